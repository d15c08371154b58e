"""SensorAssociator (ganav_core/costmap/poses.py): masks and scans paired with the odometry pose at
their own stamp, hand-computed cases, and a random stream checked against a brute-force oracle."""
import numpy as np
import pytest

from ganav_core.costmap import CLEARED, CLOCK, INTEGRATE, NO_POSE, REPLACED, PoseBuffer, SensorAssociator
from ganav_core.geometry import planar_pose_matrix


def _associator(camera_ready=True, max_gap=0.05, clock_skew_limit=5.0, horizon=2.0):
    buffer = PoseBuffer(horizon=horizon, max_gap=max_gap, max_speed=2.0, jump_tolerance=0.3)
    return SensorAssociator(buffer, clock_skew_limit=clock_skew_limit, camera_ready=camera_ready)


def _pose(x):
    return planar_pose_matrix(x, 0.0, 0.0)


def _summary(decisions):
    """(kind, stamp, outcome, pose x or None) of each decision."""
    return [(d.kind, d.stamp, d.outcome, None if d.pose is None else round(float(d.pose[0, 3]), 6))
            for d in decisions]


def test_an_input_waits_for_the_odometry_at_its_stamp_then_takes_the_nearest_pose():
    a = _associator()
    assert a.add_pose(10.00, _pose(0.0)) == (None, [])
    assert a.offer("scan", 10.05, "scan A") == []  # no pose at or after 10.05 yet: it waits
    assert set(a.pending) == {"scan"}
    problem, decisions = a.add_pose(10.04, _pose(0.04))
    assert problem is None and decisions == []  # 10.04 still does not cover 10.05
    problem, decisions = a.add_pose(10.08, _pose(0.08))
    # 10.05 lies 0.01 from 10.04 and 0.03 from 10.08
    assert _summary(decisions) == [("scan", 10.05, INTEGRATE, 0.04)]
    assert decisions[0].data == "scan A" and a.pending == {}
    # Covered already: integrated at once, with the nearest pose (10.07 is nearer 10.08).
    assert _summary(a.offer("mask", 10.07, "mask")) == [("mask", 10.07, INTEGRATE, 0.08)]
    assert _summary(a.offer("scan", 10.01, "scan B")) == [("scan", 10.01, INTEGRATE, 0.0)]


def test_waiting_inputs_go_oldest_first_whatever_order_they_came_in():
    a = _associator()
    a.add_pose(20.0, _pose(0.0))
    assert a.offer("mask", 20.09, "mask") == []
    assert a.offer("scan", 20.03, "scan") == []  # arrived later, stamped earlier
    # Odometry out of order is refused and decides nothing.
    assert a.add_pose(19.9, _pose(0.0)) == ("out_of_order", [])
    problem, decisions = a.add_pose(20.10, _pose(0.1))
    assert problem is None
    assert _summary(decisions) == [("scan", 20.03, INTEGRATE, 0.0), ("mask", 20.09, INTEGRATE, 0.1)]


def test_only_the_newest_of_each_kind_waits_and_a_replaced_one_is_dropped():
    a = _associator()
    a.add_pose(30.0, _pose(0.0))
    assert a.offer("scan", 30.02, "scan 1") == []
    assert a.offer("mask", 30.03, "mask 1") == []  # another kind: replaces nothing
    replaced = a.offer("scan", 30.04, "scan 2")
    assert _summary(replaced) == [("scan", 30.02, REPLACED, None)] and replaced[0].data == "scan 1"
    replaced = a.offer("scan", 30.01, "scan 3")  # the newest to arrive waits, even if stamped earlier
    assert replaced[0].data == "scan 2" and replaced[0].outcome == REPLACED
    _, decisions = a.add_pose(30.05, _pose(0.1))
    assert [(d.data, d.outcome) for d in decisions] == [("scan 3", INTEGRATE), ("mask 1", INTEGRATE)]


def test_a_mask_waits_for_the_camera_intrinsics_while_scans_go_on():
    a = _associator(camera_ready=False)
    a.add_pose(40.0, _pose(0.0))
    a.add_pose(40.1, _pose(0.2))
    assert a.offer("mask", 40.02, "mask 1") == []  # covered, but no intrinsics yet
    assert _summary(a.offer("scan", 40.03, "scan")) == [("scan", 40.03, INTEGRATE, 0.0)]
    assert _summary(a.offer("mask", 40.09, "mask 2")) == [("mask", 40.02, REPLACED, None)]
    assert _summary(a.set_camera_ready()) == [("mask", 40.09, INTEGRATE, 0.2)]
    assert a.pending == {} and a.set_camera_ready() == []


def test_no_pose_within_max_gap_drops_the_input_once_odometry_covers_it():
    a = _associator(max_gap=0.1)
    a.add_pose(50.0, _pose(0.0))
    assert a.offer("scan", 50.25, "scan") == []
    _, decisions = a.add_pose(50.5, _pose(0.5))  # covers 50.25, but both poses are 0.25 s away
    assert _summary(decisions) == [("scan", 50.25, NO_POSE, None)]
    # Behind the oldest pose (within the clock limit): no pose, at once.
    assert _summary(a.offer("mask", 49.5, "mask")) == [("mask", 49.5, NO_POSE, None)]
    assert _summary(a.offer("scan", 50.42, "scan")) == [("scan", 50.42, INTEGRATE, 0.5)]  # 0.08 s away


