"""The monitor: what it records in a short simulation and what it measures on the record
(add_monitor, Monitor.measurements, Monitor.link_clearances), checked against an independent
computation (sphere-to-capsule distances from the kinematics' own capsules, the flange pose
from FK); and the ground truth it makes of measurements (drake_srs.ground_truth, pure: no Drake)
on hand-made ones."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, Multiplexer, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_srs.control import PoseTrajectory, Waypoint, minimum_jerk
from drake_srs.ground_truth import COLUMN, COLUMNS, FAULT_COLUMNS, RUN_COLUMNS, Measurements, columns, ground_truth
from drake_srs.kinematics import LINK_NAMES, PA10, arm_angle, capsules_in_world, forward_kinematics
from drake_srs.scenario import load_scenario
from drake_srs.scene import add_world
from drake_srs.signals import MONITOR_SIGNALS, OBSTACLE_REPORT
from drake_srs.systems.monitor import add_monitor

Q = np.array([0.1, 0.6, -0.2, 1.4, 0.3, 1.0, -0.4])
PERIOD_S = 0.01
DURATION_S = 0.05
FLANGE_OFFSET_M = 0.01
"""The desired flange position is this far above the arm's (along z)."""
SCALARS = {"psi_command": 0.25, "intrusion": 0.03, "ik_status": 2.0, "controller_compute_s": 4e-6,
           "ik_compute_s": 6e-6, "camera_cycle_s": 5e-3}
RUN = {"protective_stop": 1.0, "threatened_link": 4.0, "watchdog_tripped": 1.0, "watchdog_trips": 2.0,
       "watchdog_tripped_s": 0.3, "task_time_s": 0.02,
       **{name: float(i + 1) for i, name in enumerate(FAULT_COLUMNS)}}
"""The constant safety status, watchdog state, task time and fault counts the monitor records,
by column."""
OBSTACLE_PATH = ("obstacles.0.waypoints=[{time_s: 0.0, position_m: [0.25, -0.75, 0.69]}, "
                 "{time_s: 0.05, position_m: [0.25, -0.15, 0.69]}]")
"""The hand comes 60 cm closer during the run."""
SEEN_W = [0.3, -0.2, 0.7]
SEEN_FROM_S = 0.025
"""The camera module reports nothing before SEEN_FROM_S, then the point SEEN_W (frame 0.02)."""
SEEN = OBSTACLE_REPORT.of(0.02, [SEEN_W], [0.4])


def build(signal_overrides=None):
    """Fig. 7's world with the arm held at Q (gravity off, no servo), constant module outputs,
    an obstacle report that appears at SEEN_FROM_S, and a desired flange pose FLANGE_OFFSET_M
    above the arm's, the hand on OBSTACLE_PATH; the monitor records every PERIOD_S."""
    scenario = load_scenario("fig7_from_right", [OBSTACLE_PATH])
    builder = DiagramBuilder()
    world = add_world(builder, scenario)
    world.plant.SetDefaultPositions(world.arm, Q)
    joints = builder.AddSystem(Demultiplexer([7, 7]))
    builder.Connect(world.plant.get_state_output_port(world.arm), joints.get_input_port())
    signals = {"q": joints.get_output_port(0)}
    for name, value in SCALARS.items():
        signals[name] = builder.AddSystem(ConstantVectorSource([value])).get_output_port()
    reports = PiecewisePolynomial.ZeroOrderHold(
        [0.0, SEEN_FROM_S, 1.0], np.column_stack([OBSTACLE_REPORT.empty(), SEEN, SEEN]))
    signals["obstacle_W"] = builder.AddSystem(TrajectorySource(reports)).get_output_port()
    for name in ("safety", "watchdog", "task_time_s", "camera_faults"):
        values = [RUN[field] for field in MONITOR_SIGNALS[name]]
        signals[name] = builder.AddSystem(ConstantVectorSource(values)).get_output_port()
    signals.update(signal_overrides(builder) if signal_overrides else {})
    X = forward_kinematics(PA10, Q)
    X[2, 3] += FLANGE_OFFSET_M
    trajectory = PoseTrajectory([Waypoint(0.0, X[:3, 3].tolist(), [0.0, np.pi, 0.0])])
    monitor = add_monitor(builder, PERIOD_S, signals, world)
    return builder.Build(), monitor, world, trajectory, scenario


@pytest.fixture(scope="module")
def recorded():
    diagram, monitor, world, trajectory, scenario = build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(DURATION_S)
    measured = monitor.measurements(diagram, simulator.get_context())
    table = ground_truth(measured, trajectory)
    return measured, dict(zip(columns(world.object_names), table)), world, scenario, diagram, monitor, simulator


def test_the_record_is_a_cpp_multiplexer_sampled_every_period(recorded):
    measured, *_, diagram, _, _ = recorded
    assert isinstance(diagram.GetSubsystemByName("monitor"), Multiplexer)
    assert np.allclose(measured.times, np.arange(0.0, DURATION_S + 1e-9, PERIOD_S))


