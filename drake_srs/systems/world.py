"""The world around the arm: the moving obstacle, registered with SceneGraph so the camera sees
it and the monitor can measure its distance to every link."""

from __future__ import annotations

import bisect

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    Capsule,
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    MakePhongIllustrationProperties,
    PerceptionProperties,
    ProximityProperties,
    Rgba,
    SceneGraph,
    Sphere,
)
from pydrake.geometry import RenderLabel
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

OBSTACLE_COLOR = Rgba(0.85, 0.55, 0.40, 1.0)


class ObstacleMotion(LeafSystem):
    """Moves a sphere (a hand) or a capsule (a forearm, its axis vertical) through waypoints,
    piecewise linearly in time (held before the first waypoint and after the last). It owns the obstacle's geometry in SceneGraph (proximity,
    perception and illustration roles) and drives its pose.

    Output ports: `geometry_pose` (FramePoseVector, to SceneGraph's source pose port) and
    `p_WO` (3,): the obstacle's centre in W, the ground truth.
    """

    def __init__(self, scene_graph: SceneGraph, times, positions, radius_m: float, length_m: float = 0.0):
        super().__init__()
        self.set_name("obstacle_motion")
        times = np.asarray(times, dtype=float)
        positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        if len(times) == 0 or len(times) != len(positions) or np.any(np.diff(times) <= 0):
            raise ValueError("obstacle waypoints need one time per position, strictly increasing")
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(positions))):
            raise ValueError("obstacle waypoints must be finite")
        self._times, self._positions = times.tolist(), positions.tolist()
        self._pose = RigidTransform()  # reused: SceneGraph copies it
        self.source_id = scene_graph.RegisterSource("obstacle")
        self.frame_id = scene_graph.RegisterFrame(self.source_id, GeometryFrame("obstacle"))
        shape = Capsule(radius_m, length_m) if length_m > 0 else Sphere(radius_m)
        instance = GeometryInstance(RigidTransform(), shape, "obstacle")
        instance.set_proximity_properties(ProximityProperties())
        perception = PerceptionProperties()
        perception.AddProperty("phong", "diffuse", OBSTACLE_COLOR)
        perception.AddProperty("label", "id", RenderLabel(1))
        instance.set_perception_properties(perception)
        instance.set_illustration_properties(MakePhongIllustrationProperties(OBSTACLE_COLOR.rgba))
        self.geometry_id = scene_graph.RegisterGeometry(self.source_id, self.frame_id, instance)
        self.DeclareAbstractOutputPort(
            "geometry_pose", lambda: AbstractValue.Make(FramePoseVector()), self._calc_pose, {self.time_ticket()})
        self.DeclareVectorOutputPort("p_WO", 3, self._calc_position, {self.time_ticket()})

    def position_at(self, t: float) -> list[float]:
        """The obstacle's centre in W at time t (held beyond the waypoints). Plain floats: SceneGraph
        asks for the pose at every plant step."""
        times, positions = self._times, self._positions
        k = bisect.bisect_right(times, t)
        if k == 0 or k == len(times):
            return list(positions[0 if k == 0 else -1])
        s = (t - times[k - 1]) / (times[k] - times[k - 1])
        return [a + s * (b - a) for a, b in zip(positions[k - 1], positions[k])]

    def _calc_pose(self, context, output):
        self._pose.set_translation(self.position_at(context.get_time()))
        output.get_mutable_value().set_value(self.frame_id, self._pose)

    def _calc_position(self, context, output):
        output.SetFromVector(self.position_at(context.get_time()))
