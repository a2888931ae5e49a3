"""The robot module's numpy math alone: eqs 7-10, the sign rule, wind-up, the return to the
nominal arm angle, the feasible-interval clamp, the IK tick, one robot cycle in closed loop
on the kinematics, and the flange trajectory."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from drake_srs.control import (
    ArmAngleInputs,
    ArmAngleState,
    AvoidanceParams,
    FeasibleIntervalCache,
    IkStatus,
    PoseTrajectory,
    RobotModuleInputs,
    RobotModuleState,
    Waypoint,
    arm_angle_step,
    avoidance_direction,
    clamp_into_interval,
    current_interval,
    ik_step,
    interval_holding,
    intrusion,
    minimum_jerk,
    nonlinear_gain,
    redundancy_circle,
    robot_module_step,
    rotation_from_rpy,
    rpy_from_rotation,
    wrap_angle,
)
from drake_srs.kinematics import (
    PA10,
    arm_angle,
    config_of,
    elbow_on_circle,
    elbow_position,
    feasible_arm_angles,
    forward_kinematics,
    shoulder_position,
    solve_ik,
    wrist_position,
)

DT = 1e-3
PARAMS = AvoidanceParams()
ZONE = PARAMS.d_st + PARAMS.d_r
Q_SIDE = np.array([0.0, 0.5, 0.0, 1.5, 0.0, 1.1, 0.0])
"""The elbow out to the side, the flange in front: the set-up of the paper's Figs 7 and 8."""
Q_NARROW = np.array([-2.73, -0.13, -2.13, -1.45, -2.69, 0.33, -2.38])
"""A pose whose feasible interval holding its arm angle is only 0.40 rad wide, next to ±π."""


def start(q):
    """The flange pose, arm angle, configuration and robot-module state of joint positions q."""
    X, psi = forward_kinematics(PA10, q), arm_angle(PA10, q)
    return X, psi, config_of(q), RobotModuleState.at_rest(PA10, q)


def unit_tangent(circle):
    return circle.tangent / np.linalg.norm(circle.tangent)


def run_loop(q0, obstacle_at, duration_s):
    """The robot module in closed loop on the kinematics, the obstacle always seen: ψ nominal =
    the start's, the flange held. Returns the rows (t, ψ command, |elbow - obstacle|, C_f, ik status, clamped) and the
    joint commands."""
    X, psi0, config, state = start(q0)
    rows, qs = [], []
    for k in range(round(duration_s / DT)):
        t = k * DT
        p_o = obstacle_at(t)
        result = robot_module_step(PA10, config, state, RobotModuleInputs(X, psi0, p_o, True), PARAMS, DT)
        state = result.state
        qs.append(state.q_command)
        rows.append((t, result.psi_command_rad, np.nan, result.intrusion_m, result.ik_status, result.clamped))
    rows, qs = np.array(rows), np.array(qs)
    obstacles = np.array([obstacle_at(t) for t in rows[:, 0]])
    rows[:, 2] = np.linalg.norm(elbow_position(PA10, qs) - obstacles, axis=1)
    return rows, qs


def reversals(psi):
    """How often the commanded ψ turns back."""
    steps = np.diff(psi)
    steps = steps[np.abs(steps) > 1e-9]
    return int(np.sum(np.diff(np.sign(steps)) != 0))


# --- eqs 7 and 10 ----------------------------------------------------------------------------


def test_intrusion_is_eq_7_signed():
    elbow = np.array([0.2, 0.0, 0.7])
    assert intrusion(elbow + [0.0, 0.1, 0.0], elbow, 0.15, 0.06) == pytest.approx(0.11)
    assert intrusion(elbow + [0.3, 0.0, 0.4], elbow, 0.15, 0.06) == pytest.approx(0.21 - 0.5)
    assert intrusion(elbow, elbow, 0.15, 0.06) == pytest.approx(0.21)


@pytest.mark.parametrize("c_f, gain", [(-0.1, 0.0), (0.0, 0.0), (0.005, 0.25), (0.01, 0.5), (0.02, 1.0), (0.5, 1.0)])
def test_nonlinear_gain_is_eq_10(c_f, gain):
    assert nonlinear_gain(c_f, 0.02) == pytest.approx(gain)


def test_params_are_checked():
    with pytest.raises(ValueError, match="K_i"):
        AvoidanceParams(K_i=0.0)
    with pytest.raises(ValueError, match="d_r"):
        AvoidanceParams(d_r=-0.01)


