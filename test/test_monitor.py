"""A node's /diagnostics figures: counters, output rate and latency windows (ganav_core.monitor)."""
import numpy as np
import pytest

from ganav_core.monitor import StreamHealth


def test_latency_figures_cover_the_last_window_samples_only():
    clock = iter(np.arange(0.0, 100.0, 0.1)).__next__
    health = StreamHealth(window=4, clock=clock)
    for ms in (100, 100, 100, 1, 2, 3, 4):  # a slow phase, then a fast one
        health.on_output(inference=ms / 1e3)
    health.add_latency("publish", 0.5)
    snap = health.snapshot()
    assert snap["inference.median_ms"] == pytest.approx(np.median([1, 2, 3, 4]))
    assert snap["inference.max_ms"] == pytest.approx(4.0)
    assert snap["publish.median_ms"] == pytest.approx(500.0)
    assert snap["processed"] == 7  # counters count everything
    assert snap["rate_hz"] == pytest.approx(10.0)  # the last 4 outputs, 0.1 s apart


def test_the_latency_bench_reads_each_phase_from_fewer_samples_than_it_holds():
    from ganav_ros.latency_bench import StackBenchConfig

    for phase_s, rates, expected in ((8.0, (10.0, 30.0), 40), (8.0, (5.0,), 26), (1.5, (10.0, 30.0), 10)):
        cfg = StackBenchConfig(phase_s=phase_s, rates_hz=rates)
        assert cfg.stats_window == expected
        assert cfg.stats_window <= max(10, phase_s * min(rates) * 2 / 3)
