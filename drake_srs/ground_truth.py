"""The ground truth of a run, as a pure function of what the monitor measured: the clearance of
every link to the nearest object and of every object to the nearest link, the flange's pose
error against the task, ψ, the joints' margins to their limits, what the modules reported and
how long their cycles took, the camera watchdog, the task's time and the camera faults — the
columns of timeseries.csv (COLUMNS, then one clearance_<object>_m per object, then
RUN_COLUMNS: columns()). The monitor (drake_srs.systems.monitor) records
the signals and asks SceneGraph for the distances; everything else is computed here, with the
kinematics."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from drake_srs.control import PoseTrajectory
from drake_srs.faults import FAULT_KINDS
from drake_srs.kinematics import LINK_NAMES, PA10, SrsArm, arm_angle, forward_kinematics, rotation_error

COLUMNS = (
    *(f"clearance_{link}_m" for link in LINK_NAMES),
    "min_clearance_m",
    "elbow_clearance_m",
    "ee_position_error_m",
    "ee_orientation_error_rad",
    "psi_rad",
    "psi_command_rad",
    "intrusion_m",
    *(f"q_{joint}_rad" for joint in PA10.joint_names),
    *(f"limit_margin_{joint}_rad" for joint in PA10.joint_names),
    "ik_status",
    "robot_cycle_s",
    "camera_cycle_s",
    "obstacle_x_m", "obstacle_y_m", "obstacle_z_m",
    "seen", "seen_x_m", "seen_y_m", "seen_z_m",
)
"""The ground truth's rows, in order (the columns of timeseries.csv after time_s), whatever the
scene: clearance_<link>_m is the signed distance of the link to the nearest object (moving or
static), min_clearance_m the least of them, elbow_clearance_m E1's; obstacle_x/y/z_m is the
centre of the first moving object (NaN without one). The per-object columns follow
(columns())."""
COLUMN = {name: i for i, name in enumerate(COLUMNS)}
"""The index of each column in the table's rows (the fixed ones; per-object ones follow)."""


FAULT_COLUMNS = tuple(f"fault_{kind}" for kind in (*FAULT_KINDS, "rejected"))
RUN_COLUMNS = ("protective_stop", "threatened_link", "watchdog_tripped", "watchdog_trips", "watchdog_tripped_s",
               "task_time_s", *FAULT_COLUMNS)
"""The last rows, after the per-object ones: the law's protective stop (1.0 while stopped) and
threatened link (its index in LINK_NAMES, -1: none), the robot module's camera watchdog (1.0 while
tripped; how many times, and for how long in all, it has tripped), the task's time (s; it
falls behind time_s while the task is paused), and the camera module's fault counts since
the start (fault_<kind> for each faults.FAULT_KINDS, then the frames rejected as bad)."""


def columns(object_names=()) -> tuple[str, ...]:
    """Every row of the table of a scene with these objects: COLUMNS, then clearance_<name>_m
    for each object (its signed distance to the nearest link), then RUN_COLUMNS."""
    return COLUMNS + tuple(f"clearance_{name}_m" for name in object_names) + RUN_COLUMNS


ELBOW_LINK = LINK_NAMES.index("E1")


class Measurements(NamedTuple):
    """What the monitor measured at n sample times (s): the joints q (n, 7) rad, the commanded
    ψ (n,) rad, C_f (n,) m, the IK status (n,), the robot module's compute time per tick (n,) s,
    the camera module's per frame (n,) s, whether an obstacle was reported (n,) and the nearest
    reported point (n, 3) in W, the signed distance of the nearest object to every link
    (n, len(LINK_NAMES)) m, the first moving object's true centre (n, 3) in W, the law's
    protective stop (n,) 1.0 / 0.0 and threatened link (n,) (index in LINK_NAMES, -1), the camera
    watchdog (each (n,): tripped 1.0 / 0.0, trips, time tripped s), the task's time (n,) s, the
    camera module's fault counts (n, len(FAULT_COLUMNS), in that order), and the signed
    distance of every object to the nearest link (n, len(object_names)) m with their names."""

    times: np.ndarray
    q: np.ndarray
    psi_command: np.ndarray
    intrusion: np.ndarray
    ik_status: np.ndarray
    robot_cycle_s: np.ndarray
    camera_cycle_s: np.ndarray
    seen: np.ndarray
    seen_W: np.ndarray
    link_clearances: np.ndarray
    obstacle_W: np.ndarray
    protective_stop: np.ndarray
    threatened_link: np.ndarray
    watchdog_tripped: np.ndarray
    watchdog_trips: np.ndarray
    watchdog_tripped_s: np.ndarray
    task_time_s: np.ndarray
    camera_faults: np.ndarray
    object_clearances: np.ndarray = np.zeros((0, 0))
    object_names: tuple[str, ...] = ()
    obstacle_reports: np.ndarray = np.zeros((0, 0))
    """The camera module's report as the robot module received it (n, signals.OBSTACLE_REPORT.size)."""


def ground_truth(measured: Measurements, trajectory: PoseTrajectory, arm: SrsArm = PA10) -> np.ndarray:
    """The table columns(measured.object_names) × n of a run whose flange was asked to follow
    `trajectory` on the task's time (the flange error is against the pose of the task's time:
    a paused task holds its pose)."""
    n = len(measured.times)
    objects = np.asarray(measured.object_clearances, dtype=float).reshape(n, len(measured.object_names))
    q = np.asarray(measured.q, dtype=float).reshape(n, 7)
    clearances = np.asarray(measured.link_clearances, dtype=float).reshape(n, len(LINK_NAMES))
    flange = [_flange_error(arm, configuration, trajectory.pose(t)) for t, configuration in zip(measured.task_time_s, q)]
    return np.vstack([
        clearances.T,
        clearances.min(axis=1),
        clearances[:, ELBOW_LINK],
        np.reshape(flange, (n, 2)).T,
        [arm_angle(arm, configuration) for configuration in q],
        measured.psi_command,
        measured.intrusion,
        q.T,
        np.minimum(q - arm.lower, arm.upper - q).T,
        measured.ik_status,
        measured.robot_cycle_s,
        measured.camera_cycle_s,
        np.asarray(measured.obstacle_W, dtype=float).reshape(n, 3).T,
        measured.seen,
        np.asarray(measured.seen_W, dtype=float).reshape(n, 3).T,
        objects.T,
        measured.protective_stop,
        measured.threatened_link,
        measured.watchdog_tripped,
        measured.watchdog_trips,
        measured.watchdog_tripped_s,
        measured.task_time_s,
        np.asarray(measured.camera_faults, dtype=float).reshape(n, len(FAULT_COLUMNS)).T,
    ]).reshape(-1, n)


def _flange_error(arm: SrsArm, q: np.ndarray, X_desired: np.ndarray) -> tuple[float, float]:
    """(position error m, orientation error rad) of the flange at q against X_desired."""
    X = forward_kinematics(arm, q)
    return float(np.linalg.norm(X[:3, 3] - X_desired[:3, 3])), rotation_error(X_desired[:3, :3], X[:3, :3])