# --- the redundancy circle and the sign rule ---------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(st.tuples(*(st.floats(lo * 0.98, hi * 0.98) for lo, hi in zip(PA10.q_lower, PA10.q_upper))).map(np.array))
def test_redundancy_circle_is_where_the_ik_puts_the_elbow(q):
    assume(min(abs(q[1]), abs(q[3]), abs(q[5])) > 0.05)
    X, psi, config = forward_kinematics(PA10, q), arm_angle(PA10, q), config_of(q)
    circle = redundancy_circle(PA10, X, psi, config)
    np.testing.assert_allclose(circle.p_elbow, elbow_position(PA10, q), atol=1e-9)
    axis = wrist_position(PA10, q) - shoulder_position(PA10)
    np.testing.assert_allclose(circle.u, axis / np.linalg.norm(axis), atol=1e-12)
    np.testing.assert_allclose(np.cross(circle.centre - shoulder_position(PA10), circle.u), 0.0, atol=1e-12)
    assert circle.radius == pytest.approx(np.linalg.norm(circle.p_elbow - circle.centre), abs=1e-12)
    step = 1e-6
    q_next = solve_ik(PA10, X, psi + step, config, q_near=q)
    assume(q_next is not None)
    derivative = (elbow_position(PA10, q_next) - elbow_position(PA10, q)) / step
    np.testing.assert_allclose(circle.tangent, derivative, atol=1e-5)
    assert elbow_on_circle(PA10, X, psi, config) == (tuple(circle.p_elbow), tuple(circle.tangent), circle.radius)


def test_unreachable_pose_has_no_circle():
    X = np.eye(4)
    X[:3, 3] = [2.0, 0.0, 0.3]
    assert redundancy_circle(PA10, X, 0.0) is None
    assert elbow_on_circle(PA10, X, 0.0) is None


def test_sign_rule_on_synthetic_geometry():
    """Tangent +x: an obstacle ahead along it (+x) sends ψ down (the elbow goes -x), one
    behind sends it up; square to the tangent the preferred way is kept."""
    elbow, tangent = np.zeros(3), np.array([1.0, 0.0, 0.0])
    assert avoidance_direction([0.05, 0.1, 0.0], elbow, tangent) == -1
    assert avoidance_direction([-0.05, 0.1, 0.0], elbow, tangent) == 1
    assert avoidance_direction([0.0, 0.1, 0.0], elbow, tangent, preferred=-1) == -1
    assert avoidance_direction([0.0, 0.1, 0.0], elbow, tangent, preferred=1) == 1


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_elbow_moves_away_along_the_circle(side):
    """An obstacle on the +tangent side lowers ψ, on the -tangent side raises it, and either
    way the elbow's distance to it grows."""
    X, psi0, config, _ = start(Q_SIDE)
    circle = redundancy_circle(PA10, X, psi0, config)
    p_o = circle.p_elbow + 0.1 * side * unit_tangent(circle) + 0.05 * circle.u
    state = ArmAngleState.at_rest(psi0)
    inputs = ArmAngleInputs(X, psi0, p_o, True, None)
    for _ in range(50):
        state, psi, c_f, clamped = arm_angle_step(PA10, config, state, inputs, PARAMS, DT)
    assert np.sign(psi - psi0) == -side
    elbow = redundancy_circle(PA10, X, psi, config).p_elbow
    assert np.linalg.norm(elbow - p_o) > np.linalg.norm(circle.p_elbow - p_o) + 0.01
    assert not clamped


# --- wind-up, rate, return ---------------------------------------------------------------------


def test_no_wind_up_with_the_obstacle_far_away():
    X, psi0, config, _ = start(Q_SIDE)
    far = redundancy_circle(PA10, X, psi0, config).p_elbow + [0.0, 0.8, 0.0]
    state = ArmAngleState.at_rest(psi0)
    inputs = ArmAngleInputs(X, psi0, far, True, None)
    for _ in range(10_000):
        state, psi, c_f, _ = arm_angle_step(PA10, config, state, inputs, PARAMS, DT)
    assert state == ArmAngleState.at_rest(psi0)
    assert c_f < 0.0


