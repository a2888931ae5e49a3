"""process_frame end to end: it finds the obstacle near the elbow and not the arm itself, never
crashes on bad frames, refuses malformed inputs, and works on real SR4000 points."""

import math

import numpy as np
import pytest
from tof_data import load_sr4000_dat

from drake_srs.kinematics import PA10, capsules_in_world, elbow_position
from drake_srs.perception import (
    CameraIntrinsics,
    PerceptionParams,
    SelfFilterParams,
    Sr4000Params,
    apply_sr4000_errors,
    capsule_clearance,
    process_frame,
    process_points,
    transform_points,
)
from drake_srs.perception.frames import inverse_pose
from drake_srs.perception.obstacle import ObstacleParams
from drake_srs.perception.scenes import look_at, render_depth

CAMERA = CameraIntrinsics()
Q = np.array([0.3, 0.6, 0.0, 1.2, 0.0, 0.5, 0.0])
X_WC = look_at([2.2, 0.5, 1.2], [0.0, 0.0, 0.6])
ROOM = [([0, 0, 0], [0, 0, 1]), ([-4.0, 0, 0], [1, 0, 0])]  # floor, and a wall behind the arm


def emulated_frame(spheres=(), seed=0, planes=ROOM, q=Q):
    depth = render_depth(CAMERA, X_WC, planes=planes, spheres=list(spheres), capsules=capsules_in_world(PA10, q))
    return apply_sr4000_errors(depth, CAMERA, Sr4000Params(), np.random.default_rng(seed))


@pytest.mark.parametrize("seed", range(3))
def test_finds_a_ball_beside_the_elbow_in_an_emulated_frame(seed):
    elbow = elbow_position(PA10, Q)
    ball = (elbow + [0.0, 0.3, 0.0], 0.08)
    depth, amplitude = emulated_frame([ball], seed)
    result = process_frame(depth, X_WC, Q, amplitude=amplitude)
    assert result.found
    assert np.linalg.norm(result.p_WO - ball[0]) < ball[1] + 0.1
    assert result.distance_m == pytest.approx(np.linalg.norm(result.p_WO - elbow))
    assert result.distance_m < 0.3
    assert result.points_C.shape == (144, 176, 3) and result.keep.shape == (144, 176)
    assert result.arm.sum() > 100  # the arm is in view, and its pixels are not kept
    np.testing.assert_array_equal(result.keep, result.jump_edge_keep & ~result.arm)
    assert len(result.free_cubes) < len(result.cubes)


def test_the_arm_is_not_its_own_obstacle():
    depth, amplitude = emulated_frame(planes=[([-4.0, 0, 0], [1, 0, 0])])  # only the arm near the elbow
    with_filter = process_frame(depth, X_WC, Q, amplitude=amplitude)
    assert not with_filter.found
    no_filter = PerceptionParams(self_filter=SelfFilterParams(enabled=False))
    without = process_frame(depth, X_WC, Q, amplitude=amplitude, params=no_filter)
    assert without.found and without.distance_m < 0.15
    assert with_filter.arm.any() and not without.arm.any()
    np.testing.assert_array_equal(without.keep, without.jump_edge_keep)
    p_a, p_b, radii = capsules_in_world(PA10, Q)
    assert capsule_clearance(without.p_WO[None], p_a, p_b, radii)[0] < 0.03


def test_the_floor_is_not_an_obstacle_unless_asked():
    depth, amplitude = emulated_frame()
    assert not process_frame(depth, X_WC, Q, amplitude=amplitude).found  # only the floor is near
    everything = PerceptionParams(obstacle=ObstacleParams(min_height_m=-np.inf))
    result = process_frame(depth, X_WC, Q, amplitude=amplitude, params=everything)
    p_a, p_b, radii = capsules_in_world(PA10, Q)
    assert result.found  # the floor is within 1 m of the elbow
    assert result.p_WO[2] < ObstacleParams().min_height_m
    assert capsule_clearance(result.p_WO[None], p_a, p_b, radii)[0] > SelfFilterParams().margin_m
    free_W = transform_points(X_WC, result.free_cubes.centroids)
    assert np.all(capsule_clearance(free_W, p_a, p_b, radii) > SelfFilterParams().margin_m)


BAD_FRAMES = {
    "all NaN": np.full(CAMERA.shape, np.nan, np.float32),
    "all zero (too close)": np.zeros(CAMERA.shape, np.float32),
    "all +inf (too far)": np.full(CAMERA.shape, np.inf, np.float32),
    "all -inf": np.full(CAMERA.shape, -np.inf, np.float32),
    "saturated at the range of view": np.full(CAMERA.shape, 8.0, np.float32),
    "saturated at the unambiguous range": np.full(CAMERA.shape, 9.993, np.float32),
    "empty scene": render_depth(CAMERA, X_WC),
}


