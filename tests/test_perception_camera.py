"""Camera intrinsics match Drake's CameraInfo; depth images become organised points in C."""

import math

import numpy as np
import pytest
from pydrake.systems.sensors import CameraInfo

from drake_srs.perception import CameraIntrinsics, depth_to_points, pixel_rays


@pytest.mark.parametrize("width, height, fov_y_deg", [(176, 144, 34.6), (640, 480, 34.6), (320, 240, 60.0)])
def test_intrinsics_match_drake_camera_info(width, height, fov_y_deg):
    ours = CameraIntrinsics(width, height, math.radians(fov_y_deg))
    drake = CameraInfo(width, height, math.radians(fov_y_deg))
    assert ours.fx == pytest.approx(drake.focal_x(), rel=1e-12)
    assert ours.fy == pytest.approx(drake.focal_y(), rel=1e-12)
    assert ours.cx == pytest.approx(drake.center_x(), rel=1e-12)
    assert ours.cy == pytest.approx(drake.center_y(), rel=1e-12)
    assert ours.fov_x == pytest.approx(drake.fov_x(), rel=1e-12)
    assert ours.shape == (height, width)


def test_default_intrinsics_are_the_sr4000():
    camera = CameraIntrinsics()
    assert camera.shape == (144, 176)
    assert camera.fov_y == pytest.approx(math.radians(34.6))
    assert math.degrees(camera.fov_x) == pytest.approx(41.7, abs=0.1)  # square pixels; datasheet 43.6


def test_points_reproject_to_their_pixels_at_their_depth():
    camera = CameraIntrinsics()
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.5, 8.0, camera.shape).astype(np.float32)
    points = depth_to_points(depth, camera)
    assert points.shape == (144, 176, 3) and points.dtype == np.float32
    v, u = np.mgrid[0:144, 0:176]
    np.testing.assert_allclose(points[..., 2], depth)
    np.testing.assert_allclose(camera.fx * points[..., 0] / points[..., 2] + camera.cx, u, atol=1e-3)
    np.testing.assert_allclose(camera.fy * points[..., 1] / points[..., 2] + camera.cy, v, atol=1e-3)


def test_axes_follow_drake_x_right_y_down():
    camera = CameraIntrinsics()
    points = depth_to_points(np.ones(camera.shape, np.float32), camera)
    assert points[72, 175, 0] > 0 > points[72, 0, 0]  # right column: +x
    assert points[143, 88, 1] > 0 > points[0, 88, 1]  # bottom row: +y


def test_invalid_depths_become_nan_points():
    camera = CameraIntrinsics()
    depth = np.full(camera.shape, 2.0, np.float32)
    depth[0, :4] = [np.nan, np.inf, 0.0, -1.0]
    depth[1, 0] = -np.inf
    points = depth_to_points(depth, camera)
    bad = np.zeros(camera.shape, bool)
    bad[0, :4] = bad[1, 0] = True
    assert np.all(np.isnan(points[bad]))
    assert np.all(np.isfinite(points[~bad]))


def test_float64_depth_gives_float64_points():
    camera = CameraIntrinsics()
    assert depth_to_points(np.ones(camera.shape), camera).dtype == np.float64


@pytest.mark.parametrize("shape", [(144, 175), (176, 144), (144, 176, 1), (144 * 176,)])
def test_wrong_depth_shape_names_the_expected_shape(shape):
    with pytest.raises(ValueError, match=r"\(144, 176\)"):
        depth_to_points(np.ones(shape, np.float32), CameraIntrinsics())


@pytest.mark.parametrize("dtype", [np.uint16, np.int32, bool])
def test_non_float_depth_is_rejected(dtype):
    with pytest.raises(ValueError, match=r"\(144, 176\)"):
        depth_to_points(np.ones((144, 176), dtype), CameraIntrinsics())


def test_rays_are_cached_and_read_only():
    camera = CameraIntrinsics()
    assert pixel_rays(camera) is pixel_rays(CameraIntrinsics())
    with pytest.raises(ValueError):
        pixel_rays(camera)[0, 0, 0] = 1.0


def test_bad_intrinsics_are_rejected():
    with pytest.raises(ValueError):
        CameraIntrinsics(0, 144)
    with pytest.raises(ValueError):
        CameraIntrinsics(176, 144, fov_y=math.pi)


def test_real_sr4000_points_are_converted_to_drakes_axes():
    """A pinhole fitted to the converted real points has positive focal lengths (x grows with the
    column, y with the row) close to the SR4000's, and its centre near the image centre."""
    from tof_data import load_sr4000_dat

    frame = load_sr4000_dat("Y1_frm_0001")
    x, y, z = np.moveaxis(frame.points_C, -1, 0)
    good = (z > 0.5) & (frame.amplitude > 100)
    v, u = np.mgrid[0:144, 0:176]
    fx, cx = np.polyfit(x[good] / z[good], u[good], 1)
    fy, cy = np.polyfit(y[good] / z[good], v[good], 1)
    assert 200 < fx < 260 and 200 < fy < 260
    assert abs(cx - 87.5) < 5 and abs(cy - 71.5) < 5


def test_perception_does_not_import_pydrake():
    import subprocess
    import sys

    code = (
        "import sys, drake_srs.perception, drake_srs.perception.scenes, drake_srs.perception.reference; "
        "sys.exit('pydrake' in sys.modules or 'scipy' in sys.modules)"
    )
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