def test_no_wind_up_just_outside_the_zone():
    """With the obstacle just outside the zone the integral holds exactly the perturbation
    and the perturbation only ever shrinks: nothing accumulates while the elbow is out."""
    X, psi0, config, _ = start(Q_SIDE)
    circle = redundancy_circle(PA10, X, psi0, config)
    state = ArmAngleState(0.0, 0.3, psi0 + 0.3, psi0 + 0.3)
    elbow = redundancy_circle(PA10, X, psi0 + 0.3, config).p_elbow
    p_o = elbow + (ZONE + 0.005) * unit_tangent(circle)  # 5 mm outside, on the far side
    radius = circle.radius
    for _ in range(3000):
        previous = state
        state, psi, c_f, _ = arm_angle_step(PA10, config, state, ArmAngleInputs(X, psi0, p_o, True, None), PARAMS, DT)
        if c_f <= 0.0:
            assert abs(state.phi_rad) <= abs(previous.phi_rad)
            assert state.integral_m_s == pytest.approx(state.phi_rad * radius / PARAMS.K_i, rel=1e-9)
    assert state.phi_rad > 0.0  # it settled at the zone's edge, not back at the nominal ψ


def test_command_is_rate_limited():
    """An obstacle appearing deep inside the zone moves ψ no faster than max_rate."""
    X, psi0, config, _ = start(Q_SIDE)
    circle = redundancy_circle(PA10, X, psi0, config)
    p_o = circle.p_elbow + 0.02 * unit_tangent(circle)
    state, psis = ArmAngleState.at_rest(psi0), [psi0]
    for _ in range(300):
        state, psi, _, _ = arm_angle_step(PA10, config, state, ArmAngleInputs(X, psi0, p_o, True, None), PARAMS, DT)
        psis.append(psi)
    steps = np.abs(np.diff(psis))
    assert steps.max() <= PARAMS.max_rate_rad_s * DT + 1e-12
    assert steps.max() == pytest.approx(PARAMS.max_rate_rad_s * DT)  # it was saturated


@pytest.mark.parametrize("leaves", ["vanishes", "moves_away"])
def test_smooth_return_to_nominal(leaves):
    """After the obstacle has gone, ψ returns to the nominal monotonically, without overshoot,
    never faster than max_rate, first order with the return time constant."""
    X, psi0, config, _ = start(Q_SIDE)
    circle = redundancy_circle(PA10, X, psi0, config)
    near = circle.p_elbow + 0.12 * unit_tangent(circle)
    far = near + [0.0, 0.0, 2.0]
    state, psis = ArmAngleState.at_rest(psi0), []
    for k in range(4000):
        gone = k >= 1000
        p_o = far if gone and leaves == "moves_away" else near
        valid = not (gone and leaves == "vanishes")
        state, psi, _, _ = arm_angle_step(PA10, config, state, ArmAngleInputs(X, psi0, p_o, valid, None), PARAMS, DT)
        psis.append(psi)
    perturbation = np.array(psis[999:]) - psi0
    assert abs(perturbation[0]) > 0.2
    magnitude = np.abs(perturbation)
    assert np.all(np.diff(magnitude) <= 0.0)
    assert np.all(np.sign(perturbation[magnitude > 1e-12]) == np.sign(perturbation[0]))
    assert np.abs(np.diff(psis)).max() <= PARAMS.max_rate_rad_s * DT + 1e-12
    decay = math.exp(-3.0 / PARAMS.return_time_constant_s)
    assert magnitude[-1] == pytest.approx(magnitude[0] * decay, rel=0.05)


# --- the feasible interval ---------------------------------------------------------------------


def test_clamp_into_interval():
    assert clamp_into_interval(0.5, 0.0, (-1.0, 1.0), 0.1) == (0.5, False)
    assert clamp_into_interval(1.5, 0.5, (-1.0, 1.0), 0.1) == (pytest.approx(0.9), True)
    # through ±π: from 3.0 up past π stays below 3.3 (= -2.983...) and is wrapped
    psi, clamped = clamp_into_interval(-2.8, 3.0, (2.9, 3.3), 0.01)
    assert clamped and psi == pytest.approx(wrap_angle(3.29))
    # a target on the far side of the circle is reached the short way, not across the gap
    assert clamp_into_interval(-0.9, 0.9, (0.5, 1.0), 0.05) == (pytest.approx(0.55), True)
    # the whole circle never clamps, a too narrow interval pins its middle
    assert clamp_into_interval(3.1, -3.1, (-math.pi, math.pi), 0.1) == (pytest.approx(3.1), False)
    assert clamp_into_interval(0.0, 0.2, (0.1, 0.15), 0.05)[0] == pytest.approx(0.125)
    # from outside the interval the nearer end is taken
    assert clamp_into_interval(1.5, 1.5, (-1.0, 1.0), 0.1) == (pytest.approx(0.9), True)
    assert clamp_into_interval(-1.5, -1.5, (-1.0, 1.0), 0.1) == (pytest.approx(-0.9), True)


