"""The robot module's LeafSystems, each alone and then as the chain TrajectoryGenerator →
ArmAngleController → AnalyticIk in a short simulation: one update per T_r, and no extra tick
of latency between the controller and the IK."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_srs.control import (
    ArmAngleState,
    AvoidanceParams,
    IkStatus,
    RobotModuleInputs,
    RobotModuleState,
    Waypoint,
    controller_tick,
    minimum_jerk,
    redundancy_circle,
    robot_module_step,
    rotation_from_rpy,
)
from drake_srs.kinematics import PA10, arm_angle, config_of, elbow_position, forward_kinematics, solve_ik
from drake_srs.signals import (
    OBSTACLE_REPORT,
    STATE_Q,
    STATE_V,
    ControllerState,
    StateCommand,
    WatchdogState,
    fields_slice,
)
from drake_srs.systems import AnalyticIk, ArmAngleController, TrajectoryGenerator
from drake_srs.systems.robot import FrameWatchdog

T_R = 1e-3
Q0 = np.array([0.0, 0.5, 0.0, 1.5, 0.0, 1.1, 0.0])
X0 = forward_kinematics(PA10, Q0)
PSI0 = arm_angle(PA10, Q0)
CONFIG = config_of(Q0)
CIRCLE = redundancy_circle(PA10, X0, PSI0, CONFIG)
NEAR_ELBOW = CIRCLE.p_elbow + 0.1 * CIRCLE.tangent / np.linalg.norm(CIRCLE.tangent)
NO_OBSTACLE = OBSTACLE_REPORT.empty()


def obstacle(p_W, frame_time=0.0):
    """The report of one obstacle point p_W seen in the frame of frame_time."""
    return OBSTACLE_REPORT.of(frame_time, [p_W], [np.linalg.norm(np.subtract(p_W, CIRCLE.p_elbow))])


def law_state(system, context):
    """The arm-angle law's state (ArmAngleState) in a controller's context."""
    stored = ControllerState(system.GetMyContextFromRoot(context).get_discrete_state(0).value())
    return ArmAngleState(*(getattr(stored, field) for field in ArmAngleState._fields))


def controller_with_inputs(obstacle_W, X_WE=X0, psi_nominal=PSI0):
    controller = ArmAngleController(PA10, CONFIG, AvoidanceParams(), T_R, psi_initial_rad=PSI0)
    context = controller.CreateDefaultContext()
    controller.GetInputPort("X_WE_desired").FixValue(context, RigidTransform(X_WE))
    controller.GetInputPort("psi_nominal").FixValue(context, [psi_nominal])
    controller.GetInputPort("obstacle_W").FixValue(context, obstacle_W)
    controller.GetInputPort("ik_status").FixValue(context, [IkStatus.OK])
    return controller, context


def tick(system, context, times=1):
    """Applies the system's periodic update `times` times, as the simulator would."""
    for _ in range(times):
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
        context.SetTime(context.get_time() + T_R)


# --- each system alone -------------------------------------------------------------------------


def test_trajectory_generator_outputs_poses_over_time():
    a = Waypoint(0.5, [0.5, 0.0, 0.6], [math.pi, 0.2, 0.0])
    b = Waypoint(1.5, [0.5, 0.3, 0.6], [math.pi, 0.2, 0.8])
    generator = TrajectoryGenerator([a, b], psi_nominal_rad=0.25)
    assert generator.get_name() == "trajectory_generator"
    context = generator.CreateDefaultContext()
    assert context.num_total_states() == 0
    pose_port = generator.GetOutputPort("X_WE_desired")
    for t, s in ((0.0, 0.0), (0.5, 0.0), (0.75, minimum_jerk(0.25)), (1.0, 0.5), (2.0, 1.0)):
        context.SetTime(t)
        pose = pose_port.Eval(context)
        assert isinstance(pose, RigidTransform)
        np.testing.assert_allclose(pose.translation(), [0.5, 0.3 * s, 0.6], atol=1e-12)
    context.SetTime(2.0)
    expected = RollPitchYaw(b.rpy_rad).ToRotationMatrix().matrix()  # Drake's own convention
    np.testing.assert_allclose(pose_port.Eval(context).rotation().matrix(), expected, atol=1e-12)
    drake_rotation = RollPitchYaw(a.rpy_rad).ToRotationMatrix().matrix()
    np.testing.assert_allclose(rotation_from_rpy(a.rpy_rad), drake_rotation, atol=1e-12)
    assert generator.GetOutputPort("psi_nominal").Eval(context)[0] == 0.25


