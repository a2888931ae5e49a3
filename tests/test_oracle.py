"""The ground-truth oracle (drake_srs.oracle): its DP against brute force over every path, its
distances against sampling, the PA-10 end to end (Fig. 7's held pose), its fast path against the
fully measured grid and against the verdicts of the oracle before it, moving boxes, and its
errors."""

import itertools
import math

import numpy as np
import pytest

from drake_srs.control import rotation_from_rpy
from drake_srs.kinematics import PA10, feasible_arm_angles
from drake_srs.oracle import (
    BoxObject,
    CapsuleObject,
    SphereObject,
    bottleneck_dp,
    oracle,
    point_box_signed_distance,
    segment_box_signed_distance,
    segment_segment_distance,
)
from drake_srs.perception.self_filter import point_capsule_clearance


# --- the DP against brute force -------------------------------------------------------------

def brute_force(C, allowed, start, W):
    """Every path from start: (best value, avoidable, latest hold index)."""
    K, N = C.shape
    b = allowed.shape[2] // 2
    best, good_from = -np.inf, set()
    for rest in itertools.product(range(N), repeat=K - 1):
        path = (start, *rest)
        if not all(C[k, i] > -np.inf for k, i in enumerate(path)):  # -inf, NaN: infeasible
            continue
        value = min(C[k, i] for k, i in enumerate(path))
        ok = True
        for k in range(K - 1):
            moves = [W[k, path[k], b + d] for d in range(-b, b + 1)
                     if (path[k] + d) % N == path[k + 1] and allowed[k, path[k], b + d]]
            if not moves:
                ok = False
                break
            value = min(value, max(moves))
        if not ok:
            continue
        best = max(best, value)
        if value > 0:
            hold = 0
            while hold + 1 < K and path[hold + 1] == start:
                hold += 1
            good_from.add(hold)  # held through 0..hold; it could also have started earlier
    latest = max(good_from) if good_from else None
    return best, bool(good_from), latest


