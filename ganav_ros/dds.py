"""The DDS environment: the user's on a robot, pinned to this host for our own jobs.

Nodes, `ganav-ros launch`, `replay` and `record` run with the DDS settings the user set
(`ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE`, `ROS_STATIC_PEERS`, `RMW_IMPLEMENTATION`,
`FASTRTPS_DEFAULT_PROFILES_FILE`) and never overwrite them; only where the discovery range is
unset do they pick LOCALHOST (drivers on the same computer are still found) and say so. The
domain is never chosen for the user: unset means ROS's own default, 0.

Self-contained jobs (the demo, the benchmarks, the tests) are different: they must never reach
another computer, so they force localhost discovery and a domain of their own (`pinned_environment`).

Everything here works on a plain mapping, so tests check the rules without touching DDS, and the
process environment is changed only by `apply`, before rclpy creates its first context.
"""
from __future__ import annotations

import os
from collections.abc import Mapping, MutableMapping
from dataclasses import dataclass
from pathlib import Path

from ganav_core.paths import params_dir

DDS_VARIABLES = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS", "RMW_IMPLEMENTATION",
                 "FASTRTPS_DEFAULT_PROFILES_FILE")
DEFAULT_RMW = "rmw_fastrtps_cpp"  # ROS 2 Jazzy's default
DEMO_DOMAIN_ID = 57  # the demo's and the Makefile's domain where the user chose none


def large_frames_profile() -> Path:
    """The shipped Fast DDS profile: shared memory sized for 1280 x 720 rgb8 frames, UDP on loopback."""
    return params_dir() / "dds" / "fastdds_large_frames.xml"


@dataclass(frozen=True)
class DdsSettings:
    """What a process runs with, and which of it was chosen for the user rather than by them."""

    domain_id: str  # as ROS reads it: "0" when unset
    discovery_range: str
    static_peers: str
    rmw: str
    profiles_file: str  # "" = none: Fast DDS's built-in transports (shared memory segments of 512 kB)
    chosen: tuple[str, ...] = ()  # variables set here, not by the user

    def describe(self) -> str:
        """One line for a node's start-up log."""
        def origin(var: str, unset: str) -> str:
            return " (chosen here: it was unset)" if var in self.chosen else unset

        domain = self.domain_id + ("" if self.domain_id != "0" else " (ROS_DOMAIN_ID unset: ROS's default)")
        text = (f"DDS: domain {domain}, discovery range {self.discovery_range}"
                f"{origin('ROS_AUTOMATIC_DISCOVERY_RANGE', '')}")
        if self.discovery_range == "LOCALHOST" and "ROS_AUTOMATIC_DISCOVERY_RANGE" in self.chosen:
            text += "; set ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET to reach other computers"
        if self.static_peers:
            text += f", static peers {self.static_peers}"
        text += f", RMW {self.rmw}{origin('RMW_IMPLEMENTATION', '')}"
        profile = self.profiles_file or ("none (Fast DDS defaults: raw frames over 512 kB may be lost; "
                                         "docs/robot.md, large frames)")
        return text + f", profile {profile}{origin('FASTRTPS_DEFAULT_PROFILES_FILE', '')}"


def _settings(env: Mapping[str, str], chosen: tuple[str, ...]) -> DdsSettings:
    return DdsSettings(domain_id=env.get("ROS_DOMAIN_ID") or "0",
                       discovery_range=env.get("ROS_AUTOMATIC_DISCOVERY_RANGE") or "SYSTEM_DEFAULT",
                       static_peers=env.get("ROS_STATIC_PEERS", ""),
                       rmw=env.get("RMW_IMPLEMENTATION") or f"{DEFAULT_RMW} (ROS's default)",
                       profiles_file=env.get("FASTRTPS_DEFAULT_PROFILES_FILE", ""), chosen=chosen)


def user_environment(env: Mapping[str, str], default_profile: bool = False,
                     profile_file: str | Path | None = None) -> tuple[dict[str, str], DdsSettings]:
    """What a node or a user-facing tool adds to `env`: LOCALHOST where the range is unset, and with
    `default_profile` the shipped large-frames profile where no profile file is set and discovery
    stays on this host. Nothing the user set is changed. Returns (variables to set, the settings
    the process then runs with). `profile_file`: where the shipped profile is (default: this install's)."""
    add: dict[str, str] = {}
    if not env.get("ROS_AUTOMATIC_DISCOVERY_RANGE"):
        add["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    local = (env.get("ROS_AUTOMATIC_DISCOVERY_RANGE") or "LOCALHOST").upper() == "LOCALHOST"
    # The shipped profile's UDP is bound to loopback: it would cut a SUBNET set-up off its other computers.
    if default_profile and local and not env.get("FASTRTPS_DEFAULT_PROFILES_FILE"):
        add["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(profile_file or large_frames_profile())
    merged = {**env, **add}
    return add, _settings(merged, tuple(add))


def pinned_environment(env: Mapping[str, str], domain_id: int | None = None, default_profile: bool = True,
                       default_domain: int = DEMO_DOMAIN_ID,
                       default_rmw: str | None = None) -> tuple[dict[str, str], DdsSettings]:
    """For the demo, benchmarks and tests: localhost discovery always, and a domain of their own
    (`domain_id`, else the one already set, else `default_domain`), the shipped profile unless one is
    set, and `default_rmw` (if given) where no RMW is set."""
    add = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    if domain_id is not None:
        add["ROS_DOMAIN_ID"] = str(domain_id)
    elif not env.get("ROS_DOMAIN_ID"):
        add["ROS_DOMAIN_ID"] = str(default_domain)
    if default_rmw and not env.get("RMW_IMPLEMENTATION"):
        add["RMW_IMPLEMENTATION"] = default_rmw
    if default_profile and not env.get("FASTRTPS_DEFAULT_PROFILES_FILE"):
        add["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(large_frames_profile())
    merged = {**env, **add}
    return add, _settings(merged, tuple(k for k in add if not env.get(k)))


def profile_environment(env: Mapping[str, str], with_profile: bool) -> dict[str, str]:
    """A copy of `env` with the shipped profile (replacing any other), or with no profile file at all
    (an empty variable would make Fast DDS report an unreadable file): the two set-ups a benchmark or
    test compares."""
    out = dict(env)
    if with_profile:
        out["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(large_frames_profile())
    else:
        out.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    return out


def apply(add: Mapping[str, str], environ: MutableMapping[str, str] | None = None) -> None:
    """Set the variables in the process environment (before rclpy.init reads them)."""
    target = os.environ if environ is None else environ
    target.update(add)


def prepare_node_environment(default_profile: bool = False) -> DdsSettings:
    """A node's start: the user's settings, LOCALHOST where the range is unset."""
    add, settings = user_environment(os.environ, default_profile)
    apply(add)
    return settings


def pin_to_localhost(domain_id: int | None = None, default_profile: bool = True,
                     default_domain: int = DEMO_DOMAIN_ID, default_rmw: str | None = None) -> DdsSettings:
    """The demo's, the benchmarks' and the test run's start: localhost discovery in a domain of their own."""
    add, settings = pinned_environment(os.environ, domain_id, default_profile, default_domain, default_rmw)
    apply(add)
    return settings
