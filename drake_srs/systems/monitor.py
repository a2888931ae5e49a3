"""The ground-truth monitor: what really happened, sampled at a fixed rate.

In the diagram the monitor only records, with no Python call per sample (a Multiplexer and a
VectorLogSink, both C++): the joints, what the robot and camera modules output and how long
their cycles took. What that means — the signed distance between the obstacle and every link,
the flange's pose error, ψ — is computed from the record afterwards (Monitor.table), on a
context of the diagram's own: SceneGraph poses the arm at each recorded q and the obstacle at
each sample's time, so the distances are still the simulator's own ground truth, and the 1 kHz
loop does not pay for them (they cost it ~40 µs per plant step at 200 Hz).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, OutputPort
from pydrake.systems.primitives import LogVectorOutput, Multiplexer

from drake_srs.control import PoseTrajectory
from drake_srs.kinematics import LINK_NAMES, PA10, SrsArm, arm_angle, forward_kinematics, rotation_error
from drake_srs.station import LINK_BODIES
from drake_srs.systems.world import ObstacleMotion

RECORDED = {"q": 7, "psi_command": 1, "intrusion": 1, "ik_status": 1, "controller_compute_s": 1,
            "ik_compute_s": 1, "camera_cycle_s": 1, "obstacle_W": 5}
"""The signals the monitor records, in order, and their sizes: q (rad), the commanded ψ (rad),
C_f (m), the IK status, the wall seconds of the controller's and the IK's last tick and of the
camera module's last frame, and what the camera module reports ([x, y, z, valid, frame_time])."""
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
"""Monitor.table's rows, in order (the columns of timeseries.csv after time_s)."""
ELBOW_LINK = LINK_NAMES.index("E1")


class Monitor:
    """Records `signals` (one OutputPort per RECORDED name, of that size) every period_s into
    a VectorLogSink named monitor_log, and turns the record into COLUMNS.

    scene_graph, plant, arm_model: the diagram's, where the arm's geometry lives (each link's
    collision geometry, LINK_NAMES order); obstacle: the ObstacleMotion whose geometry is
    measured against them; trajectory: the PoseTrajectory the flange was asked to follow.
    """

    def __init__(self, builder: DiagramBuilder, period_s: float, signals: dict[str, OutputPort], *,
                 scene_graph, plant, arm_model, obstacle: ObstacleMotion, trajectory: PoseTrajectory,
                 arm: SrsArm = PA10):
        if list(signals) != list(RECORDED):
            raise ValueError(f"Monitor records {list(RECORDED)}, in that order; got {list(signals)}")
        record = builder.AddSystem(Multiplexer(list(RECORDED.values())))
        record.set_name("monitor")
        for index, (name, port) in enumerate(signals.items()):
            if port.size() != RECORDED[name]:
                raise ValueError(f"Monitor signal '{name}' must have size {RECORDED[name]}, got {port.size()}")
            builder.Connect(port, record.get_input_port(index))
        self.log = LogVectorOutput(record.get_output_port(), builder, period_s)
        self.log.set_name("monitor_log")
        self._scene_graph, self._plant, self._arm_model = scene_graph, plant, arm_model
        self._obstacle = obstacle
        self._links = tuple(plant.GetCollisionGeometriesForBody(plant.GetBodyByName(body, arm_model))[0]
                            for body in LINK_BODIES)
        self._trajectory, self._arm = trajectory, arm

    def link_clearances(self, root_context) -> list[float]:
        """The signed distance (m) of the obstacle to every link (LINK_NAMES order) in the state
        of root_context (the running simulation's: a run can stop at contact)."""
        query = self._scene_graph.get_query_output_port().Eval(self._scene_graph.GetMyContextFromRoot(root_context))
        return [query.ComputeSignedDistancePairClosestPoints(self._obstacle.geometry_id, link).distance
                for link in self._links]

    def table(self, diagram: Diagram, root_context) -> tuple[np.ndarray, np.ndarray]:
        """(sample times (n,), COLUMNS × n) of the run whose root context is root_context."""
        record = self.log.FindLog(root_context)
        times, recorded = record.sample_times(), record.data()
        context = diagram.CreateDefaultContext()
        plant_context = self._plant.GetMyMutableContextFromRoot(context)
        rows = [self._row(context, plant_context, t, sample) for t, sample in zip(times, recorded.T)]
        return times, np.array(rows).reshape(len(times), len(COLUMNS)).T

    def _row(self, context, plant_context, t: float, sample: np.ndarray) -> np.ndarray:
        q, psi_command, intrusion, ik_status, controller_s, ik_s, camera_s = (
            sample[:7], *sample[7:13].tolist())
        seen = sample[13:]
        context.SetTime(t)
        self._plant.SetPositions(plant_context, self._arm_model, q)
        clearances = self.link_clearances(context)
        X = forward_kinematics(self._arm, q)
        X_desired = self._trajectory.pose(t)
        return np.concatenate([
            clearances,
            [min(clearances), clearances[ELBOW_LINK],
             np.linalg.norm(X[:3, 3] - X_desired[:3, 3]), rotation_error(X_desired[:3, :3], X[:3, :3]),
             arm_angle(self._arm, q), psi_command, intrusion],
            q,
            np.minimum(q - self._arm.lower, self._arm.upper - q),
            [ik_status, controller_s + ik_s, camera_s],
            self._obstacle.position_at(t),
            [seen[3], *seen[:3]],
        ])
