"""The conservative obstacle balls (perception.conservative) on emulated SR4000 frames: a hand
on the side the camera cannot see is reported no farther than it is, where the paper's
centroid is several centimetres too far; the arm and the floor never become obstacles; every
link gets its nearest ball; each tracked obstacle's centroid and balls are its own."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_srs.kinematics import PA10, capsules_in_world, elbow_position
from drake_srs.perception import (
    CameraIntrinsics,
    ConservativeParams,
    PerceptionParams,
    Sr4000Params,
    apply_sr4000_errors,
    process_frame,
)
from drake_srs.perception.conservative import conservative_obstacles
from drake_srs.perception.cubeworld import CubeWorld, CubeWorldParams
from drake_srs.perception.scenes import look_at, render_depth
from drake_srs.perception.self_filter import point_capsule_clearance

CAMERA = CameraIntrinsics()
Q = np.array([0.3, 0.6, 0.0, 1.2, 0.0, 0.5, 0.0])
P_WC = np.array([2.2, 0.5, 1.2])
X_WC = look_at(P_WC, [0.0, 0.0, 0.6])
WALL = ([-4.0, 0, 0], [1, 0, 0])
ELBOW = elbow_position(PA10, Q)
ELBOW_RADIUS = PA10.capsules[4].radius
CONSERVATIVE = PerceptionParams(conservative=ConservativeParams())


def frame(spheres=(), planes=(WALL,), seed=0, params=CONSERVATIVE):
    depth = render_depth(CAMERA, X_WC, planes=list(planes), spheres=list(spheres), capsules=capsules_in_world(PA10, Q))
    depth, amplitude = apply_sr4000_errors(depth, CAMERA, Sr4000Params(), np.random.default_rng(seed))
    return process_frame(depth, X_WC, Q, amplitude=amplitude, params=params)


def link_clearances(balls) -> np.ndarray:
    """(K,): each capsule's least clearance to the balls."""
    p_a, p_b, radii = capsules_in_world(PA10, Q)
    to_centres = point_capsule_clearance(balls.p_W[:, None, :], p_a[None], p_b[None], radii[None])
    return (to_centres - balls.radius[:, None]).min(axis=0)


def hidden_hand(gap: float, radius: float = 0.07):
    """A ball between the camera and the elbow, `gap` from the elbow's surface: the camera sees
    its near side, and its far side faces the elbow."""
    towards_camera = (P_WC - ELBOW) / np.linalg.norm(P_WC - ELBOW)
    return ELBOW + towards_camera * (ELBOW_RADIUS + gap + radius), radius


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("gap", [0.03, 0.1])
def test_a_hand_on_the_hidden_side_is_reported_no_farther_than_it_is(seed, gap):
    centre, radius = hidden_hand(gap)
    result = frame([(centre, radius)], seed=seed)
    balls = result.conservative
    given = link_clearances(balls)[4]  # the elbow's
    assert given <= gap + 0.02, (given, gap)
    assert given >= gap - 0.25  # conservative, not blind: the occlusion depth bounds it
    paper_clearance = result.distance_m - ELBOW_RADIUS  # the paper's centroid, from the elbow's surface
    assert paper_clearance > gap + 0.05, (paper_clearance, gap)


def test_without_the_space_behind_the_hand_its_far_side_is_missed():
    centre, radius = hidden_hand(0.03)
    seen_only = PerceptionParams(conservative=ConservativeParams(occlusion_depth_m=0.0))
    given = link_clearances(frame([(centre, radius)], params=seen_only).conservative)[4]
    assert given > 0.03 + 0.02


def test_the_arm_and_what_it_hides_are_no_obstacle():
    near_wall = ([-0.6, 0, 0], [1, 0, 0])  # a wall behind the arm: the arm hides part of it
    balls = frame(planes=[near_wall]).conservative
    assert len(balls.p_W) > 0  # the wall is seen
    assert link_clearances(balls).min() > 0.0


def test_the_floor_is_no_obstacle():
    balls = frame(planes=[([0, 0, 0], [0, 0, 1])]).conservative
    assert len(balls.p_W) == 0


