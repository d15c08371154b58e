"""The typed config loader: every bad key or value is named with what is allowed."""
from dataclasses import dataclass, field
from typing import Literal

import pytest

from ganav_core.config import config_to_dict, load_config, load_config_file
from ganav_core.errors import ConfigError, GanavError


@dataclass(frozen=True)
class Mount:
    height: float = field(default=0.5, metadata={"min": 0.0})
    offset: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class Example:
    backend: Literal["torch", "onnxruntime"] = "torch"
    threads: int = field(default=2, metadata={"min": 1, "max": 64})
    mount: Mount = Mount()
    topics: list[str] = field(default_factory=list)
    checkpoint: str | None = None


def test_defaults_and_nested_values_load():
    cfg = load_config(Example, {"threads": 4, "mount": {"height": 1, "offset": [0.1, -0.2]}, "topics": ["/a"]})
    assert cfg == Example(threads=4, mount=Mount(1.0, (0.1, -0.2)), topics=["/a"])
    assert isinstance(cfg.mount.height, float)
    assert load_config(Example, config_to_dict(cfg)) == cfg


@pytest.mark.parametrize("data,message", [
    ({"backend": "tensorrt"}, "node.backend: 'tensorrt' is not allowed; use one of 'torch', 'onnxruntime'"),
    ({"threads": 0}, "node.threads: 0 is below the minimum 1"),
    ({"threads": 2.5}, "node.threads: expected an integer, got 2.5"),
    ({"threads": True}, "node.threads: expected an integer, got True"),
    ({"mount": {"height": -1}}, "node.mount.height: -1.0 is below the minimum 0.0"),
    ({"mount": {"offset": [1]}}, "node.mount.offset: expected 2 values, got 1"),
    ({"mount": {"tilt": 3}}, "node.mount.tilt: unknown key; allowed keys are height, offset"),
    ({"checkpoint": 5}, "node.checkpoint: 5 is not str or null"),
])
def test_bad_values_name_the_key_and_the_allowed_values(data, message):
    with pytest.raises(ConfigError) as err:
        load_config(Example, data, where="node")
    assert str(err.value) == message


def test_ros_parameter_files_and_file_errors(tmp_path):
    good = tmp_path / "seg.yaml"
    good.write_text("segmentation_node:\n  ros__parameters:\n    backend: onnxruntime\n    threads: 3\n")
    assert load_config_file(Example, good) == Example(backend="onnxruntime", threads=3)
    wildcard = tmp_path / "all.yaml"
    wildcard.write_text("/**:\n  ros__parameters:\n    threads: 5\n")
    assert load_config_file(Example, wildcard).threads == 5
    bad = tmp_path / "bad.yaml"
    bad.write_text("segmentation_node:\n  ros__parameters:\n    threads: many\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: threads: expected an integer, got 'many'"):
        load_config_file(Example, bad)
    broken = tmp_path / "broken.yaml"
    broken.write_text("a: [1, 2\n")
    with pytest.raises(GanavError, match=r"broken\.yaml: not valid YAML at line"):
        load_config_file(Example, broken)
    with pytest.raises(GanavError, match="cannot read"):
        load_config_file(Example, tmp_path / "missing.yaml")
