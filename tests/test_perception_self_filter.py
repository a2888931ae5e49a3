"""The self filter deletes every cube of the arm at any configuration and keeps an obstacle 10 cm
from a link; the nearest obstacle is the free cube nearest the elbow, reported in W."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_srs.kinematics import PA10, capsules_in_world, elbow_position
from drake_srs.perception import (
    CubeWorldParams,
    ObstacleParams,
    SelfFilterParams,
    build_cube_world,
    capsule_clearance,
    nearest_obstacle,
    remove_arm_cubes,
    transform_points,
)
from drake_srs.perception.frames import inverse_pose
from drake_srs.perception.scenes import look_at

X_WC = look_at([2.5, 0.8, 1.4], [0.0, 0.0, 0.7])
CUBE_SIZE = CubeWorldParams().cube_size_m


def capsule_surface_points(p_a, p_b, radii, per_m2, rng, noise_m=0.0):
    """Points spread over the surfaces of capsules (K segments with radii), about per_m2 of
    them per square metre, with Gaussian noise."""
    clouds = []
    for a, b, r in zip(p_a, p_b, radii):
        area = 2 * np.pi * r * np.linalg.norm(b - a) + 4 * np.pi * r**2
        n = int(per_m2 * area)
        direction = rng.normal(size=(n, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        sample = a + rng.uniform(size=(n, 1)) * (b - a) + r * direction
        axis = b - a
        t = np.clip((sample - a) @ axis / max(axis @ axis, 1e-12), 0, 1) if axis @ axis > 0 else np.zeros(n)
        closest = a + t[:, None] * axis
        outward = sample - closest
        clouds.append(closest + r * outward / np.linalg.norm(outward, axis=1, keepdims=True))
    points = np.concatenate(clouds)
    return points + rng.normal(scale=noise_m, size=points.shape)


def sphere_surface_points(centre, radius, per_m2, rng):
    return capsule_surface_points(centre[None], centre[None], np.array([radius]), per_m2, rng)


def random_configuration(rng):
    return rng.uniform(PA10.lower, PA10.upper)


def arm_points_C(q, rng, noise_m=0.01):
    p_a, p_b, radii = capsules_in_world(PA10, q)
    return transform_points(inverse_pose(X_WC), capsule_surface_points(p_a, p_b, radii, 40000, rng, noise_m))


def test_capsule_clearance_matches_brute_force():
    rng = np.random.default_rng(0)
    p_a, p_b, radii = capsules_in_world(PA10, random_configuration(rng))
    points = rng.uniform(-1.2, 1.2, (500, 3)) + [0, 0, 0.6]
    s = np.linspace(0, 1, 2001)
    per_capsule = []
    for a, b, r in zip(p_a, p_b, radii):
        axis_samples = a + s[:, None] * (b - a)
        per_capsule.append(np.linalg.norm(points[:, None] - axis_samples[None], axis=2).min(axis=1) - r)
    brute = np.min(per_capsule, axis=0)
    np.testing.assert_allclose(capsule_clearance(points, p_a, p_b, radii), brute, atol=1e-3)
    on_surface = capsule_surface_points(p_a, p_b, radii, 2000, rng)
    assert np.all(capsule_clearance(on_surface, p_a, p_b, radii) < 1e-9)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_every_arm_cube_is_removed_at_random_configurations(seed):
    rng = np.random.default_rng(seed)
    q = random_configuration(rng)
    cubes = build_cube_world(arm_points_C(q, rng))
    assert len(cubes) > 20  # the arm is its own obstacle before the filter
    assert len(remove_arm_cubes(cubes, X_WC, q)) == 0


def obstacle_beside_a_link(q, rng, gap_m=0.10, radius_m=0.08):
    """A sphere whose surface is gap_m from the forearm's surface and at least gap_m from every
    other link: its centre is off the forearm's axis midpoint, perpendicular to it."""
    p_a, p_b, radii = capsules_in_world(PA10, q)
    forearm = 5
    axis = p_b[forearm] - p_a[forearm]
    for _ in range(100):
        side = np.cross(axis, rng.normal(size=3))
        side /= np.linalg.norm(side)
        centre = (p_a[forearm] + p_b[forearm]) / 2 + side * (radii[forearm] + gap_m + radius_m)
        if capsule_clearance(centre[None], p_a, p_b, radii)[0] >= gap_m + radius_m - 1e-9:
            return centre, radius_m
    pytest.skip("no free side of the forearm at this configuration")


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_an_obstacle_10cm_from_a_link_is_kept(seed):
    rng = np.random.default_rng(seed)
    q = random_configuration(rng)
    centre_W, radius = obstacle_beside_a_link(q, rng)
    obstacle_C = transform_points(inverse_pose(X_WC), sphere_surface_points(centre_W, radius, 40000, rng))
    obstacle_C += rng.normal(scale=0.01, size=obstacle_C.shape)
    cubes = build_cube_world(np.concatenate([arm_points_C(q, rng), obstacle_C]))
    free = remove_arm_cubes(cubes, X_WC, q)
    assert len(free) > 0
    obstacle_cubes = {tuple(i) for i in np.floor(obstacle_C / CUBE_SIZE).astype(int).tolist()}
    assert {tuple(i) for i in free.indices.tolist()} <= obstacle_cubes  # no cube of the arm alone is left
    # A kept cube holds obstacle points (maybe some of the arm's too): its centroid is inside it.
    within_a_cube = radius + np.sqrt(3) * CUBE_SIZE + 0.03
    p_WCentroids = transform_points(X_WC, free.centroids)
    assert np.all(np.linalg.norm(p_WCentroids - centre_W, axis=1) < within_a_cube)
    above_floor = p_WCentroids[:, 2] >= ObstacleParams().min_height_m
    found = nearest_obstacle(free, X_WC, q)
    assert found.found == above_floor.any()
    if found.found:
        assert np.linalg.norm(found.p_WO - centre_W) < within_a_cube
        elbow = elbow_position(PA10, q)
        assert found.distance_m == pytest.approx(np.linalg.norm(found.p_WO - elbow))
        assert found.distance_m == pytest.approx(np.min(np.linalg.norm(p_WCentroids[above_floor] - elbow, axis=1)))


