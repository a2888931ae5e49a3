"""The cube-world counts points per lattice cube exactly like the paper's kd-tree search over
the cubes of the viewing pyramid (reference.py)."""

import math

import numpy as np
import pytest
from tof_data import load_sr4000_dat

from drake_srs.kinematics import PA10, capsules_in_world
from drake_srs.perception import (
    CameraIntrinsics,
    CubeWorldParams,
    JumpEdgeParams,
    Sr4000Params,
    apply_sr4000_errors,
    arm_mask,
    build_cube_world,
    depth_to_points,
    grid_points,
    jump_edge_filter,
)
from drake_srs.perception.reference import pyramid_cube_indices, reference_cube_world
from drake_srs.perception.scenes import look_at, render_depth

CAMERA = CameraIntrinsics()


def assert_same_cubes(ours, reference):
    np.testing.assert_array_equal(ours.indices, reference.indices)
    np.testing.assert_array_equal(ours.counts, reference.counts)
    np.testing.assert_allclose(ours.centroids, reference.centroids, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ours.centres, reference.centres, rtol=1e-12, atol=1e-12)


def points_in_pyramid(rng, n, range_m=8.0, camera=CAMERA):
    """n random points inside the camera's viewing pyramid, denser near the camera."""
    z = range_m * rng.uniform(0, 1, n) ** 2
    x = z * math.tan(camera.fov_x / 2) * rng.uniform(-1, 1, n)
    y = z * math.tan(camera.fov_y / 2) * rng.uniform(-1, 1, n)
    return np.stack([x, y, z], axis=1)


LAB_Q = np.array([0.3, 0.6, 0.0, 1.2, 0.0, 0.5, 0.0])
LAB_X_WC = look_at([2.2, 0.5, 1.2], [0.0, 0.0, 0.6])


def lab_frame(seed=0):
    """An SR4000-like frame of the arm at LAB_Q in a room seen from LAB_X_WC, with noise and
    mixed pixels: (points, jump-edge keep mask)."""
    depth = render_depth(
        CAMERA, LAB_X_WC, planes=[([0, 0, 0], [0, 0, 1]), ([-4.0, 0, 0], [1, 0, 0])],
        capsules=capsules_in_world(PA10, LAB_Q),
    )
    depth, amplitude = apply_sr4000_errors(depth, CAMERA, Sr4000Params(), np.random.default_rng(seed))
    points = depth_to_points(depth, CAMERA)
    return points, jump_edge_filter(points, JumpEdgeParams(), amplitude)


def test_counts_and_centroids_of_hand_made_points():
    points = np.array(
        [[0.01, 0.02, 1.01], [0.05, 0.05, 1.05], [0.09, 0.01, 1.09], [-0.01, 0.0, 1.0], [0.5, 0.5, 2.0]]
    )
    cubes = build_cube_world(points, params=CubeWorldParams(min_points=1))
    np.testing.assert_array_equal(cubes.indices, [[-1, 0, 10], [0, 0, 10], [5, 5, 20]])
    np.testing.assert_array_equal(cubes.counts, [1, 3, 1])
    np.testing.assert_allclose(cubes.centroids[1], points[:3].mean(axis=0))
    np.testing.assert_allclose(cubes.centres[1], [0.05, 0.05, 1.05])
    assert cubes.cube_size == 0.1
    dense = build_cube_world(points, params=CubeWorldParams(min_points=3))
    np.testing.assert_array_equal(dense.indices, [[0, 0, 10]])


def test_range_of_view_is_on_z_depth():
    points = np.array([[0.0, 0.0, 7.95], [3.0, 0.0, 7.95], [0.0, 0.0, 8.0], [0.0, 0.0, -1.0], [0.0, 0.0, 0.0]])
    kept = grid_points(points, params=CubeWorldParams())
    np.testing.assert_array_equal(kept, points[:2])  # radial 8.5 m is in; z >= 8 m and z <= 0 are out


