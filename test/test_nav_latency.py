"""`ganav bench nav --latency`: masks take effect the segmentation's wall time (measured) or a fixed
delay after their frame, stamped and posed at the frame; commands the planner's wall time later."""
import time
from dataclasses import replace

import numpy as np
import pytest

from ganav_core.costmap import Costmap
from ganav_core.errors import GanavError
from ganav_core.groups import load_grouping
from ganav_core.nav_bench import TrialConfig, run_trial
from ganav_core.nav_bench import loop as loop_module

SHORT = TrialConfig(goal_route_fraction=0.08, camera_width=160, camera_height=120, time_limit_factor=2.0)
SMOOTH = 1


class RecordingCostmap(Costmap):
    """Records, for each mask, its frame's stamp and the newest scan's stamp when it went in."""

    lags: list

    def update_scan(self, points, stamp_ns, *args, **kwargs):
        self._scan_ns = stamp_ns
        return super().update_scan(points, stamp_ns, *args, **kwargs)

    def update_mask(self, mask, stamp_ns, *args, **kwargs):
        RecordingCostmap.lags.append((getattr(self, "_scan_ns", 0) - stamp_ns) * 1e-9)
        return super().update_mask(mask, stamp_ns, *args, **kwargs)


class SlowSegmenter:
    """All smooth, after `seconds` of wall time."""

    grouping = load_grouping("rugd_6")

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds

    def __call__(self, rgb):
        time.sleep(self.seconds)
        return np.full(rgb.shape[:2], SMOOTH, np.uint8)


@pytest.fixture
def lags(monkeypatch):
    RecordingCostmap.lags = []
    monkeypatch.setattr(loop_module, "Costmap", RecordingCostmap)
    return RecordingCostmap.lags


def test_a_fixed_latency_puts_each_mask_in_that_long_after_its_frame(lags):
    run_trial("walkway", 1, "jackal", "truth", config=SHORT)
    # No latency: a mask goes in at its own tick; the newest scan then is the one before its frame.
    assert lags and all(-0.1 <= x <= 0.0 for x in lags), lags
    before = float(np.median(lags))
    lags.clear()
    run_trial("walkway", 1, "jackal", "truth", config=replace(SHORT, latency="fixed", latency_s=0.6))
    # 0.6 s later: six scans (10 Hz) later, in the same phase.
    assert len(lags) > 5 and all(abs(x - before - 0.6) < 0.021 for x in lags), (before, lags)


def test_a_measured_latency_is_the_segmenters_wall_time(lags):
    run_trial("walkway", 1, "jackal", "ganav", SlowSegmenter(0.35), config=replace(SHORT, latency="measured"))
    # 0.35 s and more of wall time (a sleep never returns early), less the 0-0.1 s the newest scan lags behind
    assert len(lags) > 5 and all(0.24 <= x <= 0.5 for x in lags), lags


def test_latency_values_parse_and_bad_ones_are_one_line():
    from ganav_core.bench.nav import latency_settings

    assert latency_settings("measured") == {"latency": "measured"}
    assert latency_settings("0.3") == {"latency": "fixed", "latency_s": 0.3}
    assert latency_settings("0") == {"latency": "none"}
    for bad in ("-1", "soon", "9"):
        with pytest.raises(GanavError, match="--latency must be 'measured' or seconds"):
            latency_settings(bad)
