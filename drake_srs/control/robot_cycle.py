"""One cycle of the robot module as plain functions: the feasible interval holding the current
arm angle (recomputed only when the pose has moved), the spring-damper, and the analytic IK
that holds its last safe command where there is no solution. The robot module's LeafSystems
call exactly these, and a bench can time `robot_module_step` as one function call."""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from drake_srs.control.arm_angle import (
    TWO_PI,
    ArmAngleInputs,
    ArmAngleResult,
    ArmAngleState,
    AvoidanceParams,
    arm_angle_step,
)
from drake_srs.kinematics import SrsArm, arm_angle, feasible_arm_angles, solve_ik

DEFAULT_MAX_JOINT_STEP_RAD = 0.5
"""rad: a larger change of any joint in one tick is not a continuous branch (at 1 kHz it would
be 500 rad/s); the IK holds instead. It catches θ1, θ3 (or θ5, θ7) flipping by π across a
singular arm angle, and a joint of more than a turn taking its other turn at a limit (2π)."""


class IkStatus(IntEnum):
    """The outcome of one IK tick."""

    OK = 0
    NO_SOLUTION = 1
    """Held: the pose has no solution at this arm angle within the joint limits."""
    JOINT_JUMP = 2
    """Held: the solution is more than max_joint_step_rad away from the last command."""


class IkResult(NamedTuple):
    """The joint command q (7,) and its status."""

    q_command: np.ndarray
    status: IkStatus


def ik_step(
    arm: SrsArm, config, X_WE, psi: float, q_previous, max_joint_step_rad: float = DEFAULT_MAX_JOINT_STEP_RAD
) -> IkResult:
    """q reaching flange pose X_WE (4, 4) at arm angle psi on `config`, on the branch of
    q_previous (7,); where there is none, or it would jump, q_previous is held."""
    q_previous = np.asarray(q_previous, dtype=float)
    q = solve_ik(arm, X_WE, psi, config, q_near=q_previous, max_step=max_joint_step_rad)
    if q is not None:
        return IkResult(q, IkStatus.OK)
    jump = solve_ik(arm, X_WE, psi, config, q_near=q_previous) is not None  # refused for the jump alone
    return IkResult(q_previous, IkStatus.JOINT_JUMP if jump else IkStatus.NO_SOLUTION)


def nearest_interval(intervals, psi: float) -> tuple[tuple[float, float] | None, float]:
    """The interval of `intervals` (as from feasible_arm_angles) that holds psi, else the one
    nearest it along the circle, and how far psi is from it (rad; 0 inside); (None, inf) for no
    intervals."""
    best, best_distance = None, math.inf
    for lo, hi in intervals:
        offset = (psi - lo) % TWO_PI
        distance = 0.0 if offset <= hi - lo else min(offset - (hi - lo), TWO_PI - offset)
        if distance < best_distance:
            best, best_distance = (lo, hi), distance
    return best, best_distance


def interval_holding(intervals, psi: float) -> tuple[float, float] | None:
    """The interval of `intervals` that holds psi, else the one nearest it (nearest_interval);
    None for no intervals."""
    return nearest_interval(intervals, psi)[0]


class FeasibleIntervalCache(NamedTuple):
    """The feasible interval (or None) holding the arm angle, and the pose X_WE (4, 4) it was
    computed at (NaN: never computed)."""

    X_WE: np.ndarray
    interval: tuple[float, float] | None

    @classmethod
    def empty(cls) -> "FeasibleIntervalCache":
        return cls(np.full((4, 4), np.nan), None)


def current_interval(
    arm: SrsArm, config, cache: FeasibleIntervalCache, X_WE, psi: float, tolerance: float
) -> FeasibleIntervalCache:
    """The cache, recomputed (feasible_arm_angles, and the interval holding psi) when an entry
    of X_WE is more than `tolerance` from the pose it was computed at."""
    X_WE = np.asarray(X_WE, dtype=float)
    if X_WE.tobytes() == cache.X_WE.tobytes() or all(
            abs(a - b) <= tolerance for a, b in zip(X_WE.ravel().tolist(), cache.X_WE.ravel().tolist())):
        return cache  # (a held pose, or on floats: numpy's calls cost more than the test; NaN fails it)
    return FeasibleIntervalCache(X_WE.copy(), interval_holding(feasible_arm_angles(arm, X_WE, config), psi))