def test_interval_holding_picks_the_interval_of_psi_or_the_nearest():
    intervals = [(-2.9, -2.0), (0.0, 1.0), (2.5, 3.5)]
    assert interval_holding(intervals, 0.5) == (0.0, 1.0)
    assert interval_holding(intervals, -3.0) == (2.5, 3.5)  # -3.0 is 3.28 on the circle
    assert interval_holding(intervals, 1.4) == (0.0, 1.0)
    assert interval_holding(intervals, 2.0) == (2.5, 3.5)
    assert interval_holding([], 0.0) is None


def test_interval_is_recomputed_only_when_the_pose_moves():
    X, psi0, config, _ = start(Q_SIDE)
    cache = current_interval(PA10, config, FeasibleIntervalCache.empty(), X, psi0, 1e-3)
    assert cache.interval == interval_holding(feasible_arm_angles(PA10, X, config), psi0)
    assert current_interval(PA10, config, cache, X + 5e-4 * (np.arange(16).reshape(4, 4) % 2), psi0, 1e-3) is cache
    moved = X.copy()
    moved[0, 3] += 0.01
    refreshed = current_interval(PA10, config, cache, moved, psi0, 1e-3)
    assert refreshed is not cache and np.array_equal(refreshed.X_WE, moved)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_command_stays_inside_a_narrow_feasible_interval(side):
    """Pushed hard towards either end of a 0.4 rad interval, ψ stops margin inside it, says
    so, and the IK never loses its solution."""
    X, psi0, config, _ = start(Q_NARROW)
    lo, hi = interval_holding(feasible_arm_angles(PA10, X, config), psi0)
    assert hi - lo < 0.5
    circle = redundancy_circle(PA10, X, psi0, config)
    p_o = circle.p_elbow + 0.05 * side * unit_tangent(circle)
    rows, _ = run_loop(Q_NARROW, lambda t: p_o, 1.0)
    unwrapped = lo + (rows[:, 1] - lo) % (2 * np.pi)
    margin = PARAMS.interval_margin_rad
    assert np.all(unwrapped >= lo + margin - 1e-9) and np.all(unwrapped <= hi - margin + 1e-9)
    assert rows[-1, 5]  # clamped
    end = lo + margin if side > 0 else hi - margin
    assert unwrapped[-1] == pytest.approx(end)
    assert np.all(rows[:, 4] == IkStatus.OK)


# --- the IK tick -------------------------------------------------------------------------------


def test_ik_step_solves_and_holds():
    X, psi0, config, _ = start(Q_SIDE)
    result = ik_step(PA10, config, X, psi0, Q_SIDE)
    assert result.status == IkStatus.OK
    np.testing.assert_allclose(result.q_command, Q_SIDE, atol=1e-9)
    far = X.copy()
    far[:3, 3] = [2.0, 0.0, 0.3]
    held = ik_step(PA10, config, far, psi0, Q_SIDE)
    assert held.status == IkStatus.NO_SOLUTION and np.array_equal(held.q_command, Q_SIDE)
    jumped = ik_step(PA10, config, X, psi0 + 1.0, Q_SIDE, max_joint_step_rad=0.1)
    assert jumped.status == IkStatus.JOINT_JUMP and np.array_equal(jumped.q_command, Q_SIDE)


# --- closed loop on the kinematics -------------------------------------------------------------


@pytest.mark.parametrize("speed_m_s", [0.2, 0.5])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_approach_like_figs_7_and_8_without_oscillation(speed_m_s, side):
    """An obstacle coming at the elbow along the circle's tangent from either side, stopping
    5 cm from where the elbow was: the elbow goes the other way, ψ never turns back, and the
    elbow ends on the zone's edge."""
    X, psi0, config, _ = start(Q_SIDE)
    circle = redundancy_circle(PA10, X, psi0, config)
    t_hat = unit_tangent(circle)
    begin, end = circle.p_elbow + 0.6 * side * t_hat, circle.p_elbow + 0.05 * side * t_hat
    duration = np.linalg.norm(end - begin) / speed_m_s
    rows, _ = run_loop(Q_SIDE, lambda t: begin + (end - begin) * min(t / duration, 1.0), duration + 1.5)
    assert np.sign(rows[-1, 1] - psi0) == -side
    assert reversals(rows[:, 1]) == 0
    assert rows[-1, 2] >= ZONE - 2e-3
    assert np.all(rows[:, 4] == IkStatus.OK)


