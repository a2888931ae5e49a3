"""The jump-edge filter keeps surfaces, removes mixed and sparse pixels; on real SR4000 frames it
removes flying pixels and, with the amplitude gate, wrapped ranges."""

import math

import numpy as np
import pytest
from tof_data import load_sr4000_dat

from drake_srs.perception import CameraIntrinsics, JumpEdgeParams, Sr4000Params, apply_sr4000_errors, depth_to_points
from drake_srs.perception import jump_edge_filter
from drake_srs.perception.scenes import look_at, render_depth

CAMERA = CameraIntrinsics()
LOOK_ALONG_X = look_at([0, 0, 0], [1, 0, 0])
ONLY_DISTANCE = JumpEdgeParams(max_neighbour_dz_m=math.inf, min_amplitude=0.0)
ONLY_DZ = JumpEdgeParams(max_mean_neighbour_distance_m=math.inf, min_amplitude=0.0)
ONLY_ANGLE = JumpEdgeParams(
    max_mean_neighbour_distance_m=math.inf, max_neighbour_dz_m=math.inf, angle_test=True, min_amplitude=0.0
)
ONLY_AMPLITUDE = JumpEdgeParams(max_mean_neighbour_distance_m=math.inf, max_neighbour_dz_m=math.inf)


def plane(distance_m, tilt_rad=0.0, about="vertical"):
    """A plane crossing the optical axis at distance_m, its normal tilted by tilt_rad about the
    image's vertical or horizontal axis."""
    tilt = [0.0, math.sin(tilt_rad), 0.0] if about == "vertical" else [0.0, 0.0, math.sin(tilt_rad)]
    normal = np.array([-math.cos(tilt_rad), 0.0, 0.0]) + tilt
    return render_depth(CAMERA, LOOK_ALONG_X, planes=[([distance_m, 0, 0], normal)])


def sphere_before_wall(sphere_at_m, wall_at_m):
    wall = ([wall_at_m, 0, 0], [-1, 0, 0])
    sphere = ([sphere_at_m, 0.1, 0.05], 0.25 * sphere_at_m)
    return render_depth(CAMERA, LOOK_ALONG_X, planes=[wall], spheres=[sphere])


@pytest.mark.parametrize("distance_m", [1.0, 2.0, 3.0, 4.0, 5.0])
@pytest.mark.parametrize("tilt_deg, about", [(0, "vertical"), (60, "vertical"), (60, "horizontal")])
def test_flat_and_tilted_planes_are_kept(distance_m, tilt_deg, about):
    points = depth_to_points(plane(distance_m, math.radians(tilt_deg), about), CAMERA)
    in_range = (points[..., 2] >= 1.0) & (points[..., 2] <= 5.0)  # a 60 deg plane spans 2-14 m
    assert in_range.sum() > 5000
    for params in (JumpEdgeParams(), JumpEdgeParams(angle_test=True)):
        assert jump_edge_filter(points, params)[in_range].all()


def test_noisy_planes_are_mostly_kept():
    rng = np.random.default_rng(0)
    for distance_m in (1.0, 2.0, 3.0):
        depth, amplitude = apply_sr4000_errors(plane(distance_m, math.radians(45)), CAMERA, Sr4000Params(), rng)
        points = depth_to_points(depth, CAMERA)
        near = (points[..., 2] >= 1.0) & (points[..., 2] <= 3.0)
        assert jump_edge_filter(points, JumpEdgeParams(), amplitude)[near].mean() > 0.9


@pytest.mark.parametrize("sphere_at_m, wall_at_m", [(1.5, 3.0), (2.0, 5.0), (1.0, 8.0)])
def test_mixed_pixels_are_removed(sphere_at_m, wall_at_m):
    ideal = sphere_before_wall(sphere_at_m, wall_at_m)
    rng = np.random.default_rng(1)
    depth, amplitude = apply_sr4000_errors(ideal, CAMERA, Sr4000Params.ideal(mixed_pixels=True), rng)
    mixed = np.abs(depth - ideal) > 0.02
    assert mixed.sum() > 300
    points = depth_to_points(depth, CAMERA)
    for params in (JumpEdgeParams(), ONLY_DZ, ONLY_DISTANCE, ONLY_ANGLE):
        keep = jump_edge_filter(points, params, amplitude)
        assert not keep[mixed].any(), params
        assert keep[~mixed].mean() > 0.95, params


NEAR_SIDE = JumpEdgeParams(keep_near_side=True, min_amplitude=0.0)


def small_ball_before_wall(ball_at_m=2.5, radius_m=0.043, wall_at_m=4.0):
    """A hand-sized ball a few pixels across, the whole-arm campaigns' case, and its pixels."""
    wall = ([wall_at_m, 0, 0], [-1, 0, 0])
    ideal = render_depth(CAMERA, LOOK_ALONG_X, planes=[wall], spheres=[([ball_at_m, 0, 0], radius_m)])
    return ideal, ideal < 0.5 * (ball_at_m + wall_at_m)


