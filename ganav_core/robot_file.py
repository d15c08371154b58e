"""A robot profile from a TF tree, and its YAML (no ROS).

`profile_from_tree` turns a ganav_core.tf_tree.TransformTree into a robot profile: `camera_mount`
from base -> the camera's optical frame (the frame its images carry; the mount stores the camera
body, x forward), `lidar_mount` from base -> the LiDAR frame its clouds carry, `robot.base_frame`,
and `robot.base_height` from base_footprint (the ground under the robot, REP-120) where the tree
has it. `profile_yaml` writes that profile over its base file, keeping every other section and
comment.
"""
from __future__ import annotations

import dataclasses
import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from .errors import GanavError
from .frames import frame_name
from .robots import CameraMount, LidarMount, RobotProfile
from .tf_tree import (
    DEFAULT_FOOTPRINT,
    TransformError,
    TransformTree,
    base_height_from_transform,
    camera_mount_from_transform,
    lidar_mount_from_transform,
)

_DECIMALS = 10  # written to the YAML: 1e-10 m and 1e-10 deg, far below any mount's accuracy


@dataclasses.dataclass(frozen=True)
class SensorFramesInTree:
    """Which of the profile's sensors a tree describes: the frame used, or None (the profile's mount stays)."""

    camera: str | None
    lidar: str | None
    footprint: str | None


def frames_in_tree(base_profile: RobotProfile, tree: TransformTree, camera_frame: str | None = None,
                   lidar_frame: str | None = None, footprint: str | None = DEFAULT_FOOTPRINT) -> SensorFramesInTree:
    """The frames `profile_from_tree` takes from the tree: a named frame must be in it (TransformError
    otherwise); an unnamed one is the profile's own `frame` where the tree has it."""
    def pick(given: str | None, profile_frame: str, what: str, hint: str) -> str | None:
        if given is not None:
            if given not in tree:
                raise TransformError(f"{what} frame {frame_name(given)!r} is not in the transform tree{hint}")
            return frame_name(given)
        return profile_frame if profile_frame in tree else None

    optical = tree.optical_frames()
    hint = f" (its optical frames: {', '.join(optical)})" if optical else f" ({tree._describe(tree.frames)})"
    return SensorFramesInTree(
        camera=pick(camera_frame, base_profile.camera_mount.frame, "camera", hint),
        lidar=pick(lidar_frame, base_profile.lidar_mount.frame, "LiDAR", f" ({tree._describe(tree.frames)})"),
        footprint=frame_name(footprint) if footprint and footprint in tree else None,
    )


def profile_from_tree(base_profile: RobotProfile, tree: TransformTree, base: str = "base_link",
                      camera_frame: str | None = None, lidar_frame: str | None = None,
                      footprint: str | None = DEFAULT_FOOTPRINT) -> RobotProfile:
    """`base_profile` with its mounts, base frame and base height from the tree.

    `camera_frame` is the optical frame the camera's images carry and `lidar_frame` the frame its
    clouds carry (None: the profile's own frames, where the tree has them; a sensor the tree lacks
    keeps the profile's mount). `robot.base_height` comes from `footprint` where the tree has it."""
    base = frame_name(base)
    if base not in tree:
        raise TransformError(f"base frame {base!r} is not in the transform tree ({tree._describe(tree.frames)})")
    found = frames_in_tree(base_profile, tree, camera_frame, lidar_frame, footprint)
    camera_mount, lidar_mount = base_profile.camera_mount, base_profile.lidar_mount
    if found.camera is not None:
        camera_mount = camera_mount_from_transform(tree.lookup(base, found.camera), found.camera)
    if found.lidar is not None:
        lidar_mount = lidar_mount_from_transform(tree.lookup(base, found.lidar), found.lidar)
    limits = dataclasses.replace(base_profile.limits, base_frame=base)
    if found.footprint is not None:
        height = base_height_from_transform(tree.lookup(base, found.footprint), base, found.footprint)
        limits = dataclasses.replace(limits, base_height=height)
    return dataclasses.replace(base_profile, limits=limits, camera_mount=camera_mount, lidar_mount=lidar_mount)


# -- YAML ------------------------------------------------------------------------------------------

def _number(value: float) -> float:
    value = round(float(value), _DECIMALS)
    return 0.0 if value == 0 else value  # no -0.0


def mount_section(mount: CameraMount | LidarMount) -> dict[str, Any]:
    """A mount as its robot-file section, in the shipped files' key order."""
    if isinstance(mount, CameraMount):
        angles = {"pitch_down_deg": mount.pitch_down_deg, "yaw_deg": mount.yaw_deg, "roll_deg": mount.roll_deg}
    else:
        angles = {"roll_deg": mount.roll_deg, "pitch_deg": mount.pitch_deg, "yaw_deg": mount.yaw_deg}
    out: dict[str, Any] = {k: _number(getattr(mount, k)) for k in ("x", "y", "z")}
    out.update({k: _number(v) for k, v in angles.items()})
    if mount.quaternion is not None:
        out["quaternion"] = [_number(q) for q in mount.quaternion]
    out["frame"] = mount.frame
    return out


_PLAIN = re.compile(r"[A-Za-z_][\w./-]*\Z")
_TOP_KEY = re.compile(r"([A-Za-z_][\w-]*)\s*:")


