"""The monitor alone: what it records in a short simulation, and the ground truth it makes of
the record, checked against an independent computation (sphere-to-capsule distances from the
kinematics' own capsules, the flange pose from FK)."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, Multiplexer

from drake_srs.control import PoseTrajectory, Waypoint
from drake_srs.diagram import add_world
from drake_srs.kinematics import PA10, arm_angle, capsules_in_world, forward_kinematics
from drake_srs.scenario import load_scenario
from drake_srs.systems.monitor import COLUMNS, RECORDED, Monitor

Q = np.array([0.1, 0.6, -0.2, 1.4, 0.3, 1.0, -0.4])
PERIOD_S = 0.01
DURATION_S = 0.05
FLANGE_OFFSET_M = 0.01
"""The desired flange position is this far above the arm's (along z)."""
SCALARS = {"psi_command": 0.25, "intrusion": 0.03, "ik_status": 2.0, "controller_compute_s": 4e-6,
           "ik_compute_s": 6e-6, "camera_cycle_s": 5e-3}
OBSTACLE_PATH = ("obstacle.waypoints=[{time_s: 0.0, position_m: [0.25, -0.75, 0.69]}, "
                 "{time_s: 0.05, position_m: [0.25, -0.15, 0.69]}]")
"""The hand comes 60 cm closer during the run."""
SEEN = [0.3, -0.2, 0.7, 1.0, 0.04]
"""obstacle_W: [x, y, z, valid, frame_time]."""


def build(signal_overrides=None):
    """Fig. 7's world with the arm held at Q (gravity off, no servo), constant module outputs and
    a desired flange pose FLANGE_OFFSET_M above the arm's, the hand on OBSTACLE_PATH; the
    monitor records every PERIOD_S."""
    scenario = load_scenario("fig7_from_right", [OBSTACLE_PATH])
    builder = DiagramBuilder()
    world = add_world(builder, scenario)
    world.plant.SetDefaultPositions(world.arm, Q)
    joints = builder.AddSystem(Demultiplexer([7, 7]))
    builder.Connect(world.plant.get_state_output_port(world.arm), joints.get_input_port())
    signals = {"q": joints.get_output_port(0)}
    for name, value in SCALARS.items():
        signals[name] = builder.AddSystem(ConstantVectorSource([value])).get_output_port()
    signals["obstacle_W"] = builder.AddSystem(ConstantVectorSource(SEEN)).get_output_port()
    signals.update(signal_overrides(builder) if signal_overrides else {})
    X = forward_kinematics(PA10, Q)
    X[2, 3] += FLANGE_OFFSET_M
    waypoint = Waypoint(0.0, X[:3, 3].tolist(), [0.0, np.pi, 0.0])
    trajectory = PoseTrajectory([waypoint])
    monitor = Monitor(builder, PERIOD_S, signals, scene_graph=world.scene_graph, plant=world.plant,
                      arm_model=world.arm, obstacle=world.obstacle, trajectory=trajectory)
    return builder.Build(), monitor, world, trajectory, scenario


@pytest.fixture(scope="module")
def recorded():
    diagram, monitor, world, trajectory, scenario = build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(DURATION_S)
    times, data = monitor.table(diagram, simulator.get_context())
    return times, dict(zip(COLUMNS, data)), world, trajectory, scenario, diagram


def test_the_record_is_a_cpp_multiplexer_sampled_every_period(recorded):
    times, *_, diagram = recorded
    assert isinstance(diagram.GetSubsystemByName("monitor"), Multiplexer)
    assert np.allclose(times, np.arange(0.0, DURATION_S + 1e-9, PERIOD_S))


def test_clearances_are_the_signed_distances_from_the_obstacle_to_every_link(recorded):
    times, column, world, _, scenario, _ = recorded
    p_a, p_b, radii = capsules_in_world(PA10, Q)
    for k, t in enumerate(times):
        centre = np.asarray(world.obstacle.position_at(t))
        s = np.clip(np.einsum("ij,ij->i", centre - p_a, p_b - p_a) / np.maximum(
            np.einsum("ij,ij->i", p_b - p_a, p_b - p_a), 1e-300), 0.0, 1.0)
        expected = np.linalg.norm(centre - (p_a + s[:, None] * (p_b - p_a)), axis=1) - radii - scenario.obstacle.radius_m
        got = [column[f"clearance_{link}_m"][k] for link in ("base", "S1", "S2", "S3", "E1", "E2", "W1", "W2")]
        assert np.allclose(got, expected, atol=1e-9), t
        assert column["min_clearance_m"][k] == min(got)
        assert column["elbow_clearance_m"][k] == got[4]
        assert np.allclose([column[f"obstacle_{a}_m"][k] for a in "xyz"], centre, atol=1e-15)
    assert np.all(np.diff(column["min_clearance_m"]) < 0)  # the hand comes closer


def test_the_flange_error_psi_and_the_joints_come_from_the_recorded_q(recorded):
    _, column, *_ = recorded
    X = forward_kinematics(PA10, Q)
    X_desired = PoseTrajectory([Waypoint(0.0, (X[:3, 3] + [0, 0, FLANGE_OFFSET_M]).tolist(), [0.0, np.pi, 0.0])]).pose(0.0)
    angle = np.arccos(np.clip((np.trace(X_desired[:3, :3].T @ X[:3, :3]) - 1) / 2, -1, 1))
    assert np.allclose(column["ee_position_error_m"], FLANGE_OFFSET_M, atol=1e-12)
    assert np.allclose(column["ee_orientation_error_rad"], angle, atol=1e-7)
    assert np.allclose(column["psi_rad"], arm_angle(PA10, Q), atol=1e-12)
    for joint, q, lo, hi in zip(PA10.joint_names, Q, PA10.lower, PA10.upper):
        assert np.allclose(column[f"q_{joint}_rad"], q, atol=1e-12)
        assert np.allclose(column[f"limit_margin_{joint}_rad"], min(q - lo, hi - q), atol=1e-12)


def test_module_outputs_are_passed_through(recorded):
    _, column, *_ = recorded
    assert np.all(column["psi_command_rad"] == SCALARS["psi_command"])
    assert np.all(column["intrusion_m"] == SCALARS["intrusion"])
    assert np.all(column["ik_status"] == SCALARS["ik_status"])
    assert np.allclose(column["robot_cycle_s"], SCALARS["controller_compute_s"] + SCALARS["ik_compute_s"])
    assert np.all(column["camera_cycle_s"] == SCALARS["camera_cycle_s"])
    assert np.all(column["seen"] == SEEN[3])
    assert np.all([column[f"seen_{a}_m"] == v for a, v in zip("xyz", SEEN[:3])])


def test_signals_must_be_the_recorded_ones_in_order_and_size():
    with pytest.raises(ValueError, match="in that order"):
        build(lambda builder: {"extra": builder.AddSystem(ConstantVectorSource([0.0])).get_output_port()})
    with pytest.raises(ValueError, match="'intrusion' must have size 1, got 2"):
        build(lambda builder: {"intrusion": builder.AddSystem(ConstantVectorSource([0.0, 0.0])).get_output_port()})
    assert list(RECORDED) == ["q", "psi_command", "intrusion", "ik_status", "controller_compute_s",
                              "ik_compute_s", "camera_cycle_s", "obstacle_W"]