def neighbourhood(image: np.ndarray, fill) -> np.ndarray:
    """(9, H, W): each pixel's 3×3 neighbourhood (itself included), `fill` beyond the image."""
    padded = np.pad(image, 1, constant_values=fill)
    height, width = image.shape
    return np.stack([padded[1 + dv:1 + dv + height, 1 + du:1 + du + width] for dv in (-1, 0, 1) for du in (-1, 0, 1)])


def test_near_side_keeps_a_small_balls_rim_and_drops_the_wall_behind_it():
    ideal, ball = small_ball_before_wall()
    points = depth_to_points(ideal, CAMERA)
    paper, near_side = jump_edge_filter(points, JumpEdgeParams(min_amplitude=0.0)), jump_edge_filter(points, NEAR_SIDE)
    assert 20 <= ball.sum() <= 60
    assert paper[ball].sum() < 0.5 * ball.sum()  # the paper's filter erodes the rim: most of it
    assert near_side[ball].all()
    wall_rim = neighbourhood(ball, False).any(axis=0) & ~ball  # its 8-neighbours
    assert wall_rim.sum() > 10 and not near_side[wall_rim].any() and not paper[wall_rim].any()
    assert near_side[~ball & ~wall_rim].all()


def test_near_side_drops_a_boundary_pixel_its_mixed_return_pulled_back():
    """A patch at 2 m before a wall at 4 m: a boundary pixel pulled back 8 cm (less than Z_th)
    would cast its shadow 8 cm deeper; it goes, one pulled back 2 cm (a limb's own slope)
    stays, and so does one 8 cm back inside the patch, where no jump is."""
    depth = np.full(CAMERA.shape, 4.0, np.float32)
    depth[40:60, 40:60] = 2.0
    depth[40, 45], depth[40, 50], depth[50, 50] = 2.08, 2.02, 2.08
    keep = jump_edge_filter(depth_to_points(depth, CAMERA), NEAR_SIDE)
    assert not keep[40, 45] and keep[40, 50] and keep[50, 50]
    assert keep[41:60, 40:60].all() and keep[40, 40:44].all()


@pytest.mark.parametrize("ball_at_m, wall_at_m", [(1.5, 3.0), (2.5, 4.0), (1.0, 8.0)])
def test_near_side_drops_every_pixel_strayed_behind_its_foreground(ball_at_m, wall_at_m):
    """With mixed pixels, a kept pixel lies no more than Z_th behind the nearest surface among
    its 3×3 neighbourhood (a mixed pixel is strung between its foreground and background); the
    flying pixels between, more than Z_th from both, all go."""
    ideal, _ = small_ball_before_wall(ball_at_m, 0.1 * ball_at_m, wall_at_m)
    depth, amplitude = apply_sr4000_errors(ideal, CAMERA, Sr4000Params.ideal(mixed_pixels=True), np.random.default_rng(2))
    assert (np.abs(depth - ideal) > 0.02).sum() > 20
    keep = jump_edge_filter(depth_to_points(depth, CAMERA), NEAR_SIDE, amplitude)
    nearest = neighbourhood(ideal, np.inf).min(axis=0)
    assert np.all(depth[keep] <= nearest[keep] + NEAR_SIDE.max_neighbour_dz_m + 1e-4)
    assert not keep[flying_pixels(depth, NEAR_SIDE.max_neighbour_dz_m)].any()


def test_nan_neighbours_are_ignored_and_isolated_points_dropped():
    depth = np.full(CAMERA.shape, np.nan, np.float32)
    depth[10:30, 10:30] = 2.0  # a patch: its border pixels have NaN neighbours
    depth[60, 60] = 2.0  # alone
    depth[80, 80:82] = 2.0  # a pair
    keep = jump_edge_filter(depth_to_points(depth, CAMERA))
    assert keep[10:30, 10:30].all()
    assert not keep[60, 60]
    assert keep[80, 80:82].all()
    assert keep.sum() == 400 + 2


def test_sparse_points_are_dropped_by_their_mean_neighbour_distance():
    depth = np.full(CAMERA.shape, 2.0, np.float32)
    depth[40, 40] = 2.4  # 0.4 m from all 8 neighbours
    points = depth_to_points(depth, CAMERA)
    assert not jump_edge_filter(points, ONLY_DISTANCE)[40, 40]
    lenient = JumpEdgeParams(max_mean_neighbour_distance_m=0.5, max_neighbour_dz_m=math.inf)
    assert jump_edge_filter(points, lenient)[40, 40]


def test_neighbours_of_a_jump_are_dropped_by_their_largest_dz():
    depth = np.full(CAMERA.shape, 2.0, np.float32)
    depth[40, 40] = 2.2
    keep = jump_edge_filter(depth_to_points(depth, CAMERA), ONLY_DZ)
    assert keep.sum() == keep.size - 9  # the point and its 8 neighbours
    assert not keep[39:42, 39:42].any()


