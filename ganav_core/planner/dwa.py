"""Dynamic window approach (TERP's velocity controller), vectorised over samples and rollout steps.

Each call samples (v, w) on a grid over the velocities reachable within `dt` under the robot's
accelerations, rolls every sample out over the horizon at once (numpy, the velocity ramping to the
sample under the acceleration limits), rejects every rollout whose oriented footprint meets a
lethal cell at any pose (checked densely enough that no cell fits between two checked poses,
footprint.py), and scores the rest: progress along the path, distance from it and heading against
it at the end, mean cost under the rollout, clearance and speed. The robot rotates in place while
the heading error to the lookahead point is large and the turn is clear; where neither turn is
clear and the path lies behind, the rollouts may also back along it (`reverse_speed`) until the
turn is. It stops inside the goal tolerance. Commands move the current velocity by at most
acceleration x control_period.

Lethal cells the footprint already overlaps (noise under the robot, or a robot pressed against
something) are left out of the check, and a rollout may not bring the robot closer to them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import arc_lengths
from ..robots import RobotProfile
from .config import ControllerConfig
from .costs import PlanningGrid
from .footprint import substeps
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
    step = rate * t[None, :]
    return current + np.maximum(np.minimum(target[:, None] - current, step), -step)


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
        self.v_back = min(config.reverse_speed, profile.max_linear_velocity)
        self.rotating = False
        self._fine: dict[float, int] = {}  # resolution -> checked poses per rollout step
        self._mid: dict[int, np.ndarray] = {}  # poses per step -> mid times of the rollout's steps

    def reset(self) -> None:
        self.rotating = False

    # -- pieces ---------------------------------------------------------------------------------
    def window(self, v: float, w: float, goal_distance: float | None,
               reverse: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """(S,) sampled (v, w): a grid over the dynamic window, w = 0 included when inside it; with
        `reverse` its speeds reach back to -reverse_speed (as far as the deceleration allows)."""
        cfg = self.config
        v_cap = self.v_max
        if goal_distance is not None:  # able to stop at the goal under the deceleration limit
            v_cap = min(v_cap, math.sqrt(2.0 * self.a_v * max(goal_distance, 0.0)))
        floor = -self.v_back if reverse else 0.0
        v_hi = max(min(v_cap, v + self.a_v * cfg.dt), floor)
        v_lo = min(max(floor, v - self.a_v * cfg.dt), v_hi)
        w_hi = min(self.w_max, w + self.a_w * cfg.dt)
        w_lo = max(-self.w_max, w - self.a_w * cfg.dt)
        if w_lo > w_hi:
            w_lo = w_hi = float(np.clip(w, -self.w_max, self.w_max))
        vs = np.linspace(v_lo, v_hi, cfg.linear_samples)
        ws = np.linspace(w_lo, w_hi, cfg.angular_samples)
        if w_lo <= 0.0 <= w_hi:
            ws[np.argmin(np.abs(ws))] = 0.0
        vv, ww = np.meshgrid(vs, ws, indexing="ij")
        return vv.ravel(), ww.ravel()

    def rollout(self, x: float, y: float, yaw: float, v: float, w: float, vs: np.ndarray, ws: np.ndarray,
                fine: int = 1) -> Rollouts:
        """Integrate every sample at once (midpoint rule, velocities ramping under the accelerations),
        `fine` poses per rollout step (every fine-th is a rollout step's end)."""
        step = self.step / fine
        if fine not in self._mid:
            self._mid[fine] = (np.arange(1, len(self.times) * fine + 1) - 0.5) * step
        mid = self._mid[fine]
        dyaw = _ramp(w, ws, self.a_w, mid)
        dyaw *= step
        yaw_t = np.cumsum(dyaw, axis=1)
        yaw_t += yaw
        heading = yaw_t - 0.5 * dyaw
        ds = _ramp(v, vs, self.a_v, mid)
        ds *= step
        x_t = np.cumsum(ds * np.cos(heading), axis=1)
        x_t += x
        y_t = np.cumsum(ds * np.sin(heading), axis=1)
        y_t += y
        return Rollouts(vs, ws, x_t, y_t, yaw_t)

    def fine_steps(self, pgrid: PlanningGrid) -> int:
        res = pgrid.resolution
        if res not in self._fine:
            self._fine[res] = substeps(self.v_max, self.w_max, self.step, pgrid.footprint.circumscribed, res)
        return self._fine[res]

    def _collides(self, pgrid: PlanningGrid, roll: Rollouts, pose, lethal: np.ndarray | None) -> np.ndarray:
        """(S,) whether each rollout's footprint meets a lethal cell between its poses. Only rollouts
        that pass near a lethal cell are looked at closely: their poses are interpolated (a chord of
        each 0.1 s arc, within a millimetre of it) so no footprint point moves more than half a cell
        between two checked poses. With `lethal` (cells under the footprint left out) a rollout may
        also not come closer to those cells."""
        fine = self.fine_steps(pgrid)
        row, col, _ = pgrid.lookup(roll.x, roll.y)
        reach = pgrid.footprint.circumscribed + math.sqrt(2.0) * pgrid.resolution + 0.5 * pgrid.resolution * fine
        near = (pgrid.clearance[row, col] <= reach).any(axis=1)
        hit = np.zeros(len(roll.v), bool)
        if not near.any():
            return hit
        x0, y0, yaw0 = pose
        xs, ys, yaws = roll.x[near], roll.y[near], roll.yaw[near]
        alpha = (np.arange(1, fine + 1) / fine)[None, None, :]

        def dense(a: np.ndarray, start: float) -> np.ndarray:
            prev = np.concatenate([np.full((len(a), 1), start), a[:, :-1]], axis=1)
            return (prev[..., None] + (a - prev)[..., None] * alpha).reshape(len(a), -1)

        dx, dy, dyaw = dense(xs, x0), dense(ys, y0), dense(yaws, yaw0)
        hits = pgrid.collides(dx, dy, dyaw, lethal).any(axis=1)
        if lethal is not None:  # do not close in on the cells already under the footprint
            ur, uc = np.nonzero(pgrid.lethal & ~lethal)
            ux, uy = pgrid.grid.cell_to_world(ur, uc)
            now = float(np.min(np.hypot(ux - x0, uy - y0)))
            gap = np.min(np.hypot(dx[..., None] - ux, dy[..., None] - uy), axis=2)
            hits |= ~(gap >= now - 1e-3).all(axis=1)
        hit[near] = hits
        return hit

    def _limited(self, v: float, w: float, v_target: float, w_target: float) -> tuple[float, float]:
        period = self.config.control_period
        v_cmd = v + float(np.clip(v_target - v, -self.a_v * period, self.a_v * period))
        w_cmd = w + float(np.clip(w_target - w, -self.a_w * period, self.a_w * period))
        v_floor = min(v_target, 0.0)  # below zero only while backing up on purpose
        return float(np.clip(v_cmd, v_floor, self.v_max)), float(np.clip(w_cmd, -self.w_max, self.w_max))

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
        check, lethal = pgrid.checks_at((x, y, yaw))
        reverse = False
        if self.rotating:
            turn = float(np.clip(1.5 * heading_error, -self.w_max, self.w_max))
            # The turn the robot is about to make, over the horizon or until aligned.
            angle = math.copysign(min(abs(heading_error), self.w_max * cfg.horizon), heading_error)
            if check.spin_collides((x, y, yaw), angle, lethal):
                other = -math.copysign(min(2.0 * math.pi - abs(heading_error), self.w_max * cfg.horizon),
                                       heading_error)
                turn = None if check.spin_collides((x, y, yaw), other, lethal) else math.copysign(self.w_max, other)
            if turn is not None:
                v_cmd, w_cmd = self._limited(v, w, 0.0, turn)
                return Command(v_cmd, w_cmd, ControllerStatus.ROTATING, heading_error=heading_error)
            # Neither turn is clear: arcs may still be, and backing along the path (which lies
            # behind) makes room to turn.
            reverse = self.v_back > 0 and abs(heading_error) > 0.5 * math.pi

        vs, ws = self.window(v, w, goal_distance if goal_is_final else None, reverse)
        roll = self.rollout(x, y, yaw, v, w, vs, ws)
        valid = ~self._collides(check, roll, (x, y, yaw), lethal)
        n_valid = int(valid.sum())
        # Standing still is always safe; when nothing else is, the robot is blocked.
        moving = (np.abs(vs) > 1e-3) | (np.abs(ws) > 1e-3)
        if not (valid & moving).any():
            return Command(0.0, 0.0, ControllerStatus.BLOCKED, n_valid, len(vs), heading_error)
        row, col, inside = pgrid.lookup(roll.x, roll.y)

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
        # A rollout backing along the path is aligned when its tail points along the tangent.
        facing = np.where(vs < 0.0, roll.yaw[:, -1] + math.pi, roll.yaw[:, -1])
        heading = np.abs(wrap(facing - tangent))
        score = (cfg.progress_weight * progress - cfg.path_distance_weight * cross - cfg.heading_weight * heading
                 - cfg.terrain_cost_weight * cost + cfg.clearance_weight * clear
                 + cfg.speed_weight * np.abs(vs) / max(self.v_max, 1e-6))
        score = np.where(valid, score, -np.inf)
        best = int(np.argmax(score))
        if not moving[best]:  # every motion scores below standing still: it would stand there for good
            return Command(0.0, 0.0, ControllerStatus.BLOCKED, n_valid, len(vs), heading_error)
        v_cmd, w_cmd = self._limited(v, w, float(vs[best]), float(ws[best]))
        return Command(v_cmd, w_cmd, ControllerStatus.DRIVING, n_valid, len(vs), heading_error)
