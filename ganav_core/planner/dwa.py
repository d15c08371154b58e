"""Dynamic window approach (TERP's velocity controller), vectorised over samples and rollout steps.

Each call samples (v, w) on a grid over the velocities reachable within `dt` under the robot's
accelerations, rolls every sample out over the horizon at once (numpy, the velocity ramping to the
sample under the acceleration limits), rejects rollouts through lethal or inflated cells, and
scores the rest: progress along the path, distance from it and heading against it at the end,
mean cost under the rollout, clearance and speed. The robot rotates in place while the heading
error to the lookahead point is large, and stops inside the goal tolerance. Commands move the
current velocity by at most acceleration x control_period.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import arc_lengths
from ..robots import RobotProfile
from .config import ControllerConfig
from .costs import PlanningGrid
from .states import ControllerStatus


def wrap(angle):
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class Command:
    v: float  # m/s forward
    w: float  # rad/s counter-clockwise
    status: ControllerStatus
    valid_samples: int = 0
    samples: int = 0
    heading_error: float = 0.0


@dataclass
class Rollouts:
    """Every sample's trajectory: (S,) sample velocities, (S, T) poses and the velocities driven."""

    v: np.ndarray
    w: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray


def _ramp(current: float, target: np.ndarray, rate: float, t: np.ndarray) -> np.ndarray:
    """(S, T) velocity at times t ramping from `current` towards each target at most `rate` per second."""
    return current + np.clip(target[:, None] - current, -rate * t[None, :], rate * t[None, :])


