"""The numpy kinematics alone: FK, arm angle, Shimizu IK and its feasible arm angles."""

import math

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from drake_srs.kinematics import (
    ALL_CONFIGS,
    PA10,
    Config,
    SrsArm,
    arm_angle,
    config_of,
    elbow_position,
    feasible_arm_angles,
    feasible_arm_angles_batch,
    forward_kinematics,
    in_intervals,
    pose_coefficients,
    rotation_error,
    shoulder_position,
    solve_ik,
    solve_ik_batch,
    wrist_position,
)
from drake_srs.kinematics.fk import link_poses
from drake_srs.kinematics.ik import SINGULAR_SIN, _joint_values
from drake_srs.kinematics.intervals import INTERVAL_TOLERANCE
from drake_srs.kinematics.pose import LIMIT_TOLERANCE, one_pose_coefficients

GRID = np.linspace(-np.pi, np.pi, 3600, endpoint=False)
STEP = GRID[1] - GRID[0]

# Examples hypothesis found, kept as explicit examples. The first three: a shoulder joint at its
# limit with the elbow all but straight, so that the joint hardly moves with ψ and stays between
# INTERVAL_TOLERANCE and LIMIT_TOLERANCE beyond its limit over a wide arc of arm angles (see
# drake_srs/kinematics/intervals.py); the first, on Config(-1, 1, 1), is issue 9's. The last:
# the arm all but stretched along the S1 axis, so that |sin θ2| stays below SINGULAR_SIN over an
# arc of 0.02 rad.
S1_AT_LIMIT_WRIST_SINGULAR = np.array([3.0892327760299634, -0.5, 1.5625, 0.001953125, 0, 0, 0])
S2_AT_LIMIT = np.array([0.0, 1.6406094968746698, 0.0, 0.0078125, 0.0, 0.0, 0.0])
S1_AT_LIMIT_STRETCHED = np.array([3.089232776029963, -0.25, 0.0, 0.0, 0.0, 0.0, 0.0])
ALONG_THE_S1_AXIS = np.array([0.0, 0.0, 1.625, 1e-05, 0.0, 0.0, 0.0])
ROUNDING = 1e-8
"""rad: how far the joints of solve_ik_batch may differ from those of the interval analysis
(their arithmetic differs; near a singular arm angle by up to ~1e-16 / SINGULAR_SIN)."""


def joint_positions(margin_from_singular=0.0):
    """q within the PA-10's limits; θ2, θ4, θ6 at least `margin_from_singular` from zero."""

    def joint(k):
        lo, hi = PA10.q_lower[k], PA10.q_upper[k]
        values = st.floats(lo, hi, allow_nan=False)
        if k in (1, 3, 5) and margin_from_singular > 0:
            values = values.filter(lambda v: abs(v) >= margin_from_singular)
        return values

    return st.tuples(*(joint(k) for k in range(7))).map(np.array)


def wrapped(angle):
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def assert_same_pose(X, Y, tol=1e-9):
    np.testing.assert_allclose(X[:3, 3], Y[:3, 3], atol=tol, rtol=0)
    assert rotation_angle(X[:3, :3].T @ Y[:3, :3]) <= tol


def rotation_angle(R):
    """The angle of rotation R, accurate near zero (acos of the trace is not)."""
    skew = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return math.atan2(np.linalg.norm(skew) / 2, (np.trace(R) - 1) / 2)


def random_q(rng, n=None):
    return rng.uniform(PA10.lower, PA10.upper, None if n is None else (n, 7))


# --- forward kinematics -------------------------------------------------------------------


def test_zero_pose_points_straight_up():
    q = np.zeros(7)
    X = forward_kinematics(PA10, q)
    np.testing.assert_allclose(X[:3, :3], np.eye(3))
    np.testing.assert_allclose(X[:3, 3], [0, 0, 0.317 + 0.450 + 0.480 + 0.070])
    np.testing.assert_allclose(elbow_position(PA10, q), [0, 0, 0.317 + 0.450])
    np.testing.assert_allclose(wrist_position(PA10, q), [0, 0, 0.317 + 0.450 + 0.480])