def test_trajectory_generator_previews_the_course_ahead_of_the_task_time():
    """X_WE_ahead: the desired pose at τ + each preview offset, from the paused task's τ too
    (the course the task would take from where it is); none without preview offsets."""
    line = [Waypoint(0.0, [0.5, 0.0, 0.6], [math.pi, 0.0, 0.0]), Waypoint(1.0, [0.5, 0.3, 0.6], [math.pi, 0.0, 0.0])]
    generator = TrajectoryGenerator(line, period_s=T_R, ramp_s=0.05, preview_s=(0.1, 0.2))
    context = generator.CreateDefaultContext()
    generator.GetInputPort("task_rate").FixValue(context, [0.0])
    tick(generator, context, 400)  # paused early on: τ lags t
    tau = generator.GetOutputPort("task_time_s").Eval(context)[0]
    assert tau < 0.1 < context.get_time()
    ahead = generator.GetOutputPort("X_WE_ahead").Eval(context)
    assert [offset for offset, _ in ahead] == [0.1, 0.2]
    for offset, X_WE in ahead:
        np.testing.assert_allclose(X_WE[:3, 3], [0.5, 0.3 * minimum_jerk(tau + offset), 0.6], atol=1e-12)
    no_preview = TrajectoryGenerator(line)
    assert no_preview.GetOutputPort("X_WE_ahead").Eval(no_preview.CreateDefaultContext()) == ()


def test_controller_keeps_nominal_psi_without_obstacle():
    controller, context = controller_with_inputs(NO_OBSTACLE, psi_nominal=PSI0 + 0.0)
    assert controller.get_name() == "arm_angle_controller"
    assert controller.GetInputPort("obstacle_W").size() == OBSTACLE_REPORT.size
    assert context.get_discrete_state(0).size() == len(ControllerState.get_fields())
    tick(controller, context, 200)
    assert controller.GetOutputPort("psi_command").Eval(context)[0] == pytest.approx(PSI0, abs=1e-15)
    assert math.isnan(controller.GetOutputPort("intrusion").Eval(context)[0])
    assert controller.GetOutputPort("clamped").Eval(context)[0] == 0.0
    assert law_state(controller, context) == ArmAngleState(0.0, 0.0, PSI0, PSI0)
    stored = ControllerState(context.get_discrete_state(0).value())  # the interval's cache: at X0, holding ψ
    np.testing.assert_array_equal(np.asarray(stored)[fields_slice(ControllerState, "X_WE_00", 16)], X0.ravel())
    assert stored.interval_lo <= PSI0 <= stored.interval_hi


def test_controller_moves_psi_away_from_an_obstacle_near_the_elbow():
    """The obstacle 10 cm ahead along the elbow's tangent: ψ goes down, the elbow away; the
    output before a tick is exactly what the tick stores."""
    controller, context = controller_with_inputs(obstacle(NEAR_ELBOW))
    psi_port = controller.GetOutputPort("psi_command")
    assert controller.GetOutputPort("intrusion").Eval(context)[0] == pytest.approx(0.21 - 0.1)
    for _ in range(300):
        announced = psi_port.Eval(context)[0]
        tick(controller, context)
        assert law_state(controller, context).psi_command_rad == announced
    psi = law_state(controller, context).psi_command_rad
    assert psi < PSI0 - 0.1
    elbow = redundancy_circle(PA10, X0, psi, CONFIG).p_elbow
    assert np.linalg.norm(elbow - NEAR_ELBOW) > np.linalg.norm(CIRCLE.p_elbow - NEAR_ELBOW) + 0.05