def test_pixel_stride_takes_every_nth_row_and_column_or_every_nth_pixel():
    points = depth_to_points(np.full(CAMERA.shape, 2.0, np.float32), CAMERA)
    assert len(grid_points(points, params=CubeWorldParams(pixel_stride=1))) == 144 * 176
    assert len(grid_points(points, params=CubeWorldParams(pixel_stride=4))) == 36 * 44
    np.testing.assert_array_equal(
        grid_points(points, params=CubeWorldParams(pixel_stride=4)), points[::4, ::4].reshape(-1, 3)
    )
    flat = grid_points(points, params=CubeWorldParams(pixel_stride=5, stride_flat=True))
    np.testing.assert_array_equal(flat, points.reshape(-1, 3)[::5])


def test_keep_mask_and_invalid_points_are_left_out():
    points = depth_to_points(np.full(CAMERA.shape, 2.0, np.float32), CAMERA).copy()
    keep = np.ones(CAMERA.shape, bool)
    keep[:, :88] = False
    points[0, 100] = np.nan
    assert len(grid_points(points, keep)) == 144 * 88 - 1


def test_too_few_points_give_an_empty_cube_world():
    assert len(build_cube_world(np.zeros((0, 3)))) == 0
    assert len(build_cube_world(np.full((144, 176, 3), np.nan))) == 0
    cubes = build_cube_world(np.array([[0.0, 0.0, 1.0]] * 19))
    assert len(cubes) == 0 and cubes.centroids.shape == (0, 3)


@pytest.mark.parametrize("seed", range(5))
def test_same_cubes_as_the_reference_on_random_points(seed):
    rng = np.random.default_rng(seed)
    points = points_in_pyramid(rng, 30000)
    points[rng.uniform(size=len(points)) < 0.01] = np.nan
    for params in (
        CubeWorldParams(),
        CubeWorldParams(cube_size_m=0.05, min_points=3),
        CubeWorldParams(range_of_view_m=3.0),
    ):
        ours = build_cube_world(points, params=params)
        assert len(ours) > 10
        assert_same_cubes(ours, reference_cube_world(points, params=params))


def test_same_cubes_as_the_reference_on_lattice_faces():
    """Points exactly on cube faces and edges go to the cube above, as floor does."""
    rng = np.random.default_rng(3)
    faces = np.round(points_in_pyramid(rng, 5000, range_m=3.0) / 0.1) * 0.1
    x, y, z = faces.T
    in_view = (np.abs(x) <= z * math.tan(CAMERA.fov_x / 2)) & (np.abs(y) <= z * math.tan(CAMERA.fov_y / 2))
    faces = faces[in_view & (z > 0)]
    assert len(faces) > 3000
    params = CubeWorldParams(min_points=1)
    assert_same_cubes(build_cube_world(faces, params=params), reference_cube_world(faces, params=params))


def test_same_cubes_as_the_reference_on_an_emulated_frame():
    points, keep = lab_frame()
    off_arm = keep & ~arm_mask(points, LAB_X_WC, LAB_Q)  # the module's mask: the arm is out too
    assert off_arm.sum() < keep.sum()
    for params in (CubeWorldParams(), CubeWorldParams(pixel_stride=2, min_points=5)):
        for mask in (keep, off_arm):
            ours = build_cube_world(points, mask, params)
            assert len(ours) > 50
            assert_same_cubes(ours, reference_cube_world(points, mask, params))


def test_same_cubes_as_the_reference_on_a_real_frame():
    frame = load_sr4000_dat("Y1_frm_0001")
    keep = jump_edge_filter(frame.points_C, JumpEdgeParams(), frame.amplitude)
    # The SR4000 lens is wider than a Drake pinhole of 34.6 deg: give the reference a pyramid
    # that holds every point of the frame.
    slope = np.nanmax(np.abs(frame.points_C[..., 1] / frame.points_C[..., 2])[keep])
    lens = CameraIntrinsics(176, 144, 2 * math.atan(1.1 * slope * 176 / 144))
    params = CubeWorldParams(cube_size_m=0.1, min_points=10)
    ours = build_cube_world(frame.points_C, keep, params)
    assert len(ours) > 100
    assert_same_cubes(ours, reference_cube_world(frame.points_C, keep, params, lens))


