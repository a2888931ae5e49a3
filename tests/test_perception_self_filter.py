"""The self filter drops every pixel of the arm at any configuration, so no cube of the arm is left,
and keeps an obstacle 10 cm from a link; its per-capsule pixel boxes are exact against testing
every point; the nearest obstacle is the free cube nearest the elbow, reported in W."""

import numpy as np
import pytest
from hypothesis import assume, given, reject, settings
from hypothesis import strategies as st

from drake_srs.kinematics import PA10, capsules_in_world, elbow_position
from drake_srs.perception import (
    CameraIntrinsics,
    CubeWorldParams,
    ObstacleParams,
    SelfFilterParams,
    arm_capsules_in_camera,
    arm_mask,
    build_cube_world,
    capsule_clearance,
    depth_to_points,
    nearest_obstacle,
    transform_points,
)
from drake_srs.perception.frames import inverse_pose
from drake_srs.perception.scenes import look_at, render_depth
from drake_srs.perception.self_filter import (
    _ray_stretch,
    capsule_clearances,
    point_capsule_clearance,
    segment_segment_distance,
)

CAMERA = CameraIntrinsics()

X_WC = look_at([2.5, 0.8, 1.4], [0.0, 0.0, 0.7])
CUBE_SIZE = CubeWorldParams().cube_size_m


def capsule_surface_points(p_a, p_b, radii, per_m2, rng):
    """Points spread over the surfaces of capsules (K segments with radii), about per_m2 of
    them per square metre."""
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
    return np.concatenate(clouds)


def random_configuration(rng):
    return rng.uniform(PA10.lower, PA10.upper)


def noisy_frame_points(q, rng, spheres=(), noise_m=0.01, camera=CAMERA, X_WC=X_WC):
    """Organised points (H, W, 3) of the arm at q (and spheres, in W) seen from X_WC, with
    Gaussian depth noise clipped to 4 noise_m: every arm point stays within 4.4 noise_m (rays are
    at most 1.1 long at z = 1) of the arm's surface."""
    depth = render_depth(camera, X_WC, spheres=list(spheres), capsules=capsules_in_world(PA10, q))
    depth = depth + np.clip(rng.normal(scale=noise_m, size=depth.shape), -4 * noise_m, 4 * noise_m).astype(np.float32)
    return depth_to_points(depth, camera)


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
def test_every_arm_point_is_removed_at_random_configurations(seed):
    rng = np.random.default_rng(seed)
    q = random_configuration(rng)
    points = noisy_frame_points(q, rng)
    valid = np.isfinite(points[..., 2])
    params = CubeWorldParams(min_points=5)
    assert len(build_cube_world(points, params=params)) > 10  # the arm is its own obstacle before the filter
    on_arm = arm_mask(points, X_WC, q)
    assert np.array_equal(on_arm, valid)  # every point of the arm, and nothing where there is no point
    assert len(build_cube_world(points, ~on_arm, params)) == 0


def brute_force_arm_mask(points, X_WC, q, params):
    """arm_mask's definition on every point against every capsule, no box and no depth test."""
    flat = points.reshape(-1, 3).astype(float)
    p_a, p_b, radii = arm_capsules_in_camera(X_WC, q)
    clearance = capsule_clearances(flat, p_a, p_b, radii)  # (N, K)
    margin = params.margin_m + params.range_margin_m_per_m2 * np.square(flat[:, 2])
    if params.lateral_margin_m is None:
        return (clearance <= margin[:, None]).any(axis=1).reshape(points.shape[:2])
    ray_a, ray_b = _ray_stretch(flat, margin)
    gap = segment_segment_distance(ray_a[:, None], ray_b[:, None], p_a[None], p_b[None])
    between = (clearance <= margin[:, None] + params.lateral_margin_m) & (gap <= radii + params.lateral_margin_m)
    return ((clearance <= params.lateral_margin_m) | between).any(axis=1).reshape(points.shape[:2])


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), near=st.booleans(), margin_m=st.sampled_from([0.0, 0.05, 0.2]),
       range_margin=st.sampled_from([0.0, 0.007]), lateral_margin_m=st.sampled_from([None, 0.0, 0.03]))
