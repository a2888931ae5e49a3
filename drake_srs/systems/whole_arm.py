"""The whole-arm arm-angle law as Drake LeafSystems (control.whole_arm): ArmAnglePlanner, once
per camera frame, and WholeArmController, every robot tick; and TaskRateArbiter, which lets
the slowest safety function set the task's pace. Thin adapters: the math is in
drake_srs.control.whole_arm.

The planner's work (the clearance of every link over a grid of arm angles, about a
millisecond) is a discrete update of its own that runs on the robot tick at which a new frame
shows, not inside the controller's tick: the controller's tick stays a few microseconds.
The pair closes a loop through held state only: the planner reads the controller's state
(the ψ the arm is at) and the controller reads the planner's state (the plan), each as it was
before the tick, so there is no algebraic loop and a plan takes effect one tick after its
frame shows.
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import EventStatus, LeafSystem, ValueProducer

from drake_srs.control import (
    HeldVelocity,
    IkStatus,
    ObstacleMemory,
    ObstaclePoints,
    Recalled,
    TrackState,
    WholeArmParams,
    held_velocity,
    hold_plan,
    joined,
    plan_arm_angle,
    recall,
    remember,
    task_joint_rates,
    track_step,
)
from drake_srs.kinematics import LINK_NAMES, PA10, Config, SrsArm, feasible_arm_angles
from drake_srs.signals import OBSTACLE_REPORT, ObstacleReport, SafetyStatus, WholeArmControllerState


def obstacle_points(report: ObstacleReport, obstacle_W, velocity=None) -> ObstaclePoints:
    """The report's balls as the law's ObstaclePoints: each tracked obstacle's velocity (the
    report's; for the nearest, `velocity` (3,) where given) applies to its own balls (0 to the
    balls of none, and to an obstacle's while its velocity is unknown), and those balls may
    move (the others are static structure)."""
    p_W, radius, _, objects = report.points(obstacle_W)
    velocities = report.velocities(obstacle_W)
    if velocity is not None:
        velocities[0] = velocity
    velocities[~np.isfinite(velocities).all(axis=1)] = 0.0
    tracked = objects >= 0
    return ObstaclePoints.of(p_W, radius, np.where(tracked[:, None], velocities[np.maximum(objects, 0)], 0.0), tracked)


class _PlannerState(NamedTuple):
    """ArmAnglePlanner's abstract state: the plan, the frame time it was made for and the time
    it was made at, the pose it was made for (X_WE's bytes) with its feasible arm angles, its
    compute time (s), the obstacle memory after it and the tracked velocity it held."""

    plan: object
    frame_time: float | None
    planned_at: float
    pose: bytes
    intervals: list
    compute_s: float
    memory: ObstacleMemory
    velocity: HeldVelocity

    def __deepcopy__(self, memo):
        """Itself: nothing in it is changed in place (each update sets a new one), and Drake
        copies an abstract state at every robot tick's update event, most of which plan nothing
        (copying the plan's lists and the memory's arrays cost more than the plan itself)."""
        return self


class ArmAnglePlanner(LeafSystem):
    """The whole-arm law's per-frame plan (control.plan_arm_angle), made at the robot tick at
    which a new camera frame shows (and once before the first).

    arm, config: the S-R-S arm and its global configuration. params: WholeArmParams.
    period_s, offset_s: the robot tick T_r (s) and its phase. camera_period_s: T_c (s): the
    plan holds until the next frame, so the latency it allows for is the frame's age plus T_c.
    psi_initial_rad: the arm angle at the start. report: the layout of obstacle_W.
    Inputs: X_WE_desired (RigidTransform), psi_nominal (1,), obstacle_W (report.size, with
    the tracked velocity), psi_current (1,) (WholeArmController's psi_applied: held state),
    X_WE_ahead (optional: TrajectoryGenerator's, at control.go_on_offsets(params); where it
    is not connected, the protective stop always pauses the task).
    Outputs (from the state): plan (control.WholeArmPlan), safety (signals.SafetyStatus),
    task_rate (1,) 0.0 during a protective stop, else 1.0, compute_s (1,) the CPU seconds of
    this thread the last plan took (time.thread_time).
    Abstract state: _PlannerState. Without a new frame the plan is made again once it is T_c
    old (the pose moves; no frames come in a blind run). The plan sees the frame's balls and
    the obstacle memory's (control.obstacle_memory: what was seen near each link stays
    params.memory_s after the frames stop showing it, and so does the tracked velocity while
    the tracker restarts its estimate).
    """

    def __init__(self, arm: SrsArm = PA10, config=Config(), params: WholeArmParams = WholeArmParams(),
                 period_s: float = 1e-3, *, camera_period_s: float, psi_initial_rad: float, offset_s: float = 0.0,
                 report: ObstacleReport = OBSTACLE_REPORT):
        super().__init__()
        self.set_name("arm_angle_planner")
        self._arm, self._config, self._params, self._report = arm, Config(*config), params, report
        self._camera_period = float(camera_period_s)
        self._frame_time = report.fields.index("frame_time")
        self._pose_port = self.DeclareAbstractInputPort("X_WE_desired", AbstractValue.Make(RigidTransform()))
        self._psi_nominal_port = self.DeclareVectorInputPort("psi_nominal", 1)
        self._obstacle_port = self.DeclareVectorInputPort("obstacle_W", report.size)
        self._psi_port = self.DeclareVectorInputPort("psi_current", 1)
        self._ahead_port = self.DeclareAbstractInputPort("X_WE_ahead", AbstractValue.Make(()))
        initial = hold_plan(arm, float(psi_initial_rad), protective_stop=False)  # until the first plan
        self._state = self.DeclareAbstractState(AbstractValue.Make(
            _PlannerState(initial, None, -math.inf, b"", [], 0.0, ObstacleMemory.empty(len(arm.capsules)),
                          HeldVelocity.none())))
        self.DeclareAbstractOutputPort("plan", lambda: AbstractValue.Make(initial), self._calc_plan,
                                       {self.abstract_state_ticket(self._state)})
        self.DeclareVectorOutputPort("safety", len(SafetyStatus.get_fields()), self._calc_safety,
                                     {self.abstract_state_ticket(self._state)})
        self.DeclareVectorOutputPort("task_rate", 1, self._calc_rate, {self.abstract_state_ticket(self._state)})
        self.DeclareVectorOutputPort("compute_s", 1, self._calc_compute, {self.abstract_state_ticket(self._state)})
        self.DeclarePeriodicUnrestrictedUpdateEvent(float(period_s), offset_s, self._update)

    def _update(self, context, state):
        last = context.get_abstract_state(self._state).get_value()
        obstacle = self._obstacle_port.Eval(context)
        frame_time, now = float(obstacle[self._frame_time]), context.get_time()
        same_frame = frame_time == last.frame_time or (math.isnan(frame_time) and last.frame_time is not None
                                                       and math.isnan(last.frame_time))
        if same_frame and now - last.planned_at < self._camera_period - 1e-9:
            return EventStatus.DidNothing()
        start = time.thread_time()
        X_WE = self._pose_port.Eval(context).GetAsMatrix4()
        pose, intervals = last.pose, last.intervals
        if X_WE.tobytes() != pose:
            pose, intervals = X_WE.tobytes(), feasible_arm_angles(self._arm, X_WE, self._config)
        seen_at = now if math.isnan(frame_time) else frame_time
        psi = float(self._psi_port.Eval(context)[0])
        velocity, held = held_velocity(last.velocity, self._report.velocities(obstacle)[0], seen_at,
                                       self._params.memory_s)  # the nearest tracked obstacle's
        seen = obstacle_points(self._report, obstacle, velocity)
        memory, recalled = last.memory, Recalled(ObstaclePoints.none(), np.zeros(0, dtype=int))
        if self._params.memory_s > 0.0:
            recalled = recall(memory, seen_at, self._params.memory_s, velocity)
        task_rates = None  # the flange's own joint motion since the last plan, which ψ's rate must leave room for
        if last.pose and last.pose != pose:
            task_rates = task_joint_rates(self._arm, self._config, np.frombuffer(last.pose).reshape(4, 4), X_WE, psi,
                                          now - last.planned_at)
        plan = plan_arm_angle(
            self._arm, self._config, X_WE, psi, float(self._psi_nominal_port.Eval(context)[0]), intervals,
            joined(seen, recalled), now - seen_at + self._camera_period, self._params, previous=last.plan,
            task_rates=task_rates, now_s=now,
            poses_ahead=self._ahead_port.Eval(context) if self._ahead_port.HasValue(context) else ())
        if self._params.memory_s > 0.0:
            memory = remember(memory, self._arm, self._config, X_WE, psi, seen, recalled, seen_at,
                              tracked=self._report.points(obstacle)[3] == 0)
        state.get_mutable_abstract_state(self._state).set_value(
            _PlannerState(plan, frame_time, now, pose, intervals, time.thread_time() - start, memory, held))
        return EventStatus.Succeeded()

    def _plan(self, context):
        return context.get_abstract_state(self._state).get_value().plan

    def _calc_plan(self, context, value):
        value.set_value(self._plan(context))

    def _calc_safety(self, context, output):
        plan = self._plan(context)
        link = LINK_NAMES.index(plan.threatened_link) if plan.threatened_link else -1
        output.SetFromVector([float(plan.protective_stop), float(link)])

    def _calc_rate(self, context, output):
        output.SetAtIndex(0, 0.0 if self._plan(context).protective_stop else 1.0)

    def _calc_compute(self, context, output):
        output.SetAtIndex(0, context.get_abstract_state(self._state).get_value().compute_s)


class _Tick(NamedTuple):
    """WholeArmController's cached tick: the commanded ψ and its rate after it, the ψ it
    started from (the last one the IK carried out), C_f-like intrusion (m) and its CPU seconds."""

    track: TrackState
    psi_applied: float
    intrusion_m: float
    compute_s: float


class WholeArmController(LeafSystem):
    """The whole-arm law's tick (control.track_step): ψ moved toward the plan's target within
    the joints' speed limits, one tick every period_s.

    params: WholeArmParams. period_s, offset_s: the robot tick T_r (s) and its phase, the same
    as AnalyticIk's. psi_initial_rad: the arm angle at the start.
    Inputs: plan (ArmAnglePlanner's), psi_nominal (1,), ik_status (1,) (AnalyticIk's: whether
    it carried out the last command; held state), hold (1,) (optional: 1.0 holds ψ, the camera
    watchdog's).
    Outputs (this tick's result, as ArmAngleController's): psi_command (1,) rad, intrusion (1,)
    how far (m) the arm is inside the clearance the plan requires (0 outside, NaN with no
    obstacle or no feasible arm angle), clamped (1,) always 0.0 (the plan's range already
    bounds ψ), compute_s (1,) the CPU seconds of this thread the tick took (time.thread_time),
    psi_applied (1,) the last ψ the IK carried out (from the state).
    Discrete state: signals.WholeArmControllerState.
    """

    def __init__(self, params: WholeArmParams = WholeArmParams(), period_s: float = 1e-3, *,
                 psi_initial_rad: float, offset_s: float = 0.0):
        super().__init__()
        self.set_name("arm_angle_controller")
        self._params, self._period = params, float(period_s)
        self._plan_port = self.DeclareAbstractInputPort("plan", AbstractValue.Make(object()))
        self._psi_nominal_port = self.DeclareVectorInputPort("psi_nominal", 1)
        self._ik_status_port = self.DeclareVectorInputPort("ik_status", 1)
        self._hold_port = self.DeclareVectorInputPort("hold", 1)
        initial = WholeArmControllerState(np.zeros(len(WholeArmControllerState.get_fields())))
        initial.psi_command = initial.psi_applied = float(psi_initial_rad)
        self._state = self.DeclareDiscreteState(initial[:])
        self._tick = self.DeclareCacheEntry(
            "tick", ValueProducer(allocate=lambda: AbstractValue.Make(object()), calc=self._calc_tick),
            {self.all_input_ports_ticket(), self.xd_ticket()})
        after_tick = {self._tick.ticket()}
        self.DeclareVectorOutputPort("psi_command", 1, self._calc_psi, after_tick)
        self.DeclareVectorOutputPort("intrusion", 1, self._calc_intrusion, after_tick)
        self.DeclareVectorOutputPort("clamped", 1, lambda context, output: output.SetAtIndex(0, 0.0),
                                     {self.nothing_ticket()})
        self.DeclareVectorOutputPort("compute_s", 1, self._calc_compute, after_tick)
        self.DeclareVectorOutputPort("psi_applied", 1, self._calc_applied, {self.xd_ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, offset_s, self._update)

    def _calc_tick(self, context, value):
        start = time.thread_time()
        stored = WholeArmControllerState(context.get_discrete_state(self._state).value())
        track = TrackState(float(stored.psi_command), float(stored.rate))
        if float(self._ik_status_port.Eval(context)[0]) != IkStatus.OK:  # the IK held: the arm is where it was
            track = TrackState(float(stored.psi_applied), 0.0)
        plan = self._plan_port.Eval(context)
        if self._hold_port.HasValue(context) and float(self._hold_port.Eval(context)[0]) > 0.5:
            after = TrackState(track.psi_rad, 0.0)
        else:
            after = track_step(plan, track, self._period, self._params,
                               float(self._psi_nominal_port.Eval(context)[0])).state
        margin = plan.margin_current_m
        intrusion = max(0.0, -margin) if math.isfinite(margin) else math.nan  # (±inf: no obstacle, or no plan)
        value.set_value(_Tick(after, track.psi_rad, intrusion, time.thread_time() - start))

    def _calc_psi(self, context, output):
        output.SetAtIndex(0, self._tick.Eval(context).track.psi_rad)

    def _calc_intrusion(self, context, output):
        output.SetAtIndex(0, self._tick.Eval(context).intrusion_m)

    def _calc_compute(self, context, output):
        output.SetAtIndex(0, self._tick.Eval(context).compute_s)

    def _calc_applied(self, context, output):
        output.SetAtIndex(0, WholeArmControllerState(context.get_discrete_state(self._state).value()).psi_applied)

    def _update(self, context, discrete_state):
        tick = self._tick.Eval(context)
        stored = WholeArmControllerState(discrete_state.get_mutable_value(self._state))
        stored.psi_command, stored.rate, stored.psi_applied = tick.track.psi_rad, tick.track.rate_rad_s, tick.psi_applied
        return EventStatus.Succeeded()


class TaskRateArbiter(LeafSystem):
    """The task's rate is the least any safety function allows: task_rate (1,) = the minimum
    of inputs task_rate_0 .. task_rate_{n-1} (each (1,) in [0, 1]); no state."""

    def __init__(self, n: int):
        super().__init__()
        self.set_name("task_rate_arbiter")
        self._inputs = [self.DeclareVectorInputPort(f"task_rate_{i}", 1) for i in range(n)]
        self.DeclareVectorOutputPort("task_rate", 1, self._calc, {self.all_input_ports_ticket()})

    def _calc(self, context, output):
        output.SetAtIndex(0, min(float(port.Eval(context)[0]) for port in self._inputs))