class RobotModuleInputs(NamedTuple):
    """What the robot module receives each tick: the desired flange pose X_WE (4, 4), the
    nominal arm angle (rad), the obstacle p_WO (3,) in W and whether one was seen."""

    X_WE: np.ndarray
    psi_nominal_rad: float
    p_obstacle_W: np.ndarray
    obstacle_valid: bool


class ControllerTick(NamedTuple):
    """The spring-damper's result and the feasible-interval cache for the next tick."""

    result: ArmAngleResult
    interval_cache: FeasibleIntervalCache


def controller_tick(
    arm: SrsArm, config, state: ArmAngleState, cache: FeasibleIntervalCache, inputs: RobotModuleInputs,
    params: AvoidanceParams, dt: float, last_command_applied: bool = True,
) -> ControllerTick:
    """The arm-angle command of one tick: the interval holding the current ψ, then eqs 7-10.
    last_command_applied: whether the IK carried out the last command (its status was OK)."""
    psi_current = state.current_psi(last_command_applied)
    cache = current_interval(arm, config, cache, inputs.X_WE, psi_current, params.interval_refresh_tolerance)
    law_inputs = ArmAngleInputs(
        inputs.X_WE, inputs.psi_nominal_rad, inputs.p_obstacle_W, inputs.obstacle_valid, cache.interval,
        last_command_applied,
    )
    return ControllerTick(arm_angle_step(arm, config, state, law_inputs, params, dt), cache)


def held_tick(state: ArmAngleState, cache: FeasibleIntervalCache, last_command_applied: bool = True) -> ControllerTick:
    """The tick of a controller told to hold (its camera watchdog has tripped): the last safe
    command (the last one, or the last one the IK carried out if it refused it) is commanded
    again and the law's state is frozen (no wind-up while the obstacle is unknown)."""
    psi = state.current_psi(last_command_applied)
    held = state._replace(psi_command_rad=psi, psi_applied_rad=psi)
    return ControllerTick(ArmAngleResult(held, psi, math.nan, False), cache)


class RobotModuleState(NamedTuple):
    """Everything the robot module holds between ticks: the law's state, the feasible
    interval, the joint command sent and the IK's status when it was computed."""

    arm_angle: ArmAngleState
    interval_cache: FeasibleIntervalCache
    q_command: np.ndarray
    ik_status: IkStatus = IkStatus.OK

    @classmethod
    def at_rest(cls, arm: SrsArm, q) -> "RobotModuleState":
        """The state of the arm standing still at q (7,), its arm angle the nominal one."""
        q = np.asarray(q, dtype=float)
        return cls(ArmAngleState.at_rest(arm_angle(arm, q)), FeasibleIntervalCache.empty(), q)


class RobotModuleResult(NamedTuple):
    """One robot cycle: the next state (whose q_command is the joint command sent), the arm
    angle commanded, C_f (m, NaN with no obstacle), whether ψ was clamped, the IK status."""

    state: RobotModuleState
    psi_command_rad: float
    intrusion_m: float
    clamped: bool
    ik_status: IkStatus


def robot_module_step(
    arm: SrsArm, config, state: RobotModuleState, inputs: RobotModuleInputs, params: AvoidanceParams, dt: float,
    max_joint_step_rad: float = DEFAULT_MAX_JOINT_STEP_RAD,
) -> RobotModuleResult:
    """One cycle of the robot module (controller, then IK at the ψ it commands), as the
    ArmAngleController and AnalyticIk systems compute it in one tick."""
    tick = controller_tick(
        arm, config, state.arm_angle, state.interval_cache, inputs, params, dt, state.ik_status == IkStatus.OK
    )
    law = tick.result
    ik = ik_step(arm, config, inputs.X_WE, law.psi_command_rad, state.q_command, max_joint_step_rad)
    next_state = RobotModuleState(law.state, tick.interval_cache, ik.q_command, ik.status)
    return RobotModuleResult(next_state, law.psi_command_rad, law.intrusion_m, law.clamped, ik.status)
