"""The whole-arm arm-angle law alone (drake_srs.control.whole_arm, issue 11 deliverable 2), on
synthetic obstacle points at the held Fig. 7 pose (flange [0.6, 0, 0.3], rpy [0, π, 0],
ψ nominal 0, config (1, 1, 1)): points from every side of every link, the clearance the target
gives against ψ0's, the joints' speed limits tick by tick, the return to the nominal, the
protective stop where no ψ helps, the safe hold with no feasible arm angle, and the
speed-and-separation stand-off. Clearances are checked against kinematics.capsules_in_world at
solve_ik's joints, not the law's own closed-form placement."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from task_course import straight_course

from drake_srs.control.trajectory import rotation_from_rpy
from drake_srs.control.whole_arm import (
    GO_ON_STEP_S,
    ObstaclePoints,
    TrackState,
    WholeArmParams,
    capsule_ends,
    go_on_offsets,
    plan_arm_angle,
    speed_budget,
    task_joint_rates,
    track_step,
)
from drake_srs.kinematics import (
    LINK_NAMES,
    PA10,
    Config,
    capsules_in_world,
    feasible_arm_angles,
    redundancy_circle,
    solve_ik,
    solve_ik_batch,
)

CONFIG = Config(1, 1, 1)
X_WE = np.eye(4)
X_WE[:3, :3] = rotation_from_rpy([0.0, math.pi, 0.0])
X_WE[:3, 3] = [0.6, 0.0, 0.3]
INTERVALS = feasible_arm_angles(PA10, X_WE, CONFIG)
PSI0 = 0.0
Q0 = solve_ik(PA10, X_WE, PSI0, CONFIG)
PARAMS = WholeArmParams()
STILL = WholeArmParams(min_approach_speed_m_s=0.0, anticipated_speed_m_s=0.0)
"""The law on the velocity estimate alone: a point of no velocity stands still (by default
every point counts as coming at min_approach_speed_m_s at least, and comfortable cells are
compared as if it might set off at anticipated_speed_m_s)."""
LATENCY = 0.04
"""s: a 20 ms frame, seen 20 ms late."""
DT = 1e-3
CAMERA_EVERY = 20
V_MAX = np.array(PA10.v_max)
CAPSULE_LINK = [LINK_NAMES[c.link] for c in PA10.capsules]
CIRCLE = redundancy_circle(PA10, X_WE, PSI0, CONFIG)
OUTWARD = (CIRCLE.p_elbow - CIRCLE.centre) / np.linalg.norm(CIRCLE.p_elbow - CIRCLE.centre)
"""The unit vector from the elbow's redundancy circle's centre out to the elbow at ψ0."""
TANGENT = CIRCLE.tangent / np.linalg.norm(CIRCLE.tangent)
PROTECTED = ("S3", "E1", "E2", "W1", "W2")
"""Upper arm, elbow, forearm, wrist, hand."""


def true_link_clearance(psi, points, radius=0.0):
    """Clearance (N, K) of every capsule to the nearest of `points` (M, 3) at arm angles psi
    (N,), from solve_ik_batch and capsules_in_world; NaN rows where the IK refuses."""
    psi = np.atleast_1d(np.asarray(psi, dtype=float))
    q, ok = solve_ik_batch(PA10, X_WE, psi, CONFIG)
    out = np.full((len(psi), len(PA10.capsules)), np.nan)
    if not ok.any():
        return out
    p_a, p_b, radii = capsules_in_world(PA10, q[ok])
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    d = p_b - p_a
    w = points[None, None] - p_a[:, :, None]
    t = np.clip(np.sum(w * d[:, :, None], axis=-1) / np.maximum(np.sum(d * d, axis=-1)[..., None], 1e-300), 0, 1)
    dist = np.linalg.norm(w - t[..., None] * d[:, :, None], axis=-1)
    out[ok] = (dist - radii[None, :, None] - radius).min(axis=2)
    return out


def min_clearance(psi, points):
    return np.nanmin(true_link_clearance(psi, points), axis=1)


def capsule_frame(link: str, psi: float = PSI0):
    """The capsule of `link` at psi: its ends (3,), radius and two unit vectors square to its axis."""
    q = solve_ik(PA10, X_WE, psi, CONFIG)
    p_a, p_b, radii = capsules_in_world(PA10, q)
    k = CAPSULE_LINK.index(link)
    axis = p_b[k] - p_a[k]
    reference = axis if np.linalg.norm(axis) > 1e-9 else np.array([0.0, 0.0, 1.0])
    e1 = np.cross(reference, [0.0, 0.0, 1.0] if abs(reference[2]) < 0.9 * np.linalg.norm(reference) else [1.0, 0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(reference / np.linalg.norm(reference), e1)
    return p_a[k], p_b[k], radii[k], e1, e2


def point_beside(link, along, around, gap):
    """A point `gap` (m) from the surface of `link`'s capsule at ψ0, square to its axis at
    fraction `along` of its segment, at angle `around` about it (every side of the link)."""
    p_a, p_b, r, e1, e2 = capsule_frame(link)
    direction = math.cos(around) * e1 + math.sin(around) * e2
    return p_a + along * (p_b - p_a) + (r + gap) * direction


def run(obstacle_at, duration_s, psi_start=PSI0, params=PARAMS, velocity_at=None):
    """The law in closed loop on the kinematics, the flange held: a plan every CAMERA_EVERY
    ticks from the command, a track step every tick, the IK at each command. Returns the
    commands ψ, the joints q (N, 7), the rates and the plans."""
    state = TrackState(psi_start, 0.0)
    plan = None
    psis, qs, rates, plans = [], [], [], []
    q_prev = solve_ik(PA10, X_WE, psi_start, CONFIG)
    for k in range(round(duration_s / DT)):
        t = k * DT
        if k % CAMERA_EVERY == 0:
            points = obstacle_at(t)
            velocity = None if velocity_at is None else velocity_at(t)
            obstacles = ObstaclePoints.none() if points is None else ObstaclePoints.of(points, v_W=velocity)
            plan = plan_arm_angle(PA10, CONFIG, X_WE, state.psi_rad, PSI0, INTERVALS, obstacles, LATENCY, params,
                                  previous=plan)
            plans.append(plan)
        result = track_step(plan, state, DT, params, psi_nominal=PSI0)
        state = result.state
        q = solve_ik(PA10, X_WE, result.psi_command_rad, CONFIG, q_near=q_prev)
        assert q is not None, f"the IK refused ψ = {result.psi_command_rad} at t = {t}"
        psis.append(result.psi_command_rad)
        qs.append(q)
        rates.append(state.rate_rad_s)
        q_prev = q
    return np.array(psis), np.array(qs), np.array(rates), plans


def test_closed_form_capsules_match_forward_kinematics():
    """The law's capsules, placed from the elbow on the redundancy circle, are the FK's."""
    psi = np.linspace(-1.6, 1.6, 33)
    q, ok = solve_ik_batch(PA10, X_WE, psi, CONFIG)
    assert ok.all()
    p_a, p_b, _ = capsules_in_world(PA10, q)
    from drake_srs.kinematics import elbow_position
    z = X_WE[:3, 2]
    a, b, _ = capsule_ends(PA10, elbow_position(PA10, q), X_WE[:3, 3] - PA10.d_wf * z, z)
    np.testing.assert_allclose(a, p_a, atol=1e-9)
    np.testing.assert_allclose(b, p_b, atol=1e-9)


def test_plan_clearance_matches_forward_kinematics():
    """The plan's clearance at ψ_c and at its target are the FK's."""
    point = point_beside("E1", 0.0, 1.0, 0.05)
    plan = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, ObstaclePoints.of(point), LATENCY, PARAMS)
    assert plan.clearance_current_m == pytest.approx(min_clearance(PSI0, point)[0], abs=1e-9)
    assert plan.clearance_target_m == pytest.approx(min_clearance(plan.psi_target_rad, point)[0], abs=1e-9)


@settings(max_examples=150, deadline=None)
@given(
    link=st.sampled_from(PROTECTED),
    along=st.floats(0.0, 1.0),
    around=st.floats(-math.pi, math.pi),
    gap=st.floats(0.01, 0.13),
)
def test_target_improves_clearance_whenever_some_psi_does(link, along, around, gap):
    """A point inside the stand-off beside any link, on any side: where some arm angle in the
    plan's window gives more clearance than ψ0, the target does; where none does, the target
    keeps ψ0's. The flag is raised exactly when no window ψ keeps the stop distance (a still
    point, on the velocity estimate alone)."""
    point = point_beside(link, along, around, gap)
    plan = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, ObstaclePoints.of(point), LATENCY, STILL)
    c0 = min_clearance(PSI0, point)[0]
    lo, hi = INTERVALS[0]
    grid = np.arange(max(lo + PARAMS.interval_margin_rad, -PARAMS.window_rad),
                     min(hi - PARAMS.interval_margin_rad, PARAMS.window_rad), math.radians(0.5))
    best = np.nanmax(min_clearance(grid, point))
    target = min_clearance(plan.psi_target_rad, point)[0]
    if best > c0 + 0.005:
        assert target > c0, (plan, c0, best)
    else:
        assert target >= c0 - 0.005
    if best < PARAMS.stop_distance_m - 0.01:
        assert plan.protective_stop
    if best > PARAMS.stop_distance_m + 0.01:
        assert not plan.protective_stop
    if plan.protective_stop:
        assert plan.threatened_link in LINK_NAMES and plan.margin_target_m < PARAMS.stop_distance_m - PARAMS.d_st


@settings(max_examples=40, deadline=None)
@given(
    link=st.sampled_from(("W1", "W2")),
    along=st.floats(0.0, 1.0),
    around=st.floats(-math.pi, math.pi),
    gap=st.floats(0.0, 0.04),
)
def test_obstacle_at_the_wrist_or_hand_raises_the_protective_stop(link, along, around, gap):
    """No arm angle moves the wrist or the hand (the flange holds its pose): a point within the
    stop distance of either raises the flag, and the threatened link is at the wrist end."""
    point = point_beside(link, along, around, gap)
    plan = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, ObstaclePoints.of(point), LATENCY, PARAMS)
    assert plan.protective_stop
    assert plan.threatened_link in ("E2", "W1", "W2")
    assert plan.margin_target_m < 0.0
    beside = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS,
                            ObstaclePoints.of(point_beside(link, along, around, 0.1)), LATENCY, STILL)
    assert not beside.protective_stop and beside.threatened_link in ("E2", "W1", "W2")  # within d_st, beyond d_stop
    point_beyond_flange = X_WE[:3, 3] + X_WE[:3, 2] * (0.03 + gap)  # in front of the flange
    plan = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, ObstaclePoints.of(point_beyond_flange),
                          LATENCY, PARAMS)
    assert plan.protective_stop and plan.threatened_role == "hand"


def test_the_task_goes_on_where_its_course_takes_the_wrist_away_from_what_comes():
    """A point coming at 0.5 m/s at the wrist end, where no ψ helps, stops the task. Where the
    task's own course takes the flange 20 cm across its path within go_on_horizon_s, the
    task goes on instead; a course into it, a task at its end, no course known, or a horizon
    of 0 pause as before."""
    point = point_beside("W2", 0.5, 0.0, 0.08)
    p_a, p_b, _, _, _ = capsule_frame("W2")
    towards = point - 0.5 * (p_a + p_b)
    towards /= np.linalg.norm(towards)
    across = np.cross(X_WE[:3, 2], towards)
    coming = ObstaclePoints.of(point, 0.0, -0.5 * towards)

    def plan(poses_ahead, params=PARAMS):
        return plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, coming, LATENCY, params,
                              poses_ahead=poses_ahead)

    paused = plan(())
    assert paused.protective_stop and not paused.going_on
    going = plan(straight_course(X_WE, across, 0.2, PARAMS))
    assert going.going_on and not going.protective_stop
    assert going.psi_target_rad == paused.psi_target_rad and going.threatened_link == paused.threatened_link
    for poses_ahead in (straight_course(X_WE, towards, 0.2, PARAMS),  # into it
                        straight_course(X_WE, across, 0.0, PARAMS)):  # the task at its end
        assert plan(poses_ahead).protective_stop and not plan(poses_ahead).going_on
    assert go_on_offsets(dataclasses.replace(PARAMS, go_on_horizon_s=0.0)) == ()
    assert len(go_on_offsets(PARAMS)) == round(PARAMS.go_on_horizon_s / GO_ON_STEP_S)
    still = ObstaclePoints.of(point_beside("W2", 0.5, 0.0, 0.02))  # still, 2 cm off: no course is clearer
    assert plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, still, LATENCY, PARAMS,
                          poses_ahead=straight_course(X_WE, -towards, 0.01, PARAMS)).protective_stop


def test_empty_feasible_set_holds_and_flags():
    """No feasible arm angle (or a pose out of reach): the safe hold, ψ exactly where it was."""
    point = point_beside("E1", 0.0, 0.3, 0.05)
    far = X_WE.copy()
    far[:3, 3] = [2.0, 0.0, 0.3]
    assert feasible_arm_angles(PA10, far, CONFIG) == []
    for pose, intervals in ((X_WE, []), (far, feasible_arm_angles(PA10, far, CONFIG))):
        plan = plan_arm_angle(PA10, CONFIG, pose, 0.3, PSI0, intervals, ObstaclePoints.of(point), LATENCY, PARAMS)
        assert plan.protective_stop and not plan.follow_nominal
        assert plan.psi_target_rad == 0.3
        state = TrackState(0.3, 0.5)
        for _ in range(10):
            result = track_step(plan, state, DT, PARAMS, psi_nominal=PSI0)
            state = result.state
            assert result.psi_command_rad == 0.3 and result.protective_stop and state.rate_rad_s == 0.0


def test_nothing_near_returns_to_nominal():
    """From ψ = 0.8 with nothing seen: every plan follows the nominal, ψ reaches it without
    overshoot and stays."""
    psis, _, rates, plans = run(lambda t: None, 2.5, psi_start=0.8)
    assert all(p.follow_nominal and not p.protective_stop for p in plans)
    assert abs(psis[-1] - PSI0) < 1e-9 and rates[-1] == 0.0
    assert np.all(psis >= PSI0 - 1e-12) and np.all(np.diff(psis) <= 1e-12)


def test_a_target_moved_in_closer_than_psi_can_stop_is_overshot_at_the_acceleration_bound():
    """ψ at 0.6 rad/s towards a far target; the next plan's target lies 2 mrad ahead, closer
    than ψ stops at the acceleration bound (4.5 mrad). ψ does not stop dead on it (a jerk the
    servos turn into flange error): its rate changes by at most about a·dt a tick, it passes
    the target and comes back to rest on it."""
    clear = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, ObstaclePoints.none(), LATENCY, PARAMS)
    assert min(clear.cell_rate_rad_s) > 0.6
    near = clear._replace(follow_nominal=False, psi_target_rad=PSI0 + 0.002)
    state, psis, rates = TrackState(PSI0, 0.6), [], [0.6]
    for _ in range(300):
        state = track_step(near, state, DT, PARAMS).state
        psis.append(state.psi_rad)
        rates.append(state.rate_rad_s)
    assert np.max(np.abs(np.diff(rates))) <= 2.0 * PARAMS.max_acceleration_rad_s2 * DT + 1e-12
    assert max(psis) > PSI0 + 0.002 + 0.002
    assert psis[-1] == PSI0 + 0.002 and rates[-1] == 0.0


def test_the_tick_may_brake_into_the_interval_margin_where_the_interval_cuts_the_cells():
    """The cells stop interval_margin_rad inside the feasible interval (at most a cell more
    inside, the grid's). The tick's range goes on to halfway into that margin, so a ψ still
    moving when the pose brings the cut in brakes there instead of jumping back onto the last
    cell; where the window cuts the cells, the range ends at the last cell."""
    margin = PARAMS.interval_margin_rad
    plan = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, [(-0.3, 0.3)], ObstaclePoints.none(), LATENCY, PARAMS)
    cells = (plan.i0 + np.array([0, len(plan.cell_rate_rad_s) - 1])) * plan.grid_step_rad
    assert plan.range_lo_rad == pytest.approx(-0.3 + margin / 2) and plan.range_hi_rad == pytest.approx(0.3 - margin / 2)
    assert plan.range_lo_rad < -0.3 + margin <= cells[0] and cells[1] <= 0.3 - margin < plan.range_hi_rad
    narrow = dataclasses.replace(PARAMS, window_rad=0.2)
    windowed = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, [(-0.3, 0.3)], ObstaclePoints.none(), LATENCY, narrow)
    cells = (windowed.i0 + np.array([0, len(windowed.cell_rate_rad_s) - 1])) * windowed.grid_step_rad
    assert (windowed.range_lo_rad, windowed.range_hi_rad) == pytest.approx(tuple(cells))
    # ψ at 0.6 rad/s, 2 mrad short of the last cell, where the cut has just come in a cell:
    # braked at the bound, it stays within the range, its rate never jumps.
    moved_in = plan._replace(follow_nominal=False, psi_target_rad=cells[1] - plan.grid_step_rad,
                             range_hi_rad=plan.range_hi_rad - plan.grid_step_rad)
    state, rates = TrackState(float(cells[1]) - 0.002, 0.6), [0.6]
    for _ in range(100):
        state = track_step(moved_in, state, DT, PARAMS).state
        rates.append(state.rate_rad_s)
        assert state.psi_rad <= moved_in.range_hi_rad + 1e-12
    assert np.max(np.abs(np.diff(rates))) <= 2.0 * PARAMS.max_acceleration_rad_s2 * DT + 1e-12


def test_obstacle_nowhere_near_keeps_nominal():
    """A point 1.2 m from every link, beyond what it could close at the anticipated speed in
    the latency and the reserves: ψ stays at the nominal."""
    point = point_beside("E1", 0.0, 0.5, 1.2)
    reach = PARAMS.d_st + PARAMS.comfort_margin_m + PARAMS.anticipated_speed_m_s * (
        LATENCY + PARAMS.stopping_time_s + PARAMS.escape_reserve_s)
    assert min_clearance(PSI0, point)[0] > reach
    psis, _, _, plans = run(lambda t: point, 0.3)
    assert np.all(psis == PSI0) and all(p.follow_nominal for p in plans)


@settings(max_examples=8, deadline=None)
@given(
    link=st.sampled_from(("S3", "E1", "E2")),
    along=st.floats(0.0, 1.0),
    around=st.floats(-math.pi, math.pi),
    gap=st.floats(0.02, 0.1),
)
def test_tick_commands_within_joint_speed_limits(link, along, around, gap):
    """A point appears beside a link (from nothing, at once), stays 1 s, then goes: ψ steers
    away and back with every joint's change between consecutive commands within v_max·T_r,
    ψ's rate within the plan's bound and its acceleration bounded; the clearance rises to what
    the plans target."""
    point = point_beside(link, along, around, gap)
    psis, qs, rates, plans = run(lambda t: point if 0.05 <= t < 1.05 else None, 2.2)
    steps = np.abs(np.diff(np.vstack([Q0, qs]), axis=0))
    assert np.all(steps <= V_MAX * DT * (1 + 1e-9)), np.max(steps / (V_MAX * DT))
    previous = np.concatenate([[0.0], rates[:-1]])
    accel = np.abs(rates - previous) / DT
    speeding_up = np.abs(rates) > np.abs(previous)  # a slow-down may be forced by the rate bound or a landing
    assert np.all(accel[speeding_up] <= PARAMS.max_acceleration_rad_s2 * (1 + 1e-9))
    held = plans[round(1.0 / DT) // CAMERA_EVERY]  # a plan made while the point is there, late on
    c_end = min_clearance(psis[round(1.04 / DT)], point)[0]
    assert c_end >= min(min_clearance(PSI0, point)[0], held.clearance_target_m) - 0.01
    assert abs(psis[-1] - PSI0) < 1e-6  # back at the nominal once the point has gone


def test_noisy_static_obstacle_does_not_dither():
    """A point beside the elbow seen with 3 mm of noise each frame: after it settles the target
    keeps one value (hysteresis), and ψ settles."""
    rng = np.random.default_rng(1)
    point = point_beside("E1", 0.0, 0.4, 0.06)
    noise = rng.normal(0.0, 0.003, (200, 3))
    psis, _, _, plans = run(lambda t: point + noise[round(t / DT) // CAMERA_EVERY], 4.0)
    targets = [round(p.psi_target_rad, 9) for p in plans[len(plans) // 2:]]
    assert len(set(targets)) == 1, sorted(set(targets))
    assert np.ptp(psis[len(psis) // 2:]) < 1e-9


def test_stand_off_grows_with_approach_speed_and_latency():
    """Speed and separation: a point 0.3 m from the elbow is clear when it stands still (on
    the velocity estimate alone) and threatens when it comes at 1.5 m/s; its margin falls by
    v·Δlatency."""
    p_a, _, r, e1, _ = capsule_frame("E1")
    point = p_a + (r + 0.30) * e1
    towards = -1.5 * e1
    still = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, ObstaclePoints.of(point), LATENCY, STILL)
    assert still.follow_nominal and not still.protective_stop
    margins = []
    for latency in (0.02, 0.06):
        plan = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, ObstaclePoints.of(point, v_W=towards),
                              latency, PARAMS)
        assert not plan.follow_nominal
        margins.append(plan.margin_current_m)
    assert margins[0] - margins[1] == pytest.approx(1.5 * 0.04, abs=1e-9)
    assert margins[0] == pytest.approx(0.30 - PARAMS.d_st - 1.5 * (0.02 + PARAMS.stopping_time_s), abs=1e-9)
    away = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, ObstaclePoints.of(point, v_W=-towards),
                          LATENCY, STILL)
    assert away.follow_nominal  # a point going away asks for no more than d_st


def test_far_side_of_an_obstacle_is_not_reached_through_it():
    """Points on both sides of the elbow's circle, the one on ψ's positive side touching-close:
    the target never lies beyond a cell where a link would touch."""
    plus = point_beside("E1", 0.0, 0.0, 0.0)
    psi = np.linspace(-1.5, 1.5, 61)
    clear_plus = min_clearance(psi, plus)
    plan = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, ObstaclePoints.of(plus), LATENCY, PARAMS)
    between = np.linspace(PSI0, plan.psi_target_rad, 50)[1:]
    assert np.all(min_clearance(between, plus) > -0.01)
    assert np.nanmax(clear_plus) > 0.1 and plan.clearance_target_m > 0.1


def test_threat_too_fast_to_escape_stops_yet_steers_away():
    """A point 8 cm from the elbow coming at 1 m/s: no ψ keeps d_req in time (protective stop),
    and the target still gives more clearance than ψ0 (the arm escapes while the task pauses)."""
    p_a, _, r, e1, _ = capsule_frame("E1")
    point = p_a + (r + 0.08) * e1
    plan = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, ObstaclePoints.of(point, v_W=-1.0 * e1),
                          LATENCY, PARAMS)
    assert plan.protective_stop and plan.threatened_role == "elbow"
    assert min_clearance(plan.psi_target_rad, point)[0] > min_clearance(PSI0, point)[0] + 0.02


def test_an_escape_keeps_going_the_way_it_started():
    """A point coming at the elbow square to its circle: either way out is about as good, and
    no cell is comfortable. Whichever way the last target lay, ψ keeps going that way."""
    obstacles = ObstaclePoints.of(CIRCLE.p_elbow + 0.19 * OUTWARD, v_W=-0.5 * OUTWARD)
    first = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, obstacles, LATENCY, PARAMS)
    assert not first.follow_nominal and first.psi_target_rad != PSI0
    for side in (1.0, -1.0):
        previous = first._replace(psi_target_rad=PSI0 + side * abs(first.psi_target_rad - PSI0))
        plan = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, obstacles, LATENCY, PARAMS, previous=previous)
        assert np.sign(plan.psi_target_rad - PSI0) == side
        assert min_clearance(plan.psi_target_rad, obstacles.p_W)[0] > min_clearance(PSI0, obstacles.p_W)[0] + 0.02


def test_an_arm_that_cannot_get_away_is_at_rest_when_the_obstacle_arrives():
    """A point coming at the elbow at 1.2 m/s from 25 cm, square to its circle: ψ escapes, too
    slowly, then brakes once the point would arrive before the next plan; at contact ψ is at
    rest. Without rest_before_contact the arm is still moving then."""
    start = CIRCLE.p_elbow + (0.07 + 0.25) * OUTWARD
    velocity = -1.2 * OUTWARD
    for rest in (True, False):
        params = WholeArmParams(rest_before_contact=rest)
        psis, _, rates, plans = run(lambda t: start + t * velocity, 0.35, params=params, velocity_at=lambda t: velocity)
        clearance = np.array([min_clearance(psi, start + k * DT * velocity)[0] for k, psi in enumerate(psis)])
        contact = int(np.flatnonzero(clearance <= 0.0)[0])
        assert np.ptp(psis[:contact]) > 0.05  # it did try to get away
        if rest:
            assert rates[contact] == 0.0 and any(plan.brake and plan.protective_stop for plan in plans)
        else:
            assert abs(rates[contact]) > 0.1 and not any(plan.brake for plan in plans)


def test_a_slow_obstacle_is_outrun_not_waited_for():
    """A point 5 mm from the elbow coming along its circle's tangent at 0.1 m/s: within the
    brake's reach of a still arm (0.1 m/s × 55 ms), but ψ's escape opens the gap faster than
    the point closes it, so the law never brakes and the arm keeps clear."""
    start, velocity = CIRCLE.p_elbow + (0.07 + 0.005) * TANGENT, -0.1 * TANGENT
    psis, _, _, plans = run(lambda t: start + t * velocity, 0.5, velocity_at=lambda t: velocity)
    assert not any(plan.brake for plan in plans)
    assert min(min_clearance(psi, start + k * DT * velocity)[0] for k, psi in enumerate(psis)) > 0.0


def test_a_point_already_inside_the_arm_does_not_brake_the_escape():
    """A ball overlapping the elbow by 2 cm and still closing (the occluded space behind a
    hand, swept into the arm): ψ can take the elbow out of it, so no brake, ψ goes on getting
    away."""
    p_a, _, r, e1, _ = capsule_frame("E1")
    closing = ObstaclePoints.of(p_a + (r - 0.02) * e1, v_W=-0.5 * e1)
    plan = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, closing, LATENCY, PARAMS)
    assert not plan.brake and plan.psi_target_rad != PSI0
    near = ObstaclePoints.of(p_a + (r + 0.01) * e1, v_W=-0.5 * e1)  # 1 cm out, at 0.5 m/s: brakes
    assert plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, near, LATENCY, PARAMS).brake


def test_an_arm_caught_within_contact_at_every_arm_angle_brakes_and_stays_braked():
    """Balls 2 cm inside the elbow at every arm angle ψ can reach, all closing on its circle (a
    hand pressed on it whichever way ψ goes): no escape takes the elbow out of contact, so ψ
    brakes rather than sweep the elbow along the hand. A brake holds while a ball within
    contact gains, even once the target clears; without one a point inside that the target
    clears does not brake."""
    radius = capsule_frame("E1")[2]
    psi = np.linspace(-math.pi, math.pi, 721)
    radial = CIRCLE.p_elbow - CIRCLE.centre
    ring = CIRCLE.centre + np.cos(psi)[:, None] * radial + np.sin(psi)[:, None] * CIRCLE.tangent
    out = (ring - CIRCLE.centre) / np.linalg.norm(ring - CIRCLE.centre, axis=1, keepdims=True)
    pressed = ObstaclePoints.of(ring + (radius - 0.02) * out, v_W=-0.5 * out)
    plan = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, pressed, LATENCY, PARAMS)
    assert plan.brake and plan.protective_stop and plan.clearance_target_m <= 0.0
    p_a, _, r, e1, _ = capsule_frame("E1")
    inside = ObstaclePoints.of(p_a + (r - 0.02) * e1, v_W=-0.5 * e1)
    free = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, inside, LATENCY, PARAMS)
    assert not free.brake and free.clearance_target_m > 0.0
    held = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, inside, LATENCY, PARAMS, previous=plan)
    assert held.brake and held.protective_stop
    still = ObstaclePoints.of(inside.p_W)  # no longer gaining: released
    assert not plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, still, LATENCY, STILL, previous=plan).brake


def test_a_least_approach_speed_makes_a_still_point_count_as_coming():
    """min_approach_speed_m_s: a still point (no velocity known) is planned as if it came at
    that speed: the required clearance grows by it, and step 6 sees it closing (a still
    point once crashed the plan there)."""
    still = ObstaclePoints.of(point_beside("E1", 0.0, 0.0, 0.30))
    plain = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, still, LATENCY, STILL)
    coming = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, still, LATENCY,
                            WholeArmParams(min_approach_speed_m_s=0.5))
    assert coming.margin_current_m == pytest.approx(plain.margin_current_m - 0.5 * (LATENCY + PARAMS.stopping_time_s))
    default = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, still, LATENCY, PARAMS)
    assert PARAMS.min_approach_speed_m_s > 0.0 and default.margin_current_m == pytest.approx(
        plain.margin_current_m - PARAMS.min_approach_speed_m_s * (LATENCY + PARAMS.stopping_time_s))
    near = ObstaclePoints.of(point_beside("E1", 0.0, 0.0, 0.01))
    assert plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, near, LATENCY,
                          WholeArmParams(min_approach_speed_m_s=0.5)).brake


def test_a_still_point_turns_the_arm_away_before_it_sets_off():
    """A still point 35 cm beside the elbow, comfortably clear at the least approach speed but
    not were it to set off at the anticipated speed: ψ turns the elbow away from it without
    stopping the task (without anticipation, or were it a table's, ψ stays at the nominal),
    and the head start keeps more clearance when it then comes at 1.5 m/s."""
    p_a, _, r, _, _ = capsule_frame("E1")
    start = p_a + (r + 0.35) * TANGENT
    plain = WholeArmParams(anticipated_speed_m_s=0.0)
    psis, _, _, plans = run(lambda t: start, 1.0, params=plain)
    assert np.all(psis == PSI0) and all(p.follow_nominal for p in plans)
    table = ObstaclePoints.of(start, movable=False)  # static structure sets off at no speed
    assert plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, table, LATENCY, PARAMS).follow_nominal
    psis, _, _, plans = run(lambda t: start, 1.0)
    assert not any(p.protective_stop for p in plans) and not plans[-1].follow_nominal
    assert min_clearance(psis[-1], start)[0] > min_clearance(PSI0, start)[0] + 0.1

    def coming(t):  # still until 1 s, then at the elbow at 1.5 m/s, held 3 cm from it
        return p_a + (r + max(0.03, 0.35 - 1.5 * max(0.0, t - 1.0))) * TANGENT

    def velocity(t):
        return -1.5 * TANGENT if 1.0 <= t and 0.35 - 1.5 * (t - 1.0) > 0.03 else np.zeros(3)

    closest = {}
    for name, params in (("plain", plain), ("anticipated", PARAMS)):
        psis, _, _, _ = run(coming, 1.6, params=params, velocity_at=velocity)
        times = np.arange(len(psis)) * DT
        closest[name] = min(min_clearance(psis[k], coming(times[k]))[0] for k in range(0, len(psis), 10))
    assert closest["anticipated"] > closest["plain"] + 0.05, closest


def test_static_structure_near_a_link_neither_steers_nor_pins_psi_but_counts_for_the_stop():
    """A table's ball (movable False) 10 cm from the elbow, inside d_st but beyond the stop
    distance: ψ stays at the nominal, where a hand's ball there sends it away; the margin (the
    protective stop's) is the same for both. With a still hand 35 cm off on the other side,
    the table does not hold ψ where it is farthest from the table: ψ turns away from the hand
    and keeps the stop distance (and the comfort margin) from the table."""
    p_a, _, r, _, _ = capsule_frame("E1")
    at_table = p_a + (r + 0.10) * OUTWARD
    table = ObstaclePoints.of(at_table, movable=False)
    hand_there = ObstaclePoints.of(at_table)
    static = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, table, LATENCY, PARAMS)
    movable = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, hand_there, LATENCY, PARAMS)
    assert static.follow_nominal and not movable.follow_nominal
    assert static.margin_current_m == pytest.approx(movable.margin_current_m, abs=1e-12)
    assert static.margin_current_m < 0.0
    hand = p_a + (r + 0.35) * TANGENT
    both = ObstaclePoints(np.vstack([table.p_W, [hand]]), np.zeros(2), np.zeros((2, 3)), np.array([False, True]))
    plan = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, both, LATENCY, PARAMS)
    assert min_clearance(plan.psi_target_rad, hand)[0] > min_clearance(PSI0, hand)[0] + 0.05
    assert min_clearance(plan.psi_target_rad, at_table)[0] >= PARAMS.stop_distance_m + PARAMS.comfort_margin_m


KNOB_VALUES = {
    "d_st": 0.3, "contact_margin_m": 0.02, "stopping_time_s": 0.0, "stop_distance_m": 0.0,
    "min_approach_speed_m_s": 0.3, "comfort_margin_m": 0.0, "hysteresis_m": 0.0, "hysteresis_rad": 0.0,
    "futile_margin_m": 0.0, "escape_hysteresis_m": 0.0, "grid_step_rad": math.radians(5.0), "window_rad": 0.3,
    "rate_fraction": 1.0, "max_rate_rad_s": 0.1, "max_acceleration_rad_s2": 1.0, "interval_margin_rad": 0.0,
    "memory_s": 0.0, "anticipated_speed_m_s": 0.0, "escape_reserve_s": 0.0, "rest_before_contact": False,
    "caught_fall_m": 0.0, "caught_hold_s": 0.0, "go_on_horizon_s": 0.0, "go_on_gain_m": 0.0,
}
"""A value other than the default for every WholeArmParams field (a limit where it has one)."""


@pytest.mark.parametrize("knob", sorted(KNOB_VALUES))
def test_every_knob_away_from_its_default_plans_and_tracks(knob):
    """Each field at another value, against nothing, a still point, one inside the forearm and
    one coming, the task's course ahead known: two plans (the second with the first as
    previous) and a tick, without error."""
    assert set(KNOB_VALUES) == {field.name for field in dataclasses.fields(WholeArmParams)}
    params = WholeArmParams(**{knob: KNOB_VALUES[knob], **({"stop_distance_m": 0.05} if knob == "contact_margin_m" else {})})
    for points in (ObstaclePoints.none(), ObstaclePoints.of(point_beside("E1", 0.0, 0.0, 0.05)),
                   ObstaclePoints.of(point_beside("E2", 0.5, 0.0, -0.03), 0.05),
                   ObstaclePoints.of(point_beside("E1", 0.0, 0.0, 0.05), 0.03, np.array([0.0, 0.0, -1.0]))):
        ahead = straight_course(X_WE, [0.0, 1.0, 0.0], 0.1, params)
        plan = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, points, LATENCY, params, poses_ahead=ahead)
        again = plan_arm_angle(PA10, CONFIG, X_WE, PSI0 + 0.1, PSI0, INTERVALS, points, LATENCY, params,
                               previous=plan, now_s=0.02, poses_ahead=ahead)
        step = track_step(again, TrackState(PSI0 + 0.1, 0.0), 1e-3, params, PSI0)
        assert math.isfinite(step.state.psi_rad) and math.isfinite(again.psi_target_rad)


def test_an_arm_caught_within_a_still_obstacle_stays_where_it_is():
    """A still ball 10 cm deep in the upper arm at its shoulder end (or in the forearm at its
    wrist end), where no arm angle takes the link out of it: ψ holds, not braked, rather than
    sweep the link along it (the law before this swept the upper arm 1.5 rad); where some arm
    angle takes it out, ψ goes there. By default the ball counts as coming at the least approach
    speed, and ψ first brakes where it is instead (until the overlap has stood caught_hold_s)."""
    for link, along in (("S3", 0.0), ("E2", 1.0)):
        p_a, p_b, r, e1, _ = capsule_frame(link)
        centre = p_a + along * (p_b - p_a) + (r + 0.08 - 0.10) * e1
        ball = ObstaclePoints.of(centre, 0.08)
        plan = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, ball, LATENCY, STILL)
        assert plan.psi_target_rad == PSI0 and not plan.follow_nominal and not plan.brake
        assert plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, ball, LATENCY, PARAMS).brake
        assert plan.clearance_current_m < 0.0 and plan.clearance_target_m == plan.clearance_current_m
        shallow = ObstaclePoints.of(p_a + 0.5 * (p_b - p_a) + (r + 0.08 - 0.03) * e1, 0.08)
        assert abs(plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, shallow, LATENCY,
                                  PARAMS).psi_target_rad - PSI0) > 0.5


def test_a_caught_brake_holds_while_the_clearance_falls_and_releases_once_it_stands_still():
    """The hand pressed on the elbow at every arm angle, its tracked velocity closing: braked at
    0 s and still at 0.1 s; at 0.3 s, the clearance no lower than at 0 s (a shadow standing over
    the arm, the velocity the tracker's noise), released, and braked again once it falls by
    caught_fall_m. On the velocity estimate alone (by default the points just outside the elbow
    would count as coming at the least approach speed, and brake it)."""
    radius = capsule_frame("E1")[2]
    psi = np.linspace(-math.pi, math.pi, 721)
    radial = CIRCLE.p_elbow - CIRCLE.centre
    ring = CIRCLE.centre + np.cos(psi)[:, None] * radial + np.sin(psi)[:, None] * CIRCLE.tangent
    out = (ring - CIRCLE.centre) / np.linalg.norm(ring - CIRCLE.centre, axis=1, keepdims=True)

    def pressed(depth):
        return ObstaclePoints.of(ring + (radius - depth) * out, v_W=-0.05 * out)

    def plan(depth, now_s, previous):
        return plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, pressed(depth), LATENCY, STILL,
                              previous=previous, now_s=now_s)

    first = plan(0.02, 0.0, None)
    assert first.brake and first.caught_low_at_s == 0.0 and first.caught_low_m == pytest.approx(-0.02, abs=1e-6)
    held = plan(0.02, 0.1, first)
    assert held.brake
    released = plan(0.025, 0.3, held)  # 5 mm deeper: within caught_fall_m, standing still
    assert STILL.caught_hold_s < 0.3 and not released.brake and released.caught_low_at_s == 0.0
    again = plan(0.02 + STILL.caught_fall_m + 0.005, 0.35, released)
    assert again.brake and again.caught_low_at_s == 0.35
    clear = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, ObstaclePoints.none(), LATENCY, STILL,
                           previous=again, now_s=0.4)
    assert clear.caught_low_m == math.inf


def test_an_arm_within_a_standing_overlap_is_released_to_escape_after_the_hold():
    """A still ball 2 cm inside the elbow (the shadow of a box cast over the arm from the first
    frame) and a still point 5 mm from the forearm's wrist end, which by default counts as
    coming at the least approach speed, faster than ψ opens that gap: braked at 0 s and 0.1 s;
    from caught_hold_s on, the clearance at ψ_c not having fallen, released, ψ heading for a
    cell clear of the elbow's ball (braked, the arm would wait there for the box to come). Had
    the point been measured coming, the brake would hold."""
    p_a, _, r, e1, _ = capsule_frame("E1")
    e1_forearm = capsule_frame("E2")[3]
    near_wrist = point_beside("E2", 1.0, 0.0, 0.005)
    for coming in (0.0, 0.5):
        points = ObstaclePoints.of(np.array([p_a + (r - 0.02) * e1, near_wrist]),
                                   v_W=np.array([np.zeros(3), -coming * e1_forearm]))
        previous = None
        for now_s in (0.0, 0.1, PARAMS.caught_hold_s):
            plan = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, points, LATENCY, PARAMS,
                                  previous=previous, now_s=now_s)
            assert plan.brake == (coming > 0.0 or now_s < PARAMS.caught_hold_s) and plan.protective_stop
            assert plan.clearance_current_m < 0.0 < plan.clearance_target_m and plan.psi_target_rad != PSI0
            previous = plan
    alone = ObstaclePoints.of(near_wrist)  # the arm out of contact: the point brakes it
    assert plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, alone, LATENCY, PARAMS,
                          previous=previous, now_s=0.3).brake


def test_the_escape_reserve_sets_psi_off_while_a_fast_obstacle_is_still_far():
    """A point 0.45 m from the elbow coming at it at 1 m/s: the nominal keeps its stand-off for
    the latency and T_stop (0.45 - 0.15 - 1·0.14 m), but not with ψ's escape reserve too, so ψ
    sets off; the reserve decides no protective stop (the margin stays T_stop's)."""
    p_a, _, r, e1, _ = capsule_frame("E1")
    coming = ObstaclePoints.of(p_a + (r + 0.45) * e1, v_W=-1.0 * e1)
    without = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, coming, LATENCY,
                             WholeArmParams(escape_reserve_s=0.0))
    assert without.follow_nominal
    plan = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, coming, LATENCY, PARAMS)
    assert PARAMS.escape_reserve_s > 0.0 and not plan.follow_nominal and plan.psi_target_rad != PSI0
    assert not plan.protective_stop
    assert plan.margin_current_m == pytest.approx(without.margin_current_m, abs=1e-12)
    assert plan.margin_current_m == pytest.approx(0.45 - PARAMS.d_st - 1.0 * (LATENCY + PARAMS.stopping_time_s), abs=1e-9)


def test_the_task_joint_rates_are_the_poses_ik_differenced():
    """A flange moving 1 cm along x in 20 ms: the joints' rates at a fixed ψ are the IK's change
    over the time; no time, or a pose out of reach, gives none."""
    moved = X_WE.copy()
    moved[0, 3] += 0.01
    rates = task_joint_rates(PA10, CONFIG, X_WE, moved, PSI0, 0.02)
    expected = (solve_ik(PA10, moved, PSI0, CONFIG) - Q0) / 0.02
    np.testing.assert_allclose(rates, expected, atol=1e-9)
    assert np.abs(rates).max() > 0.1
    assert task_joint_rates(PA10, CONFIG, X_WE, moved, PSI0, 0.0) is None
    far = X_WE.copy()
    far[:3, 3] = [3.0, 0.0, 0.3]
    assert task_joint_rates(PA10, CONFIG, X_WE, far, PSI0, 0.02) is None


def test_psi_leaves_the_moving_flange_its_share_of_each_joint_speed():
    """With the task moving S1 at 0.5 rad/s, ψ's share of S1 is rate_fraction·1 - 0.5 rad/s
    (never below 0), and on every edge of the plan's rate table ψ's rate times each joint's
    change per rad of ψ stays within that joint's share."""
    task = np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    budget = speed_budget(PA10, PARAMS.rate_fraction, task)
    np.testing.assert_allclose(budget, PARAMS.rate_fraction * V_MAX - np.abs(task))
    assert speed_budget(PA10, 0.8, np.full(7, 10.0)).tolist() == [0.0] * 7
    np.testing.assert_allclose(speed_budget(PA10, 0.8, None), 0.8 * V_MAX)
    near = ObstaclePoints.of(point_beside("E1", 0.0, 0.3, 0.05))
    still = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, near, LATENCY, PARAMS)
    moving = plan_arm_angle(PA10, CONFIG, X_WE, PSI0, PSI0, INTERVALS, near, LATENCY, PARAMS, task_rates=task)
    rates = np.array(moving.cell_rate_rad_s)
    assert np.all(rates <= np.array(still.cell_rate_rad_s) + 1e-12) and rates.max() < max(still.cell_rate_rad_s)
    psi = (moving.i0 + np.arange(len(rates))) * moving.grid_step_rad
    q, ok = solve_ik_batch(PA10, X_WE, psi, CONFIG)
    per_rad = np.abs(np.diff(q, axis=0)) / moving.grid_step_rad  # (edges, 7)
    edge_rate = np.minimum(rates[:-1], rates[1:])
    assert np.all(edge_rate[:, None] * per_rad <= budget * (1 + 1e-9))