def test_clearances_are_the_signed_distances_from_the_obstacle_to_every_link(recorded):
    measured, column, world, scenario, *_ = recorded
    p_a, p_b, radii = capsules_in_world(PA10, Q)
    for k, t in enumerate(measured.times):
        centre = np.asarray(world.obstacles[0].position_at(t))
        s = np.clip(np.einsum("ij,ij->i", centre - p_a, p_b - p_a) / np.maximum(
            np.einsum("ij,ij->i", p_b - p_a, p_b - p_a), 1e-300), 0.0, 1.0)
        expected = np.linalg.norm(centre - (p_a + s[:, None] * (p_b - p_a)), axis=1) - radii - scenario.obstacles[0].radius_m
        got = [column[f"clearance_{link}_m"][k] for link in ("base", "S1", "S2", "S3", "E1", "E2", "W1", "W2")]
        assert np.allclose(got, expected, atol=1e-9), t
        assert column["min_clearance_m"][k] == min(got)
        assert column["elbow_clearance_m"][k] == got[4]
        assert np.allclose([column[f"obstacle_{a}_m"][k] for a in "xyz"], centre, atol=1e-15)
    assert np.all(np.diff(column["min_clearance_m"]) < 0)  # the hand comes closer


def test_link_clearances_of_the_running_context_are_the_last_sample(recorded):
    measured, *_, monitor, simulator = recorded
    assert simulator.get_context().get_time() == measured.times[-1] == DURATION_S
    np.testing.assert_allclose(monitor.link_clearances(simulator.get_context()), measured.link_clearances[-1],
                               rtol=0, atol=1e-12)


def test_the_flange_error_psi_and_the_joints_come_from_the_recorded_q(recorded):
    measured, column, *_ = recorded
    np.testing.assert_array_equal(measured.q, np.tile(Q, (len(measured.times), 1)))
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
    measured, column, *_ = recorded
    assert np.all(column["psi_command_rad"] == SCALARS["psi_command"])
    assert np.all(column["intrusion_m"] == SCALARS["intrusion"])
    assert np.all(column["ik_status"] == SCALARS["ik_status"])
    assert np.allclose(column["robot_cycle_s"], SCALARS["controller_compute_s"] + SCALARS["ik_compute_s"])
    assert np.all(column["camera_cycle_s"] == SCALARS["camera_cycle_s"])
    seen = measured.times >= SEEN_FROM_S
    assert 0 < seen.sum() < len(seen)
    np.testing.assert_array_equal(column["seen"], seen.astype(float))  # count > 0, not a stale point
    seen_W = np.array([column[f"seen_{a}_m"] for a in "xyz"]).T
    assert np.isnan(seen_W[~seen]).all()
    np.testing.assert_array_equal(seen_W[seen], np.tile(SEEN[OBSTACLE_REPORT.position_slice(0)], (seen.sum(), 1)))
    for name in RUN_COLUMNS:
        assert np.all(column[name] == RUN[name]), name


def test_the_obstacle_report_is_kept_whole_at_every_sample(recorded):
    measured, *_ = recorded
    assert measured.obstacle_reports.shape == (len(measured.times), OBSTACLE_REPORT.size)
    seen = measured.times >= SEEN_FROM_S
    np.testing.assert_array_equal(measured.obstacle_reports[seen], np.tile(SEEN, (seen.sum(), 1)))
    empty = np.tile(OBSTACLE_REPORT.empty(), ((~seen).sum(), 1))
    np.testing.assert_array_equal(measured.obstacle_reports[~seen], empty)


def test_signals_must_be_the_recorded_ones_in_order_and_size():
    with pytest.raises(ValueError, match="in that order"):
        build(lambda builder: {"extra": builder.AddSystem(ConstantVectorSource([0.0])).get_output_port()})
    with pytest.raises(ValueError, match="'intrusion' must have size 1, got 2"):
        build(lambda builder: {"intrusion": builder.AddSystem(ConstantVectorSource([0.0, 0.0])).get_output_port()})
    with pytest.raises(ValueError, match=f"'obstacle_W' must have size {OBSTACLE_REPORT.size}"):
        build(lambda builder: {"obstacle_W": builder.AddSystem(ConstantVectorSource(np.zeros(5))).get_output_port()})
    assert list(MONITOR_SIGNALS) == ["q", "psi_command", "intrusion", "ik_status", "controller_compute_s",
                                     "ik_compute_s", "camera_cycle_s", "obstacle_W", "safety", "watchdog",
                                     "task_time_s", "camera_faults"]


# --- the ground truth alone, on hand-made measurements -------------------------------------------

TIMES = np.array([0.0, 0.5, 1.0])
N = len(TIMES)
W2_TURN_RAD = np.array([0.0, 0.1, -0.2])
"""Each sample's arm is Q with the last joint turned this much: the flange turns about its own
axis and stays where it is; ψ is unchanged."""
MOVE_M = np.array([0.02, 0.0, 0.0])
"""The trajectory moves the flange's position this far from Q's in 1 s, orientation held."""


