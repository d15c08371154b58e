"""Where the shipped files live, for an editable checkout and for an installed package alike."""
from __future__ import annotations

import os
import sys
from pathlib import Path

CORE_DIR = Path(__file__).resolve().parent
WEIGHTS_DIR = CORE_DIR / "weights"


def params_dir() -> Path:
    """The `params/` folder: $GANAV_PARAMS, the checkout's, or the installed share/ganav_ros/params."""
    env = os.environ.get("GANAV_PARAMS")
    if env:
        return Path(env)
    checkout = CORE_DIR.parent / "params"
    if checkout.is_dir():
        return checkout
    return Path(sys.prefix) / "share" / "ganav_ros" / "params"
