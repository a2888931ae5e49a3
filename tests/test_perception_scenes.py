"""The ray caster that makes ideal depth images for the perception tests and benchmarks."""

import numpy as np
import pytest

from drake_srs.kinematics import PA10, capsules_in_world
from drake_srs.perception import CameraIntrinsics, capsule_clearance, depth_to_points, transform_points
from drake_srs.perception.scenes import look_at, render_depth

CAMERA = CameraIntrinsics()


def test_look_at_points_z_at_the_target_with_the_image_upright():
    X_WC = look_at([2.0, 1.0, 1.5], [0.0, 0.0, 0.5])
    R = X_WC[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[:, 2], -np.array([2.0, 1.0, 1.0]) / np.sqrt(6.0))
    assert R[2, 1] < 0  # image down (+y of C) points down in W
    assert R[2, 0] == pytest.approx(0.0)  # image right is horizontal
    with pytest.raises(ValueError):
        look_at([0, 0, 1], [0, 0, 0])


def test_planes_and_spheres_are_at_their_analytic_depth():
    X_WC = look_at([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    wall = render_depth(CAMERA, X_WC, planes=[([3.0, 0, 0], [-1, 0, 0])])
    np.testing.assert_allclose(wall, 3.0, rtol=1e-6)
    ball = render_depth(CAMERA, X_WC, spheres=[([2.0, 0.0, 0.0], 0.5)])
    assert ball[72, 88] == pytest.approx(1.5, abs=2e-3) and np.isinf(ball[0, 0])
    floor = render_depth(CAMERA, X_WC, planes=[([0, 0, -1.0], [0, 0, 1])])
    assert np.all(np.isinf(floor[:72])) and np.all(np.isfinite(floor[73:]))  # the floor is below the horizon
    far = render_depth(CAMERA, X_WC, planes=[([3.0, 0, 0], [-1, 0, 0])], max_depth_m=2.0)
    assert np.all(np.isinf(far))


def test_capsule_pixels_lie_on_the_capsule_surface():
    q = np.array([0.2, 0.7, 0.1, 1.0, 0.3, 0.6, 0.0])
    X_WC = look_at([2.0, 0.6, 1.2], [0.0, 0.0, 0.7])
    capsules = capsules_in_world(PA10, q)
    depth = render_depth(CAMERA, X_WC, capsules=capsules)
    hit = np.isfinite(depth)
    assert hit.sum() > 500
    points_W = transform_points(X_WC, depth_to_points(depth, CAMERA)[hit].astype(float))
    np.testing.assert_allclose(capsule_clearance(points_W, *capsules), 0.0, atol=1e-4)