def test_the_controller_holds_its_last_command_while_told_to():
    """With hold on (the camera watchdog tripped) the obstacle near the elbow moves nothing: ψ
    and the law's state stay as they were; with hold off again the law goes on from there."""
    controller, context = controller_with_inputs(obstacle(NEAR_ELBOW))
    tick(controller, context, 50)
    before = law_state(controller, context)
    controller.GetInputPort("hold").FixValue(context, [1.0])
    tick(controller, context, 100)
    assert controller.GetOutputPort("psi_command").Eval(context)[0] == before.psi_command_rad
    assert law_state(controller, context) == before._replace(psi_applied_rad=before.psi_command_rad)
    assert math.isnan(controller.GetOutputPort("intrusion").Eval(context)[0])
    controller.GetInputPort("hold").FixValue(context, [0.0])
    tick(controller, context, 50)
    assert law_state(controller, context).psi_command_rad < before.psi_command_rad


def test_the_task_clock_eases_to_a_pause_and_back():
    """task_rate 0: the task's time slows along a smoothstep over ramp_s and stops; 1: it
    eases back to full speed, keeping the delay it gathered; at full speed τ is t exactly."""
    ramp_s = 0.05
    generator = TrajectoryGenerator([Waypoint(0.0, [0.5, 0.0, 0.6], [math.pi, 0.0, 0.0]),
                                     Waypoint(1.0, [0.5, 0.3, 0.6], [math.pi, 0.0, 0.0])],
                                    period_s=T_R, ramp_s=ramp_s)
    context = generator.CreateDefaultContext()
    task_time = generator.GetOutputPort("task_time_s")
    generator.GetInputPort("task_rate").FixValue(context, [1.0])
    tick(generator, context, 100)
    assert task_time.Eval(context)[0] == context.get_time()
    generator.GetInputPort("task_rate").FixValue(context, [0.0])
    times = []
    for _ in range(100):
        tick(generator, context)
        times.append(task_time.Eval(context)[0])
    rates = np.diff(times) / T_R
    assert np.all(np.diff(rates) <= 1e-9) and rates[0] > 0.99 and np.all(np.abs(rates[60:]) < 1e-9)
    assert np.max(np.abs(np.diff(rates))) < 2.0 * T_R / ramp_s  # no step in the rate
    paused_at = times[-1]
    np.testing.assert_allclose(generator.GetOutputPort("X_WE_desired").Eval(context).translation()[1],
                               0.3 * minimum_jerk(paused_at), atol=1e-12)
    generator.GetInputPort("task_rate").FixValue(context, [1.0])
    tick(generator, context, 100)
    delay = context.get_time() - task_time.Eval(context)[0]
    assert 0.05 < delay < 0.15
    tick(generator, context, 10)
    assert context.get_time() - task_time.Eval(context)[0] == pytest.approx(delay, abs=1e-12)


def test_the_frame_watchdog_trips_on_an_old_frame_and_resumes_on_a_fresh_one():
    watchdog = FrameWatchdog(0.06, first_frame_s=0.0, period_s=T_R)
    context = watchdog.CreateDefaultContext()
    watchdog.GetInputPort("obstacle_W").FixValue(context, NO_OBSTACLE)  # no frame yet
    tick(watchdog, context, 60)
    assert watchdog.GetOutputPort("hold").Eval(context)[0] == 0.0
    tick(watchdog, context, 2)
    assert watchdog.GetOutputPort("hold").Eval(context)[0] == 1.0
    assert watchdog.GetOutputPort("task_rate").Eval(context)[0] == 0.0
    watchdog.GetInputPort("obstacle_W").FixValue(context, obstacle(NEAR_ELBOW, frame_time=context.get_time() - 0.03))
    tick(watchdog, context, 10)
    state = WatchdogState(watchdog.GetOutputPort("watchdog").Eval(context))
    assert (state.tripped, state.trips) == (0.0, 1.0) and state.tripped_s == pytest.approx(T_R)
    assert watchdog.GetOutputPort("task_rate").Eval(context)[0] == 1.0
    with pytest.raises(ValueError, match="max_frame_age_s"):
        FrameWatchdog(0.0)