def test_reference_refuses_points_outside_its_pyramid():
    with pytest.raises(ValueError, match="outside the viewing pyramid"):
        reference_cube_world(np.array([[5.0, 0.0, 1.0]] * 30))


def test_the_pyramid_of_eq_1_holds_about_1e5_cubes():
    camera_45deg = CameraIntrinsics(100, 100, math.radians(45.0))
    n = len(pyramid_cube_indices(camera_45deg, CubeWorldParams()))
    assert 1e5 < n < 1.5e5  # eq 1: 102554 (a pyramid of about 45 deg, 8 m, 10 cm)


def test_select_keeps_the_cubes_of_a_mask():
    points, keep = lab_frame()
    cubes = build_cube_world(points, keep)
    near = cubes.centroids[:, 2] < 3.0
    subset = cubes.select(near)
    assert 0 < len(subset) < len(cubes)
    np.testing.assert_array_equal(subset.counts, cubes.counts[near])
    np.testing.assert_array_equal(subset.indices, cubes.indices[near])


def test_bad_parameters_and_shapes_raise():
    for bad in (dict(cube_size_m=0.0), dict(min_points=0), dict(range_of_view_m=-1.0), dict(pixel_stride=0)):
        with pytest.raises(ValueError):
            CubeWorldParams(**bad)
    with pytest.raises(ValueError, match="points_C"):
        build_cube_world(np.zeros((10, 2)))
    with pytest.raises(ValueError, match="keep"):
        build_cube_world(np.zeros((144, 176, 3)), np.ones((10, 10), bool))


def brute_force_cubes(points, params):
    """{lattice index: (count, centroid)} by a Python dict, for cube worlds of any extent."""
    cells = {}
    for p in grid_points(points, params=params):
        cells.setdefault(tuple(np.floor(p / params.cube_size_m).astype(int)), []).append(p)
    return {k: (len(v), np.mean(v, axis=0)) for k, v in cells.items() if len(v) >= params.min_points}


@pytest.mark.parametrize("spread_m", [0.2, 1.0, 3000.0])  # each of the three counting paths
def test_same_cubes_as_brute_force_whatever_the_extent(spread_m):
    rng = np.random.default_rng(4)
    clusters = rng.uniform(-spread_m, spread_m, (40, 3))
    clusters[:, 2] = rng.uniform(0.5, 7.5, 40)
    points = np.repeat(clusters, 30, axis=0) + rng.normal(scale=0.03, size=(1200, 3))
    params = CubeWorldParams(min_points=5)
    cubes = build_cube_world(points, params=params)
    expected = brute_force_cubes(points, params)
    assert len(cubes) == len(expected) > 20
    for index, count, centroid in zip(cubes.indices.tolist(), cubes.counts, cubes.centroids):
        assert expected[tuple(index)][0] == count
        np.testing.assert_allclose(expected[tuple(index)][1], centroid, rtol=1e-12)


