"""Odometry poses for sensor stamps: a short pose buffer with jump and order checks, and the
associator that holds masks and scans until the odometry at their stamp has arrived.

No message_filters: masks and scans look up the odometry pose nearest their own stamp. A pose
older than the newest is refused (out of order); a pose further from the previous one than the
robot can drive in the time between them is a jump: the buffer restarts from it, and the
caller drops what it built in the old odometry frame.
"""
from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PoseLookup:
    pose: np.ndarray  # 4x4 odom_T_base
    stamp: float  # the pose's stamp, seconds
    gap: float  # |pose stamp - asked stamp|, seconds


class PoseBuffer:
    def __init__(self, horizon: float = 2.0, max_gap: float = 0.1, max_speed: float = 4.0,
                 jump_tolerance: float = 0.5) -> None:
        self.horizon = horizon  # seconds of poses kept
        self.max_gap = max_gap  # a sensor stamp further than this from every pose has no pose
        self.max_speed = max_speed  # m/s the robot cannot exceed
        self.jump_tolerance = jump_tolerance  # m allowed beyond max_speed * dt
        self._stamps: deque[float] = deque()
        self._poses: deque[np.ndarray] = deque()

    def __len__(self) -> int:
        return len(self._stamps)

    @property
    def newest_stamp(self) -> float | None:
        return self._stamps[-1] if self._stamps else None

    @property
    def oldest_stamp(self) -> float | None:
        return self._stamps[0] if self._stamps else None

    def clear(self) -> None:
        self._stamps.clear()
        self._poses.clear()

    def add(self, stamp: float, pose: np.ndarray) -> str | None:
        """Store a pose; returns None, "out_of_order" (refused) or "jump" (buffer restarted from it)."""
        if self._stamps:
            last = self._stamps[-1]
            if stamp <= last:
                return "out_of_order"
            moved = math.hypot(pose[0, 3] - self._poses[-1][0, 3], pose[1, 3] - self._poses[-1][1, 3])
            if moved > self.max_speed * (stamp - last) + self.jump_tolerance:
                self.clear()
                self._stamps.append(stamp)
                self._poses.append(pose)
                return "jump"
        self._stamps.append(stamp)
        self._poses.append(pose)
        while self._stamps and self._stamps[0] < stamp - self.horizon:
            self._stamps.popleft()
            self._poses.popleft()
        return None

    def nearest(self, stamp: float) -> PoseLookup | None:
        """The pose nearest `stamp`, or None when none lies within max_gap."""
        if not self._stamps:
            return None
        stamps = self._stamps
        i = bisect.bisect_left(stamps, stamp)
        best = None
        for j in (i - 1, i):
            if 0 <= j < len(stamps):
                gap = abs(stamps[j] - stamp)
                if best is None or gap < best[0]:
                    best = (gap, j)
        gap, j = best
        if gap > self.max_gap:
            return None
        return PoseLookup(self._poses[j], stamps[j], gap)

    def covers(self, stamp: float) -> bool:
        """True once a pose at or after `stamp` arrived (the nearest pose can no longer change)."""
        return bool(self._stamps) and self._stamps[-1] >= stamp


# What became of a mask or scan handed to SensorAssociator.
INTEGRATE = "integrate"  # its pose is known: integrate it now
REPLACED = "replaced"  # a newer input of its kind came while it waited: dropped
CLEARED = "cleared"  # odometry jumped while it waited (its pose would be in the old frame): dropped
NO_POSE = "no_pose"  # odometry covers its stamp but no pose lies within max_gap: dropped
CLOCK = "clock"  # stamped further than clock_skew_limit from every odometry stamp: another clock, dropped
DROPPED_OUTCOMES = (REPLACED, CLEARED)  # never integrated through no fault of the input itself


@dataclass(frozen=True)
class Decision:
    kind: str  # "mask" or "scan"
    stamp: float  # the input's stamp, seconds
    data: object  # the decoded input, as offered
    outcome: str  # INTEGRATE, REPLACED, CLEARED, NO_POSE or CLOCK
    pose: np.ndarray | None = None  # 4x4 odom_T_base when INTEGRATE
    reference: float | None = None  # CLOCK: the odometry stamp it is furthest past (newest or oldest)

    @property
    def skew(self) -> float:
        """CLOCK: seconds from the odometry (positive: the input is ahead of it)."""
        return 0.0 if self.reference is None else self.stamp - self.reference