def hand_made():
    q = np.tile(Q, (N, 1))
    q[:, 6] += W2_TURN_RAD
    clearances = np.array([[0.5, 0.4, 0.3, 0.6, 0.2, 0.7, 0.8, 0.9],
                           [0.5, 0.4, 0.1, 0.6, 0.2, 0.7, 0.8, 0.9],
                           [0.5, 0.4, 0.3, 0.6, 0.2, 0.7, 0.8, -0.05]])
    return Measurements(
        times=TIMES, q=q, psi_command=np.array([0.1, 0.2, 0.3]), intrusion=np.array([np.nan, 0.01, 0.02]),
        ik_status=np.array([0.0, 1.0, 2.0]), robot_cycle_s=np.array([1e-5, 2e-5, 3e-5]),
        camera_cycle_s=np.array([np.nan, 4e-3, 5e-3]), seen=np.array([0.0, 1.0, 1.0]),
        seen_W=np.array([[np.nan] * 3, [0.1, 0.2, 0.3], [0.4, 0.5, 0.6]]), link_clearances=clearances,
        obstacle_W=np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]),
        protective_stop=np.array([0.0, 1.0, 1.0]), threatened_link=np.array([-1.0, 7.0, 6.0]),
        watchdog_tripped=np.array([0.0, 1.0, 0.0]), watchdog_trips=np.array([0.0, 1.0, 1.0]),
        watchdog_tripped_s=np.array([0.0, 0.2, 0.4]), task_time_s=np.array([0.0, 0.4, 0.6]),
        camera_faults=np.arange(N * len(FAULT_COLUMNS), dtype=float).reshape(N, len(FAULT_COLUMNS)))


def hand_made_trajectory():
    X = forward_kinematics(PA10, Q)
    moved = X.copy()
    moved[:3, 3] += MOVE_M
    return PoseTrajectory([Waypoint.from_pose(0.0, X), Waypoint.from_pose(1.0, moved)])


def test_ground_truth_puts_each_measurement_in_its_column():
    measured = hand_made()
    table = ground_truth(measured, hand_made_trajectory())
    assert table.shape == (len(columns()), N) and len(COLUMN) == len(COLUMNS)
    for i, link in enumerate(LINK_NAMES):
        np.testing.assert_array_equal(table[COLUMN[f"clearance_{link}_m"]], measured.link_clearances[:, i])
    for name, measurement in [("psi_command_rad", "psi_command"), ("intrusion_m", "intrusion"),
                              ("ik_status", "ik_status"), ("robot_cycle_s", "robot_cycle_s"),
                              ("camera_cycle_s", "camera_cycle_s"), ("seen", "seen")]:
        np.testing.assert_array_equal(table[COLUMN[name]], getattr(measured, measurement))
    run = dict(zip(RUN_COLUMNS, table[len(COLUMNS):]))
    for name in ("protective_stop", "threatened_link", "watchdog_tripped", "watchdog_trips", "watchdog_tripped_s",
                 "task_time_s"):
        np.testing.assert_array_equal(run[name], getattr(measured, name))
    for i, name in enumerate(FAULT_COLUMNS):
        np.testing.assert_array_equal(run[name], measured.camera_faults[:, i])
    for a, axis in zip("xyz", range(3)):
        np.testing.assert_array_equal(table[COLUMN[f"obstacle_{a}_m"]], measured.obstacle_W[:, axis])
        np.testing.assert_array_equal(table[COLUMN[f"seen_{a}_m"]], measured.seen_W[:, axis])
    for j, joint in enumerate(PA10.joint_names):
        q = measured.q[:, j]
        np.testing.assert_array_equal(table[COLUMN[f"q_{joint}_rad"]], q)
        np.testing.assert_allclose(table[COLUMN[f"limit_margin_{joint}_rad"]],
                                   np.minimum(q - PA10.lower[j], PA10.upper[j] - q), rtol=0, atol=1e-15)


def test_ground_truth_min_and_elbow_clearance():
    table = ground_truth(hand_made(), hand_made_trajectory())
    np.testing.assert_array_equal(table[COLUMN["min_clearance_m"]], [0.2, 0.1, -0.05])  # E1, then S3, then W2
    np.testing.assert_array_equal(table[COLUMN["elbow_clearance_m"]], [0.2, 0.2, 0.2])  # E1's


def test_ground_truth_flange_error_is_against_the_trajectory_at_each_sample_task_time():
    measured = hand_made()
    assert not np.array_equal(measured.task_time_s, TIMES)  # the task fell behind: paused
    table = ground_truth(measured, hand_made_trajectory())
    expected_m = [np.linalg.norm(MOVE_M) * minimum_jerk(t) for t in measured.task_time_s]  # the arm stays
    np.testing.assert_allclose(table[COLUMN["ee_position_error_m"]], expected_m, rtol=0, atol=1e-12)
    np.testing.assert_allclose(table[COLUMN["ee_orientation_error_rad"]], np.abs(W2_TURN_RAD), rtol=0, atol=1e-9)
    np.testing.assert_allclose(table[COLUMN["psi_rad"]], arm_angle(PA10, Q), rtol=0, atol=1e-12)
