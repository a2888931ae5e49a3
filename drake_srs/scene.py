"""The scene of a scenario in one SceneGraph: the PA-10 plant, the room, the moving obstacles and
the static boxes.
Both the simulation (drake_srs.diagram) and the camera module's own copy of the scene
(drake_srs.camera_scene) are built by add_world, so the camera sees what the arm lives in."""

from __future__ import annotations

from typing import NamedTuple

from pydrake.geometry import CollisionFilterDeclaration, GeometrySet, Role, SceneGraph
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from drake_srs.kinematics import PA10
from drake_srs.scenario import Scenario
from drake_srs.station import add_pa10, add_room
from drake_srs.systems import ObstacleMotion
from drake_srs.systems.world import add_static_boxes


class World(NamedTuple):
    """What add_world added: the plant and its SceneGraph, the arm's model instance, one
    ObstacleMotion per moving object, and the objects the monitor measures (object_names,
    object_ids: the moving objects, then the static boxes, as Scenario.object_names). The
    room (floor, walls, its far table) is not among them: it is the camera's background and
    the plant's contact, beyond the arm's reach but for the floor the base stands on."""

    plant: MultibodyPlant
    scene_graph: SceneGraph
    arm: object
    obstacles: tuple[ObstacleMotion, ...]
    object_names: tuple[str, ...]
    object_ids: tuple


def add_world(builder: DiagramBuilder, scenario: Scenario, joint_damping=None) -> World:
    """The scene of `scenario` in one SceneGraph: the PA-10 (discrete at T_r, gravity off for the
    arm: the servo holds it; joint_damping (7,) N·m·s/rad, the servo's implicit part, if given;
    its output ports live, not sampled: the plant steps in the same discrete update as the
    robot module, from the same state), the room, an ObstacleMotion per moving object and the
    static boxes (anchored). Every object is kept out of the plant's contact, with the arm and
    with each other (the monitor's pairwise distance query ignores filters, so it still
    measures every link)."""
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=scenario.rates.robot_period_s)
    arm = add_pa10(plant)
    if joint_damping is not None:
        for name, damping in zip(PA10.joint_names, joint_damping, strict=True):
            plant.GetJointByName(name, arm).set_default_damping(float(damping))
    add_room(plant)
    plant.SetUseSampledOutputPorts(False)
    plant.set_gravity_enabled(arm, False)
    plant.Finalize()
    names = scenario.object_names()
    motions = []
    for name, obstacle in zip(names, scenario.obstacles):
        motion = builder.AddSystem(ObstacleMotion(
            scene_graph, [w.time_s for w in obstacle.waypoints], [w.position_m for w in obstacle.waypoints],
            obstacle.radius_m, obstacle.length_m if obstacle.shape == "capsule" else 0.0,
            size_m=obstacle.size_m if obstacle.shape == "box" else None, name=name))
        builder.Connect(motion.GetOutputPort("geometry_pose"), scene_graph.get_source_pose_port(motion.source_id))
        motions.append(motion)
    static_ids = add_static_boxes(scene_graph, [
        (name, (box.position_m, box.rpy_rad), box.size_m) for name, box in zip(names[len(motions):], scenario.static)])
    objects = [m.geometry_id for m in motions] + static_ids
    others = [g for g in scene_graph.model_inspector().GetAllGeometryIds(Role.kProximity) if g not in objects]
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(GeometrySet(objects)).ExcludeBetween(GeometrySet(objects),
                                                                                         GeometrySet(others)))
    return World(plant, scene_graph, arm, tuple(motions), tuple(names), tuple(objects))