def _escape_is_possible(q0, p_o):
    """Whether the arm, walked by the IK from q0 along its branch the way the sign rule picks
    and within the feasible interval, reaches an elbow position comfortably outside the zone."""
    X, psi0, config, _ = start(q0)
    circle = redundancy_circle(PA10, X, psi0, config)
    direction = avoidance_direction(p_o, circle.p_elbow, circle.tangent)
    lo, hi = interval_holding(feasible_arm_angles(PA10, X, config), psi0)
    current = lo + (psi0 - lo) % (2 * np.pi)
    end = (lo + PARAMS.interval_margin_rad) if direction < 0 else (hi - PARAMS.interval_margin_rad)
    q = q0
    for psi in np.arange(current, end, 0.01 * direction):
        q, status = ik_step(PA10, config, X, psi, q, max_joint_step_rad=0.1)
        if status != IkStatus.OK:
            return False
        if np.linalg.norm(elbow_position(PA10, q) - p_o) > ZONE + 0.02:
            return True
    return False


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    q=st.tuples(*(st.floats(lo * 0.9, hi * 0.9) for lo, hi in zip(PA10.q_lower, PA10.q_upper))).map(np.array),
    direction=st.tuples(*(st.floats(-1.0, 1.0),) * 3).map(np.array),
)
def test_closed_loop_moves_the_elbow_out_and_holds_the_flange(q, direction):
    """An obstacle at the stand-off distance d_st from the elbow (so C_f = d_r inside the
    zone): two seconds of the robot module, IK and FK at each 1 ms tick, leave the elbow on
    the zone's edge while the flange stays exactly at the commanded pose."""
    assume(min(abs(q[1]), abs(q[3]), abs(q[5])) > 0.2 and np.linalg.norm(direction) > 0.3)
    X, psi0, config, _ = start(q)
    circle = redundancy_circle(PA10, X, psi0, config)
    assume(circle.radius > 0.2)
    direction = direction / np.linalg.norm(direction)
    assume(abs(direction @ unit_tangent(circle)) > 0.3)
    p_o = circle.p_elbow + PARAMS.d_st * direction
    assume(_escape_is_possible(q, p_o))
    rows, qs = run_loop(q, lambda t: p_o, 2.0)
    assert rows[0, 3] == pytest.approx(PARAMS.d_r)
    assert rows[-1, 2] >= ZONE - 2e-3
    assert np.all(rows[:, 4] == IkStatus.OK)
    flange = forward_kinematics(PA10, qs)
    np.testing.assert_allclose(flange[:, :3, 3], np.broadcast_to(X[:3, 3], (len(qs), 3)), atol=1e-9, rtol=0)
    np.testing.assert_allclose(flange[:, :3, :3], np.broadcast_to(X[:3, :3], (len(qs), 3, 3)), atol=1e-9, rtol=0)


def test_a_step_the_ik_refuses_stops_the_command_at_the_arm():
    """E2 (a joint of more than a full turn) reaches its limit on the current branch inside
    the feasible interval: the IK holds, and the command stays within one step of where the
    arm is, the joints never jump, the integral stops growing, and once the obstacle has gone
    ψ returns to its nominal."""
    q0 = np.array([0.0, 1.0, 0.5, -1.0, 4.0, 1.0, 0.0])
    X, psi0, config, state = start(q0)
    p_o = redundancy_circle(PA10, X, psi0, config).p_elbow + [0.0, 0.0, PARAMS.d_st]
    psis, qs, statuses, integral_when_refused = [], [], [], None
    for k in range(3000):
        result = robot_module_step(PA10, config, state, RobotModuleInputs(X, psi0, p_o, k < 2000), PARAMS, DT)
        state = result.state
        psis.append(result.psi_command_rad)
        qs.append(state.q_command)
        statuses.append(result.ik_status)
        if result.ik_status != IkStatus.OK and integral_when_refused is None:
            integral_when_refused = state.arm_angle.integral_m_s
        if k == 1999:
            assert state.arm_angle.integral_m_s == integral_when_refused
    psis, qs, statuses = np.array(psis), np.array(qs), np.array(statuses)
    assert np.any(statuses == IkStatus.JOINT_JUMP)
    assert np.max(np.abs(psis - arm_angle(PA10, qs))) <= PARAMS.max_rate_rad_s * DT + 1e-9
    assert np.max(np.abs(np.diff(qs, axis=0))) < 0.01
    assert np.all(statuses[-900:] == IkStatus.OK)
    assert abs(psis[-1] - psi0) < abs(psis[1999] - psi0) * 0.2