class SensorAssociator:
    """Pairs masks and scans with the odometry pose at their own stamp (no message_filters).

    An input whose stamp the odometry does not cover yet waits, only the newest of each kind (a
    replaced one is dropped, so a late odometry stream never builds a queue); masks also wait for
    the camera's intrinsics. Waiting inputs go out oldest first once a pose at or after their stamp
    arrived, with the nearest pose, or as NO_POSE when none lies within the buffer's max_gap. An
    input stamped more than `clock_skew_limit` from every odometry stamp (ahead of the newest or
    behind the oldest) is dropped at once as CLOCK: its driver stamps on another clock, and waiting
    would hold it forever. An odometry jump drops what waits (CLEARED).
    """

    KINDS = ("mask", "scan")

    def __init__(self, poses: PoseBuffer, clock_skew_limit: float = 5.0, camera_ready: bool = True) -> None:
        self.poses = poses
        self.clock_skew_limit = clock_skew_limit
        self.camera_ready = camera_ready  # False until the intrinsics for masks are known
        self.pending: dict[str, tuple[float, object]] = {}  # kind -> (stamp s, decoded input)

    def add_pose(self, stamp: float, pose: np.ndarray) -> tuple[str | None, list[Decision]]:
        """Store an odometry pose; (PoseBuffer.add's problem, the decisions it made possible)."""
        problem = self.poses.add(stamp, pose)
        if problem == "out_of_order":
            return problem, []
        decisions = []
        if problem == "jump":
            decisions = [Decision(kind, s, data, CLEARED) for kind, (s, data) in self._oldest_first()]
            self.pending.clear()
        return problem, decisions + self.drain()

    def set_camera_ready(self) -> list[Decision]:
        """The camera's intrinsics are known: waiting masks may go."""
        self.camera_ready = True
        return self.drain()

    def offer(self, kind: str, stamp: float, data) -> list[Decision]:
        """A decoded mask or scan; the decisions it caused (possibly none: it waits)."""
        if kind not in self.KINDS:
            raise ValueError(f"kind must be one of {self.KINDS}, got {kind!r}")
        reference = self._clock_reference(stamp)
        if reference is not None:
            return [Decision(kind, stamp, data, CLOCK, reference=reference)]
        decisions = []
        if kind in self.pending:
            old_stamp, old_data = self.pending[kind]
            decisions.append(Decision(kind, old_stamp, old_data, REPLACED))
        self.pending[kind] = (stamp, data)
        return decisions + self.drain()

    def drain(self) -> list[Decision]:
        """The waiting inputs that can go now, oldest first."""
        decisions = []
        for kind, (stamp, data) in self._oldest_first():
            reference = self._clock_reference(stamp)
            if reference is not None:
                decisions.append(Decision(kind, stamp, data, CLOCK, reference=reference))
            elif kind == "mask" and not self.camera_ready:
                continue
            elif not self.poses.covers(stamp):
                continue  # the odometry at its stamp has not arrived yet
            else:
                hit = self.poses.nearest(stamp)
                decisions.append(Decision(kind, stamp, data, NO_POSE) if hit is None else
                                 Decision(kind, stamp, data, INTEGRATE, pose=hit.pose))
            del self.pending[kind]
        return decisions

    def _oldest_first(self) -> list[tuple[str, tuple[float, object]]]:
        return sorted(self.pending.items(), key=lambda item: item[1][0])

    def _clock_reference(self, stamp: float) -> float | None:
        """The odometry stamp `stamp` lies more than clock_skew_limit beyond, or None (no odometry yet,
        or within the limit of the buffered span)."""
        newest, oldest = self.poses.newest_stamp, self.poses.oldest_stamp
        if newest is None:
            return None
        if stamp > newest + self.clock_skew_limit:
            return newest
        if stamp < oldest - self.clock_skew_limit:
            return oldest
        return None
