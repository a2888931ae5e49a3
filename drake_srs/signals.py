"""The layout of every vector signal and state vector the systems exchange, each defined once
as a pydrake namedview (the `manipulation` course's idiom): the producer, every consumer, the
monitor and the tests name the entries through these, never by index.

- ObstacleReport: `obstacle_W`, what the camera module sends the robot module — the frame
  time, how many obstacle points were found, the tracked obstacles' centroids and velocities
  (up to MAX_TRACKED_OBJECTS, nearest the arm first), then up to `max_points` points (x, y, z
  in W, the radius around each that may be occupied, their distance from the arm, nearest
  first, and which tracked obstacle each belongs to).
- StateCommand: a joint-space desired state [q, v] (`state_command`, the servo's
  `desired_state`).
- PendingFrame: the camera frame in process, [frame_time, q].
- ControllerState: the arm-angle controller's discrete state — the law's state
  (control.ArmAngleState), then the feasible interval's cache: the pose it was computed at
  (16 entries, row-major) and the interval's ends.
- CameraFaults: the camera module's counts of the faults it met (faults.FAULT_KINDS, then the
  frames the camera chain rejected as bad).
- WholeArmControllerState: the whole-arm law's tick state.
- SafetyStatus: the arm-angle law's protective stop and threatened link.
- WatchdogState: the robot module's camera watchdog — whether it is tripped, how many times it
  tripped and for how long in all.
- TaskClockState: the trajectory's task clock (control.TaskClock).
- MonitorSample: what the monitor records at each sample (MONITOR_SIGNALS, in order).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.containers import namedview

from drake_srs.control import ArmAngleState, TaskClock
from drake_srs.faults import FAULT_KINDS
from drake_srs.kinematics import PA10

JOINTS = PA10.joint_names


def fields_slice(view_class, first: str, count: int = 1) -> slice:
    """The slice of `count` entries of a namedview layout from the field `first` on: for the
    blocks a hot loop copies at once (the controller's cached pose, a recorded obstacle report)."""
    start = view_class.get_fields().index(first)
    return slice(start, start + count)


MAX_TRACKED_OBJECTS = 3
"""The most obstacles one report carries a centroid and a velocity for (a campaign trial has
up to two moving objects; a table or a wall is static structure, never tracked)."""
ObstacleHeader = namedview("ObstacleHeader", ["frame_time", "count", *(
    f"{field}_{j}" for j in range(MAX_TRACKED_OBJECTS) for field in ("cx", "cy", "cz", "vx", "vy", "vz"))])
"""frame_time: when the frame was taken (s; NaN before the first frame); count: the number of
obstacle points found in it (0: none seen); for each tracked obstacle j, nearest the arm
first: cx_j, cy_j, cz_j, its centroid in W (m; NaN: none), and vx_j, vy_j, vz_j, its velocity
in W (m/s), estimated across frames by the robot module's tracker (NaN: not yet known)."""
ObstaclePoint = namedview("ObstaclePoint", ["x", "y", "z", "radius", "distance", "object"])
"""An obstacle point in W (m), the radius of the ball around it that may be occupied (m; 0 for
a bare point), its distance (m) from the arm (the paper's extractor: from the elbow centre;
the conservative one: the clearance to the nearest link) and the index j of the tracked
obstacle it belongs to, whose velocity the header carries (-1: none, static structure)."""

MAX_OBSTACLE_POINTS = 16
"""The most obstacle points one report carries (the layout's capacity; perception's
max_points chooses how many are filled)."""


class ObstacleReport:
    """The layout of obstacle_W for up to max_points obstacle points: ObstacleHeader, then
    max_points ObstaclePoints (unused ones NaN, distance inf)."""

    def __init__(self, max_points: int = 1):
        if not max_points >= 1:
            raise ValueError(f"an obstacle report carries at least one point, got {max_points}")
        self.max_points = int(max_points)
        self._header_size, self._point_size = len(ObstacleHeader.get_fields()), len(ObstaclePoint.get_fields())
        self.size = self._header_size + self.max_points * self._point_size
        self.fields = (*ObstacleHeader.get_fields(), *(
            f"{field}_{i}" for i in range(self.max_points) for field in ObstaclePoint.get_fields()))
        self.count_index = self.fields.index("count")
        self.objects = MAX_TRACKED_OBJECTS
        self.centroid_index = np.array([[self.fields.index(f"{axis}_{j}") for axis in ("cx", "cy", "cz")]
                                        for j in range(self.objects)])
        self.velocity_index = np.array([[self.fields.index(f"{axis}_{j}") for axis in ("vx", "vy", "vz")]
                                        for j in range(self.objects)])
        """Where each tracked obstacle's centroid and velocity lie: vector[index] is (objects, 3)."""
        self._empty = self.of(np.nan, np.zeros((0, 3)), np.zeros(0))

    def empty(self) -> np.ndarray:
        """No frame yet: frame_time NaN, no points."""
        return self._empty.copy()

    def of(self, frame_time: float, points_W, distances, radii=None, objects=None, centroids_W=None) -> np.ndarray:
        """The report of a frame taken at frame_time with obstacle points (k, 3) in W and their
        distances (k,), nearest first, their radii (k,) (default 0) and the tracked obstacle
        each belongs to (k,) (an index into centroids_W; default -1, none), and the tracked
        obstacles' centroids (n, 3) (default none); the first max_points points and the first
        `objects` obstacles are kept (a point of an obstacle beyond them belongs to none). The
        velocities are left NaN (the tracker fills them)."""
        points_W = np.asarray(points_W, dtype=float).reshape(-1, 3)[: self.max_points]
        k = len(points_W)
        distances = np.asarray(distances, dtype=float).reshape(-1)[: self.max_points]
        vector = np.full(self.size, np.nan)
        header = self.header(vector)
        header.frame_time, header.count = frame_time, k
        if centroids_W is not None:
            centroids = np.asarray(centroids_W, dtype=float).reshape(-1, 3)[: self.objects]
            vector[self.centroid_index[: len(centroids)]] = centroids
        rows = self._rows(vector)
        rows[:] = (np.nan, np.nan, np.nan, np.nan, np.inf, -1.0)
        rows[:k, :3], rows[:k, 4] = points_W, distances
        rows[:k, 3] = 0.0 if radii is None else np.asarray(radii, dtype=float).reshape(-1)[:k]
        if objects is not None:
            index = np.asarray(objects, dtype=float).reshape(-1)[:k]
            rows[:k, 5] = np.where(index < self.objects, index, -1.0)
        return vector

    def _rows(self, vector) -> np.ndarray:
        return vector[self._header_size:].reshape(self.max_points, self._point_size)

    def header(self, vector) -> ObstacleHeader:
        return ObstacleHeader(vector[: self._header_size])

    def points(self, vector):
        """The report's points as arrays: p_W (k, 3), radius (k,), distance (k,) and the tracked
        obstacle each belongs to (k,) int (-1: none) (copies; k = count)."""
        rows = self._rows(np.asarray(vector))[: int(vector[self.count_index])]
        return rows[:, :3].copy(), rows[:, 3].copy(), rows[:, 4].copy(), rows[:, 5].astype(int)

    def centroids(self, vector) -> np.ndarray:
        """The tracked obstacles' centroids (objects, 3) in W (a copy; NaN rows: none)."""
        return np.asarray(vector)[self.centroid_index]

    def velocities(self, vector) -> np.ndarray:
        """The tracked obstacles' velocities (objects, 3) in W (a copy; NaN rows: unknown)."""
        return np.asarray(vector)[self.velocity_index]

    def position_slice(self, i: int) -> slice:
        """Where x, y, z of point i lie in the vector."""
        start = self.fields.index(f"x_{i}")
        return slice(start, start + 3)

    def point(self, vector, i: int) -> ObstaclePoint:
        """Point i (a view: writes go to vector)."""
        if not 0 <= i < self.max_points:
            raise IndexError(f"obstacle point {i} of {self.max_points}")
        start = self._header_size + i * self._point_size
        return ObstaclePoint(vector[start : start + self._point_size])


OBSTACLE_REPORT = ObstacleReport(MAX_OBSTACLE_POINTS)
"""The layout the camera module sends: up to MAX_OBSTACLE_POINTS points (the paper's
extractor fills one, the obstacle nearest the elbow)."""

StateCommand = namedview("StateCommand", [*(f"q_{j}" for j in JOINTS), *(f"v_{j}" for j in JOINTS)])
STATE_Q = fields_slice(StateCommand, f"q_{JOINTS[0]}", len(JOINTS))
STATE_V = fields_slice(StateCommand, f"v_{JOINTS[0]}", len(JOINTS))
"""The positions and the velocities in a StateCommand."""
PendingFrame = namedview("PendingFrame", ["frame_time", *(f"q_{j}" for j in JOINTS)])
ControllerState = namedview("ControllerState", [
    *ArmAngleState._fields, *(f"X_WE_{i}{j}" for i in range(4) for j in range(4)), "interval_lo", "interval_hi"])

CameraFaults = namedview("CameraFaults", [*FAULT_KINDS, "rejected"])
"""Counts since the start: each injected fault kind (faults.FAULT_KINDS) and the frames the
camera chain rejected as bad (a wrong image shape, or no valid return: faults.no_valid_return),
which are treated as missing."""
WatchdogState = namedview("WatchdogState", ["tripped", "trips", "tripped_s"])
"""tripped: 1.0 while the shown frame is too old; trips: how many times it tripped; tripped_s:
the time (s) it has been tripped in all."""
TaskClockState = namedview("TaskClockState", list(TaskClock._fields))
WholeArmControllerState = namedview("WholeArmControllerState", ["psi_command", "rate", "psi_applied"])
"""The whole-arm law's tick state: the commanded ψ (rad) and its rate (rad/s)
(control.TrackState), and the last ψ the IK carried out (rad)."""
SafetyStatus = namedview("SafetyStatus", ["protective_stop", "threatened_link"])
"""The arm-angle law's safety status: protective_stop 1.0 while no arm angle keeps the
required clearance (the task pauses); threatened_link the index in kinematics.LINK_NAMES of
the link of least margin (-1: none threatened; the paper's law reports none)."""

MONITOR_SIGNALS = {
    "q": tuple(f"q_{j}" for j in JOINTS),
    "psi_command": ("psi_command",),
    "intrusion": ("intrusion",),
    "ik_status": ("ik_status",),
    "controller_compute_s": ("controller_compute_s",),
    "ik_compute_s": ("ik_compute_s",),
    "camera_cycle_s": ("camera_cycle_s",),
    "obstacle_W": tuple(f"obstacle_{f}" for f in OBSTACLE_REPORT.fields),
    "safety": tuple(SafetyStatus.get_fields()),
    "watchdog": tuple(f"watchdog_{f}" for f in WatchdogState.get_fields()),
    "task_time_s": ("task_time_s",),
    "camera_faults": tuple(f"fault_{f}" for f in CameraFaults.get_fields()),
}
"""The signals the monitor records, in order, and their entries: q (rad), the commanded ψ
(rad), C_f (m), the IK status, the wall seconds of the controller's and the IK's last tick and
of the camera module's last frame, the camera module's report (ObstacleReport), the law's
safety status (SafetyStatus), the robot module's camera watchdog (WatchdogState), the task's
time (s) and the camera module's fault counts (CameraFaults). The last four are named as
ground_truth.RUN_COLUMNS."""
MonitorSample = namedview("MonitorSample", [field for fields in MONITOR_SIGNALS.values() for field in fields])
