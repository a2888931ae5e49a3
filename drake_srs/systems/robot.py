"""The robot module as Drake LeafSystems: TrajectoryGenerator → ArmAngleController →
AnalyticIk, and the camera watchdog (FrameWatchdog) that pauses the first and holds the
second. Thin adapters of drake_srs.control: ports and events here, the math there.

One held boundary per tick of T_r, no extra latency. ArmAngleController and AnalyticIk both
update on the same periodic event (period_s, offset_s), and every discrete update of a tick
sees the context as it was before the tick. ArmAngleController's outputs are therefore not
its state but the tick computed from its state and its current inputs (a cache entry, so the
work is done once per tick): at tick k AnalyticIk reads ψ_k computed from the tick-k pose
and obstacle, and ArmAngleController stores the very same result as its state. A change of
the desired pose in (t_{k-1}, t_k] reaches q_command at t_k, as in
`drake_srs.control.robot_module_step`, which the pair reproduces exactly. Held for the rest
of the diagram is what AnalyticIk outputs, q_command: the robot module's boundary. Between
ticks ArmAngleController's outputs show the tick that would be taken with the current inputs.

Poses on ports are RigidTransform (AbstractValue); obstacle_W is the camera module's report
(drake_srs.signals.ObstacleReport); the controller reads its nearest point.
"""

from __future__ import annotations

import logging
import math
import time
from typing import NamedTuple

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import EventStatus, LeafSystem, ValueProducer

from drake_srs.control import (
    DEFAULT_MAX_JOINT_STEP_RAD,
    ArmAngleState,
    AvoidanceParams,
    FeasibleIntervalCache,
    IkStatus,
    PoseTrajectory,
    RobotModuleInputs,
    TaskClock,
    controller_tick,
    frame_age,
    held_tick,
    ik_step,
    task_clock_step,
    tripped,
)
from drake_srs.kinematics import PA10, Config, SrsArm
from drake_srs.signals import (
    OBSTACLE_REPORT,
    STATE_Q,
    STATE_V,
    ControllerState,
    ObstacleReport,
    StateCommand,
    TaskClockState,
    WatchdogState,
    fields_slice,
)

_log = logging.getLogger(__name__)

_LAW = fields_slice(ControllerState, ArmAngleState._fields[0], len(ArmAngleState._fields))
_CACHED_POSE = fields_slice(ControllerState, "X_WE_00", 16)
_INTERVAL = fields_slice(ControllerState, "interval_lo", 2)


class _TickValue(NamedTuple):
    """ArmAngleController's cached tick: the result, the wall seconds it took, and whether the
    feasible interval was recomputed (then the state's cache is rewritten)."""

    tick: object
    compute_s: float
    recomputed: bool


