"""Rigid transforms (REP-103: x forward, y left, z up; rotations Rz(yaw) Ry(pitch) Rx(roll)).

A positive pitch turns x towards -z (nose down); a positive roll lifts the y (left) axis.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import rigid, rotation_rpy


def rotate_columns(rotation: np.ndarray, vectors: np.ndarray, dtype=np.float32) -> np.ndarray:
    """rotation @ vectors for (3, N) vectors, element-wise (no BLAS threads for a 3x3 product)."""
    r = np.asarray(rotation, np.float64)
    x, y, z = vectors[0], vectors[1], vectors[2]
    out = np.empty((3,) + vectors.shape[1:], dtype)
    for row in range(3):
        out[row] = dtype(r[row, 0]) * x + dtype(r[row, 1]) * y + dtype(r[row, 2]) * z
    return out


def apply_transform(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N, ..., 3) points mapped by a 4x4 transform, element-wise in float64."""
    p = np.asarray(points, np.float64)
    out = np.empty(p.shape)
    for row in range(3):
        out[..., row] = (matrix[row, 0] * p[..., 0] + matrix[row, 1] * p[..., 1] + matrix[row, 2] * p[..., 2]
                         + matrix[row, 3])
    return out


def quaternion_from_rotation(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix, w >= 0."""
    m = rotation
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = (
            (m[2, 1] - m[1, 2]) / s,
            (m[0, 2] - m[2, 0]) / s,
            (m[1, 0] - m[0, 1]) / s,
            0.25 * s,
        )
    else:
        i = int(np.argmax([m[0, 0], m[1, 1], m[2, 2]]))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1e-12, 1.0 + m[i, i] - m[j, j] - m[k, k]))
        v = [0.0, 0.0, 0.0]
        v[i] = 0.25 * s
        v[j] = (m[j, i] + m[i, j]) / s
        v[k] = (m[k, i] + m[i, k]) / s
        q = (v[0], v[1], v[2], (m[k, j] - m[j, k]) / s)
    x, y, z, w = (float(c) for c in q)
    if w < 0:
        x, y, z, w = -x, -y, -z, -w
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    return x / norm, y / norm, z / norm, w / norm


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def wrap_angle(angle):
    """Angles wrapped to [-pi, pi) (scalars or arrays)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class Pose3D:
    """A body pose in the world: position and roll/pitch/yaw (radians)."""

    x: float
    y: float
    z: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0

    @property
    def rotation(self) -> np.ndarray:
        return rotation_rpy(self.roll, self.pitch, self.yaw)

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])

    def matrix(self) -> np.ndarray:
        return rigid(self.rotation, self.position)


def raised(pose: Pose3D, height: float) -> Pose3D:
    """The pose of a frame `height` metres up the z axis of `pose` (base_link over base_footprint);
    `pose` itself at height 0."""
    if height == 0:
        return pose
    up = pose.rotation[:, 2] * float(height)
    return Pose3D(pose.x + float(up[0]), pose.y + float(up[1]), pose.z + float(up[2]), pose.roll, pose.pitch, pose.yaw)


@dataclass(frozen=True)
class Pose2D:
    """A planar pose (x, y, yaw) in the world frame, e.g. a start or goal."""

    x: float
    y: float
    yaw: float = 0.0
