"""What one camera could see (drake_srs.line_of_sight) on hand-made scenes: a camera on W's x
axis looking back at the origin, a hand (sphere) at the origin and an arm link (capsule) or a
box put between them; and the object geometry it rests on (oracle.object_surface_point), the
slab test against the oracle's box distance, and the room's boxes read from its SDF."""

import math

import numpy as np
import pytest

from drake_srs.line_of_sight import TOLERANCE_M, CameraView, covered, segment_enters_box, witnesses
from drake_srs.oracle import BoxObject, CapsuleObject, SphereObject, object_surface_point, point_box_signed_distance, \
    segment_box_signed_distance
from drake_srs.perception.scenes import look_at
from drake_srs.trial_oracle import room_boxes

CAMERA_W = np.array([3.0, 0.0, 0.0])
VIEW = CameraView.of(look_at(CAMERA_W, [0.0, 0.0, 0.0]), math.radians(43.6), math.radians(34.6), 5.0)
HAND = SphereObject(np.zeros((1, 3)), 0.05)
NEAR_SIDE = np.array([0.05, 0.0, 0.0])
"""The hand's point facing the camera; (-0.05, 0, 0) is the one away from it."""
NO_ARM = (np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))


def link_across_the_ray(x: float, radius: float = 0.04):
    """An arm capsule across the camera's ray to the hand, at distance x along W's x axis."""
    return np.array([[x, 0.0, -0.2]]), np.array([[x, 0.0, 0.2]]), np.array([radius])


def test_the_witness_is_the_objects_point_nearest_the_capsule():
    p_a, p_b, radii = np.array([[0.0, 0.3, -0.2]]), np.array([[0.0, 0.3, 0.2]]), np.array([0.04])
    points, clearance = witnesses(p_a, p_b, radii, [HAND], 0)
    np.testing.assert_allclose(points[0], [0.0, 0.05, 0.0], atol=1e-12)
    assert clearance[0] == pytest.approx(0.3 - 0.05 - 0.04)
    far = SphereObject(np.array([[0.0, 2.0, 0.0]]), 0.05)
    points, _ = witnesses(p_a, p_b, radii, [far, HAND], 0)  # the nearer of two objects
    np.testing.assert_allclose(points[0], [0.0, 0.05, 0.0], atol=1e-12)
    points, clearance = witnesses(p_a, p_b, radii, [], 0)
    assert np.isnan(points).all() and np.isinf(clearance).all()


def test_a_point_in_plain_view_is_covered_and_one_out_of_the_view_or_range_is_not():
    assert covered(VIEW, NEAR_SIDE, *NO_ARM, [HAND], 0, 0.0).tolist() == [True]
    beside = np.array([0.0, 3.0, 0.0])  # 90° off the optical axis
    assert covered(VIEW, beside, *NO_ARM, [], 0, 0.0).tolist() == [False]
    short_range = VIEW._replace(range_m=2.0)
    assert covered(short_range, NEAR_SIDE, *NO_ARM, [HAND], 0, 0.0).tolist() == [False]
    assert covered(CameraView.unbounded(CAMERA_W), beside, *NO_ARM, [], 0, 0.0).tolist() == [True]


def test_the_far_side_of_an_object_is_seen_only_within_the_occlusion_depth():
    far_side = -NEAR_SIDE  # 10 cm of hand in front of it
    assert covered(VIEW, far_side, *NO_ARM, [HAND], 0, 0.0).tolist() == [False]
    assert covered(VIEW, far_side, *NO_ARM, [HAND], 0, 0.1 - TOLERANCE_M + 1e-3).tolist() == [True]


