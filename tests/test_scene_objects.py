"""Scenes with several objects (issue 10, item 1): add_world registers every moving obstacle
(sphere, capsule, box) and every static box with the roles the camera and the monitor need and
out of the plant's contact; the camera renders a static box; the monitor's clearance of every
object to every link agrees with an independent computation (drake_srs.oracle's distances to
the kinematics' own capsules); and a short run's metrics.json holds each object's minimum."""

import json

import numpy as np
import pytest
from pydrake.geometry import Role
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import DiagramBuilder

from drake_srs.ground_truth import columns
from drake_srs.kinematics import LINK_NAMES, PA10, capsules_in_world
from drake_srs.oracle import BoxObject, CapsuleObject, SphereObject, link_object_clearance
from drake_srs.perception.scenes import look_at
from drake_srs.perception.sr4000 import Sr4000Params
from drake_srs.scenario import load_scenario
from drake_srs.scene import add_world
from drake_srs.simulation import simulate
from drake_srs.systems import TofCamera, add_renderer
from drake_srs.systems.monitor import Monitor

Q = np.array([0.1, 0.6, -0.2, 1.4, 0.3, 1.0, -0.4])
SCENE = [
    "obstacles=[{name: hand, shape: sphere, radius_m: 0.06,"
    "  waypoints: [{time_s: 0.0, position_m: [0.25, -0.6, 0.69]}, {time_s: 0.4, position_m: [0.25, -0.3, 0.69]}]},"
    " {name: arm2, shape: capsule, radius_m: 0.05, length_m: 0.3,"
    "  waypoints: [{time_s: 0.0, position_m: [0.5, 0.5, 0.8]}]},"
    " {name: crate, shape: box, size_m: [0.1, 0.12, 0.14],"
    "  waypoints: [{time_s: 0.0, position_m: [0.25, 0.0, 1.2]}, {time_s: 0.4, position_m: [0.25, 0.0, 1.0]}]}]",
    "static=[{name: table, position_m: [0.6, 0.0, 0.1], rpy_rad: [0.0, 0.0, 0.3], size_m: [0.4, 0.6, 0.04]}]",
]
"""Fig. 7's task with a hand coming from -y, a forearm standing at the side, a box coming down
over the elbow and a table under the flange (none touches the arm's start)."""


def oracle_objects(scenario, t):
    """The scene's objects at time t as drake_srs.oracle's objects (one oracle time)."""
    objects = []
    for obstacle in scenario.obstacles:
        centre = np.array([np.interp(t, [w.time_s for w in obstacle.waypoints],
                                     [w.position_m[axis] for w in obstacle.waypoints]) for axis in range(3)])
        if obstacle.shape == "sphere":
            objects.append(SphereObject(centre[None], obstacle.radius_m))
        elif obstacle.shape == "capsule":
            objects.append(CapsuleObject(centre[None], obstacle.radius_m, obstacle.length_m / 2))
        else:
            X = np.eye(4)
            X[:3, 3] = centre
            objects.append(BoxObject(X, tuple(obstacle.size_m)))
    for box in scenario.static:
        objects.append(BoxObject(RigidTransform(RollPitchYaw(box.rpy_rad), box.position_m).GetAsMatrix4(),
                                 tuple(box.size_m)))
    return objects


def expected_clearances(scenario, t, q) -> np.ndarray:
    """(objects, links) signed distances of the oracle's objects at t to the arm's capsules at q."""
    p_a, p_b, radii = capsules_in_world(PA10, q)
    return np.array([link_object_clearance(p_a[None, None], p_b[None, None], radii, obj, np.zeros(1, int),
                                           box_tolerance_m=1e-9)[0, 0] for obj in oracle_objects(scenario, t)])


@pytest.fixture(scope="module")
def world_and_diagram():
    scenario = load_scenario("fig7_from_right", SCENE)
    builder = DiagramBuilder()
    world = add_world(builder, scenario)
    world.plant.SetDefaultPositions(world.arm, Q)
    return scenario, world, builder.Build()