class TrajectoryGenerator(LeafSystem):
    """The desired flange pose and nominal arm angle as functions of the task's time.

    waypoints: drake_srs.control.Waypoint, sorted by time (see PoseTrajectory: hold before
    the first and after the last, minimum-jerk lines between, a step where two share a time).
    psi_nominal_rad: the arm angle (rad) to hold when nothing is in the way.
    period_s: None, the task runs on the simulation's time (no state, no input); else the
    task clock's tick (the robot tick T_r, with offset_s), and the task runs on its own time
    τ = t - delay, whose rate eases toward the `task_rate` input over ramp_s (s) (see
    drake_srs.control.watchdog: what pauses the task sets the input, 1 runs it at full speed).
    preview_s: the task times ahead (s) of the X_WE_ahead output.
    Input (with a clock): task_rate (1,) in [0, 1].
    Outputs: X_WE_desired (RigidTransform), psi_nominal (1,), task_time_s (1,) τ (s),
    X_WE_ahead (a tuple of (offset_s, X_WE (4, 4)) pairs: the desired pose at τ + offset_s for
    each of preview_s, the course the task would take at full speed from now).
    Discrete state (with a clock): signals.TaskClockState.
    """

    def __init__(self, waypoints, psi_nominal_rad: float = 0.0, *, period_s: float | None = None,
                 ramp_s: float = 0.2, offset_s: float = 0.0, preview_s=()):
        super().__init__()
        self.set_name("trajectory_generator")
        self._trajectory = PoseTrajectory(waypoints)
        self._psi_nominal = float(psi_nominal_rad)
        self._preview = tuple(float(t) for t in preview_s)
        self._last_pose = (b"", RigidTransform())  # (pose bytes, its RigidTransform): a pure memo
        self._clock = None
        pose_depends = {self.time_ticket()}
        if period_s is not None:
            if not ramp_s > 0:
                raise ValueError(f"TrajectoryGenerator.ramp_s must be > 0, got {ramp_s}")
            self._period, self._ramp = float(period_s), float(ramp_s)
            self._rate_port = self.DeclareVectorInputPort("task_rate", 1)
            self._clock = self.DeclareDiscreteState(np.array(TaskClock(), dtype=float))
            self.DeclarePeriodicDiscreteUpdateEvent(self._period, offset_s, self._tick)
            pose_depends.add(self.xd_ticket())
        self.DeclareAbstractOutputPort(
            "X_WE_desired", lambda: AbstractValue.Make(RigidTransform()), self._calc_pose, pose_depends
        )
        self.DeclareVectorOutputPort("psi_nominal", 1, self._calc_psi, {self.nothing_ticket()})
        self.DeclareVectorOutputPort("task_time_s", 1, self._calc_task_time, pose_depends)
        self.DeclareAbstractOutputPort("X_WE_ahead", lambda: AbstractValue.Make(()), self._calc_ahead, pose_depends)

    def task_time(self, context) -> float:
        """τ (s) in this system's context."""
        if self._clock is None:
            return context.get_time()
        return context.get_time() - TaskClockState(context.get_discrete_state(self._clock).value()).delay_s

    def _tick(self, context, discrete_state):
        clock = TaskClock(*context.get_discrete_state(self._clock).value().tolist())
        rate = float(self._rate_port.Eval(context)[0])
        discrete_state.set_value(self._clock, np.array(task_clock_step(clock, rate, self._period, self._ramp)))
        return EventStatus.Succeeded()

    def _calc_pose(self, context, value):
        X_WE = self._trajectory.pose(self.task_time(context))
        key = X_WE.tobytes()
        if key != self._last_pose[0]:  # a held pose is not converted again at every tick
            self._last_pose = (key, RigidTransform(X_WE))
        value.set_value(self._last_pose[1])

    def _calc_psi(self, context, output):
        output.SetAtIndex(0, self._psi_nominal)

    def _calc_ahead(self, context, value):
        tau = self.task_time(context)
        value.set_value(tuple((offset_s, self._trajectory.pose(tau + offset_s)) for offset_s in self._preview))

    def _calc_task_time(self, context, output):
        output.SetAtIndex(0, self.task_time(context))


class FrameWatchdog(LeafSystem):
    """The robot module's camera watchdog, one tick every period_s: while the obstacle report it
    shows is older than max_frame_age_s (control.watchdog.frame_age; before the first frame,
    the time since first_frame_s, when the first frame is taken), it is tripped: the task
    pauses (task_rate 0) and the arm-angle controller holds its last safe command (hold 1).
    A trip and a resume are logged as warnings with their times.

    max_frame_age_s: the oldest frame (s) that is still fresh. first_frame_s: the time of the
    camera's first frame. period_s, offset_s: the robot tick T_r (s) and its phase.
    report: the layout of obstacle_W.
    Input: obstacle_W (report.size). Outputs (from the state): hold (1,) 1.0 while tripped,
    task_rate (1,) 0.0 while tripped, else 1.0, watchdog (signals.WatchdogState).
    Discrete state: signals.WatchdogState.
    """

    def __init__(self, max_frame_age_s: float, *, first_frame_s: float = 0.0, period_s: float = 1e-3,
                 offset_s: float = 0.0, report: ObstacleReport = OBSTACLE_REPORT):
        super().__init__()
        self.set_name("frame_watchdog")
        if not max_frame_age_s > 0:
            raise ValueError(f"FrameWatchdog.max_frame_age_s must be > 0, got {max_frame_age_s}")
        self._max_age, self._first_frame, self._period = float(max_frame_age_s), float(first_frame_s), float(period_s)
        self._frame_time = report.fields.index("frame_time")
        self._obstacle_port = self.DeclareVectorInputPort("obstacle_W", report.size)
        self._state = self.DeclareDiscreteState(np.zeros(len(WatchdogState.get_fields())))
        self.DeclareVectorOutputPort("hold", 1, self._calc_hold, {self.xd_ticket()})
        self.DeclareVectorOutputPort("task_rate", 1, self._calc_rate, {self.xd_ticket()})
        self.DeclareStateOutputPort("watchdog", self._state)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, offset_s, self._tick)

    def _tick(self, context, discrete_state):
        now = context.get_time()
        before = WatchdogState(context.get_discrete_state(self._state).value())
        state = WatchdogState(discrete_state.get_mutable_value(self._state))  # starts as the current state
        frame_time = float(self._obstacle_port.Eval(context)[self._frame_time])
        age = frame_age(frame_time, now, self._first_frame)
        now_tripped = tripped(age, self._max_age)
        if before.tripped:
            state.tripped_s = before.tripped_s + self._period
        if now_tripped != bool(before.tripped):
            state.tripped = float(now_tripped)
            if now_tripped:
                state.trips = before.trips + 1
                _log.warning("camera watchdog tripped at t = %.3f s: the shown frame is %.3f s old (max %.3f s); "
                             "the task pauses and the arm angle is held", now, age, self._max_age)
            else:
                _log.warning("camera watchdog: fresh frames again at t = %.3f s (after %.3f s tripped in all); "
                             "the task resumes", now, state.tripped_s)
        return EventStatus.Succeeded()

    def _calc_hold(self, context, output):
        output.SetAtIndex(0, WatchdogState(context.get_discrete_state(self._state).value()).tripped)

    def _calc_rate(self, context, output):
        output.SetAtIndex(0, 1.0 - WatchdogState(context.get_discrete_state(self._state).value()).tripped)