def test_fk_matches_the_dh_table():
    """The product-of-rotations FK equals the standard DH chain of pa10.md."""
    alpha = [-np.pi / 2, np.pi / 2, -np.pi / 2, np.pi / 2, -np.pi / 2, np.pi / 2, 0]
    d = [PA10.d_bs, 0, PA10.d_se, 0, PA10.d_ew, 0, PA10.d_wf]
    rng = np.random.default_rng(0)
    for q in random_q(rng, 50):
        T = np.eye(4)
        for theta, a, di in zip(q, alpha, d):
            ct, st_, ca, sa = np.cos(theta), np.sin(theta), np.cos(a), np.sin(a)
            T = T @ np.array([[ct, -st_ * ca, st_ * sa, 0], [st_, ct * ca, -ct * sa, 0], [0, sa, ca, di], [0, 0, 0, 1]])
        np.testing.assert_allclose(forward_kinematics(PA10, q), T, atol=1e-12)


def test_rotation_error_is_the_angle_between_rotations():
    rng = np.random.default_rng(5)
    for q in random_q(rng, 20):
        R = forward_kinematics(PA10, q)[:3, :3]
        angle = rng.uniform(1e-9, 3.0)
        turn = forward_kinematics(PA10, np.array([angle, 0, 0, 0, 0, 0, 0]))[:3, :3]  # Rz(angle)
        assert rotation_error(R, R @ turn) == pytest.approx(angle, rel=1e-9, abs=1e-15)


def test_fk_is_batched():
    q = random_q(np.random.default_rng(1), 12).reshape(3, 4, 7)
    X = forward_kinematics(PA10, q)
    assert X.shape == (3, 4, 4, 4)
    np.testing.assert_allclose(X[2, 1], forward_kinematics(PA10, q[2, 1]))


# --- round trip ---------------------------------------------------------------------------


@settings(max_examples=300, deadline=None)
@given(joint_positions(margin_from_singular=0.05))
def test_round_trip_returns_q(q):
    X = forward_kinematics(PA10, q)
    psi, config = arm_angle(PA10, q), config_of(q)
    near = solve_ik(PA10, X, psi, config, q_near=q)
    assert near is not None
    np.testing.assert_allclose(near, q, atol=1e-8, rtol=0)
    # Without q_near, joints whose range exceeds ±π may come back a turn away.
    plain = solve_ik(PA10, X, psi, config)
    np.testing.assert_allclose(wrapped(plain - q), 0, atol=1e-8)
    assert_same_pose(forward_kinematics(PA10, plain), X)


def test_max_step_refuses_a_solution_that_jumps_from_q_near():
    q = np.array([0.3, 0.7, -0.4, 1.2, 0.5, -0.8, 0.2])
    X, psi, config = forward_kinematics(PA10, q), arm_angle(PA10, q), config_of(q)
    moved = solve_ik(PA10, X, psi + 0.2, config, q_near=q)
    jump = np.max(np.abs(moved - q))
    np.testing.assert_array_equal(solve_ik(PA10, X, psi + 0.2, config, q_near=q, max_step=1.01 * jump), moved)
    assert solve_ik(PA10, X, psi + 0.2, config, q_near=q, max_step=0.99 * jump) is None