@pytest.mark.parametrize("spread_m", [0.2, 1.0, 3000.0])
def test_octants_are_the_occupied_cubes_of_half_the_edge_inside_each_cube(spread_m):
    """Also on points exactly on the half-edge lattice's faces, where a floor could go either way."""
    rng = np.random.default_rng(5)
    clusters = rng.uniform(-spread_m, spread_m, (40, 3))
    clusters[:, 2] = rng.uniform(0.5, 7.5, 40)
    points = np.repeat(clusters, 30, axis=0) + rng.normal(scale=0.03, size=(1200, 3))
    points[::7] = np.round(points[::7] / 0.05) * 0.05
    params = CubeWorldParams(min_points=5)
    cubes = build_cube_world(points, params=params, octants=True)
    fine = {}
    for p in grid_points(points, params=params):
        index = np.floor(p / (params.cube_size_m / 2)).astype(int)
        fine.setdefault(tuple(index // 2), set()).add(tuple(index))
    assert cubes.octants.shape == (len(cubes), 8) and cubes.octants.any(axis=1).all()
    centres, owner = cubes.octant_centres()
    assert len(centres) == cubes.octants.sum() > len(cubes)
    for m, index in enumerate(cubes.indices.tolist()):
        expected = sorted(fine[tuple(index)])
        np.testing.assert_allclose(centres[owner == m], (np.array(expected) + 0.5) * params.cube_size_m / 2, atol=1e-12)
    same = build_cube_world(points, params=params)
    np.testing.assert_array_equal(same.counts, cubes.counts)  # the octants change nothing else
    assert same.octants is None


def test_octants_go_with_select_and_are_asked_for():
    points, keep = lab_frame()
    cubes = build_cube_world(points, keep, octants=True)
    near = cubes.centroids[:, 2] < 3.0
    np.testing.assert_array_equal(cubes.select(near).octants, cubes.octants[near])
    assert build_cube_world(points[:1], octants=True).octants.shape == (0, 8)  # too few points: empty, with octants
    with pytest.raises(ValueError, match="octants=True"):
        build_cube_world(points, keep).octant_centres()


def brute_force_block_cubes(points, params):
    """{lattice index: count} of the cubes holding a point that hold NP points or lie in a
    2×2×2 block of cubes holding NP points none of whose cubes holds NP, by Python dicts."""
    cells = {}
    for p in grid_points(points, params=params):
        key = tuple(np.floor(p / params.cube_size_m).astype(int))
        cells[key] = cells.get(key, 0) + 1

    def split(corner):
        counts = [cells.get((corner[0] + i, corner[1] + j, corner[2] + k), 0)
                  for i in (0, 1) for j in (0, 1) for k in (0, 1)]
        return sum(counts) >= params.min_points and max(counts) < params.min_points

    return {key: n for key, n in cells.items()
            if n >= params.min_points or any(split((key[0] - i, key[1] - j, key[2] - k))
                                             for i in (0, 1) for j in (0, 1) for k in (0, 1))}


@pytest.mark.parametrize("spread_m", [0.2, 1.0, 3000.0])  # each of the counting paths
def test_counted_by_blocks_the_cubes_are_brute_forces(spread_m):
    rng = np.random.default_rng(6)
    clusters = rng.uniform(-spread_m, spread_m, (60, 3))
    clusters[:, 2] = rng.uniform(0.5, 7.5, 60)
    sizes = rng.integers(1, 12, 60)  # some clusters too small for a cube, some for any block
    points = np.concatenate([c + rng.normal(scale=0.03, size=(n, 3)) for c, n in zip(clusters, sizes)])
    params = CubeWorldParams(min_points=6, count_blocks=True)
    cubes = build_cube_world(points, params=params, octants=True)
    expected = brute_force_block_cubes(points, params)
    assert {tuple(i) for i in cubes.indices.tolist()} == set(expected)
    assert dict(zip(map(tuple, cubes.indices.tolist()), cubes.counts.tolist())) == expected
    per_cube = build_cube_world(points, params=CubeWorldParams(min_points=6))
    assert len(per_cube) < len(cubes)  # the blocks found cubes the paper's count does not


def test_a_ball_smaller_than_a_cube_split_by_the_lattice_counts_whole_and_lone_points_do_not():
    rng = np.random.default_rng(7)
    corner = np.array([0.3, -0.2, 2.5])  # a corner of the 10 cm lattice
    ball = corner + rng.normal(size=(24, 3)) * 0.02  # 24 points over the 8 cubes at the corner
    lone = np.array([[1.05, 0.55, 3.05], [-0.65, 0.35, 4.05], [0.45, 0.85, 5.55]])  # far apart
    hand = np.array([1.55, 0.55, 3.55]) + rng.uniform(-0.04, 0.04, (30, 3))  # one cube of 30
    stray = np.array([[1.65, 0.55, 3.55]])  # a point in the next cube
    points = np.concatenate([ball, lone, hand, stray])
    per_cube = build_cube_world(points, params=CubeWorldParams(min_points=8))
    blocks = build_cube_world(points, params=CubeWorldParams(min_points=8, count_blocks=True))
    assert len(per_cube) == 1  # the hand's cube alone: no cube of the ball holds 8
    assert blocks.counts.sum() == 24 + 30 and len(blocks) >= 5  # every cube of the ball; no lone or stray point
