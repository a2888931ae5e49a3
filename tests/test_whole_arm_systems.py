"""The whole-arm law's LeafSystems alone (ArmAnglePlanner, WholeArmController,
TaskRateArbiter: build a context, fix the inputs, evaluate the outputs), then planner →
controller → AnalyticIk in a short Simulator: the elbow leaves a ball beside it within the
joints' speed limits while the flange holds, and a ball at the hand stops the task (or lets it
go on where the task's course leaves it)."""


import dataclasses

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource
from task_course import straight_course

from drake_srs.control import IkStatus, WholeArmParams, redundancy_circle
from drake_srs.kinematics import LINK_NAMES, PA10, arm_angle, config_of, elbow_position, forward_kinematics
from drake_srs.signals import OBSTACLE_REPORT, SafetyStatus
from drake_srs.systems import AnalyticIk, ArmAnglePlanner, TaskRateArbiter, WholeArmController
from drake_srs.systems.whole_arm import obstacle_points

T_R, T_C = 1e-3, 0.02
Q0 = np.array([0.0, 0.5, 0.0, 1.5, 0.0, 1.1, 0.0])
X0 = forward_kinematics(PA10, Q0)
PSI0 = arm_angle(PA10, Q0)
CONFIG = config_of(Q0)
CIRCLE = redundancy_circle(PA10, X0, PSI0, CONFIG)
BESIDE_ELBOW = CIRCLE.p_elbow + 0.2 * CIRCLE.tangent / np.linalg.norm(CIRCLE.tangent)
"""A ball 20 cm from the elbow's centre along its circle: inside the stand-off (13 cm from its
surface against 15 cm), so ψ must go the other way."""
AT_HAND = X0[:3, 3] + X0[:3, 2] * 0.1
"""A ball 10 cm in front of the flange: no arm angle moves the hand away from it."""
PARAMS = WholeArmParams()


def report(p_W, frame_time=0.0, radius=0.03, velocity=None):
    vector = OBSTACLE_REPORT.of(frame_time, [p_W], [0.0], radii=[radius], objects=[0], centroids_W=[p_W])
    if velocity is not None:
        vector[OBSTACLE_REPORT.velocity_index[0]] = velocity
    return vector


def planned(obstacle_W, psi_current=PSI0, until_s=1e-4, ahead=None):
    """The planner's context after it ran (a Simulator, ticks every T_R from 0) until until_s
    with these inputs (X_WE_ahead left unconnected unless `ahead` is given)."""
    planner = ArmAnglePlanner(PA10, CONFIG, PARAMS, T_R, camera_period_s=T_C, psi_initial_rad=PSI0)
    context = planner.CreateDefaultContext()
    planner.GetInputPort("X_WE_desired").FixValue(context, RigidTransform(X0))
    planner.GetInputPort("psi_nominal").FixValue(context, [PSI0])
    planner.GetInputPort("obstacle_W").FixValue(context, obstacle_W)
    planner.GetInputPort("psi_current").FixValue(context, [psi_current])
    if ahead is not None:
        planner.GetInputPort("X_WE_ahead").FixValue(context, ahead)
    Simulator(planner, context).AdvanceTo(until_s)
    return planner, context