def test_loop_is_deterministic_and_stateless_between_calls():
    """The step is a pure function of its arguments: the same inputs give the same result."""
    X, psi0, config, state = start(Q_SIDE)
    p_o = redundancy_circle(PA10, X, psi0, config).p_elbow + [0.0, 0.1, 0.0]
    inputs = RobotModuleInputs(X, psi0, p_o, True)
    first = robot_module_step(PA10, config, state, inputs, PARAMS, DT)
    second = robot_module_step(PA10, config, state, inputs, PARAMS, DT)
    assert first.psi_command_rad == second.psi_command_rad
    np.testing.assert_array_equal(first.state.q_command, second.state.q_command)


# --- the flange trajectory ---------------------------------------------------------------------


def test_minimum_jerk_scaling():
    assert [minimum_jerk(s) for s in (-1.0, 0.0, 0.5, 1.0, 2.0)] == [0.0, 0.0, 0.5, 1.0, 1.0]
    h = 1e-4
    for s in (0.0, 1.0):  # zero velocity at both ends
        assert abs(minimum_jerk(s + h) - minimum_jerk(s - h)) / (2 * h) < 1e-6


def test_rpy_round_trip():
    rng = np.random.default_rng(0)
    for rpy in rng.uniform([-np.pi, -1.5, -np.pi], [np.pi, 1.5, np.pi], (50, 3)):
        R = rotation_from_rpy(rpy)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(rpy_from_rotation(R), rpy, atol=1e-9)


def test_pose_trajectory_hold_line_and_step():
    a = Waypoint(1.0, [0.5, 0.0, 0.6], [np.pi, 0.0, 0.0])
    b = Waypoint(3.0, [0.5, 0.2, 0.4], [np.pi, 0.0, 1.0])
    c = Waypoint(3.0, [0.4, 0.2, 0.4], [np.pi, 0.0, 1.0])
    trajectory = PoseTrajectory([a, b, c])
    np.testing.assert_allclose(trajectory.pose(0.0), a.pose(), atol=1e-12)
    np.testing.assert_allclose(trajectory.pose(1.0), a.pose(), atol=1e-12)
    middle = trajectory.pose(2.0)
    np.testing.assert_allclose(middle[:3, 3], [0.5, 0.1, 0.5], atol=1e-12)
    relative = a.pose()[:3, :3].T @ middle[:3, :3]
    half_turn = rotation_from_rpy([0.0, 0.0, -0.5])  # half of Rx(π)ᵀ·Rz(1)·Rx(π), a turn about -z
    np.testing.assert_allclose(relative, half_turn, atol=1e-12)
    np.testing.assert_allclose(trajectory.pose(3.0 - 1e-9)[:3, 3], b.position_m, atol=1e-9)
    np.testing.assert_allclose(trajectory.pose(3.0), c.pose(), atol=1e-12)  # the step, at its time
    np.testing.assert_allclose(trajectory.pose(10.0), c.pose(), atol=1e-12)


def test_waypoint_round_trip_and_checks():
    X = forward_kinematics(PA10, Q_SIDE)
    np.testing.assert_allclose(Waypoint.from_pose(0.0, X).pose(), X, atol=1e-12)
    with pytest.raises(ValueError, match="position_m"):
        PoseTrajectory([Waypoint(0.0, [1.0, 2.0])])
    with pytest.raises(ValueError, match="decrease"):
        PoseTrajectory([Waypoint(1.0), Waypoint(0.0)])


def test_slerp_takes_the_short_way_near_a_half_turn():
    a = Waypoint(0.0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    b = Waypoint(1.0, [0.0, 0.0, 0.0], [0.0, 0.0, np.pi - 0.01])
    middle = PoseTrajectory([a, b]).pose(0.5)
    np.testing.assert_allclose(middle[:3, :3], rotation_from_rpy([0.0, 0.0, (np.pi - 0.01) / 2]), atol=1e-9)
