"""The world around the arm: the moving obstacles (ObstacleMotion, one each) and the static boxes
(add_static_boxes), registered with SceneGraph so the camera sees them and the monitor can
measure their distance to every link."""

from __future__ import annotations

import bisect

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    Box,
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
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import LeafSystem

OBSTACLE_COLOR = Rgba(0.85, 0.55, 0.40, 1.0)
STATIC_COLOR = Rgba(0.45, 0.50, 0.60, 1.0)


def _object_instance(name: str, shape, X: RigidTransform, color: Rgba, label: int) -> GeometryInstance:
    """One object's geometry with the proximity (the monitor), perception (the camera) and
    illustration (Meshcat) roles."""
    instance = GeometryInstance(X, shape, name)
    instance.set_proximity_properties(ProximityProperties())
    perception = PerceptionProperties()
    perception.AddProperty("phong", "diffuse", color)
    perception.AddProperty("label", "id", RenderLabel(label))
    instance.set_perception_properties(perception)
    instance.set_illustration_properties(MakePhongIllustrationProperties(color.rgba))
    return instance


def add_static_boxes(scene_graph: SceneGraph, boxes) -> list:
    """Registers each box of `boxes` (name, X_WB a RigidTransform or (position, rpy), size (3,)
    m) as anchored geometry of one source "static_objects"; returns their GeometryIds in order.
    Anchored: SceneGraph needs no pose for them."""
    if not boxes:
        return []
    source_id = scene_graph.RegisterSource("static_objects")
    ids = []
    for name, X_WB, size in boxes:
        if not isinstance(X_WB, RigidTransform):
            position, rpy = X_WB
            X_WB = RigidTransform(RollPitchYaw(rpy), position)
        ids.append(scene_graph.RegisterAnchoredGeometry(
            source_id, _object_instance(f"static_{name}", Box(*size), X_WB, STATIC_COLOR, 2)))
    return ids


class ObstacleMotion(LeafSystem):
    """Moves a sphere (a hand), a capsule (a forearm, its axis vertical: length_m > 0) or a box
    (size_m (3,) along W's axes, given instead of radius_m) through waypoints, piecewise
    linearly in time (held before the first waypoint and after the last). It owns the
    obstacle's geometry in SceneGraph (proximity, perception and illustration roles) and drives
    its pose. `name` tells several apart: the system is obstacle_motion_<name> and its source
    obstacle_<name> (without a name: obstacle_motion and obstacle).

    Output ports: `geometry_pose` (FramePoseVector, to SceneGraph's source pose port) and
    `p_WO` (3,): the obstacle's centre in W, the ground truth.
    """

    def __init__(self, scene_graph: SceneGraph, times, positions, radius_m: float = 0.0, length_m: float = 0.0, *,
                 size_m=None, name: str = ""):
        super().__init__()
        self.set_name(f"obstacle_motion_{name}" if name else "obstacle_motion")
        times = np.asarray(times, dtype=float)
        positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        if len(times) == 0 or len(times) != len(positions) or np.any(np.diff(times) <= 0):
            raise ValueError("obstacle waypoints need one time per position, strictly increasing")
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(positions))):
            raise ValueError("obstacle waypoints must be finite")
        self._times, self._positions = times.tolist(), positions.tolist()
        self._pose = RigidTransform()  # reused: SceneGraph copies it
        label = f"obstacle_{name}" if name else "obstacle"
        self.source_id = scene_graph.RegisterSource(label)
        self.frame_id = scene_graph.RegisterFrame(self.source_id, GeometryFrame(label))
        if size_m is not None:
            shape = Box(*np.asarray(size_m, dtype=float))
        elif radius_m > 0:
            shape = Capsule(radius_m, length_m) if length_m > 0 else Sphere(radius_m)
        else:
            raise ValueError("an obstacle needs radius_m > 0 (sphere, capsule) or size_m (box)")
        self.geometry_id = scene_graph.RegisterGeometry(
            self.source_id, self.frame_id, _object_instance(label, shape, RigidTransform(), OBSTACLE_COLOR, 1))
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