class ArmAngleController(LeafSystem):
    """The spring-damper of eqs 7-10 on the arm angle, one tick every period_s.

    arm, config: the S-R-S arm and the global configuration the IK runs on. params: the
    AvoidanceParams. period_s, offset_s: the robot tick T_r (s) and its phase, the same as
    AnalyticIk's. psi_initial_rad: the arm angle the arm starts at (rad; give the nominal
    one for a smooth start).
    report: the layout of obstacle_W.
    Inputs: X_WE_desired (RigidTransform), psi_nominal (1,), obstacle_W (report.size: its
    nearest point is the obstacle), ik_status (1,) (AnalyticIk's: whether it carried out the
    last command; it is held state, so this feedback makes no algebraic loop).
    Outputs (this tick's result, see the module docstring): psi_command (1,) rad,
    intrusion (1,) C_f in m (NaN with no obstacle), clamped (1,) 1.0 where ψ was clamped
    into its feasible interval, compute_s (1,) the CPU seconds of this thread the tick took
    (time.thread_time: a measurement, not simulated time; time the process spent on its other
    threads or lost to other processes is not the module's).
    Discrete state, one group read once per tick (signals.ControllerState): the law's state
    (control.ArmAngleState), then the feasible interval's cache (the pose it was computed at,
    NaN: never; the interval's ends, NaN: none).
    """

    def __init__(
        self, arm: SrsArm = PA10, config=Config(), params: AvoidanceParams = AvoidanceParams(),
        period_s: float = 1e-3, *, psi_initial_rad: float, offset_s: float = 0.0,
        report: ObstacleReport = OBSTACLE_REPORT,
    ):
        super().__init__()
        self.set_name("arm_angle_controller")
        self._count, self._nearest = report.count_index, report.position_slice(0)
        self._arm, self._config, self._params, self._period = arm, Config(*config), params, float(period_s)
        self._pose_port = self.DeclareAbstractInputPort("X_WE_desired", AbstractValue.Make(RigidTransform()))
        self._psi_nominal_port = self.DeclareVectorInputPort("psi_nominal", 1)
        self._obstacle_port = self.DeclareVectorInputPort("obstacle_W", report.size)
        self._ik_status_port = self.DeclareVectorInputPort("ik_status", 1)
        self._hold_port = self.DeclareVectorInputPort("hold", 1)
        initial = np.full(len(ControllerState.get_fields()), np.nan)
        initial[_LAW] = ArmAngleState.at_rest(float(psi_initial_rad))
        self._state = self.DeclareDiscreteState(initial)
        self._tick = self.DeclareCacheEntry(
            "controller_tick",
            ValueProducer(allocate=lambda: AbstractValue.Make(object()), calc=self._calc_tick),
            {self.all_input_ports_ticket(), self.xd_ticket()},
        )
        after_tick = {self._tick.ticket()}
        self.DeclareVectorOutputPort("psi_command", 1, self._calc_psi, after_tick)
        self.DeclareVectorOutputPort("intrusion", 1, self._calc_intrusion, after_tick)
        self.DeclareVectorOutputPort("clamped", 1, self._calc_clamped, after_tick)
        self.DeclareVectorOutputPort("compute_s", 1, self._calc_compute_time, after_tick)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, offset_s, self._update)

    def _calc_tick(self, context, value):
        start = time.thread_time()
        obstacle = self._obstacle_port.Eval(context)
        inputs = RobotModuleInputs(
            self._pose_port.Eval(context).GetAsMatrix4(),
            float(self._psi_nominal_port.Eval(context)[0]),
            obstacle[self._nearest],
            bool(obstacle[self._count] > 0.5),
        )
        stored = context.get_discrete_state(self._state).value()
        state = ArmAngleState(*stored[_LAW].tolist())
        lo, hi = stored[_INTERVAL].tolist()
        cache = FeasibleIntervalCache(stored[_CACHED_POSE].reshape(4, 4), None if math.isnan(lo) else (lo, hi))
        applied = float(self._ik_status_port.Eval(context)[0]) == IkStatus.OK  # (numpy against an enum is slow)
        if self._hold_port.HasValue(context) and float(self._hold_port.Eval(context)[0]) > 0.5:
            tick = held_tick(state, cache, applied)
        else:
            tick = controller_tick(self._arm, self._config, state, cache, inputs, self._params, self._period, applied)
        value.set_value(_TickValue(tick, time.thread_time() - start, tick.interval_cache is not cache))

    def _calc_psi(self, context, output):
        output.SetAtIndex(0, self._tick.Eval(context).tick.result.psi_command_rad)

    def _calc_intrusion(self, context, output):
        output.SetAtIndex(0, self._tick.Eval(context).tick.result.intrusion_m)

    def _calc_clamped(self, context, output):
        output.SetAtIndex(0, float(self._tick.Eval(context).tick.result.clamped))

    def _calc_compute_time(self, context, output):
        output.SetAtIndex(0, self._tick.Eval(context).compute_s)

    def _update(self, context, discrete_state):
        tick, _, recomputed = self._tick.Eval(context)
        stored = discrete_state.get_mutable_value(self._state)  # starts as the current state
        stored[_LAW] = tick.result.state
        if recomputed:
            cache = tick.interval_cache
            stored[_CACHED_POSE] = cache.X_WE.ravel()
            stored[_INTERVAL] = (math.nan, math.nan) if cache.interval is None else cache.interval
        return EventStatus.Succeeded()