def test_analytic_ik_solves_then_holds_an_unreachable_pose():
    ik = AnalyticIk(PA10, CONFIG, T_R, q_initial=Q0)
    assert ik.get_name() == "analytic_ik"
    context = ik.CreateDefaultContext()
    np.testing.assert_array_equal(ik.GetOutputPort("q_command").Eval(context), Q0)
    moved = X0.copy()
    moved[1, 3] += 0.005
    ik.GetInputPort("X_WE_desired").FixValue(context, RigidTransform(moved))
    ik.GetInputPort("psi_command").FixValue(context, [PSI0])
    tick(ik, context)
    q = ik.GetOutputPort("q_command").Eval(context)
    np.testing.assert_allclose(forward_kinematics(PA10, q), moved, atol=1e-9)
    assert arm_angle(PA10, q) == pytest.approx(PSI0, abs=1e-9)
    assert ik.GetOutputPort("ik_status").Eval(context)[0] == IkStatus.OK
    command = ik.GetOutputPort("state_command").Eval(context)
    assert len(command) == len(StateCommand.get_fields())
    np.testing.assert_allclose(command[STATE_Q], q, atol=1e-9)
    np.testing.assert_allclose(command[STATE_V], (q - Q0) / T_R, atol=1e-9)

    unreachable = X0.copy()
    unreachable[:3, 3] = [2.0, 0.0, 0.3]
    ik.GetInputPort("X_WE_desired").FixValue(context, RigidTransform(unreachable))
    tick(ik, context, 3)
    np.testing.assert_array_equal(ik.GetOutputPort("q_command").Eval(context), q)
    assert ik.GetOutputPort("ik_status").Eval(context)[0] == IkStatus.NO_SOLUTION
    command = ik.GetOutputPort("state_command").Eval(context)
    np.testing.assert_array_equal(command[STATE_Q], q)
    np.testing.assert_array_equal(command[STATE_V], np.zeros(7))


def test_analytic_ik_checks_its_initial_q():
    with pytest.raises(ValueError, match="q_initial"):
        AnalyticIk(PA10, CONFIG, T_R, q_initial=np.zeros(6))


# --- the robot module in a diagram -------------------------------------------------------------


def robot_module(waypoints, obstacle_W):
    """TrajectoryGenerator → ArmAngleController → AnalyticIk; obstacle_W a vector (held
    constant) or a trajectory of it."""
    builder = DiagramBuilder()
    generator = builder.AddSystem(TrajectoryGenerator(waypoints, PSI0))
    controller = builder.AddSystem(ArmAngleController(PA10, CONFIG, AvoidanceParams(), T_R, psi_initial_rad=PSI0))
    ik = builder.AddSystem(AnalyticIk(PA10, CONFIG, T_R, q_initial=Q0))
    if isinstance(obstacle_W, PiecewisePolynomial):
        source = builder.AddSystem(TrajectorySource(obstacle_W))
    else:
        source = builder.AddSystem(ConstantVectorSource(obstacle_W))
    source.set_name("obstacle")
    pose = generator.GetOutputPort("X_WE_desired")
    builder.Connect(pose, controller.GetInputPort("X_WE_desired"))
    builder.Connect(pose, ik.GetInputPort("X_WE_desired"))
    builder.Connect(generator.GetOutputPort("psi_nominal"), controller.GetInputPort("psi_nominal"))
    builder.Connect(source.get_output_port(), controller.GetInputPort("obstacle_W"))
    builder.Connect(controller.GetOutputPort("psi_command"), ik.GetInputPort("psi_command"))
    builder.Connect(ik.GetOutputPort("ik_status"), controller.GetInputPort("ik_status"))
    diagram = builder.Build()
    return diagram, controller, ik