def test_amplitude_gate_drops_dark_pixels_and_leaves_them_out_as_neighbours():
    depth = np.full(CAMERA.shape, 2.0, np.float32)
    depth[50, 50] = 0.3  # a wrapped range, dark
    amplitude = np.full(CAMERA.shape, 1000.0, np.float32)
    amplitude[50, 50] = 5.0
    points = depth_to_points(depth, CAMERA)
    keep = jump_edge_filter(points, JumpEdgeParams(), amplitude)
    assert keep.sum() == keep.size - 1 and not keep[50, 50]
    assert jump_edge_filter(points, ONLY_AMPLITUDE, amplitude).sum() == keep.size - 1
    assert jump_edge_filter(points, JumpEdgeParams(min_amplitude=0.0), amplitude).sum() == keep.size - 9


def test_disabled_filter_keeps_every_finite_point():
    depth = sphere_before_wall(1.5, 3.0)
    depth[5, 5] = np.nan
    points = depth_to_points(depth, CAMERA)
    off = JumpEdgeParams(enabled=False)
    np.testing.assert_array_equal(jump_edge_filter(points, off, np.zeros(CAMERA.shape)), np.isfinite(depth))
    no_tests = JumpEdgeParams(max_mean_neighbour_distance_m=math.inf, max_neighbour_dz_m=math.inf, min_amplitude=0)
    np.testing.assert_array_equal(jump_edge_filter(points, no_tests), np.isfinite(depth))


def test_bad_shapes_raise():
    with pytest.raises(ValueError, match="H, W, 3"):
        jump_edge_filter(np.zeros((144, 176)))
    with pytest.raises(ValueError, match="amplitude"):
        jump_edge_filter(np.zeros((144, 176, 3)), amplitude=np.zeros((10, 10)))


@pytest.mark.parametrize("field, value", [("max_neighbour_dz_m", 0.0), ("max_mean_neighbour_distance_m", -1.0),
                                          ("max_edge_angle_rad", math.nan), ("near_side_max_dz_m", -0.01),
                                          ("min_amplitude", -1.0)])
def test_bad_params_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        JumpEdgeParams(**{field: value})


# Real SR4000 frames (camera still, indoor lab, far wall of boxes at ~4.6 m, 30 MHz).
REAL_FRAMES = ["Y1_frm_0001", "Y2_frm_0001", "Y3_frm_0001", "Y4_frm_0001"]


def flying_pixels(z: np.ndarray, gap_m: float = 0.3) -> np.ndarray:
    """Pixels strung between their two horizontal or two vertical neighbours, more than gap_m
    from both: the mixed pixels of a depth jump."""
    flying = np.zeros(z.shape, bool)
    for before, centre, after, target in (
        (z[:, :-2], z[:, 1:-1], z[:, 2:], flying[:, 1:-1]),
        (z[:-2], z[1:-1], z[2:], flying[1:-1]),
    ):
        low, high = np.minimum(before, after), np.maximum(before, after)
        target |= (centre > low + gap_m) & (centre < high - gap_m)
    return flying


@pytest.mark.parametrize("name", REAL_FRAMES)
def test_real_flying_pixels_are_removed_by_the_geometric_tests(name):
    frame = load_sr4000_dat(name)
    z = frame.points_C[..., 2]
    bright_flying = flying_pixels(z) & (frame.amplitude >= 100)  # the amplitude gate lets them through
    assert bright_flying.sum() > 200
    for params in (JumpEdgeParams(min_amplitude=0.0), NEAR_SIDE):
        keep = jump_edge_filter(frame.points_C, params)
        assert keep[bright_flying].mean() < 0.01, params


@pytest.mark.parametrize("name", REAL_FRAMES)
def test_real_wrapped_pixels_are_rejected_by_the_amplitude_gate(name):
    frame = load_sr4000_dat(name)
    wrapped = frame.points_C[..., 2] < 0.5  # the far room folded back by the 5 m ambiguity
    assert wrapped.sum() > 200
    gated = jump_edge_filter(frame.points_C, ONLY_AMPLITUDE, frame.amplitude)
    assert not gated[wrapped].any()
    assert gated[~wrapped].mean() > 0.7


@pytest.mark.parametrize("name", REAL_FRAMES)
def test_real_floor_and_far_wall_are_kept(name):
    frame = load_sr4000_dat(name)
    keep = jump_edge_filter(frame.points_C, JumpEdgeParams(), frame.amplitude)
    assert keep[110:144, 20:160].mean() > 0.95  # the floor in front of the camera
    assert keep[5:75, 40:80].mean() > 0.7  # the wall of boxes at 4.6 m, 2-3 cm noise