@pytest.mark.parametrize("name", BAD_FRAMES)
@pytest.mark.parametrize("with_amplitude", [False, True])
def test_bad_frames_find_nothing_and_do_not_crash(name, with_amplitude):
    depth = BAD_FRAMES[name]
    amplitude = np.zeros(CAMERA.shape, np.float32) if with_amplitude else None
    result = process_frame(depth, X_WC, Q, amplitude=amplitude)
    assert not result.found
    assert np.all(np.isnan(result.p_WO)) and result.p_WO.shape == (3,)
    assert result.distance_m == math.inf


def test_bad_frames_through_the_error_model_find_nothing():
    rng = np.random.default_rng(0)
    for name, depth in BAD_FRAMES.items():
        measured, amplitude = apply_sr4000_errors(depth, CAMERA, Sr4000Params(), rng)
        assert not process_frame(measured, X_WC, Q, amplitude=amplitude).found, name


@pytest.mark.parametrize(
    "depth, message",
    [
        (np.ones((144, 175), np.float32), r"\(144, 176\)"),
        (np.ones((144, 176, 1), np.float32), r"\(144, 176\)"),
        (np.ones(144 * 176, np.float32), r"\(144, 176\)"),
        (np.ones((144, 176), np.uint16), "floating-point"),
        (np.ones((144, 176), bool), "floating-point"),
    ],
)
def test_malformed_depth_raises(depth, message):
    with pytest.raises(ValueError, match=message):
        process_frame(depth, X_WC, Q)


def test_malformed_configuration_or_pose_raises():
    depth = np.full(CAMERA.shape, 3.0, np.float32)
    with pytest.raises(ValueError, match="NaN"):
        process_frame(depth, X_WC, np.r_[Q[:6], np.nan])
    with pytest.raises(ValueError, match="shape"):
        process_frame(depth, X_WC, Q[:6])
    for bad in (np.eye(3), np.full((4, 4), np.nan), np.diag([1.0, 1.0, -1.0, 1.0]), 2 * np.eye(4)):
        with pytest.raises(ValueError, match="X_WC"):
            process_frame(depth, bad, Q)


def test_other_resolutions_take_their_intrinsics():
    camera = CameraIntrinsics(640, 480)
    depth = render_depth(camera, X_WC, planes=ROOM, capsules=capsules_in_world(PA10, Q))
    result = process_frame(depth, X_WC, Q, params=PerceptionParams(intrinsics=camera))
    assert result.keep.shape == (480, 640) and len(result.cubes) > len(result.free_cubes) > 0


# A real SR4000 frame: no arm in it, so put a virtual one before the wall of boxes at 4.6 m.
def real_frame_with_an_elbow_before_the_wall(gap_m=0.5):
    frame = load_sr4000_dat("Y1_frm_0001")
    wall_C = np.median(frame.points_C[5:75, 40:80].reshape(-1, 3), axis=0)
    q = np.zeros(7)  # the arm straight up, parallel to the wall, the elbow gap_m in front of it
    X_WC = np.eye(4)
    X_WC[:3, :3] = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]  # image up (-y of C) is up (+z of W)
    X_WC[:3, 3] = elbow_position(PA10, q) - X_WC[:3, :3] @ (wall_C - [0.0, 0.0, gap_m])
    return frame, wall_C, q, X_WC


def test_real_frame_the_far_wall_is_found_where_its_points_are():
    frame, wall_C, q, X_WC = real_frame_with_an_elbow_before_the_wall()
    result = process_points(frame.points_C, X_WC, q, amplitude=frame.amplitude)
    assert result.found
    p_CO = transform_points(inverse_pose(X_WC), result.p_WO)
    assert p_CO[2] == pytest.approx(wall_C[2], abs=0.1)  # on the wall, by the frame's own z
    assert result.distance_m == pytest.approx(0.5, abs=0.1)
    box_region = frame.points_C[5:75, 40:80].reshape(-1, 3)
    assert np.all((p_CO[:2] > box_region[:, :2].min(axis=0)) & (p_CO[:2] < box_region[:, :2].max(axis=0)))


def test_real_frame_wrapped_pixels_make_no_cubes():
    frame, _, q, X_WC = real_frame_with_an_elbow_before_the_wall()
    assert (frame.points_C[..., 2] < 0.5).sum() > 200
    result = process_points(frame.points_C, X_WC, q, amplitude=frame.amplitude)
    assert np.all(result.cubes.centroids[:, 2] > 0.5)
    assert not result.keep[frame.points_C[..., 2] < 0.5].any()


def test_points_must_be_organised_floats():
    with pytest.raises(ValueError, match="points_C"):
        process_points(np.zeros((100, 3)), np.eye(4), np.zeros(7))
    with pytest.raises(ValueError, match="points_C"):
        process_points(np.zeros((144, 176, 3), np.int32), np.eye(4), np.zeros(7))