def test_disabled_self_filter_keeps_the_arm():
    rng = np.random.default_rng(1)
    q = random_configuration(rng)
    cubes = build_cube_world(arm_points_C(q, rng))
    assert len(remove_arm_cubes(cubes, X_WC, q, params=SelfFilterParams(enabled=False))) == len(cubes)


def test_margin_sets_how_far_from_the_capsules_a_cube_is_the_arm():
    q = np.zeros(7)
    p_a, p_b, radii = capsules_in_world(PA10, q)
    forearm_mid = (p_a[5] + p_b[5]) / 2
    X_CW = inverse_pose(X_WC)
    for offset, kept_by_default in ((0.06 + 0.04, False), (0.06 + 0.06, True)):
        blob_W = forearm_mid + [offset, 0.0, 0.0] + np.zeros((30, 3))
        cubes = build_cube_world(transform_points(X_CW, blob_W))
        assert len(remove_arm_cubes(cubes, X_WC, q)) == int(kept_by_default)
        assert len(remove_arm_cubes(cubes, X_WC, q, params=SelfFilterParams(margin_m=0.0))) == 1


def test_nearest_obstacle_is_the_nearest_cube_within_the_search_distance():
    q = np.zeros(7)
    elbow_W = elbow_position(PA10, q)
    X_CW = inverse_pose(X_WC)
    blobs_W = [elbow_W + [0.5, 0, 0], elbow_W + [0, -0.3, 0], elbow_W + [0, 0, 1.2]]
    cubes = build_cube_world(transform_points(X_CW, np.repeat(blobs_W, 25, axis=0)))
    assert len(cubes) == 3
    found = nearest_obstacle(cubes, X_WC, q)
    assert found.found and found.distance_m == pytest.approx(0.3)
    np.testing.assert_allclose(found.p_WO, blobs_W[1], atol=1e-9)
    far = nearest_obstacle(cubes, X_WC, q, params=ObstacleParams(search_distance_m=0.2))
    assert not far.found and np.all(np.isnan(far.p_WO)) and far.distance_m == np.inf
    empty = nearest_obstacle(cubes.select(np.zeros(3, bool)), X_WC, q)
    assert not empty.found


def test_bad_pose_or_configuration_raise():
    cubes = build_cube_world(np.zeros((0, 3)))
    with pytest.raises(ValueError, match="NaN"):
        remove_arm_cubes(cubes, X_WC, np.full(7, np.nan))
    with pytest.raises(ValueError, match="shape"):
        remove_arm_cubes(cubes, X_WC, np.zeros(6))
    skewed = X_WC.copy()
    skewed[:3, :3] *= 1.1
    with pytest.raises(ValueError, match="rotation"):
        nearest_obstacle(cubes, skewed, np.zeros(7))