def _scalar(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return json.dumps(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list):
        return "[" + ", ".join(_scalar(v) for v in value) + "]"
    text = str(value)
    return text if _PLAIN.match(text) and text.lower() not in {"true", "false", "null", "yes", "no", "on", "off"} \
        else json.dumps(text)


def _blocks(lines: list[str]) -> list[tuple[str | None, int, int]]:
    """(top-level key or None, first line, end line) of each top-level block of a YAML text; a block's
    body runs over its indented and blank lines, trailing blank lines left to what follows."""
    starts = [(m.group(1), i) for i, line in enumerate(lines) if (m := _TOP_KEY.match(line))]
    out = []
    for key, start in starts:
        end = start + 1
        while end < len(lines) and (not lines[end].strip() or lines[end][:1] in " \t"):
            end += 1
        while end > start + 1 and not lines[end - 1].strip():
            end -= 1
        out.append((key, start, end))
    return out


def _comment_of(line: str) -> str:
    """The trailing comment of a `key:` line (with its spacing), or ''."""
    m = re.match(r"[^#]*?(\s+#.*)$", line)
    return m.group(1) if m else ""


def _section_lines(name: str, values: Mapping[str, Any], comment: str) -> list[str]:
    return [f"{name}:{comment}"] + [f"  {key}: {_scalar(value)}" for key, value in values.items()]


def _set_key(lines: list[str], start: int, end: int, key: str, value: Any) -> list[str]:
    """The block lines[start:end] with `key: value` set (the line's comment kept) or appended."""
    block = lines[start:end]
    pattern = re.compile(rf"^(\s+){re.escape(key)}\s*:")
    for i, line in enumerate(block[1:], 1):
        m = pattern.match(line)
        if m:
            block[i] = f"{m.group(1)}{key}: {_scalar(value)}{_comment_of(line)}"
            return block
    indents = [re.match(r"\s+", line).group(0) for line in block[1:] if line.strip() and not line.lstrip()
               .startswith("#")]
    block.append(f"{indents[0] if indents else '  '}{key}: {_scalar(value)}")
    return block


def profile_sections(base: RobotProfile, profile: RobotProfile) -> dict[str, dict[str, Any]]:
    """What `profile_yaml` changes: {"robot": {key: value}, "camera_mount": {...}, "lidar_mount": {...}},
    only the sections and keys that differ from `base`."""
    out: dict[str, dict[str, Any]] = {}
    robot = {k: getattr(profile.limits, k) for k in ("base_frame", "base_height")
             if getattr(profile.limits, k) != getattr(base.limits, k) or k == "base_frame"}
    if "base_height" in robot:
        robot["base_height"] = _number(robot["base_height"])
    out["robot"] = robot
    for name in ("camera_mount", "lidar_mount"):
        if getattr(profile, name) != getattr(base, name):
            out[name] = mount_section(getattr(profile, name))
    return out


def profile_yaml(base_text: str, base: RobotProfile, profile: RobotProfile, header: str = "",
                 comments: Mapping[str, str] | None = None) -> str:
    """The robot file `base_text` (of `base`) with `profile`'s base frame, base height and mounts; every
    other section, key and comment stays. `header` goes on top as comment lines; `comments` gives a
    trailing comment per replaced section. Falls back to a plain YAML dump where the file's layout
    (flow style, anchors) does not allow an in-place edit."""
    document = yaml.safe_load(base_text) or {}
    if not isinstance(document, Mapping):
        raise GanavError("a robot file must be a mapping of sections")
    changes = profile_sections(base, profile)
    expected = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in document.items()}
    expected["robot"] = {**(expected.get("robot") or {}), **changes["robot"]}
    for name in ("camera_mount", "lidar_mount"):
        if name in changes:
            expected[name] = changes[name]
    header_lines = [f"# {line}".rstrip() for line in header.splitlines()] if header else []
    edited = _edit_in_place(base_text.splitlines(), changes, comments or {})
    if edited is not None:
        text = "\n".join(header_lines + edited) + "\n"
        try:
            if yaml.safe_load(text) == expected:
                return text
        except yaml.YAMLError:
            pass
    return "\n".join(header_lines) + ("\n" if header_lines else "") + yaml.safe_dump(
        expected, sort_keys=False, default_flow_style=None)


def _edit_in_place(lines: list[str], changes: Mapping[str, Mapping[str, Any]],
                   comments: Mapping[str, str]) -> list[str] | None:
    """The file's lines with the changed sections and keys replaced; None where it has no block-style
    robot section to edit."""
    for name in ("camera_mount", "lidar_mount", "robot"):
        if name not in changes:
            continue
        block = next(((s, e) for key, s, e in _blocks(lines) if key == name), None)
        if name == "robot":
            if block is None:
                return None
            start, end = block
            new = lines[start:end]
            for key, value in changes["robot"].items():
                new = _set_key(new, 0, len(new), key, value)
        else:
            comment = f"  # {comments[name]}" if name in comments else (_comment_of(lines[block[0]]) if block else "")
            new = _section_lines(name, changes[name], comment)
            if block is None:  # a new section at the end
                start = end = len(lines)
                new = [""] + new
            else:
                start, end = block
        lines = lines[:start] + new + lines[end:]
    return lines


def write_profile(base_path: str | Path, base: RobotProfile, profile: RobotProfile, out: str | Path,
                  header: str = "", comments: Mapping[str, str] | None = None) -> Path:
    """Write `profile` as a robot file at `out`, built from the base profile's file (see profile_yaml)."""
    base_path, out = Path(base_path), Path(out)
    try:
        text = base_path.read_text()
    except OSError as exc:
        raise GanavError(f"{base_path}: cannot read ({exc.strerror or exc})") from exc
    result = profile_yaml(text, base, profile, header, comments)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(result)
    except OSError as exc:
        raise GanavError(f"{out}: cannot write ({exc.strerror or exc})") from exc
    return out
