"""A short buffer of odometry poses: the pose nearest a sensor stamp, with jump and order checks.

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