def test_the_pixel_boxes_are_exact_against_testing_every_point(seed, near, margin_m, range_margin, lateral_margin_m):
    """Random points (most about the arm's surface, the others anywhere, NaN here and there),
    random intrinsics and configurations, the camera far from the arm or among its links (some
    boxes reach behind the camera plane: the whole image), with and without the range and the
    lateral margins."""
    rng = np.random.default_rng(seed)
    q = random_configuration(rng)
    camera = CameraIntrinsics(int(rng.integers(80, 200)), int(rng.integers(60, 150)), rng.uniform(0.5, 1.5))
    capsules_W = capsules_in_world(PA10, q)
    while True:  # a camera outside the links, by 10 cm at least
        low, high = ([-0.5, -0.5, 0.2], [0.5, 0.5, 1.2]) if near else ([1.5, -1.5, 0.5], [2.5, 1.5, 2.0])
        position = rng.uniform(low, high)
        if capsule_clearance(position[None], *capsules_W)[0] > 0.1:
            break
    link = rng.integers(len(capsules_W[2]))
    X_WCamera = look_at(position, (capsules_W[0][link] + capsules_W[1][link]) / 2)  # a link in view
    arm_depth = render_depth(camera, X_WCamera, capsules=capsules_W)
    depth = np.where(
        np.isfinite(arm_depth) & (rng.uniform(size=camera.shape) < 0.7),
        arm_depth + rng.uniform(-0.3, 0.3, camera.shape),  # about the arm's surface
        rng.uniform(0.0, 3.0, camera.shape),
    ).astype(np.float32)
    depth[rng.uniform(size=camera.shape) < 0.05] = np.nan
    points = depth_to_points(depth, camera)
    params = SelfFilterParams(margin_m=margin_m, range_margin_m_per_m2=range_margin, lateral_margin_m=lateral_margin_m)
    mask = arm_mask(points, X_WCamera, q, intrinsics=camera, params=params)
    brute = brute_force_arm_mask(points, X_WCamera, q, params)
    assert brute.sum() > 0
    np.testing.assert_array_equal(mask, brute)


def test_points_of_another_shape_are_all_tested():
    rng = np.random.default_rng(2)
    q = random_configuration(rng)
    points = noisy_frame_points(q, rng)[::2, ::3]  # not the pixels of the intrinsics
    clearance = capsule_clearance(points.reshape(-1, 3).astype(float), *arm_capsules_in_camera(X_WC, q))
    np.testing.assert_array_equal(arm_mask(points, X_WC, q), (clearance <= 0.05).reshape(points.shape[:2]))
    assert arm_mask(points, X_WC, q).any()


def obstacle_beside_a_link(q, rng, gap_m=0.10, radius_m=0.08):
    """A sphere whose surface is gap_m from the forearm's surface and at least gap_m from every
    other link: its centre is off the forearm's axis midpoint, perpendicular to it, on `side`
    (3,) (a unit vector). Returns (centre, radius, side)."""
    p_a, p_b, radii = capsules_in_world(PA10, q)
    forearm = 5
    axis = p_b[forearm] - p_a[forearm]
    for _ in range(100):
        side = np.cross(axis, rng.normal(size=3))
        side /= np.linalg.norm(side)
        centre = (p_a[forearm] + p_b[forearm]) / 2 + side * (radii[forearm] + gap_m + radius_m)
        if capsule_clearance(centre[None], p_a, p_b, radii)[0] >= gap_m + radius_m - 1e-9 and abs(side[2]) < 0.9:
            return centre, radius_m, side
    reject()  # no free side of the forearm at this configuration: hypothesis draws another


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_an_obstacle_10cm_from_a_link_is_kept(seed):
    rng = np.random.default_rng(seed)
    q = random_configuration(rng)
    centre_W, radius, side = obstacle_beside_a_link(q, rng)
    X_WCamera = look_at(centre_W + 1.5 * side, centre_W)  # the obstacle in front of the forearm
    points = noisy_frame_points(q, rng, spheres=[(centre_W, radius)], X_WC=X_WCamera)
    p_WPoints = transform_points(X_WCamera, points)
    clearance_W = capsule_clearance(p_WPoints.reshape(-1, 3), *capsules_in_world(PA10, q)).reshape(CAMERA.shape)
    on_obstacle = np.abs(np.linalg.norm(p_WPoints - centre_W, axis=-1) - radius) < 0.045
    arm_alone = np.isfinite(points[..., 2]) & ~on_obstacle
    # another link between the camera and the obstacle (or the arm out of view): not this test's case
    assume(on_obstacle.sum() > 100 and arm_alone.sum() > 100)
    params = CubeWorldParams(min_points=5)
    on_arm = arm_mask(points, X_WCamera, q)
    assert not on_arm[on_obstacle].any()  # the obstacle surface is >= 10 cm - noise from every link
    assert on_arm[arm_alone].all()
    assert np.all(clearance_W[on_arm] <= SelfFilterParams().margin_m)
    free = build_cube_world(points, ~on_arm, params)
    assert len(free) > 0
    obstacle_cubes = {tuple(i) for i in np.floor(points[on_obstacle] / CUBE_SIZE).astype(int).tolist()}
    assert {tuple(i) for i in free.indices.tolist()} <= obstacle_cubes  # no cube of the arm alone is left
    within_a_cube = radius + np.sqrt(3) * CUBE_SIZE + 0.03
    p_WCentroids = transform_points(X_WCamera, free.centroids)
    assert np.all(np.linalg.norm(p_WCentroids - centre_W, axis=1) < within_a_cube)
    above_floor = p_WCentroids[:, 2] >= ObstacleParams().min_height_m
    found = nearest_obstacle(free, X_WCamera, q)
    assert found.found == above_floor.any()
    if found.found:
        assert np.linalg.norm(found.p_WO - centre_W) < within_a_cube
        elbow = elbow_position(PA10, q)
        assert found.distance_m == pytest.approx(np.linalg.norm(found.p_WO - elbow))
        assert found.distance_m == pytest.approx(np.min(np.linalg.norm(p_WCentroids[above_floor] - elbow, axis=1)))