class DwaController:
    """`command(pgrid, pose, velocity, path, goal, goal_is_final) -> Command`; keeps the rotate-in-place state."""

    def __init__(self, config: ControllerConfig, profile: RobotProfile) -> None:
        self.config = config
        self.v_max = min(config.cruise_speed, profile.max_linear_velocity)
        self.w_max = min(config.max_turn_rate, profile.max_angular_velocity)
        self.a_v = profile.linear_acceleration
        self.a_w = profile.angular_acceleration
        steps = max(1, int(round(config.horizon / config.rollout_step)))
        self.step = config.horizon / steps
        self.times = np.arange(1, steps + 1) * self.step  # end of each rollout step
        self.rotating = False

    def reset(self) -> None:
        self.rotating = False

    # -- pieces ---------------------------------------------------------------------------------
    def window(self, v: float, w: float, goal_distance: float | None) -> tuple[np.ndarray, np.ndarray]:
        """(S,) sampled (v, w): a grid over the dynamic window, w = 0 included when inside it."""
        cfg = self.config
        v_cap = self.v_max
        if goal_distance is not None:  # able to stop at the goal under the deceleration limit
            v_cap = min(v_cap, math.sqrt(2.0 * self.a_v * max(goal_distance, 0.0)))
        v_hi = min(v_cap, v + self.a_v * cfg.dt)
        v_lo = min(max(0.0, v - self.a_v * cfg.dt), v_hi)
        w_hi = min(self.w_max, w + self.a_w * cfg.dt)
        w_lo = max(-self.w_max, w - self.a_w * cfg.dt)
        if w_lo > w_hi:
            w_lo = w_hi = float(np.clip(w, -self.w_max, self.w_max))
        vs = np.linspace(max(v_lo, 0.0), max(v_hi, 0.0), cfg.linear_samples)
        ws = np.linspace(w_lo, w_hi, cfg.angular_samples)
        if w_lo <= 0.0 <= w_hi:
            ws[np.argmin(np.abs(ws))] = 0.0
        vv, ww = np.meshgrid(vs, ws, indexing="ij")
        return vv.ravel(), ww.ravel()

    def rollout(self, x: float, y: float, yaw: float, v: float, w: float, vs: np.ndarray, ws: np.ndarray) -> Rollouts:
        """Integrate every sample at once (midpoint rule, velocities ramping under the accelerations)."""
        mid = self.times - 0.5 * self.step
        v_t = _ramp(v, vs, self.a_v, mid)
        w_t = _ramp(w, ws, self.a_w, mid)
        dyaw = w_t * self.step
        yaw_t = yaw + np.cumsum(dyaw, axis=1)
        heading = yaw_t - 0.5 * dyaw
        x_t = x + np.cumsum(v_t * self.step * np.cos(heading), axis=1)
        y_t = y + np.cumsum(v_t * self.step * np.sin(heading), axis=1)
        return Rollouts(vs, ws, x_t, y_t, yaw_t)

    def _limited(self, v: float, w: float, v_target: float, w_target: float) -> tuple[float, float]:
        period = self.config.control_period
        v_cmd = v + float(np.clip(v_target - v, -self.a_v * period, self.a_v * period))
        w_cmd = w + float(np.clip(w_target - w, -self.a_w * period, self.a_w * period))
        return float(np.clip(v_cmd, 0.0, self.v_max)), float(np.clip(w_cmd, -self.w_max, self.w_max))

    # -- the command ----------------------------------------------------------------------------
    def command(self, pgrid: PlanningGrid, pose: tuple[float, float, float], velocity: tuple[float, float],
                path: np.ndarray, goal: tuple[float, float], goal_is_final: bool = True) -> Command:
        cfg = self.config
        x, y, yaw = (float(p) for p in pose)
        v, w = (float(u) for u in velocity)
        goal_distance = math.hypot(goal[0] - x, goal[1] - y)
        if goal_is_final and goal_distance < cfg.goal_tolerance:
            self.rotating = False
            return Command(0.0, 0.0, ControllerStatus.GOAL_REACHED)
        path = np.asarray(path, float)
        if len(path) < 2:
            path = np.asarray([[x, y], goal], float)
        arc = arc_lengths(path)
        here = int(np.argmin(np.hypot(path[:, 0] - x, path[:, 1] - y)))
        s0 = arc[here]
        ahead = np.nonzero(arc >= s0 + cfg.lookahead)[0]
        target = path[ahead[0]] if ahead.size else path[-1]
        heading_error = float(wrap(math.atan2(target[1] - y, target[0] - x) - yaw))
        threshold = cfg.rotate_in_place_above
        if self.rotating and abs(heading_error) < 0.5 * threshold:
            self.rotating = False
        elif not self.rotating and abs(heading_error) > threshold:
            self.rotating = True
        if self.rotating:
            v_cmd, w_cmd = self._limited(v, w, 0.0, float(np.clip(1.5 * heading_error, -self.w_max, self.w_max)))
            return Command(v_cmd, w_cmd, ControllerStatus.ROTATING, heading_error=heading_error)

        vs, ws = self.window(v, w, goal_distance if goal_is_final else None)
        roll = self.rollout(x, y, yaw, v, w, vs, ws)
        row, col, inside = pgrid.lookup(roll.x, roll.y)
        blocked = pgrid.blocked[row, col] & inside
        r0, c0, in0 = pgrid.lookup(x, y)
        if in0 and pgrid.blocked[r0, c0]:
            # Already inside inflated cells: allow moves that get no closer to the lethal cells.
            clearance = pgrid.clearance[row, col]
            blocked = inside & (pgrid.lethal[row, col] | (blocked & (clearance < pgrid.clearance[r0, c0] - 1e-3)))
        valid = ~blocked.any(axis=1)
        n_valid = int(valid.sum())
        if n_valid == 0:
            return Command(0.0, 0.0, ControllerStatus.BLOCKED, 0, len(vs), heading_error)

        cost = np.where(inside, pgrid.cost[row, col], pgrid.outside_cost).mean(axis=1) / 100.0
        clear = np.where(inside, pgrid.clearance[row, col], cfg.clearance_cap).min(axis=1)
        clear = np.clip(clear, 0.0, cfg.clearance_cap) / cfg.clearance_cap
        # Progress: where each rollout's end projects onto the nearby part of the path.
        reach = self.v_max * cfg.horizon
        near = np.nonzero((arc >= s0 - 0.5) & (arc <= s0 + reach + 1.0))[0]
        seg = path[near]
        ex, ey = roll.x[:, -1], roll.y[:, -1]
        d = np.hypot(ex[:, None] - seg[None, :, 0], ey[:, None] - seg[None, :, 1])
        j = np.argmin(d, axis=1)
        cross = d[np.arange(len(j)), j]
        progress = (arc[near][j] - s0) / max(reach, 1e-6)
        k = near[j]
        a, b = path[np.maximum(k - 1, 0)], path[np.minimum(k + 1, len(path) - 1)]
        tangent = np.arctan2(b[:, 1] - a[:, 1], b[:, 0] - a[:, 0])
        heading = np.abs(wrap(roll.yaw[:, -1] - tangent))
        score = (cfg.progress_weight * progress - cfg.path_distance_weight * cross - cfg.heading_weight * heading
                 - cfg.terrain_cost_weight * cost + cfg.clearance_weight * clear
                 + cfg.speed_weight * vs / max(self.v_max, 1e-6))
        score = np.where(valid, score, -np.inf)
        best = int(np.argmax(score))
        v_cmd, w_cmd = self._limited(v, w, float(vs[best]), float(ws[best]))
        return Command(v_cmd, w_cmd, ControllerStatus.DRIVING, n_valid, len(vs), heading_error)