def test_every_link_gets_its_nearest_ball_and_each_object_is_tracked_nearest_first():
    p_a, p_b, _ = capsules_in_world(PA10, Q)
    near_elbow = (ELBOW + [0.0, 0.25, 0.0], 0.08)
    near_hand = (p_b[7] + [0.0, -0.3, 0.0], 0.06)
    links = len(PA10.capsules) + 1  # and the elbow's circle
    params = PerceptionParams(conservative=ConservativeParams(max_points=links))
    balls = frame([near_elbow, near_hand], params=params).conservative
    assert len(balls.p_W) == links
    assert np.all(np.diff(balls.clearance) >= 0)  # nearest first
    by_object = np.linalg.norm(balls.p_W[:, None] - np.array([near_elbow[0], near_hand[0]])[None], axis=2).argmin(1)
    assert set(by_object.tolist()) == {0, 1}  # the hand's nearest is kept though the elbow's ball has more
    nearest = by_object[0]
    assert np.array_equal(balls.objects, np.where(by_object == nearest, 0, 1))  # the nearest object is the first
    assert balls.centroids_W.shape == (2, 3)
    for j, which in enumerate((nearest, 1 - nearest)):
        assert np.linalg.norm(balls.centroids_W[j] - [near_elbow, near_hand][which][0]) < 0.1
    one = PerceptionParams(conservative=ConservativeParams(max_points=links, tracked_objects=1))
    only_nearest = frame([near_elbow, near_hand], params=one).conservative
    by_object = np.linalg.norm(only_nearest.p_W[:, None] - np.array([near_elbow[0], near_hand[0]])[None], axis=2).argmin(1)
    assert np.array_equal(only_nearest.objects, np.where(by_object == nearest, 0, -1))
    np.testing.assert_array_equal(only_nearest.centroids_W, balls.centroids_W[:1])


def test_a_far_object_beyond_a_nearer_one_keeps_its_nearest_balls():
    """A box half a metre from the elbow, and a slab under the elbow that is nearer every link
    with more balls than the report carries: the report keeps the box's ball nearest the arm
    (the box is what may come), and it is the farthest kept."""
    p_a, p_b, _ = capsules_in_world(PA10, Q)
    slab = [(ELBOW + [dx, dy, -0.12], 0.05) for dx in (-0.1, 0.0, 0.1) for dy in (-0.1, 0.0, 0.1)]
    box = (ELBOW + [0.0, 0.55, 0.0], 0.06)
    params = PerceptionParams(conservative=ConservativeParams(max_points=len(PA10.capsules) + 3, tracked_objects=3))
    balls = frame(slab + [box], params=params).conservative
    from_box = np.linalg.norm(balls.p_W - box[0], axis=1) < 0.2
    assert from_box.sum() >= 1 and np.all(balls.objects[from_box] >= 0)
    assert len(balls.p_W) == params.conservative.max_points  # full, and the box's the farthest kept
    assert balls.clearance[from_box].min() > balls.clearance[~from_box].max() + 0.05


def test_no_cube_no_ball():
    balls = conservative_obstacles(CubeWorld.empty(0.1, octants=True), X_WC, Q)
    assert len(balls.p_W) == 0 and balls.centroids_W.shape == (0, 3)


@pytest.mark.parametrize("field, value", [("max_points", 0), ("max_points", 1.5), ("occlusion_depth_m", -0.1),
                                          ("search_distance_m", 0.0), ("max_object_extent_m", -1.0)])
def test_bad_params_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        ConservativeParams(**{field: value})