@pytest.mark.parametrize("seed", range(40))
def test_bottleneck_dp_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    K, N = rng.integers(2, 6), rng.integers(2, 6)
    b = rng.integers(0, min(3, (N - 1) // 2 + 1))  # moves distinct modulo N
    C = rng.normal(0.3, 0.5, (K, N))
    C[rng.random((K, N)) < 0.15] = -np.inf  # infeasible cells
    C[0, 0] = abs(C[0, 0]) if seed % 3 else C[0, 0]
    allowed = rng.random((K - 1, N, 2 * b + 1)) < 0.6
    W = rng.normal(0.4, 0.5, allowed.shape) if seed % 2 else np.full(allowed.shape, np.inf)
    result = bottleneck_dp(C, allowed, 0, W)
    best, avoidable, latest = brute_force(C, allowed, 0, W)
    assert result.best == pytest.approx(best) if np.isfinite(best) else result.best == best
    assert result.avoidable == avoidable == (best > 0)
    assert result.latest_hold == latest
    if result.path is not None:  # the path it gives achieves its value
        path = result.path
        value = min(C[k, i] for k, i in enumerate(path))
        for k, d in enumerate(result.offsets):
            assert (path[k] + d) % N == path[k + 1] and allowed[k, path[k], b + d]
            value = min(value, W[k, path[k], b + d])
        assert value == pytest.approx(result.best)


def test_bottleneck_dp_reports_where_no_cell_is_reachable():
    C = np.ones((3, 2))
    C[1] = -np.inf
    result = bottleneck_dp(C, np.ones((2, 2, 3), dtype=bool))
    assert result.unreachable_from == 1 and not result.avoidable and result.path is None


# --- distances against sampling -------------------------------------------------------------

def sampled_segment(a, b, n=400):
    s = np.linspace(0, 1, n)[:, None]
    return a + s * (b - a)


def test_segment_segment_and_point_segment_distances_match_sampling():
    rng = np.random.default_rng(1)
    for trial in range(100):
        p1, q1, p2, q2 = rng.normal(0, 0.5, (4, 3))
        if trial % 5 == 0:
            q1 = p1  # a point
        if trial % 7 == 0:
            q2 = p2 + 0.3 * (q1 - p1)  # parallel
        exact = segment_segment_distance(p1, q1, p2, q2)
        a, b = sampled_segment(p1, q1, 200), sampled_segment(p2, q2, 200)
        sampled = np.linalg.norm(a[:, None] - b[None, :], axis=-1).min()
        step = (np.linalg.norm(q1 - p1) + np.linalg.norm(q2 - p2)) / 199
        assert exact <= sampled + 1e-12 and sampled - exact <= step
        point = point_capsule_clearance(p1, p2, q2)
        assert point == pytest.approx(segment_segment_distance(p1, p1, p2, q2), abs=1e-12)


def test_segment_segment_distance_broadcasts():
    p = np.zeros((5, 3))
    q = np.tile([1.0, 0, 0], (5, 1))
    other = np.array([[0.5, 1.0, 0.0], [0.5, 1.0, 0.0]])
    assert segment_segment_distance(p[:, None], q[:, None], other, other).shape == (5, 2)


def test_box_distances_match_sampling():
    rng = np.random.default_rng(2)
    X = np.eye(4)
    X[:3, :3] = rotation_from_rpy([0.3, -0.2, 1.1])
    X[:3, 3] = [0.2, -0.1, 0.4]
    size = np.array([0.6, 0.3, 0.2])
    # the box's surface, densely, for the distance of outside points
    g = np.linspace(-0.5, 0.5, 41)
    faces = []
    for axis in range(3):
        for side in (-0.5, 0.5):
            u, v = np.meshgrid(g, g)
            face = np.zeros(u.shape + (3,))
            face[..., axis] = side
            face[..., (axis + 1) % 3], face[..., (axis + 2) % 3] = u, v
            faces.append(face.reshape(-1, 3))
    surface_B = np.concatenate(faces) * size
    for _ in range(40):
        a, b = rng.normal(0.2, 0.5, (2, 3))
        exact = segment_box_signed_distance(a, b, X, size, tolerance_m=1e-9)
        points_W = sampled_segment(a, b)
        points_B = (points_W - X[:3, 3]) @ X[:3, :3]
        per_point = point_box_signed_distance(points_B, size / 2)
        step = np.linalg.norm(b - a) / 399
        # never more than the truth (within the tolerance), and the sampled minimum bounds it
        assert exact <= per_point.min() + 1e-9 and per_point.min() - exact <= step
        outside = per_point > 0
        if outside.any():  # the point-box distance itself, against the sampled surface
            some = points_B[outside][::25]
            brute = np.linalg.norm(some[:, None] - surface_B[None], axis=-1).min(axis=1)
            assert np.all(per_point[outside][::25] <= brute + 1e-12)
            assert np.all(brute - per_point[outside][::25] <= 0.6 / 40)
    # a point inside: minus its depth
    assert point_box_signed_distance(np.array([0.25, 0.0, 0.0]), size / 2) == pytest.approx(-0.05)


# --- the PA-10 end to end: Fig. 7's held pose ---------------------------------------------

def fig7_pose():
    X = np.eye(4)
    X[:3, :3] = rotation_from_rpy([0.0, math.pi, 0.0])
    X[:3, 3] = [0.6, 0.0, 0.3]
    return X


TIMES = np.arange(0.0, 4.0 + 1e-9, 0.02)


def fig7_sphere(times=TIMES):
    """diagrams/paper.scenarios.yaml fig7_from_right: r = 6 cm, coming at the elbow from -y."""
    wt, wy = [0.0, 0.5, 2.0, 3.0, 4.0], [-0.75, -0.75, -0.10, -0.10, -0.75]
    centres = np.stack([np.full_like(times, 0.25), np.interp(times, wt, wy), np.full_like(times, 0.69)], axis=1)
    return SphereObject(centres, 0.06)


def test_fig7_approach_is_avoidable_by_moving_psi():
    verdict = oracle(TIMES, fig7_pose(), [fig7_sphere()], 0.0, config=(1, 1, 1), exact_grid=True)
    assert verdict.avoidable and verdict.reason == ""
    assert verdict.best_min_clearance_m > 0
    path = verdict.best_path_psi
    assert path.shape == TIMES.shape and path[0] == 0.0 and np.ptp(np.unwrap(path)) > 0.2
    # holding ψ0 throughout would collide, so the arm must start moving before the end
    held = verdict.clearance[:, 0]
    assert np.nanmin(held) < 0
    assert verdict.latest_start_s is not None and 0.5 <= verdict.latest_start_s < TIMES[np.argmax(held < 0)]
    # the path's cells are feasible and its clearance is the reported best (up to the sweeps)
    lo_hi = feasible_arm_angles(PA10, fig7_pose(), (1, 1, 1))
    assert any(lo - 1e-9 <= p <= hi + 1e-9 for p in path[::10] for lo, hi in lo_hi)
    # the per-link and per-object grids agree with the total
    np.testing.assert_allclose(verdict.link_clearance.min(axis=-1), verdict.clearance)  # NaN where infeasible
    np.testing.assert_allclose(verdict.object_clearance[..., 0], verdict.clearance)
    assert verdict.psi_grid[0] == 0.0 and np.all(np.diff(verdict.psi_grid[:10]) <= math.radians(0.5) + 1e-12)


def test_a_sphere_on_the_flange_is_not_avoidable():
    times = TIMES[::5]
    on_flange = SphereObject(np.tile(fig7_pose()[:3, 3], (len(times), 1)), 0.06)
    verdict = oracle(times, fig7_pose(), [on_flange], 0.0)
    assert not verdict.avoidable and verdict.latest_start_s is None
    assert verdict.best_min_clearance_m < 0 and "contact" in verdict.reason


def test_capsules_and_boxes_enter_the_clearance():
    times = TIMES[:5]
    sphere = fig7_sphere(times)
    capsule = CapsuleObject(sphere.centres + [0.0, 0.0, 0.1], 0.05, 0.1)
    table = BoxObject(np.eye(4), (2.0, 2.0, 0.1))  # through the base: every cell touches it
    verdict = oracle(times, fig7_pose(), [sphere, capsule, table], 0.0, exact_grid=True)
    assert verdict.object_clearance.shape[-1] == 3
    assert np.all(verdict.object_clearance[..., 2][verdict.feasible] < 0) and not verdict.avoidable


# --- bad input -------------------------------------------------------------------------------

def test_bad_input_names_the_problem():
    sphere = fig7_sphere()
    infeasible = [p for p in np.linspace(-math.pi, math.pi, 721)
                  if not any(lo <= p <= hi for lo, hi in feasible_arm_angles(PA10, fig7_pose(), (1, 1, 1)))]
    with pytest.raises(ValueError, match="psi0"):
        oracle(TIMES, fig7_pose(), [sphere], infeasible[len(infeasible) // 2])
    with pytest.raises(ValueError, match="X_WE"):
        oracle(TIMES, np.tile(fig7_pose(), (3, 1, 1)), [sphere], 0.0)
    with pytest.raises(ValueError, match=r"objects\[0\].*centres"):
        oracle(TIMES, fig7_pose(), [fig7_sphere(TIMES[:5])], 0.0)
    with pytest.raises(ValueError, match="times"):
        oracle(TIMES[::-1], fig7_pose(), [sphere], 0.0)
    with pytest.raises(ValueError, match="box"):
        oracle(TIMES, fig7_pose(), [BoxObject(np.eye(3), (1, 1, 1))], 0.0)


# --- the fast path against the fully measured grid (and today's numbers) -------------------

def line_task(times):
    """The flange 40 cm along y (minimum-jerk), as diagrams/paper.scenarios.yaml
    line_with_crossing_forearm, with that forearm, a hand from +y and a table under the flange."""
    from drake_srs.control import PoseTrajectory
    from drake_srs.control.trajectory import Waypoint

    rpy = [0.0, math.pi, 0.0]
    trajectory = PoseTrajectory([Waypoint(0.0, [0.6, -0.2, 0.3], rpy), Waypoint(0.5, [0.6, -0.2, 0.3], rpy),
                                 Waypoint(4.5, [0.6, 0.2, 0.3], rpy)])

    def through(waypoint_times, points):
        points = np.asarray(points, dtype=float)
        return np.stack([np.interp(times, waypoint_times, points[:, axis]) for axis in range(3)], axis=1)

    forearm = CapsuleObject(through([0, 1, 3, 5], [[0.25, -0.8, 0.75], [0.25, -0.8, 0.75], [0.25, 0.0, 0.75],
                                                   [0.25, -0.8, 0.75]]), 0.05, 0.15)
    hand = SphereObject(through([0, 1.5, 3.5, 5], [[0.3, 0.8, 0.6], [0.3, 0.8, 0.6], [0.3, 0.15, 0.7],
                                                  [0.3, 0.8, 0.6]]), 0.06)
    X_table = np.eye(4)
    X_table[:3, 3] = [0.6, 0.0, 0.1]
    return np.stack([trajectory.pose(t) for t in times]), [forearm, hand, BoxObject(X_table, (0.4, 0.6, 0.04))]


def falling_crate(times, size=(0.1, 0.12, 0.14)):
    """A box coming down over the elbow and back up (test_scene_objects' crate, lower)."""
    z = np.interp(times, [0.0, 1.0, 2.0, 3.0], [1.2, 0.78, 0.78, 1.2])
    return BoxObject(np.eye(4), size, "crate", np.stack([np.full_like(times, 0.25), np.zeros_like(times), z], axis=1))


LINE_TIMES = np.arange(0.0, 5.0 + 1e-9, 0.02)
CRATE_TIMES = np.arange(0.0, 3.0 + 1e-9, 0.01)
CASES = {  # name: (times, X_WE, objects, oracle options)
    "fig7": (TIMES, fig7_pose(), [fig7_sphere()], {}),
    "fig7_5ms": (np.arange(0.0, 4.0 + 1e-9, 0.005), fig7_pose(), [fig7_sphere(np.arange(0.0, 4.0 + 1e-9, 0.005))],
                 {"psi_step_rad": math.radians(1.0)}),
    "line": (LINE_TIMES, *line_task(LINE_TIMES), {"psi_step_rad": math.radians(1.0)}),
    "crate": (CRATE_TIMES, fig7_pose(), [falling_crate(CRATE_TIMES), fig7_sphere(CRATE_TIMES)], {}),
}
BEFORE = {  # the verdicts of the oracle before it measured only what matters (commit acb81c2)
    "fig7": (True, 0.3150315206591826, 1.8),
    "fig7_5ms": (True, 0.3150315206591826, 1.75),
    "line": (True, 0.1549999999999999, 1.4),
}


@pytest.fixture(scope="module")
def verdicts():
    """Each case's verdict, fast and fully measured."""
    return {name: (oracle(times, X, objects, 0.0, **options), oracle(times, X, objects, 0.0, exact_grid=True, **options))
            for name, (times, X, objects, options) in CASES.items()}


@pytest.mark.parametrize("name", list(CASES))
def test_the_fast_verdict_is_the_fully_measured_grids(verdicts, name):
    fast, full = verdicts[name]
    assert full.exact.all() and not fast.exact.all() and fast.link_clearance is None
    assert fast.avoidable == full.avoidable and fast.latest_start_s == full.latest_start_s
    assert fast.best_min_clearance_m == pytest.approx(full.best_min_clearance_m, abs=1e-12)
    np.testing.assert_array_equal(fast.feasible, full.feasible)
    exact = fast.exact & fast.feasible
    np.testing.assert_allclose(fast.clearance[exact], full.clearance[exact], rtol=0, atol=1e-12)
    assert np.all(fast.clearance[fast.feasible] <= full.clearance[fast.feasible] + 1e-12)  # a lower bound elsewhere
    assert fast.exact[:, 0].all()  # the held arm angle's clearance, at every time
    # the path it gives keeps the best it reports, on the fully measured grid
    k = np.searchsorted(full.times, fast.dp_times_s)
    cells = np.rint((np.unwrap(fast.best_path_psi[k]) - fast.psi_grid[0]) / (2 * math.pi / len(full.psi_grid)))
    assert np.nanmin(full.clearance[k, cells.astype(int) % len(full.psi_grid)]) >= fast.best_min_clearance_m - 1e-12


@pytest.mark.parametrize("name", list(BEFORE))
def test_the_verdicts_are_those_of_the_oracle_before(verdicts, name):
    avoidable, best, latest = BEFORE[name]
    fast, _ = verdicts[name]
    assert fast.avoidable == avoidable and fast.latest_start_s == pytest.approx(latest, abs=1e-12)
    assert fast.best_min_clearance_m == pytest.approx(best, abs=1e-6)  # the box tolerance


def test_capsules_placed_from_shoulder_elbow_and_wrist_are_fks():
    from drake_srs.kinematics import capsules_in_world, forward_kinematics
    from drake_srs.oracle import _capsule_ends, _placements

    rng = np.random.default_rng(3)
    q = rng.uniform(PA10.lower, PA10.upper, (50, 7))
    X = forward_kinematics(PA10, q)
    t1, t2 = q[:, 0], q[:, 1]
    p_E = np.stack([np.cos(t1) * np.sin(t2), np.sin(t1) * np.sin(t2), np.cos(t2)], axis=1) * PA10.d_se
    p_E[:, 2] += PA10.d_bs
    p_W = X[:, :3, 3] - PA10.d_wf * X[:, :3, 2]
    p_a, p_b = _capsule_ends(PA10, _placements(PA10), p_E, p_W, X[:, :3, 2])
    expected_a, expected_b, _ = capsules_in_world(PA10, q)
    np.testing.assert_allclose(p_a, expected_a, atol=1e-12)
    np.testing.assert_allclose(p_b, expected_b, atol=1e-12)


def test_an_arm_with_a_capsule_off_its_links_axis_is_refused():
    import dataclasses

    from drake_srs.kinematics import Capsule

    off = dataclasses.replace(PA10, capsules=(*PA10.capsules[:3], Capsule(3, (0.01, 0.0, 0.1), (0.01, 0.0, 0.3), 0.06)))
    with pytest.raises(ValueError, match="off"):
        oracle(TIMES[:3], fig7_pose(), [], 0.0, arm=off)


def test_a_moving_box_is_measured_where_it_is_at_each_time(verdicts):
    from drake_srs.kinematics import capsules_in_world, solve_ik_batch

    times, X, (crate, sphere), _ = CASES["crate"]
    fast, _ = verdicts["crate"]
    q, _ = solve_ik_batch(PA10, X, 0.0)
    p_a, p_b, radii = capsules_in_world(PA10, q)
    held = []
    for k in range(0, len(times), 10):
        X_box = np.eye(4)  # a static box where the crate is at t_k
        X_box[:3, 3] = crate.centres[k]
        d = [segment_box_signed_distance(p_a[i], p_b[i], X_box, crate.size, 1e-9) - radii[i] for i in range(len(radii))]
        sphere_d = point_capsule_clearance(sphere.centres[k], p_a, p_b, radii) - sphere.radius
        held.append(min(min(d), sphere_d.min()))
    np.testing.assert_allclose(fast.clearance[::10, 0], held, atol=1e-6)
    # holding ψ0 the crate comes down onto the arm; moving the elbow aside avoids it
    assert min(held) < 0 and fast.avoidable and fast.latest_start_s is not None


def test_a_moving_box_needs_one_centre_per_time():
    with pytest.raises(ValueError, match="box centres"):
        oracle(TIMES, fig7_pose(), [falling_crate(TIMES[:5])], 0.0)
