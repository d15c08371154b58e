"""Where the shipped files live, for an editable checkout and for an installed package alike."""
from __future__ import annotations

import os
import sys
from pathlib import Path

CORE_DIR = Path(__file__).resolve().parent
WEIGHTS_DIR = CORE_DIR / "weights"


def params_dir() -> Path:
    """The `params/` folder: $GANAV_PARAMS, the checkout's, a colcon install's or pip's share/ganav_ros/params."""
    env = os.environ.get("GANAV_PARAMS")
    if env:
        return Path(env)
    checkout = CORE_DIR.parent / "params"
    if checkout.is_dir():
        return checkout
    # colcon: <install>/ganav_ros/lib/pythonX.Y/site-packages/ganav_core -> <install>/ganav_ros/share/ganav_ros
    colcon = CORE_DIR.parents[3] / "share" / "ganav_ros" / "params" if len(CORE_DIR.parents) > 3 else None
    if colcon is not None and colcon.is_dir():
        return colcon
    return Path(sys.prefix) / "share" / "ganav_ros" / "params"
