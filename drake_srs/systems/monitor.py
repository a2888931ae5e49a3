"""The ground-truth monitor: what really happened, sampled at a fixed rate for the log."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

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
"""The monitor's output, in order (the columns of timeseries.csv after time_s)."""
ELBOW_LINK = LINK_NAMES.index("E1")


class Monitor(LeafSystem):
    """Ground truth from SceneGraph and the plant, no state: the signed distance between the
    obstacle and every link of the arm (their collision geometry), the elbow's clearance, the
    flange's pose error against the desired pose, ψ (actual and commanded), C_f, the joints and
    their limit margins, the IK status, and the compute time of the last robot and camera
    cycles (wall-clock measurements). Log its `sample` output with a VectorLogSink.

    obstacle_geometry: the obstacle's GeometryId; link_geometries: one GeometryId per link
    (LINK_NAMES order). Inputs: query_object, q (7,), X_WE_desired (RigidTransform),
    psi_command, intrusion, ik_status, controller_compute_s, ik_compute_s, camera_cycle_s (1,
    each), p_WO_true (3,), obstacle_W (5,: what the camera module reports).
    """

    def __init__(self, obstacle_geometry, link_geometries, arm: SrsArm = PA10):
        super().__init__()
        self.set_name("monitor")
        if len(link_geometries) != len(LINK_NAMES):
            raise ValueError(f"Monitor needs one geometry per link ({len(LINK_NAMES)}), got {len(link_geometries)}")
        self._obstacle, self._links, self._arm = obstacle_geometry, tuple(link_geometries), arm
        self._query = self.DeclareAbstractInputPort("query_object", AbstractValue.Make(QueryObject()))
        self._q = self.DeclareVectorInputPort("q", 7)
        self._pose = self.DeclareAbstractInputPort("X_WE_desired", AbstractValue.Make(RigidTransform()))
        self._scalars = {name: self.DeclareVectorInputPort(name, 1) for name in (
            "psi_command", "intrusion", "ik_status", "controller_compute_s", "ik_compute_s", "camera_cycle_s")}
        self._true_obstacle = self.DeclareVectorInputPort("p_WO_true", 3)
        self._seen = self.DeclareVectorInputPort("obstacle_W", 5)
        self.DeclareVectorOutputPort("sample", len(COLUMNS), self._calc_sample)

    def _calc_sample(self, context, output):
        query = self._query.Eval(context)
        clearances = [query.ComputeSignedDistancePairClosestPoints(self._obstacle, link).distance
                      for link in self._links]
        q = self._q.Eval(context)
        X = forward_kinematics(self._arm, q)
        X_desired = self._pose.Eval(context).GetAsMatrix4()
        scalar = {name: port.Eval(context)[0] for name, port in self._scalars.items()}
        seen = self._seen.Eval(context)
        output.SetFromVector(np.concatenate([
            clearances,
            [min(clearances), clearances[ELBOW_LINK],
             np.linalg.norm(X[:3, 3] - X_desired[:3, 3]), rotation_error(X_desired[:3, :3], X[:3, :3]),
             arm_angle(self._arm, q), scalar["psi_command"], scalar["intrusion"]],
            q,
            np.minimum(q - self._arm.lower, self._arm.upper - q),
            [scalar["ik_status"], scalar["controller_compute_s"] + scalar["ik_compute_s"], scalar["camera_cycle_s"]],
            self._true_obstacle.Eval(context),
            [seen[3], *seen[:3]],
        ]))
