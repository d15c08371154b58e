"""Bad input gets one clear error naming the problem, never a traceback."""
import subprocess
import sys

import pytest
import torch

from ganav_core.checkpoint import load_checkpoint
from ganav_core.cli import main
from ganav_core.config import load_config
from ganav_core.errors import ConfigError, GanavError
from ganav_core.model import ModelConfig, build_model


@pytest.fixture(scope="module")
def model():
    return build_model(variant="ganav-r32").eval()


@pytest.mark.parametrize("tensor,message", [
    (torch.zeros(1, 4, 32, 32), "expected 3 colour channels, got 4"),
    (torch.zeros(1, 3, 0, 32), "zero-size tensor"),
    (torch.zeros(0, 3, 32, 32), "zero-size tensor"),
    (torch.zeros(1, 3, 32, 32, dtype=torch.uint8), "expected a floating-point tensor"),
    (torch.zeros(3, 32, 32), "expected shape (batch, 3, height, width)"),
])
def test_bad_image_tensors(model, tensor, message):
    with pytest.raises(GanavError) as err:
        model(tensor)
    assert message in str(err.value)


def test_unknown_variant_and_bad_config_values_name_the_key():
    with pytest.raises(ConfigError, match=r"model\.variant: 'ganav-r64' is not allowed; use one of 'ganav-r8'"):
        load_config(ModelConfig, {"variant": "ganav-r64"}, where="model")
    with pytest.raises(ConfigError, match=r"model\.num_classes: 1 is below the minimum 2"):
        load_config(ModelConfig, {"num_classes": 1}, where="model")
    with pytest.raises(ConfigError, match=r"model\.dropout: expected a number, got 'high'"):
        load_config(ModelConfig, {"dropout": "high"}, where="model")
    with pytest.raises(ConfigError, match=r"model\.heads: unknown key; allowed keys are"):
        load_config(ModelConfig, {"heads": 6}, where="model")
    with pytest.raises(ConfigError, match=r"model\.variant"):
        build_model(variant="unet")


def test_cli_prints_one_line_for_a_bad_checkpoint(tmp_path):
    bad = tmp_path / "bad.pt"
    torch.save({"weights": torch.zeros(2)}, bad)
    with pytest.raises(GanavError, match="not a GA-Nav checkpoint"):
        load_checkpoint(bad)
    proc = subprocess.run([sys.executable, "-m", "ganav_core.cli", "export", "--checkpoint", str(bad),
                           "--onnx", str(tmp_path / "x.onnx")], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [f"ganav export: error: {bad}: not a GA-Nav checkpoint "
                                                "(no 'ganav-checkpoint' header)"]
    assert not (tmp_path / "x.onnx").exists()


def test_cli_rejects_unknown_variant_names(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["model-info", "--variant", "ganav-r64"])
    assert exit_info.value.code == 2
    assert "invalid choice: 'ganav-r64'" in capsys.readouterr().err


def test_cli_rejects_non_positive_sizes(capsys):
    assert main(["model-info", "--variant", "ganav-r32", "--size", "0", "64"]) == 2
    assert "--size: height and width must be positive" in capsys.readouterr().err


def test_a_file_system_error_is_one_line_naming_the_path(tmp_path):
    """An output folder under a broken link (an unmounted disk): one line with the path, exit 2."""
    (tmp_path / "runs").symlink_to(tmp_path / "unmounted")
    proc = subprocess.run([sys.executable, "-m", "ganav_core.cli", "sim", "dataset", "--out",
                           str(tmp_path / "runs" / "set"), "--n", "1", "--seed", "1", "--width", "64", "--height",
                           "48"], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [f"ganav sim: error: File exists: {tmp_path / 'runs'} (a link to "
                                                f"{tmp_path / 'unmounted'}, which does not exist)"]


def test_os_error_lines():
    from ganav_core.errors import os_error_line

    assert os_error_line(PermissionError(13, "Permission denied", "/data/x")) == "Permission denied: /data/x"
    moved = OSError(18, "Invalid cross-device link", "/a", None, "/b")
    assert os_error_line(moved) == "Invalid cross-device link: /a -> /b"
    assert os_error_line(OSError("disk on fire")) == "OSError (disk on fire)"