class AnalyticIk(LeafSystem):
    """Shimizu's analytic IK at the commanded arm angle, one tick every period_s: the robot
    module's held joint command.

    arm, config: the S-R-S arm and the global configuration to stay on. period_s, offset_s:
    the robot tick T_r (s) and its phase, the same as ArmAngleController's. q_initial (7,):
    the command before the first tick. max_joint_step_rad: a solution farther than this from
    the last command (a branch change) is refused like a missing one.
    Inputs: X_WE_desired (RigidTransform), psi_command (1,).
    Outputs: q_command (7,); state_command (signals.StateCommand: q_command and its change
    over the last tick / period_s), the desired state of a PD-controlled plant with velocity feed-forward;
    ik_status (1,) 0 = ok, 1 = held: no solution, 2 = held: the solution would jump;
    compute_s (1,) the CPU seconds of this thread the last tick's solve took (time.thread_time,
    inputs already read).
    Discrete state: state_command (14,), ik_status, compute_s (the outputs of the same names,
    which the plant and the monitor read as they are, with no Python call per step).
    """

    def __init__(
        self, arm: SrsArm = PA10, config=Config(), period_s: float = 1e-3, *, q_initial,
        max_joint_step_rad: float = DEFAULT_MAX_JOINT_STEP_RAD, offset_s: float = 0.0,
    ):
        super().__init__()
        self.set_name("analytic_ik")
        q_initial = np.asarray(q_initial, dtype=float)
        if q_initial.shape != (7,) or not np.all(np.isfinite(q_initial)):
            raise ValueError(f"AnalyticIk.q_initial must be 7 finite joint angles, got {q_initial}")
        self._arm, self._config, self._period = arm, Config(*config), float(period_s)
        self._max_joint_step = float(max_joint_step_rad)
        self._pose_port = self.DeclareAbstractInputPort("X_WE_desired", AbstractValue.Make(RigidTransform()))
        self._psi_port = self.DeclareVectorInputPort("psi_command", 1)
        state_command = np.zeros(len(StateCommand.get_fields()))
        state_command[STATE_Q] = q_initial
        self._state_command = self.DeclareDiscreteState(state_command)
        self._status = self.DeclareDiscreteState(1)
        self._compute_time = self.DeclareDiscreteState(np.full(1, np.nan))
        self.DeclareVectorOutputPort("q_command", 7, self._calc_q_command, {self.xd_ticket()})
        self.DeclareStateOutputPort("state_command", self._state_command)
        self.DeclareStateOutputPort("ik_status", self._status)
        self.DeclareStateOutputPort("compute_s", self._compute_time)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, offset_s, self._update)

    def _calc_q_command(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._state_command).value()[STATE_Q])

    def _update(self, context, discrete_state):
        command = discrete_state.get_mutable_value(self._state_command)  # starts as the current state
        q_previous = command[STATE_Q].copy()
        X_WE, psi = self._pose_port.Eval(context).GetAsMatrix4(), float(self._psi_port.Eval(context)[0])
        start = time.thread_time()
        ik = ik_step(self._arm, self._config, X_WE, psi, q_previous, self._max_joint_step)
        discrete_state.get_mutable_value(self._compute_time)[0] = time.thread_time() - start
        command[STATE_V] = (ik.q_command - q_previous) / self._period
        command[STATE_Q] = ik.q_command
        discrete_state.get_mutable_value(self._status)[0] = ik.status
        return EventStatus.Succeeded()
