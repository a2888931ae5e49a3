"""Desired flange poses over time from waypoints: hold, straight lines with a minimum-jerk time
scaling (position linear, orientation slerp), and steps (two waypoints at the same time)."""

import bisect
import math
from dataclasses import dataclass, field

import numpy as np


def rotation_from_rpy(rpy_rad) -> np.ndarray:
    """R (3, 3) = Rz(yaw)·Ry(pitch)·Rx(roll), Drake's RollPitchYaw convention."""
    roll, pitch, yaw = rpy_rad
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def rpy_from_rotation(R) -> np.ndarray:
    """(roll, pitch, yaw) of rotation R (3, 3), the inverse of rotation_from_rpy (pitch in
    [-π/2, π/2]; at pitch = ±π/2 the roll is taken as 0)."""
    R = np.asarray(R, dtype=float)
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if math.hypot(R[0, 0], R[1, 0]) < 1e-12:
        return np.array([0.0, pitch, math.atan2(-R[0, 1], R[1, 1])])
    return np.array([math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])])


def minimum_jerk(s: float) -> float:
    """The quintic time scaling 10s³ - 15s⁴ + 6s⁵ of s in [0, 1]: zero velocity and
    acceleration at both ends."""
    s = min(1.0, max(0.0, s))
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def _axis_angle(R: np.ndarray) -> tuple[np.ndarray, float]:
    """The unit axis and angle in [0, π] of rotation R, from its quaternion (robust at π)."""
    trace = np.trace(R)
    diagonal = np.diag(R)
    k = int(np.argmax(diagonal))
    if trace > diagonal[k]:
        w = math.sqrt(1.0 + trace) / 2.0
        v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (4.0 * w)
    else:
        i, j = (k + 1) % 3, (k + 2) % 3
        v = np.empty(3)
        v[k] = math.sqrt(max(0.0, 1.0 + 2.0 * R[k, k] - trace)) / 2.0
        v[i] = (R[i, k] + R[k, i]) / (4.0 * v[k])
        v[j] = (R[j, k] + R[k, j]) / (4.0 * v[k])
        w = (R[j, i] - R[i, j]) / (4.0 * v[k])
    if w < 0.0:  # the shorter way round
        w, v = -w, -v
    norm = float(np.linalg.norm(v))
    if norm < 1e-15:
        return np.array([0.0, 0.0, 1.0]), 0.0
    return v / norm, 2.0 * math.atan2(norm, w)


def _rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: the rotation by `angle` about unit `axis`."""
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


@dataclass
class Waypoint:
    """The flange pose to be at, at time_s (s): position_m (3,) in W and orientation as
    roll-pitch-yaw rpy_rad (3,) (Drake's convention, R = Rz·Ry·Rx). A plain dataclass, so
    that yaml_load_typed can fill it; PoseTrajectory checks it."""

    time_s: float = 0.0
    position_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy_rad: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def check(self) -> None:
        """Raises ValueError unless the time is finite and both vectors are 3 finite numbers."""
        if not math.isfinite(self.time_s):
            raise ValueError(f"Waypoint.time_s must be finite, got {self.time_s}")
        for name in ("position_m", "rpy_rad"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (3,) or not np.all(np.isfinite(value)):
                raise ValueError(f"Waypoint.{name} must be 3 finite numbers, got {getattr(self, name)}")

    @classmethod
    def from_pose(cls, time_s: float, X_WE) -> "Waypoint":
        """The waypoint of pose X_WE (4, 4) at time_s."""
        X = np.asarray(X_WE, dtype=float)
        return cls(float(time_s), X[:3, 3].tolist(), rpy_from_rotation(X[:3, :3]).tolist())

    def pose(self) -> np.ndarray:
        """X_WE (4, 4)."""
        X = np.eye(4)
        X[:3, :3] = rotation_from_rpy(self.rpy_rad)
        X[:3, 3] = self.position_m
        return X


class PoseTrajectory:
    """The desired flange pose as a function of time through waypoints (sorted by time): the
    first pose before the first waypoint, the last one after the last; between two waypoints
    a straight line, position linear and orientation slerped (the shorter way), with a
    minimum-jerk time scaling, so velocity and acceleration are zero at each waypoint. Two
    waypoints at the same time make a step to the later one at that time. Immutable."""

    def __init__(self, waypoints):
        waypoints = list(waypoints)
        if not waypoints:
            raise ValueError("a trajectory needs at least one waypoint")
        for waypoint in waypoints:
            waypoint.check()
        times = [w.time_s for w in waypoints]
        if any(b < a for a, b in zip(times, times[1:])):
            raise ValueError(f"waypoint times must not decrease, got {times}")
        self._times = times
        self._poses = [w.pose() for w in waypoints]
        self._segments = [  # each segment's start pose, translation, and the axis and angle of its rotation
            (a, b[:3, 3] - a[:3, 3], *_axis_angle(a[:3, :3].T @ b[:3, :3])) for a, b in zip(self._poses, self._poses[1:])
        ]

    @property
    def start_time_s(self) -> float:
        return self._times[0]

    @property
    def end_time_s(self) -> float:
        return self._times[-1]

    def pose(self, t: float) -> np.ndarray:
        """X_WE (4, 4) desired at time t (s)."""
        i = bisect.bisect_right(self._times, t) - 1
        if i < 0:
            return self._poses[0].copy()
        if i >= len(self._times) - 1:
            return self._poses[-1].copy()
        start, translation, axis, angle = self._segments[i]
        s = minimum_jerk((t - self._times[i]) / (self._times[i + 1] - self._times[i]))
        X = start.copy()
        if angle != 0.0:  # (a segment that only translates keeps the start's rotation exactly)
            X[:3, :3] = start[:3, :3] @ _rotation_about(axis, s * angle)
        X[:3, 3] += s * translation
        return X