def test_every_object_is_registered_with_every_role_and_out_of_the_plants_contact(world_and_diagram):
    scenario, world, diagram = world_and_diagram
    assert world.object_names == ("hand", "arm2", "crate", "table")
    assert [m.get_name() for m in world.obstacles] == ["obstacle_motion_hand", "obstacle_motion_arm2",
                                                       "obstacle_motion_crate"]
    inspector = world.scene_graph.model_inspector()
    assert world.object_ids[:3] == tuple(m.geometry_id for m in world.obstacles)
    table = world.object_ids[3]
    assert inspector.GetFrameId(table) == inspector.world_frame_id()  # anchored
    assert [inspector.GetShape(g).__class__.__name__ for g in world.object_ids] == ["Sphere", "Capsule", "Box",
                                                                                     "Box"]
    for geometry in world.object_ids:
        assert inspector.GetProximityProperties(geometry) is not None
        assert inspector.GetPerceptionProperties(geometry) is not None
        assert inspector.GetIllustrationProperties(geometry) is not None
    links = [g for g in inspector.GetAllGeometryIds(Role.kProximity) if g not in world.object_ids]
    assert links
    for geometry in world.object_ids:
        assert all(inspector.CollisionFiltered(geometry, other) for other in links + list(world.object_ids)
                   if other != geometry)


def test_the_camera_sees_a_static_box():
    # A camera 2 m to the side (-y) looking along +y at a box 1 m in front of it: the centre
    # pixel's depth is the distance to the box's near face, where without the box it is the far wall's.
    with_shelf = load_scenario("fig7_from_right", [
        "static=[{name: shelf, position_m: [1.2, -1.0, 0.4], size_m: [0.3, 0.2, 0.3]}]"])
    depths = []
    for scenario in (with_shelf, load_scenario("fig7_from_right")):
        builder = DiagramBuilder()
        world = add_world(builder, scenario)
        add_renderer(world.scene_graph)
        camera = builder.AddSystem(TofCamera(look_at([1.2, -2.0, 0.4], [1.2, 0.0, 0.4]), sr4000=Sr4000Params.ideal()))
        builder.Connect(world.scene_graph.get_query_output_port(), camera.GetInputPort("query_object"))
        diagram = builder.Build()
        context = diagram.CreateDefaultContext()
        image = camera.GetOutputPort("depth_image_ideal").Eval(camera.GetMyContextFromRoot(context)).data[:, :, 0]
        h, w = image.shape
        depths.append(float(image[h // 2, w // 2]))
    assert depths[0] == pytest.approx(0.9, abs=2e-3)
    assert depths[1] > 4.0


@pytest.mark.parametrize("t", [0.0, 0.2, 0.4])
def test_the_monitor_measures_every_object_against_every_link(world_and_diagram, t):
    scenario, world, diagram = world_and_diagram
    context = diagram.CreateDefaultContext()
    context.SetTime(t)
    monitor = Monitor(None, world)
    got = monitor.object_clearances(context)
    assert got.shape == (4, len(LINK_NAMES))
    np.testing.assert_allclose(got, expected_clearances(scenario, t, Q), rtol=0, atol=1e-5)
    np.testing.assert_allclose(monitor.link_clearances(context), got.min(axis=0), rtol=0, atol=0)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    scenario = load_scenario("fig7_from_right", [*SCENE, "duration_s=0.4"])
    out = tmp_path_factory.mktemp("objects") / "run"
    simulate(scenario, out, replay=False, progress=None, camera="in_process", plots=False)
    return scenario, json.loads((out / "metrics.json").read_text()), out / "timeseries.csv"


def test_a_run_reports_each_objects_minimum_and_the_overall_one(short_run):
    scenario, metrics, timeseries = short_run
    header = timeseries.read_text().splitlines()[0].split(",")
    assert header == ["time_s", *columns(scenario.object_names())]
    table = dict(zip(header, np.loadtxt(timeseries, delimiter=",", skiprows=1).T))
    per_object = metrics["min_clearance_per_object_m"]
    assert list(per_object) == ["hand", "arm2", "crate", "table"]
    # Each object's minimum over the run, from the recorded joints and the true object paths.
    q = np.column_stack([table[f"q_{joint}_rad"] for joint in PA10.joint_names])
    expected = np.min([expected_clearances(scenario, t, q_t).min(axis=1) for t, q_t in zip(table["time_s"], q)],
                      axis=0)
    np.testing.assert_allclose([per_object[name] for name in per_object], expected, rtol=0, atol=1e-5)
    assert metrics["min_clearance_m"] == min(per_object.values()) == pytest.approx(table["min_clearance_m"].min())
    assert metrics["collision"] is False and metrics["min_clearance_m"] > 0.0
    # The hand stays the first moving object: its centre is obstacle_x/y/z_m.
    np.testing.assert_allclose(table["obstacle_y_m"], np.interp(table["time_s"], [0.0, 0.4], [-0.6, -0.3]),
                               rtol=0, atol=1e-9)