@settings(max_examples=200, deadline=None)
@given(joint_positions())
@example(S1_AT_LIMIT_WRIST_SINGULAR)
@example(S2_AT_LIMIT)
@example(S1_AT_LIMIT_STRETCHED)
@example(ALONG_THE_S1_AXIS)
def test_one_configuration_fk_and_arm_angle_equal_the_vectorised_ones(q):
    """forward_kinematics, link_poses and arm_angle of one q run on floats; they must equal the
    numpy paths."""
    np.testing.assert_array_equal(forward_kinematics(PA10, q), link_poses(PA10, q)[8])  # one float chain
    np.testing.assert_allclose(link_poses(PA10, q), link_poses(PA10, q[None])[0], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(forward_kinematics(PA10, q[None])[0], link_poses(PA10, q[None])[0, 8])
    assert abs(wrapped(arm_angle(PA10, q) - arm_angle(PA10, q[None])[0])) < 1e-14


def near_singular(q, distance=1e-6):
    return min(abs(math.sin(q[1])), abs(q[3]), abs(math.sin(q[5]))) < distance


@settings(max_examples=300, deadline=None)
@given(joint_positions())
@example(S1_AT_LIMIT_WRIST_SINGULAR)
@example(S2_AT_LIMIT)
@example(S1_AT_LIMIT_STRETCHED)
@example(ALONG_THE_S1_AXIS)
def test_every_solution_reaches_the_pose_within_limits(q):
    """Even at and near the singular configurations (θ2, θ4 or θ6 near 0). Within SINGULAR_SIN
    of the shoulder or wrist singularity the pair (θ1, θ3) or (θ5, θ7) is split evenly, which
    meets the pose to π·SINGULAR_SIN; elsewhere to 1e-9."""
    X = forward_kinematics(PA10, q)
    result = solve_ik(PA10, X, arm_angle(PA10, q), config_of(q))
    assert result is not None
    assert np.all(result >= PA10.lower - LIMIT_TOLERANCE) and np.all(result <= PA10.upper + LIMIT_TOLERANCE)
    assert_same_pose(forward_kinematics(PA10, result), X, tol=np.pi * SINGULAR_SIN if near_singular(q) else 1e-9)


def test_home_pose_straight_up():
    """q = 0 is singular three times over: stretched, wrist on the S1 axis, θ2 = θ6 = 0."""
    X = forward_kinematics(PA10, np.zeros(7))
    assert arm_angle(PA10, np.zeros(7)) == 0.0
    np.testing.assert_allclose(solve_ik(PA10, X, 0.0), np.zeros(7), atol=1e-7)
    intervals = feasible_arm_angles(PA10, X)
    assert in_intervals(intervals, 0.0)


def test_batched_round_trip():
    rng = np.random.default_rng(2)
    q = random_q(rng, 2000)
    q[:, [1, 3, 5]] = np.abs(q[:, [1, 3, 5]]) + 0.05  # one configuration for the whole batch
    q = np.clip(q, PA10.lower, PA10.upper)
    X = forward_kinematics(PA10, q)
    result, ok = solve_ik_batch(PA10, X, arm_angle(PA10, q), Config(1, 1, 1), q_near=q)
    assert ok.all()
    np.testing.assert_allclose(result, q, atol=1e-8, rtol=0)


def test_batch_broadcasts_one_pose_over_many_angles():
    X = forward_kinematics(PA10, np.array([0.3, 0.7, -0.4, 1.2, 0.5, -0.8, 0.2]))
    q, ok = solve_ik_batch(PA10, X, GRID[::100])
    assert q.shape == (36, 7) and ok.shape == (36,)
    for psi, qi, oki in zip(GRID[::100], q, ok):
        single = solve_ik(PA10, X, psi)
        assert (single is not None) == oki
        if oki:
            np.testing.assert_allclose(qi, single, atol=1e-12)
        else:
            assert np.isnan(qi).all()


def test_one_pose_is_solved_from_remembered_coefficients_as_a_batch_of_one():
    """solve_ik_batch of one pose (4, 4) takes its coefficients from a cache; they are the batch's
    own, read-only, so that no caller can change what the next one gets; a NaN pose still raises."""
    X = forward_kinematics(PA10, np.array([0.3, 0.7, -0.4, 1.2, 0.5, -0.8, 0.2]))
    one, ok_one = solve_ik_batch(PA10, X, GRID[::50])
    batch, ok_batch = solve_ik_batch(PA10, X[None], GRID[::50][None])
    np.testing.assert_array_equal(ok_one, ok_batch[0])
    np.testing.assert_allclose(one, batch[0], atol=1e-14, rtol=0)
    coeffs = one_pose_coefficients(PA10, np.ascontiguousarray(X).tobytes(), 1)
    assert coeffs is one_pose_coefficients(PA10, np.ascontiguousarray(X).tobytes(), 1)
    with pytest.raises(ValueError):
        coeffs.entries[0, 0] = 1.0
    bad = X.copy()
    bad[0, 3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        solve_ik_batch(PA10, bad, 0.0)


@pytest.mark.parametrize("config", ALL_CONFIGS)
def test_each_global_configuration(config):
    """A pose inside the workspace has solutions on all 8 branches, each on its own branch."""
    X = forward_kinematics(PA10, np.array([0.2, 0.6, 0.3, 1.3, 0.4, 0.9, -0.5]))
    intervals = feasible_arm_angles(PA10, X, config)
    assert intervals, f"no feasible arm angle on {config}"
    lo, hi = intervals[0]
    q = solve_ik(PA10, X, 0.5 * (lo + hi), config)
    assert config_of(q) == config
    assert_same_pose(forward_kinematics(PA10, q), X)


# --- feasible arm angles ------------------------------------------------------------------


def near_an_end(psi, intervals):
    return any(min(abs(wrapped(psi - lo)), abs(wrapped(psi - hi))) < STEP for lo, hi in intervals)


def beyond_limits(q):
    """How far (rad) the joint of q (..., 7) farthest outside its limits is beyond them
    (negative where every joint is inside)."""
    return np.max(np.maximum(q - PA10.upper, PA10.lower - q), axis=-1)


def within_the_margin(q):
    """Whether a solution q (..., 7) that feasible_arm_angles may leave out is one: some joint
    more than INTERVAL_TOLERANCE beyond its limit (solve_ik accepts up to LIMIT_TOLERANCE)."""
    return beyond_limits(q) > INTERVAL_TOLERANCE - ROUNDING


def in_the_even_split(X, config):
    """Per ψ of GRID: whether θ2 or θ6 is within SINGULAR_SIN of its singularity, where
    solve_ik splits (θ1, θ3) or (θ5, θ7) evenly and the analysis has atan2 (a factor 2 over
    SINGULAR_SIN, as solve_ik tests hypot(n, d), which |sin θ| follows far closer)."""
    joints = _joint_values(pose_coefficients(PA10, X, config.elbow), GRID, config)
    return (np.abs(np.sin(joints[1])) < 2 * SINGULAR_SIN) | (np.abs(np.sin(joints[5])) < 2 * SINGULAR_SIN)


@settings(max_examples=120, deadline=None)
@given(joint_positions(), st.sampled_from(ALL_CONFIGS))
@example(S1_AT_LIMIT_WRIST_SINGULAR, Config(-1, 1, 1))
@example(S2_AT_LIMIT, Config(1, 1, 1))
@example(S1_AT_LIMIT_STRETCHED, Config(-1, 1, 1))
@example(ALONG_THE_S1_AXIS, Config(1, 1, 1))
def test_intervals_agree_with_a_dense_grid(q, config):
    """Every ψ of a 3600-point grid inside an interval solves within limits; every ψ outside
    does not, up to one grid step at the ends, but for two known limitations:

    - a ψ left out may solve with a joint between INTERVAL_TOLERANCE and LIMIT_TOLERANCE beyond
      its limit (the bound feasible_arm_angles documents);
    - within SINGULAR_SIN of the shoulder or wrist singularity solve_ik splits (θ1, θ3) or
      (θ5, θ7) evenly, which the analysis's cuts do not model: such ψ are not checked. Near the
      arm stretched along the S1 axis they span a wide arc (0.02 rad in ALONG_THE_S1_AXIS, θ2 = 0
      and θ4 = 1e-5); with θ2 and θ4 both within 1e-5 of 0, |sin θ2| hovers around SINGULAR_SIN
      over the whole circle, and such poses are left out (the exact home pose and the fully
      stretched arm have tests of their own).

    The arm's own ψ is checked only where the elbow is bent: stretched, the circle is a point
    and ψ undefined."""
    assume(not (abs(q[1]) < 1e-5 and abs(q[3]) < 1e-5))
    X = forward_kinematics(PA10, q)
    intervals = feasible_arm_angles(PA10, X, config)
    solutions, ok = solve_ik_batch(PA10, X, GRID, config)
    inside = np.array([in_intervals(intervals, psi) for psi in GRID])
    even_split = in_the_even_split(X, config)
    disagree = [(psi, "solves" if b else "fails")
                for psi, a, b, qi, split in zip(GRID, inside, ok, solutions, even_split)
                if a != b and not near_an_end(psi, intervals) and not split and not (b and within_the_margin(qi))]
    assert not disagree, f"{intervals}: grid disagrees at {disagree[:5]}"
    if config == config_of(q) and abs(q[3]) > 1e-6:
        assert in_intervals(intervals, arm_angle(PA10, q), tolerance=1e-9)


def test_intervals_are_well_formed_and_batched():
    rng = np.random.default_rng(3)
    X = forward_kinematics(PA10, random_q(rng, 200))
    batch = feasible_arm_angles_batch(PA10, X)
    for Xi, intervals in zip(X, batch):
        assert intervals == feasible_arm_angles(PA10, Xi)
        for lo, hi in intervals:
            assert -np.pi <= lo < np.pi and lo < hi <= lo + 2 * np.pi


@settings(max_examples=60, deadline=None)
@given(joint_positions(margin_from_singular=0.05))
def test_interval_ends_solve_and_just_outside_does_not(q):
    """Just outside, within the margin feasible_arm_angles documents."""
    X = forward_kinematics(PA10, q)
    config = config_of(q)
    for lo, hi in feasible_arm_angles(PA10, X, config):
        assert solve_ik(PA10, X, lo, config) is not None
        assert solve_ik(PA10, X, hi, config) is not None
        full_circle = hi - lo >= 2 * np.pi - 1e-12
        for outside in (lo - 1e-2, hi + 1e-2):
            if not full_circle and not in_intervals(feasible_arm_angles(PA10, X, config), outside):
                solution = solve_ik(PA10, X, outside, config)
                assert solution is None or within_the_margin(solution)


def test_what_the_intervals_leave_out_is_within_the_margin():
    """Issue 9's example: S1 at its upper limit and the elbow 2e-3 rad from straight, so that
    S1 hardly moves with ψ. Over 9 mrad of arm angles it rises to 7.2e-8 rad beyond its limit
    and comes back: feasible_arm_angles leaves that arc out (beyond INTERVAL_TOLERANCE) where
    solve_ik solves it (within LIMIT_TOLERANCE)."""
    X = forward_kinematics(PA10, S1_AT_LIMIT_WRIST_SINGULAR)
    config = Config(-1, 1, 1)
    intervals = feasible_arm_angles(PA10, X, config)
    (_, gap_lo), (gap_hi, _) = intervals[:2]
    assert 8e-3 < gap_hi - gap_lo < 1e-2
    for psi in np.linspace(gap_lo, gap_hi, 21)[1:-1]:
        assert not in_intervals(intervals, psi)
        q = solve_ik(PA10, X, psi, config)
        assert q is not None and INTERVAL_TOLERANCE < beyond_limits(q) <= LIMIT_TOLERANCE
        assert np.argmax(q - PA10.upper) == 0


# --- self-motion --------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(joint_positions(margin_from_singular=0.05))
def test_self_motion_keeps_the_flange_and_turns_the_elbow_on_its_circle(q):
    X = forward_kinematics(PA10, q)
    config = config_of(q)
    psi0 = arm_angle(PA10, q)
    lo, hi = next((lo, hi) for lo, hi in feasible_arm_angles(PA10, X, config) if in_intervals([(lo, hi)], psi0, 1e-9))
    p_S, p_W = shoulder_position(PA10), wrist_position(PA10, q)
    u = (p_W - p_S) / np.linalg.norm(p_W - p_S)
    e0 = elbow_position(PA10, q) - p_S
    for psi in np.linspace(lo, hi, 9):
        qi = solve_ik(PA10, X, psi, config, q_near=q)
        assert_same_pose(forward_kinematics(PA10, qi), X)
        assert abs(wrapped(arm_angle(PA10, qi) - psi)) < 1e-8
        # The elbow is e0 turned by ψ - ψ0 about the shoulder-wrist axis (Rodrigues).
        t = psi - psi0
        expected = e0 * np.cos(t) + np.cross(u, e0) * np.sin(t) + u * (u @ e0) * (1 - np.cos(t))
        np.testing.assert_allclose(elbow_position(PA10, qi) - p_S, expected, atol=1e-9)


# --- edge cases ---------------------------------------------------------------------------


def pose_with_wrist_at(p_W, R=np.eye(3)):
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = np.asarray(p_W) + PA10.d_wf * R[:, 2]
    return X


def test_fully_stretched_arm():
    q = np.array([0.4, 0.8, -0.3, 0.0, 0.6, -0.7, 0.1])
    X = forward_kinematics(PA10, q)
    psi = arm_angle(PA10, q)
    assert math.isfinite(psi)
    for config in ALL_CONFIGS:
        intervals = feasible_arm_angles(PA10, X, config)
        for lo, hi in intervals:
            result = solve_ik(PA10, X, 0.5 * (lo + hi), config)
            assert result is not None and abs(result[3]) < 1e-6
            assert_same_pose(forward_kinematics(PA10, result), X)
    assert in_intervals(feasible_arm_angles(PA10, X, config_of(q)), psi, 1e-9)


def test_wrist_on_the_s1_axis_is_defined():
    """The algorithmic singularity: the reference plane takes azimuth 0 there. With the flange
    upright, θ3 = 0 on the branches where θ2 and θ4 have opposite signs and θ3 = ±π (beyond
    S3's limits) on the others, so only half the branches are feasible."""
    X = pose_with_wrist_at([0, 0, PA10.d_bs + 0.7])
    feasible = {config: feasible_arm_angles(PA10, X, config) for config in ALL_CONFIGS}
    assert {config for config, intervals in feasible.items() if intervals} == {
        config for config in ALL_CONFIGS if config.shoulder == -config.elbow}
    for config, intervals in feasible.items():
        for lo, hi in intervals:
            for psi in np.linspace(lo, hi, 7):
                result = solve_ik(PA10, X, psi, config)
                assert result is not None
                assert_same_pose(forward_kinematics(PA10, result), X)
                assert abs(wrapped(arm_angle(PA10, result) - psi)) < 1e-7


def test_reach_boundaries():
    reach = PA10.d_se + PA10.d_ew
    horizontal = np.array([1.0, 0.0, 0.0])
    shoulder = shoulder_position(PA10)
    on_boundary = pose_with_wrist_at(shoulder + reach * horizontal)
    assert feasible_arm_angles(PA10, on_boundary)
    result = solve_ik(PA10, on_boundary, feasible_arm_angles(PA10, on_boundary)[0][0])
    assert result is not None and abs(result[3]) < 1e-6
    too_far = pose_with_wrist_at(shoulder + (reach + 1e-6) * horizontal)
    assert solve_ik(PA10, too_far, 0.0) is None
    assert feasible_arm_angles(PA10, too_far) == []
    # Nearer than |d_se - d_ew| (and, for the PA-10, folded beyond E1's ±137°).
    for distance in (0.0, 0.01, abs(PA10.d_se - PA10.d_ew), 0.2):
        too_close = pose_with_wrist_at(shoulder + distance * horizontal)
        assert solve_ik(PA10, too_close, 0.0) is None
        assert feasible_arm_angles(PA10, too_close) == []
    _, ok = solve_ik_batch(PA10, np.stack([on_boundary, too_far]), 0.0)
    assert not ok[1]


def test_singular_arm_angle_cuts_the_interval():
    """With θ2 = 0 at ψ*, θ1 and θ3 jump by π there: ψ* must be an end of an interval."""
    q = np.array([0.3, 0.0, 0.5, 1.0, 0.2, 0.7, 0.1])
    X = forward_kinematics(PA10, q)
    psi_star = arm_angle(PA10, q)
    ends = [end for interval in feasible_arm_angles(PA10, X, Config(1, 1, 1)) for end in interval]
    assert min(abs(wrapped(np.array(ends) - psi_star))) < 1e-6
    result = solve_ik(PA10, X, psi_star, Config(1, 1, 1))
    assert result is not None and abs(result[1]) < 1e-6


def test_joint_ranges_beyond_a_turn_use_q_near():
    q = np.array([0.3, 0.7, -0.4, 1.2, 4.0, -0.8, -4.2])  # E2 and W2 beyond ±π
    X = forward_kinematics(PA10, q)
    result = solve_ik(PA10, X, arm_angle(PA10, q), config_of(q), q_near=q)
    np.testing.assert_allclose(result, q, atol=1e-8)
    plain = solve_ik(PA10, X, arm_angle(PA10, q), config_of(q))
    assert abs(plain[4] - (4.0 - 2 * np.pi)) < 1e-8


def test_a_turn_nearest_q_near_outside_the_limits_turns_back_inward():
    """S1 at -3.0 with q_near's S1 at 3.0: the turn nearest q_near, 3.28, is beyond S1's limit,
    so one turn inward gives -3.0 again, 6 rad from q_near: a solution where max_step allows
    that, none where it does not (below π as above it: _into_limits skips the turn inward for a
    max_step below 3)."""
    q = np.array([-3.0, 0.7, -0.4, 1.2, -2.5, -0.8, 0.2])
    X, psi, config = forward_kinematics(PA10, q), arm_angle(PA10, q), config_of(q)
    near = q + [6.0, 0, 0, 0, 0, 0, 0]
    np.testing.assert_allclose(solve_ik(PA10, X, psi, config, q_near=near), q, atol=1e-8)
    np.testing.assert_allclose(solve_ik(PA10, X, psi, config, q_near=near, max_step=6.1), q, atol=1e-8)
    for max_step in (0.5, 2.9, 3.1, 5.9):
        assert solve_ik(PA10, X, psi, config, q_near=near, max_step=max_step) is None
    e2_turned = q + [0, 0, 0, 0, 2 * np.pi, 0, 0]  # within E2's ±255°: the turn nearest q_near stays
    q_batch, ok = solve_ik_batch(PA10, X, np.full(3, psi), config, q_near=np.stack([near, q, e2_turned]))
    assert ok.all()
    np.testing.assert_allclose(q_batch, np.stack([q, q, e2_turned]), atol=1e-8)


@settings(max_examples=100, deadline=None)
@given(joint_positions(), st.lists(st.sampled_from([-2, -1, 0, 1, 2]), min_size=7, max_size=7),
       st.sampled_from([0.05, 0.5, 3.0, 2 * np.pi, np.inf]))
def test_one_solution_and_the_batch_pick_the_same_turns(q, turns, max_step):
    """solve_ik (floats) and solve_ik_batch (arrays) share their limit handling: at every arm
    angle of a coarse grid, with q_near whole turns (and a little) away from q, they agree on
    whether there is a solution and on the turn of each joint (solve_ik's max_step aside)."""
    X, config = forward_kinematics(PA10, q), config_of(q)
    near = q + 2 * np.pi * np.array(turns) + 0.25
    psis = GRID[::60]
    q_batch, ok = solve_ik_batch(PA10, X, psis, config, q_near=np.broadcast_to(near, (len(psis), 7)))
    for psi, qi, oki in zip(psis, q_batch, ok):
        single = solve_ik(PA10, X, psi, config, q_near=near)
        assert (single is not None) == oki
        if oki:
            np.testing.assert_allclose(single, qi, atol=1e-9)
            stepped = solve_ik(PA10, X, psi, config, q_near=near, max_step=max_step)
            assert (stepped is not None) == (np.max(np.abs(single - near)) <= max_step)


def test_another_srs_arm_is_just_other_parameters():
    iiwa = SrsArm(0.340, 0.400, 0.400, 0.126, q_lower=(-2.96, -2.09, -2.96, -2.09, -2.96, -2.09, -3.05),
                  q_upper=(2.96, 2.09, 2.96, 2.09, 2.96, 2.09, 3.05))
    rng = np.random.default_rng(4)
    for q in rng.uniform(iiwa.lower, iiwa.upper, (100, 7)):
        X = forward_kinematics(iiwa, q)
        result = solve_ik(iiwa, X, arm_angle(iiwa, q), config_of(q))
        assert result is not None
        assert_same_pose(forward_kinematics(iiwa, result), X)


# --- bad input ----------------------------------------------------------------------------


def test_malformed_input_raises_value_error_naming_the_problem():
    X = forward_kinematics(PA10, np.full(7, 0.3))
    with pytest.raises(ValueError, match="shape"):
        solve_ik_batch(PA10, X[:3, :3], 0.0)
    with pytest.raises(ValueError, match=r"one pose \(4, 4\)"):
        solve_ik(PA10, X[:3, :3], 0.0)
    with pytest.raises(ValueError, match="one pose"):
        solve_ik(PA10, np.stack([X, X]), 0.0)
    skewed = X.copy()
    skewed[0, 0] += 0.01
    with pytest.raises(ValueError, match="orthonormal"):
        solve_ik(PA10, skewed, 0.0)
    with pytest.raises(ValueError, match="orthonormal"):
        feasible_arm_angles(PA10, skewed)
    mirrored = X.copy()
    mirrored[:3, 0] *= -1
    with pytest.raises(ValueError, match="reflection"):
        solve_ik_batch(PA10, mirrored, 0.0)
    with pytest.raises(ValueError, match="NaN"):
        solve_ik(PA10, np.where(np.eye(4) > 0, np.nan, X), 0.0)
    with pytest.raises(ValueError, match="NaN"):
        solve_ik(PA10, X, float("nan"))
    with pytest.raises(ValueError, match="last row"):
        solve_ik(PA10, X + np.diag([0, 0, 0, 1.0]), 0.0)
    with pytest.raises(ValueError, match="sign"):
        solve_ik(PA10, X, 0.0, (1, 0, 1))
    with pytest.raises(ValueError, match=r"\(\.\.\., 7\)"):
        arm_angle(PA10, np.zeros(6))
    with pytest.raises(ValueError, match="NaN"):
        forward_kinematics(PA10, np.full(7, np.nan))
    with pytest.raises(ValueError, match="q_lower < q_upper"):
        SrsArm(0.3, 0.4, 0.4, 0.1, q_lower=(1.0,) * 7, q_upper=(0.0,) * 7)


def test_malformed_urdf_names_the_joint(tmp_path):
    from drake_srs.models import PA10_URDF

    text = PA10_URDF.read_text().replace('<origin xyz="0 0 0.450"/>', '<origin xyz="0.01 0 0.450"/>')
    path = tmp_path / "bent.urdf"
    path.write_text(text)
    with pytest.raises(ValueError, match="E1"):
        SrsArm.from_urdf(path)