def test_the_octants_left_unswept_give_no_ball_within_the_search_distance():
    """Only octants within the search distance + the occlusion depth of the arm are swept: the
    balls are those of sweeping every octant."""
    from drake_srs.perception.conservative import _clearances, _elbow_circle, _shadow

    walls = [([-0.6, 0, 0], [1, 0, 0]), ([0, 0, 0], [0, 0, 1])]
    params = ConservativeParams(max_points=10**6, search_distance_m=0.4)
    result = frame([(ELBOW + [0.0, 0.25, 0.0], 0.08)], planes=walls,
                   params=PerceptionParams(conservative=params))
    balls = result.conservative
    cubes = result.free_cubes
    cubes = cubes.select(cubes.centroids @ X_WC[2, :3] + X_WC[2, 3] >= params.min_height_m)
    centres_C, _ = cubes.octant_centres()
    rho = 0.5 * cubes.cube_size * np.sqrt(3.0) / 2.0
    along, radii = _shadow(np.linalg.norm(centres_C, axis=1), rho, params.occlusion_depth_m)
    rays = centres_C / np.linalg.norm(centres_C, axis=1, keepdims=True)
    swept_C = (centres_C[:, None] + along[..., None] * rays[:, None]).reshape(-1, 3)
    swept_W = swept_C @ X_WC[:3, :3].T + X_WC[:3, 3]
    nearest = _clearances(swept_W, PA10, capsules_in_world(PA10, Q), _elbow_circle(PA10, Q), radii.reshape(-1)).min(1)
    assert (nearest > params.search_distance_m + params.occlusion_depth_m).sum() > len(nearest) / 2  # some left out
    within = np.sort(nearest[nearest <= params.search_distance_m])
    np.testing.assert_allclose(np.sort(balls.clearance), within, atol=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_a_small_ball_far_from_the_camera_is_seen(seed):
    """A 3 cm ball 6 cm beside the elbow, 2 m from the camera: its rim goes to the jump-edge
    filter, and what is left is fewer points than the paper's NP = 20 a cube. With the
    whole-arm law's NP = 8 it is reported, within 2 cm of its true clearance."""
    side = np.cross(P_WC - ELBOW, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    gap, radius = 0.06, 0.03
    centre = ELBOW + side * (ELBOW_RADIUS + gap + radius)
    assert np.linalg.norm(centre - P_WC) > 2.0
    paper_np = PerceptionParams(cube_world=CubeWorldParams(min_points=20), conservative=ConservativeParams())
    whole_arm_np = PerceptionParams(cube_world=CubeWorldParams(min_points=8), conservative=ConservativeParams())
    assert len(frame([(centre, radius)], seed=seed, params=paper_np).conservative.p_W) == 0  # NP = 20: nothing
    assert link_clearances(frame([(centre, radius)], seed=seed, params=whole_arm_np).conservative)[4] <= gap + 0.02


RHO = 0.05 * np.sqrt(3.0) / 2.0  # an octant's ball at SC = 10 cm


@settings(max_examples=300, deadline=None)
@given(distance=st.floats(2 * RHO, 6.0), direction=st.tuples(*[st.floats(-1, 1)] * 2),
       offset=st.tuples(*[st.floats(-1, 1)] * 3), depth=st.floats(0.0, 0.4), behind=st.floats(0.0, 1.0))
def test_the_shadow_balls_hold_every_point_behind_the_octant(distance, direction, offset, depth, behind):
    """A point x of the octant's ball B(c, ρ) and any point λx behind it up to the occlusion
    depth along its own ray lie in one of the balls _shadow gives."""
    from drake_srs.perception.conservative import _shadow

    c = np.array([*direction, 1.0])
    c *= distance / np.linalg.norm(c)
    x = c + RHO * np.asarray(offset) / max(1.0, np.linalg.norm(offset))
    y = x * (1.0 + behind * depth / np.linalg.norm(x))
    along, radii = _shadow(np.array([distance]), RHO, depth)
    centres = c + along[0][:, None] * (c / distance)
    assert np.any(np.linalg.norm(y - centres, axis=1) <= radii[0] + 1e-12)


def test_the_shadow_balls_widen_towards_the_camera():
    """2-3 m from the camera (the campaigns') the balls are 4-13 % wider than the octant's ball,
    where balls of 1.25·ρ were used at every distance: those were 0.5-0.9 cm too wide there,
    and too narrow nearer the camera than about 1 m (at 0.5 m the cone's far end needs 1.46·ρ)."""
    from drake_srs.perception.conservative import _shadow

    _, radii = _shadow(np.array([2.0, 2.5, 3.0, 1.0, 0.5]), RHO, 0.2)
    assert np.all(np.diff(radii, axis=1) >= 0)  # wider towards the far end
    assert np.all((radii[:3] > 1.04 * RHO) & (radii[:3] < 1.13 * RHO))
    assert radii[3, -1] < 1.25 * RHO < radii[4, -1]