def test_the_report_becomes_the_laws_balls_with_the_tracked_velocity_on_its_own():
    vector = OBSTACLE_REPORT.of(0.0, [[1.0, 0, 0], [2.0, 0, 0], [3.0, 0, 0]], [0.1, 0.2, 0.3],
                                radii=[0.04, 0.05, 0.06], objects=[0, -1, 1])
    unknown = obstacle_points(OBSTACLE_REPORT, vector)
    assert unknown.radius.tolist() == [0.04, 0.05, 0.06] and not unknown.v_W.any()  # NaN velocity: none assumed
    assert unknown.movable.tolist() == [True, False, True]  # a tracked obstacle's may move, static structure not
    vector[OBSTACLE_REPORT.velocity_index[0]] = [0.0, 1.0, 0.0]
    one_known = obstacle_points(OBSTACLE_REPORT, vector)
    assert one_known.v_W.tolist() == [[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    vector[OBSTACLE_REPORT.velocity_index[1]] = [-1.0, 0.0, 0.0]  # the second obstacle's, on its own ball
    both = obstacle_points(OBSTACLE_REPORT, vector)
    assert both.v_W.tolist() == [[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]
    held = obstacle_points(OBSTACLE_REPORT, vector, velocity=[0.0, 0.0, 2.0])  # the nearest's held velocity
    assert held.v_W.tolist() == [[0.0, 0.0, 2.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]


def test_nothing_seen_plans_the_nominal_and_the_task_runs():
    planner, context = planned(OBSTACLE_REPORT.of(0.0, np.zeros((0, 3)), []))
    plan = planner.GetOutputPort("plan").Eval(context)
    assert plan.follow_nominal and not plan.protective_stop
    assert planner.GetOutputPort("task_rate").Eval(context)[0] == 1.0
    assert SafetyStatus(planner.GetOutputPort("safety").Eval(context)).threatened_link == -1


def test_a_ball_beside_the_elbow_plans_psi_away_and_the_task_runs():
    planner, context = planned(report(BESIDE_ELBOW))
    plan = planner.GetOutputPort("plan").Eval(context)
    assert not plan.follow_nominal and not plan.protective_stop
    step = plan.psi_target_rad - PSI0
    moved = redundancy_circle(PA10, X0, PSI0 + 0.1 * np.sign(step), CONFIG).p_elbow
    assert np.linalg.norm(moved - BESIDE_ELBOW) > np.linalg.norm(CIRCLE.p_elbow - BESIDE_ELBOW)  # away from it
    assert planner.GetOutputPort("task_rate").Eval(context)[0] == 1.0
    assert planner.GetOutputPort("compute_s").Eval(context)[0] > 0.0


def test_a_ball_at_the_hand_stops_the_task_and_names_the_hand():
    planner, context = planned(report(AT_HAND))
    assert planner.GetOutputPort("plan").Eval(context).protective_stop
    assert planner.GetOutputPort("task_rate").Eval(context)[0] == 0.0
    safety = SafetyStatus(planner.GetOutputPort("safety").Eval(context))
    assert safety.protective_stop == 1.0 and LINK_NAMES[int(safety.threatened_link)] in ("W1", "W2")


def test_a_ball_coming_at_the_hand_lets_the_task_go_on_where_its_course_leaves_it():
    """X_WE_ahead reaches the law: a ball coming at the hand at 0.5 m/s stops the task held
    in place (no course known, or a course that stays), and lets it go on along a course that
    takes the flange 25 cm sideways in go_on_horizon_s."""
    coming = report(AT_HAND, velocity=-0.5 * X0[:3, 2])
    sideways = np.cross(X0[:3, 2], [0.0, 0.0, 1.0])
    sideways /= np.linalg.norm(sideways)

    for ahead, goes_on in ((None, False), (straight_course(X0, sideways, 0.0, PARAMS), False),
                           (straight_course(X0, sideways, 0.25, PARAMS), True)):
        planner, context = planned(coming, ahead=ahead)
        plan = planner.GetOutputPort("plan").Eval(context)
        assert plan.going_on == goes_on and plan.protective_stop == (not goes_on)
        assert planner.GetOutputPort("task_rate").Eval(context)[0] == float(goes_on)


def test_an_approaching_ball_needs_more_room_than_a_still_one():
    """The tracked velocity reaches the law: a ball coming at 1 m/s has less margin than the
    same ball still, by at least 1 m/s over the frame's age and T_stop (with the least
    approach speed assumed of the still one)."""
    far = CIRCLE.p_elbow + 0.45 * CIRCLE.tangent / np.linalg.norm(CIRCLE.tangent)  # beyond the stand-off
    towards = -CIRCLE.tangent / np.linalg.norm(CIRCLE.tangent)
    still, coming = (planner.GetOutputPort("plan").Eval(context)
                     for planner, context in (planned(report(far)), planned(report(far, velocity=1.0 * towards))))
    assert still.margin_current_m > 0.0 and not still.protective_stop
    assert coming.margin_current_m < still.margin_current_m - (1.0 - PARAMS.min_approach_speed_m_s) * PARAMS.stopping_time_s


def test_the_planner_plans_once_per_frame_and_again_after_a_camera_period():
    def planned_at(until_s):
        planner, context = planned(report(BESIDE_ELBOW, frame_time=0.0), until_s=until_s)
        return context.get_abstract_state(0).get_value()[2]

    assert planned_at(0.0105) == 0.0  # the same frame, within a camera period: planned once
    assert planned_at(T_C + 0.0005) == pytest.approx(T_C)  # then again (the pose may have moved)


def test_a_cloned_context_keeps_its_plan_while_the_original_plans_on():
    """Drake's copies of the planner's state share it (it is never changed in place): a clone
    taken after the first plan keeps that plan while the original, shown a new frame, plans
    another; and a clone simulated on its own plans as the original did."""
    planner, context = planned(report(BESIDE_ELBOW, frame_time=0.0))
    clone = context.Clone()
    first = clone.get_abstract_state(0).get_value()
    planner.GetInputPort("obstacle_W").FixValue(context, report(AT_HAND, frame_time=T_C))
    Simulator(planner, context).AdvanceTo(T_C + 0.0005)
    assert context.get_abstract_state(0).get_value().plan.protective_stop
    assert clone.get_abstract_state(0).get_value() is first and not first.plan.protective_stop
    planner.GetInputPort("obstacle_W").FixValue(clone, report(AT_HAND, frame_time=T_C))
    Simulator(planner, clone).AdvanceTo(T_C + 0.0005)
    mine, theirs = clone.get_abstract_state(0).get_value().plan, context.get_abstract_state(0).get_value().plan
    assert mine is not theirs and (mine.psi_target_rad, mine.protective_stop) == (theirs.psi_target_rad, True)


def controller_context(plan, hold=0.0, ik_status=IkStatus.OK):
    controller = WholeArmController(PARAMS, T_R, psi_initial_rad=PSI0)
    context = controller.CreateDefaultContext()
    controller.GetInputPort("plan").FixValue(context, plan)
    controller.GetInputPort("psi_nominal").FixValue(context, [PSI0])
    controller.GetInputPort("ik_status").FixValue(context, [ik_status])
    controller.GetInputPort("hold").FixValue(context, [hold])
    return controller, context


def test_the_controller_moves_psi_toward_the_target_within_its_rate_and_holds_when_told():
    planner, planner_context = planned(report(BESIDE_ELBOW))
    plan = planner.GetOutputPort("plan").Eval(planner_context)
    controller, context = controller_context(plan)
    simulator = Simulator(controller, context)
    simulator.AdvanceTo(0.05)
    psi = controller.GetOutputPort("psi_command").Eval(context)[0]
    assert 0.0 < (psi - PSI0) * np.sign(plan.psi_target_rad - PSI0) <= PARAMS.max_rate_rad_s * 0.051
    assert controller.GetOutputPort("intrusion").Eval(context)[0] > 0.0  # inside the stand-off
    held, held_context = controller_context(plan, hold=1.0)
    Simulator(held, held_context).AdvanceTo(0.05)
    assert held.GetOutputPort("psi_command").Eval(held_context)[0] == PSI0


def test_the_task_runs_at_the_least_rate_allowed():
    arbiter = TaskRateArbiter(2)
    context = arbiter.CreateDefaultContext()
    arbiter.GetInputPort("task_rate_0").FixValue(context, [1.0])
    arbiter.GetInputPort("task_rate_1").FixValue(context, [0.0])
    assert arbiter.GetOutputPort("task_rate").Eval(context)[0] == 0.0


@pytest.mark.parametrize("ball, stops", [(BESIDE_ELBOW, False), (AT_HAND, True)])
def test_planner_controller_and_ik_keep_the_flange_and_clear_the_elbow(ball, stops):
    """A still ball, on the velocity estimate alone (no least approach speed assumed of it):
    beside the elbow ψ takes the elbow away and the task goes on; at the hand the task stops."""
    params = dataclasses.replace(PARAMS, min_approach_speed_m_s=0.0)
    builder = DiagramBuilder()
    pose = builder.AddSystem(ConstantVectorSource([PSI0]))
    seen = builder.AddSystem(ConstantVectorSource(report(ball)))
    planner = builder.AddSystem(ArmAnglePlanner(PA10, CONFIG, params, T_R, camera_period_s=T_C, psi_initial_rad=PSI0))
    controller = builder.AddSystem(WholeArmController(params, T_R, psi_initial_rad=PSI0))
    ik = builder.AddSystem(AnalyticIk(PA10, CONFIG, T_R, q_initial=Q0))
    builder.Connect(pose.get_output_port(), planner.GetInputPort("psi_nominal"))
    builder.Connect(pose.get_output_port(), controller.GetInputPort("psi_nominal"))
    builder.Connect(seen.get_output_port(), planner.GetInputPort("obstacle_W"))
    builder.Connect(controller.GetOutputPort("psi_applied"), planner.GetInputPort("psi_current"))
    builder.Connect(planner.GetOutputPort("plan"), controller.GetInputPort("plan"))
    builder.Connect(controller.GetOutputPort("psi_command"), ik.GetInputPort("psi_command"))
    builder.Connect(ik.GetOutputPort("ik_status"), controller.GetInputPort("ik_status"))
    builder.ExportInput(planner.GetInputPort("X_WE_desired"), "planner_pose")
    builder.ExportInput(ik.GetInputPort("X_WE_desired"), "ik_pose")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    for name in ("planner_pose", "ik_pose"):
        diagram.GetInputPort(name).FixValue(context, RigidTransform(X0))
    simulator = Simulator(diagram, context)
    elbow_before = elbow_position(PA10, Q0)
    q_log = []
    for k in range(1, 301):
        simulator.AdvanceTo(k * T_R)
        q_log.append(ik.GetOutputPort("q_command").Eval(ik.GetMyContextFromRoot(context)).copy())
    q_log = np.array(q_log)
    flange = forward_kinematics(PA10, q_log[-1])
    assert np.allclose(flange[:3, 3], X0[:3, 3], atol=1e-6)
    assert np.all(np.abs(np.diff(q_log, axis=0)) <= np.asarray(PA10.v_max) * T_R + 1e-9)  # the joints' speed limits
    planner_context = planner.GetMyContextFromRoot(context)
    assert planner.GetOutputPort("task_rate").Eval(planner_context)[0] == (0.0 if stops else 1.0)
    if not stops:
        elbow_after = elbow_position(PA10, q_log[-1])
        assert np.linalg.norm(elbow_after - ball) > np.linalg.norm(elbow_before - ball) + 0.05
    assert np.isfinite(q_log).all()