def test_one_update_per_tick_and_the_same_cycle_as_the_plain_function():
    """0.2 s at T_r = 1 ms with an obstacle near the elbow: 200 discrete updates (ticks at 0,
    1, ..., 199 ms), and q_command equal, bit for bit, to robot_module_step run 200 times:
    the IK at tick k uses the ψ the controller computes at tick k."""
    diagram, controller, ik = robot_module([Waypoint.from_pose(0.0, X0)], obstacle(NEAR_ELBOW))
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.2)
    assert simulator.get_num_discrete_updates() == 200
    context = simulator.get_context()
    state = RobotModuleState.at_rest(PA10, Q0)
    X_WE = RigidTransform(Waypoint.from_pose(0.0, X0).pose()).GetAsMatrix4()
    for _ in range(200):
        inputs = RobotModuleInputs(X_WE, PSI0, NEAR_ELBOW, True)
        state = robot_module_step(PA10, CONFIG, state, inputs, AvoidanceParams(), T_R).state
    np.testing.assert_array_equal(ik.GetOutputPort("q_command").Eval(ik.GetMyContextFromRoot(context)), state.q_command)
    assert law_state(controller, context) == state.arm_angle
    assert np.linalg.norm(elbow_position(PA10, state.q_command) - NEAR_ELBOW) > 0.15


def test_the_controller_is_computed_once_per_tick(monkeypatch):
    """Both the IK's update and the controller's own read the tick: it is a cache entry,
    computed once per tick, not once per reader."""
    import drake_srs.systems.robot as robot

    calls = []

    def counted(*args):
        calls.append(args)
        return controller_tick(*args)

    monkeypatch.setattr(robot, "controller_tick", counted)
    diagram, _, _ = robot_module([Waypoint.from_pose(0.0, X0)], obstacle(NEAR_ELBOW))
    Simulator(diagram).AdvanceTo(0.05)
    assert len(calls) == 50


def test_a_step_reaches_q_command_at_the_next_tick():
    """At t = 100.5 ms the desired pose steps 1 cm and an obstacle appears near the elbow:
    after the tick at 100 ms q_command still holds the old pose at the nominal ψ; right after
    the tick at 101 ms it reaches the new pose at the ψ the controller computed in that same
    tick, away from the nominal. A controller→IK chain of held stages would show the new ψ
    only a tick later."""
    after = X0.copy()
    after[0, 3] += 0.01
    step_s = 0.1005
    waypoints = [Waypoint.from_pose(0.0, X0), Waypoint.from_pose(step_s, X0), Waypoint.from_pose(step_s, after)]
    appears = PiecewisePolynomial.ZeroOrderHold(
        [0.0, step_s, 1.0], np.column_stack([NO_OBSTACLE, obstacle(NEAR_ELBOW), obstacle(NEAR_ELBOW)])
    )
    diagram, controller, ik = robot_module(waypoints, appears)
    simulator = Simulator(diagram)
    q_port = ik.GetOutputPort("q_command")
    ik_context = ik.GetMyContextFromRoot(simulator.get_context())

    simulator.AdvanceTo(0.1009)  # ticks up to 100 ms taken
    q_before = q_port.Eval(ik_context)
    np.testing.assert_allclose(forward_kinematics(PA10, q_before), X0, atol=1e-9)
    assert arm_angle(PA10, q_before) == pytest.approx(PSI0, abs=1e-9)
    simulator.AdvanceTo(0.1011)  # and the tick at 101 ms
    psi = law_state(controller, simulator.get_context()).psi_command_rad
    # the first step away, as large as the acceleration limit lets it be after rest
    assert abs(psi - PSI0) == pytest.approx(AvoidanceParams().max_acceleration_rad_s2 * T_R**2, rel=1e-6)
    q = q_port.Eval(ik_context)
    np.testing.assert_allclose(forward_kinematics(PA10, q), after, atol=1e-9)
    np.testing.assert_allclose(q, solve_ik(PA10, waypoints[-1].pose(), psi, CONFIG, q_near=q_before), atol=1e-12)
    assert ik.GetOutputPort("ik_status").Eval(ik_context)[0] == IkStatus.OK