def test_disabled_self_filter_keeps_the_arm():
    rng = np.random.default_rng(1)
    q = random_configuration(rng)
    points = noisy_frame_points(q, rng)
    assert arm_mask(points, X_WC, q).any()
    assert not arm_mask(points, X_WC, q, params=SelfFilterParams(enabled=False)).any()


def test_margin_sets_how_far_from_the_capsules_a_point_is_the_arm():
    q = np.zeros(7)
    p_a, p_b, radii = capsules_in_world(PA10, q)
    forearm_mid = (p_a[5] + p_b[5]) / 2
    X_CW = inverse_pose(X_WC)
    for offset, kept_by_default in ((0.06 + 0.04, False), (0.06 + 0.06, True)):
        point_C = transform_points(X_CW, forearm_mid + [offset, 0.0, 0.0])
        points = np.full(CAMERA.shape + (3,), np.nan)
        u = int(round(CAMERA.fx * point_C[0] / point_C[2] + CAMERA.cx))
        v = int(round(CAMERA.fy * point_C[1] / point_C[2] + CAMERA.cy))
        points[v, u] = point_C  # at its own pixel, to within half a pixel
        assert arm_mask(points, X_WC, q)[v, u] == (not kept_by_default)
        assert not arm_mask(points, X_WC, q, params=SelfFilterParams(margin_m=0.0)).any()
        assert arm_mask(points, X_WC, q).sum() == int(not kept_by_default)


def test_the_range_margin_grows_with_the_square_of_the_depth():
    """A point 8 cm from the forearm, about 2.5 m from the camera, is the arm's with the range
    margin (5 + 0.007·2.5² ≈ 9.4 cm), not with the fixed 5 cm; about 0.9 m away (5.6 cm) it is
    not."""
    q = np.zeros(7)
    p_a, p_b, radii = capsules_in_world(PA10, q)
    forearm_mid = (p_a[5] + p_b[5]) / 2
    growing = SelfFilterParams(range_margin_m_per_m2=0.007)
    for camera_at, arm_with_range_margin in (([2.6, 0.0, forearm_mid[2] + 0.5], True),
                                             ([1.0, 0.0, forearm_mid[2] + 0.2], False)):
        X_WC_here = look_at(camera_at, forearm_mid)
        point_W = forearm_mid + [0.06 + 0.08, 0.0, 0.0]
        point_C = transform_points(inverse_pose(X_WC_here), point_W)
        points = np.full(CAMERA.shape + (3,), np.nan)
        u = int(round(CAMERA.fx * point_C[0] / point_C[2] + CAMERA.cx))
        v = int(round(CAMERA.fy * point_C[1] / point_C[2] + CAMERA.cy))
        points[v, u] = point_C
        assert not arm_mask(points, X_WC_here, q)[v, u]
        assert arm_mask(points, X_WC_here, q, params=growing)[v, u] == arm_with_range_margin


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_with_a_lateral_margin_every_arm_point_is_still_removed(seed):
    """Range noise moves a point along its own pixel's ray, so the ray's stretch within the
    margin still reaches the arm's surface: no lateral margin is needed for that."""
    rng = np.random.default_rng(seed)
    q = random_configuration(rng)
    points = noisy_frame_points(q, rng)
    along_ray = SelfFilterParams(lateral_margin_m=0.0)
    assert np.array_equal(arm_mask(points, X_WC, q, params=along_ray), np.isfinite(points[..., 2]))