def test_a_point_behind_the_arm_is_hidden_whatever_the_occlusion_depth():
    link = link_across_the_ray(0.5)
    assert covered(VIEW, NEAR_SIDE, *link, [HAND], 0, 1.0).tolist() == [False]
    # The link beside the ray: seen, unless the self filter's margin reaches it.
    beside = (link[0] + [0.0, 0.06, 0.0], link[1] + [0.0, 0.06, 0.0], link[2])
    assert covered(VIEW, NEAR_SIDE, *beside, [HAND], 0, 0.0).tolist() == [True]
    assert covered(VIEW, NEAR_SIDE, *beside, [HAND], 0, 0.0, arm_margin_m=0.03).tolist() == [False]


def test_a_box_in_front_hides_unless_it_is_within_the_occlusion_depth():
    box = BoxObject(np.eye(4), (0.02, 0.4, 0.4))
    box_at = lambda x: BoxObject(np.eye(4), box.size, centres=np.array([[x, 0.0, 0.0]]))  # noqa: E731
    assert covered(VIEW, NEAR_SIDE, *NO_ARM, [HAND, box_at(1.0)], 0, 0.2).tolist() == [False]
    assert covered(VIEW, NEAR_SIDE, *NO_ARM, [HAND, box_at(0.2)], 0, 0.2).tolist() == [True]
    assert covered(VIEW, np.zeros((0, 3)), *NO_ARM, [HAND], 0, 0.0).shape == (0,)


def test_the_slab_test_agrees_with_the_boxs_signed_distance():
    rng = np.random.default_rng(3)
    X_WB = look_at([0.2, -0.1, 0.3], [1.0, 0.5, -0.2])  # a turned box
    box = BoxObject(X_WB, (0.3, 0.2, 0.1))
    p_a, p_b = rng.uniform(-0.6, 0.9, (4000, 3)), rng.uniform(-0.6, 0.9, (4000, 3))
    distance = segment_box_signed_distance(p_a, p_b, X_WB, box.size, tolerance_m=1e-9)
    clear = np.abs(distance) > 1e-6
    assert np.count_nonzero(distance[clear] < 0) > 100 and np.count_nonzero(distance[clear] > 0) > 100
    np.testing.assert_array_equal(segment_enters_box(p_a, p_b, box, 0)[clear], distance[clear] < 0)


@pytest.mark.parametrize("obj", [
    BoxObject(look_at([0.2, -0.1, 0.3], [1.0, 0.5, -0.2]), (0.3, 0.2, 0.1)),
    SphereObject(np.array([[0.1, 0.2, 0.3]]), 0.15),
    CapsuleObject(np.array([[0.1, 0.2, 0.3]]), 0.08, 0.2, axis=(1.0, 1.0, 0.0)),
], ids=["box", "sphere", "capsule"])
def test_the_surface_point_lies_on_the_object_at_the_points_distance(obj):
    centre = obj.X_WB[:3, 3] if isinstance(obj, BoxObject) else obj.centres[0]
    points = centre + np.random.default_rng(4).uniform(-0.3, 0.3, (500, 3))
    surface, distance = object_surface_point(points, obj, 0)
    np.testing.assert_allclose(np.linalg.norm(points - surface, axis=1), np.abs(distance), atol=1e-12)
    np.testing.assert_allclose(object_surface_point(surface, obj, 0)[1], 0.0, atol=1e-12)  # on the surface
    assert np.any(distance < 0) and np.any(distance > 0)
    if isinstance(obj, BoxObject):
        local = (points - obj.X_WB[:3, 3]) @ obj.X_WB[:3, :3]
        np.testing.assert_allclose(distance, point_box_signed_distance(local, 0.5 * np.array(obj.size)), atol=1e-12)


def test_the_room_is_read_from_its_sdf():
    boxes = {box.name: box for box in room_boxes()}
    assert {"floor", "wall_front", "table_top"} <= set(boxes) and len(boxes) == 10
    np.testing.assert_allclose(boxes["table_top"].X_WB[:3, 3], [2.0, 0.0, 0.73])
    assert boxes["table_top"].size == (0.8, 1.2, 0.04)