def test_an_odometry_jump_drops_what_waits():
    a = _associator()
    a.add_pose(60.0, _pose(0.0))
    a.offer("scan", 60.15, "scan")
    a.offer("mask", 60.3, "mask")
    problem, decisions = a.add_pose(60.2, _pose(25.0))  # 25 m in 0.2 s
    assert problem == "jump"
    assert _summary(decisions) == [("scan", 60.15, CLEARED, None), ("mask", 60.3, CLEARED, None)]
    assert a.pending == {} and len(a.poses) == 1
    # The buffer restarted from the jump: the next input takes the new frame's pose.
    assert _summary(a.offer("scan", 60.19, "scan")) == [("scan", 60.19, INTEGRATE, 25.0)]


def test_a_stamp_far_from_every_odometry_stamp_is_a_clock_problem_dropped_at_once():
    a = _associator(clock_skew_limit=5.0)
    a.add_pose(1000.0, _pose(0.0))
    a.add_pose(1000.1, _pose(0.1))
    behind = a.offer("scan", 1000.0 - 3600.0, "old scan")  # an hour before the oldest pose
    assert _summary(behind) == [("scan", -2600.0, CLOCK, None)]
    assert behind[0].reference == 1000.0 and behind[0].skew == pytest.approx(-3600.0)
    ahead = a.offer("mask", 1000.1 + 5.5, "mask from the future")
    assert ahead[0].outcome == CLOCK and ahead[0].reference == 1000.1 and ahead[0].skew == pytest.approx(5.5)
    assert a.pending == {}  # neither is left waiting
    # Within the limit of the newest pose it waits as usual; within the limit behind the oldest: no pose.
    assert a.offer("mask", 1000.1 + 4.5, "mask") == [] and set(a.pending) == {"mask"}
    assert _summary(a.offer("scan", 1000.0 - 4.5, "scan")) == [("scan", 995.5, NO_POSE, None)]


def test_inputs_that_came_before_any_odometry_are_clock_checked_when_it_arrives():
    a = _associator(camera_ready=False)
    assert a.offer("scan", 5000.0, "scan") == []  # no odometry: nothing to compare with, it waits
    assert a.offer("mask", 1000.05, "mask") == []
    _, decisions = a.add_pose(1000.0, _pose(0.0))
    # The scan is 4000 s ahead (dropped although not covered); the mask, near, still waits for the camera.
    assert _summary(decisions) == [("scan", 5000.0, CLOCK, None)] and decisions[0].skew == pytest.approx(4000.0)
    assert set(a.pending) == {"mask"}
    a.add_pose(1000.1, _pose(0.1))
    assert _summary(a.set_camera_ready()) == [("mask", 1000.05, INTEGRATE, 0.0)]


def test_an_unknown_kind_is_refused():
    with pytest.raises(ValueError, match="kind must be one of"):
        _associator().offer("radar", 1.0, None)


def test_a_random_stream_matches_a_brute_force_oracle():
    """Every input ends exactly once (integrated with the truly nearest pose, replaced, no pose) or
    still waits at the end; what is integrated goes out in stamp order within each call."""
    rng = np.random.default_rng(7)
    max_gap, horizon = 0.03, 1.0
    a = _associator(max_gap=max_gap, horizon=horizon, clock_skew_limit=50.0)
    poses: list[tuple[float, float]] = []  # (stamp, x) of every pose the buffer accepted
    ended: dict[int, str] = {}
    t = 0.0
    for step in range(600):
        if rng.random() < 0.5:
            t += float(rng.uniform(0.005, 0.06))
            problem, decisions = a.add_pose(t, _pose(0.5 * t))
            assert problem is None
            poses.append((t, 0.5 * t))
        else:
            kind = "mask" if rng.random() < 0.5 else "scan"
            stamp = t + float(rng.uniform(-0.3, 0.1))
            decisions = a.offer(kind, stamp, step)
        integrated = [d.stamp for d in decisions if d.outcome == INTEGRATE]
        assert integrated == sorted(integrated)
        for d in decisions:
            assert d.data not in ended, "an input ended twice"
            ended[d.data] = d.outcome
            if d.outcome in (INTEGRATE, NO_POSE):
                kept = [(s, x) for s, x in poses if s >= t - horizon]  # what the buffer still holds
                assert kept[-1][0] >= d.stamp  # the odometry covered it
                gap, x = min((abs(s - d.stamp), x) for s, x in kept)
                if d.outcome == INTEGRATE:
                    assert gap <= max_gap and d.pose[0, 3] == pytest.approx(x)
                else:
                    assert gap > max_gap
            else:
                assert d.outcome == REPLACED
    waiting = {data for _, data in a.pending.values()}
    assert not waiting & set(ended)
    assert {INTEGRATE, NO_POSE, REPLACED} <= set(ended.values())
