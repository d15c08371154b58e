"""A shortened `ganav-ros demo`: the whole stack closed-loop over real DDS reaches a near goal."""
import json

import pytest

pytest.importorskip("rclpy")

from ros_helpers import pin_domain, unique_domain

from ganav_core.bags.io import read_messages
from ganav_ros.demo import run_demo


def test_short_demo_reaches_its_goal_without_collision(tmp_path, monkeypatch):
    pin_domain(monkeypatch, unique_domain())
    out = tmp_path / "demo"
    summary = run_demo(out, goal_fraction=0.12, wall_time_limit=300, echo=lambda line: None)
    assert summary.reached, summary
    assert summary.collisions == 0 and not summary.entered_water
    assert summary.path_length_m > 4.0 and summary.on_most_navigable_surface > 0.9
    assert json.loads((out / "summary.json").read_text())["reached"] is True
    assert (out / "summary.png").stat().st_size > 10_000
    counts = {}
    for topic, _, _, _ in read_messages(out, ["/ganav/groups", "/ganav/costmap", "/cmd_vel", "/ganav/sim/pose"]):
        counts[topic] = counts.get(topic, 0) + 1
    assert set(counts) == {"/ganav/groups", "/ganav/costmap", "/cmd_vel", "/ganav/sim/pose"}
    assert counts == {k: summary.recorded[k] for k in counts}