def test_the_lateral_margin_keeps_a_hand_beside_the_arm_far_from_the_camera():
    """2.5 m from the camera, with the depth-grown margin (9.4 cm there): a point 5 cm beside
    the forearm, square to the camera's ray, is the arm's in every direction and kept with a
    3 cm lateral margin; a point 8 cm in front of it along the ray is the arm's either way."""
    q = np.zeros(7)
    p_a, p_b, radii = capsules_in_world(PA10, q)
    forearm_mid = (p_a[5] + p_b[5]) / 2
    X_WC_here = look_at([forearm_mid[0] + 2.5, forearm_mid[1], forearm_mid[2]], forearm_mid)
    every_way = SelfFilterParams(range_margin_m_per_m2=0.007)
    lateral = SelfFilterParams(range_margin_m_per_m2=0.007, lateral_margin_m=0.03)
    for offset_W, arm_with_lateral in (([0.0, radii[5] + 0.05, 0.0], False), ([radii[5] + 0.08, 0.0, 0.0], True)):
        point_C = transform_points(inverse_pose(X_WC_here), forearm_mid + np.array(offset_W))
        points = np.full(CAMERA.shape + (3,), np.nan)
        u = int(round(CAMERA.fx * point_C[0] / point_C[2] + CAMERA.cx))
        v = int(round(CAMERA.fy * point_C[1] / point_C[2] + CAMERA.cy))
        points[v, u] = point_C
        assert arm_mask(points, X_WC_here, q, params=every_way)[v, u]
        assert arm_mask(points, X_WC_here, q, params=lateral)[v, u] == arm_with_lateral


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


def test_bad_pose_configuration_or_points_raise():
    points = np.full(CAMERA.shape + (3,), np.nan)
    with pytest.raises(ValueError, match="NaN"):
        arm_mask(points, X_WC, np.full(7, np.nan))
    with pytest.raises(ValueError, match="shape"):
        arm_mask(points, X_WC, np.zeros(6))
    with pytest.raises(ValueError, match="points_C"):
        arm_mask(np.zeros((100, 3)), X_WC, np.zeros(7))
    skewed = X_WC.copy()
    skewed[:3, :3] *= 1.1
    with pytest.raises(ValueError, match="rotation"):
        nearest_obstacle(build_cube_world(np.zeros((0, 3))), skewed, np.zeros(7))


def test_the_broadcast_point_capsule_clearance_is_capsule_clearances_formula():
    rng = np.random.default_rng(5)
    points = rng.uniform(-1.0, 1.0, (6, 3))
    p_a, p_b, radii = capsules_in_world(PA10, rng.uniform(PA10.lower, PA10.upper))
    broadcast = point_capsule_clearance(points[:, None], p_a[None], p_b[None], radii)
    np.testing.assert_array_equal(broadcast, capsule_clearances(points, p_a, p_b, radii))
    one = point_capsule_clearance(points[0], p_a[2], p_b[2], radii[2])
    assert np.ndim(one) == 0 and one == broadcast[0, 2]


def test_the_ring_behind_the_outline_takes_the_arms_mixed_pixels_the_near_side_filter_leaves():
    """An arm whose outline bulges 3 cm beyond its capsules (as the meshes do, up to the
    lateral margin) before a wall, with mixed pixels on every depth jump: after the jump-edge
    filter that keeps the near side of a jump and the whole-arm law's self filter, no point is
    left within 10 cm of the arm with the ring behind the arm's outline; without it, some of
    the outline's pixels, pulled back towards the wall, are."""
    from drake_srs.perception import JumpEdgeParams, Sr4000Params, apply_sr4000_errors, jump_edge_filter

    camera_W, target_W = np.array([2.5, 0.8, 1.4]), np.array([0.0, 0.0, 0.7])
    normal = (camera_W - target_W) / np.linalg.norm(camera_W - target_W)
    wall = (target_W - 0.7 * normal, normal)
    strays = {True: 0, False: 0}
    for seed in range(3):
        rng = np.random.default_rng(seed)
        q = random_configuration(rng)
        p_a, p_b, radii = capsules_in_world(PA10, q)
        ideal = render_depth(CAMERA, X_WC, planes=[wall], capsules=(p_a, p_b, radii + 0.03))
        depth, amplitude = apply_sr4000_errors(ideal, CAMERA, Sr4000Params.ideal(mixed_pixels=True), rng)
        points = depth_to_points(depth, CAMERA)
        kept = jump_edge_filter(points, JumpEdgeParams(keep_near_side=True), amplitude)
        points_W = transform_points(X_WC, points.reshape(-1, 3))
        clearance = point_capsule_clearance(points_W[:, None], p_a[None], p_b[None], radii[None]).min(axis=1)
        for ring in strays:
            params = SelfFilterParams(range_margin_m_per_m2=0.007, lateral_margin_m=0.03, ring_behind_outline=ring)
            left = kept & ~arm_mask(points, X_WC, q, params=params)
            assert left.sum() > 20000  # the wall
            strays[ring] += int(np.count_nonzero(left.reshape(-1) & (clearance < 0.1)))
    assert strays[True] == 0 and strays[False] > 0, strays
