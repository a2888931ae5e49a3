"""The self filter (paper Fig 5): drop the pixels that see the arm itself, using the joint angles
the camera module receives, so the arm is not its own obstacle. It runs on the organised points,
before the cube-world, so the grid only ever counts points off the arm."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from drake_srs.kinematics.arm import PA10, SrsArm
from drake_srs.kinematics.fk import capsules_in_world
from drake_srs.perception.camera import CameraIntrinsics
from drake_srs.perception.frames import as_configuration, as_pose, inverse_pose, transform_points

_MIN_CORNER_DEPTH_M = 1e-3
"""A capsule's box with a corner nearer the camera plane than this is tested on the whole image:
its projection is unbounded (or ill-conditioned) there."""
_PIXEL_PAD = 1
"""Pixels added around each projected box: covers the rounding between a pixel's index and the
projection of its point."""
_BOX_CORNERS = np.array([[(i >> axis) & 1 for axis in range(3)] for i in range(8)], dtype=bool)


@dataclass(frozen=True)
class SelfFilterParams:
    """A point is the arm's when it is within radius + margin of a capsule axis; or, with a
    lateral margin, when the stretch of its pixel's ray within the (depth-grown) margin of it
    passes within radius + lateral_margin_m of a capsule axis."""

    enabled: bool = True
    margin_m: float = 0.05
    """Covers range noise and mixed pixels on the arm's outline; an obstacle surface 10 cm from
    a link keeps its points."""
    range_margin_m_per_m2: float = 0.0
    """The margin grows by this × z² at a point of depth z (m): ToF range noise grows with the
    square of the distance (the returned light falls with it). 0.007 is 3σ of the SR4000
    model's noise on a white surface (Sr4000Params: 3.5 mm at amplitude 1000 and 30 MHz, the
    amplitude 3000/z² at 15 MHz): an arm 2.5 m away then takes 9.4 cm around it."""
    lateral_margin_m: float | None = None
    """None: the margin is the same in every direction. A value: margin_m (+ the depth term) is
    the margin along the pixel's ray only, where a ToF camera's range noise lies, and this one
    across it (the pixel's footprint, the outline's mixed pixels, the capsules' fit to the
    meshes): a hand 5 cm beside the forearm 2.5 m away stays seen, where the same margin in
    every direction (9.4 cm there) took it for the arm's."""
    ring_behind_outline: bool = False
    """Also the pixels next to an arm pixel that lie behind it: the arm's outline's mixed
    pixels, strung behind it towards what lies beyond, which a jump-edge filter that keeps the
    near side of a jump (JumpEdgeParams.keep_near_side) leaves when they stray less than its
    threshold (the paper's drops both sides of every jump, these with them)."""

    def __post_init__(self):
        for name in ("margin_m", "range_margin_m_per_m2"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"self filter {name} must be >= 0, got {getattr(self, name)}")
        if self.lateral_margin_m is not None and not self.lateral_margin_m >= 0:
            raise ValueError(f"self filter lateral_margin_m must be >= 0 or None, got {self.lateral_margin_m}")


def _segment_clearance(x, y, z, a, axis, inverse_length2, radius):
    """The distance from points (x, y, z) to the surface of the capsule a + [0, 1] axis swept by
    radius; a, axis are 3-sequences of arrays or scalars that broadcast with x. One formula for
    arm_mask and capsule_clearances, so that the two agree to the last bit. In place on its own
    temporaries: arm_mask calls it on small boxes, where every array made costs."""
    rel = [x - a[0], y - a[1], z - a[2]]
    t = rel[0] * axis[0]
    term = rel[1] * axis[1]
    t += term
    t += np.multiply(rel[2], axis[2], out=term)
    t *= inverse_length2
    np.minimum(np.maximum(t, 0.0, out=t), 1.0, out=t)  # t = 0 for a sphere (p_a == p_b)
    for j in range(3):
        rel[j] -= np.multiply(t, axis[j], out=term)  # now the component off the axis
    distance2 = np.multiply(rel[0], rel[0], out=rel[0])
    distance2 += np.multiply(rel[1], rel[1], out=rel[1])
    distance2 += np.multiply(rel[2], rel[2], out=rel[2])
    clearance = np.sqrt(distance2, out=distance2)
    clearance -= radius
    return clearance


def segment_segment_distance(p1, q1, p2, q2) -> np.ndarray:
    """Exact distance (...) between the segments p1-q1 and p2-q2 (..., 3), broadcast; a segment
    may be a point (p == q). Closest points by Ericson's clamped solution (Real-Time Collision
    Detection, 5.1.9), vectorised one coordinate at a time (on the self filter's path, about
    twice as fast as over a last axis of 3)."""
    p1, q1, p2, q2 = (np.asarray(x, dtype=float) for x in (p1, q1, p2, q2))
    d1 = [q1[..., j] - p1[..., j] for j in range(3)]
    d2 = [q2[..., j] - p2[..., j] for j in range(3)]
    r = [p1[..., j] - p2[..., j] for j in range(3)]

    def dot(u, v):
        return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]

    a, e, f = dot(d1, d1), dot(d2, d2), dot(d2, r)
    c, b = dot(d1, r), dot(d1, d2)
    eps = 1e-18
    point1, point2 = a <= eps, e <= eps
    a_safe, e_safe = np.where(point1, 1.0, a), np.where(point2, 1.0, e)
    denom = a * e - b * b
    general = denom > 1e-12 * np.maximum(a * e, eps)
    s = np.where(general, np.clip((b * f - c * e) / np.where(general, denom, 1.0), 0.0, 1.0), 0.0)
    t_raw = (b * s + f) / e_safe
    t = np.clip(t_raw, 0.0, 1.0)
    s = np.where(t_raw < 0.0, np.clip(-c / a_safe, 0.0, 1.0),
                 np.where(t_raw > 1.0, np.clip((b - c) / a_safe, 0.0, 1.0), s))
    # degenerate segments
    s = np.where(point1, 0.0, np.where(point2, np.clip(-c / a_safe, 0.0, 1.0), s))
    t = np.where(point2, 0.0, np.where(point1, np.clip(f / e_safe, 0.0, 1.0), t))
    gap = [r[j] + s * d1[j] - t * d2[j] for j in range(3)]
    return np.sqrt(dot(gap, gap))


def _ray_stretch(points, reach):
    """Each point's stretch of camera ray within reach of it, its ends p ∓ reach·u (u = p/|p|;
    points (..., 3) in C, reach (...) or scalar; NaN stays NaN)."""
    points = np.asarray(points, dtype=float)
    rho = np.sqrt(np.einsum("...j,...j->...", points, points))
    half = points * (np.asarray(reach, dtype=float) / np.maximum(rho, 1e-12))[..., None]
    return points - half, points + half


def _inverse_length2(axis: np.ndarray) -> np.ndarray:
    """1 / |axis|² over the last axis (0 for a sphere's zero axis)."""
    length2 = np.einsum("...j,...j->...", axis, axis)
    return np.divide(1.0, length2, out=np.zeros_like(length2), where=length2 > 0)


def capsule_clearances(points: np.ndarray, p_a: np.ndarray, p_b: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(N, K): the distance from each point (N, 3) to the surface of each of K capsules
    (segments p_a-p_b (K, 3) swept by radii (K,)); negative inside a capsule."""
    points = np.asarray(points, dtype=float)
    axis = p_b - p_a
    # One (N, K) array per coordinate: cheaper than (N, K, 3) einsums at these sizes.
    x, y, z = (points[:, j, None] for j in range(3))
    return _segment_clearance(x, y, z, p_a.T, axis.T, _inverse_length2(axis), radii)


def point_capsule_clearance(points, p_a, p_b, radii=0.0) -> np.ndarray:
    """(...): the distance from points (..., 3) to the surfaces of capsules (segments p_a-p_b
    (..., 3) swept by radii), all broadcast against each other; radii 0 gives the distance to
    the segments. The formula of capsule_clearances, for any leading dimensions."""
    points, p_a = np.asarray(points, dtype=float), np.asarray(p_a, dtype=float)
    axis = np.asarray(p_b, dtype=float) - p_a
    one = points.ndim == p_a.ndim == 1  # one point, one segment: arrays of one (the formula works in place)
    if one:
        points, p_a, axis = points[None], p_a[None], axis[None]
    clearance = _segment_clearance(*np.moveaxis(points, -1, 0), np.moveaxis(p_a, -1, 0), np.moveaxis(axis, -1, 0),
                                   _inverse_length2(axis), radii)
    return clearance[0] if one else clearance


def capsule_clearance(points: np.ndarray, p_a: np.ndarray, p_b: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(N,): the smallest distance from each point (N, 3) to the surface of the K capsules."""
    return capsule_clearances(points, p_a, p_b, radii).min(axis=1)


def arm_capsules_in_camera(X_WC, q, arm: SrsArm = PA10):
    """The arm's capsules at q in C: p_a, p_b (K, 3) and radii (K,). Validates X_WC and q."""
    X_CW = inverse_pose(as_pose(X_WC))
    p_a, p_b, radii = capsules_in_world(arm, as_configuration(q))
    return transform_points(X_CW, p_a), transform_points(X_CW, p_b), radii


def capsule_pixel_boxes(p_a, p_b, reach, intrinsics: CameraIntrinsics) -> np.ndarray:
    """(K, 4) int [row_start, row_stop, col_start, col_stop]: for each capsule (in C), the image
    rectangle that holds the pixel of every point within `reach` (K,) of its segment, clamped to
    the image. The segment's axis-aligned box inflated by reach is convex and, when all its
    corners are in front of the camera, projects inside the bounding rectangle of its corners'
    projections; otherwise the rectangle is the whole image."""
    low = np.minimum(p_a, p_b) - reach[:, None]
    high = np.maximum(p_a, p_b) + reach[:, None]
    corners = np.where(_BOX_CORNERS.T[:, None], high.T[:, :, None], low.T[:, :, None])  # (3, K, 8)
    ahead = corners[2] > _MIN_CORNER_DEPTH_M
    depth = np.where(ahead, corners[2], 1.0)
    focal = np.array([intrinsics.fy, intrinsics.fx])[:, None, None]
    centre = np.array([intrinsics.cy, intrinsics.cx])[:, None, None]
    pixels = focal * corners[1::-1] / depth + centre  # (2, K, 8): the row (from y), the column (from x)
    height, width = intrinsics.shape
    boxes = np.empty((len(reach), 4))
    boxes[:, 0::2] = (np.floor(pixels.min(axis=2)) - _PIXEL_PAD).T
    boxes[:, 1::2] = (np.ceil(pixels.max(axis=2)) + (_PIXEL_PAD + 1)).T
    boxes[~ahead.all(axis=1)] = [0, height, 0, width]
    return np.clip(boxes, 0, [height, height, width, width]).astype(np.int64)


def _box_candidates(depth, boxes, z_low, z_high):
    """The flat pixel index (into depth's H·W) of each pixel in a capsule's box (K, 4) whose
    depth (H, W) is within [z_low, z_high] (K,) of it (NaN never is), capsule by capsule, and
    how many each capsule has (K,): most of a box is the background behind the arm, and the
    per-point math then runs once on every capsule's candidates together. The bounds are
    rounded outwards to depth's dtype, so the test is done in it and can only keep more."""
    dtype = depth.dtype if np.issubdtype(depth.dtype, np.floating) else np.dtype(float)
    low = np.nextafter(z_low.astype(dtype), -np.inf, dtype=dtype).tolist()
    high = np.nextafter(z_high.astype(dtype), np.inf, dtype=dtype).tolist()
    index = _pixel_index(depth.shape)
    pixels = []
    with np.errstate(invalid="ignore"):
        for k, (row_start, row_stop, col_start, col_stop) in enumerate(boxes.tolist()):
            box = (slice(row_start, row_stop), slice(col_start, col_stop))
            pixels.append(index[box][(depth[box] >= low[k]) & (depth[box] <= high[k])])
    return np.concatenate(pixels), np.array([len(p) for p in pixels])


@functools.lru_cache(maxsize=4)
def _pixel_index(shape: tuple[int, int]) -> np.ndarray:
    """(H, W): each pixel's flat index (read-only)."""
    index = np.arange(shape[0] * shape[1]).reshape(shape)
    index.flags.writeable = False
    return index


def arm_mask(
    points_C, X_WC, q, *, arm: SrsArm = PA10, intrinsics: CameraIntrinsics = CameraIntrinsics(),
    params: SelfFilterParams = SelfFilterParams(),
) -> np.ndarray:
    """(H, W) bool: the pixels whose point (organised points (H, W, 3) in C, camera at X_WC) is
    within radius + margin of a capsule of the arm at q (with params.lateral_margin_m: whose
    ray's stretch within the margin of the point passes within radius + lateral margin of the
    capsule's axis); NaN points never are. Each capsule is tested only on the pixels of its
    projected box (capsule_pixel_boxes), which is exact for points of a pinhole camera with
    these intrinsics (points of another shape are all tested against every capsule), and of
    those only on the points whose depth is within reach of its segment's. All False when the
    filter is disabled. Validates X_WC and q."""
    points = np.asarray(points_C)
    if points.ndim != 3 or points.shape[2] != 3:
        raise ValueError(f"points_C must be (H, W, 3), got shape {points.shape}")
    p_a, p_b, radii = arm_capsules_in_camera(X_WC, q, arm)
    mask = np.zeros(points.shape[:2], dtype=bool)
    if not params.enabled:
        return mask
    # The margin at the farthest depth a capsule's box can hold (its ends' depth, its reach).
    far = np.maximum(p_a[:, 2], p_b[:, 2]) + radii + params.margin_m + 0.1
    reach = radii + params.margin_m + params.range_margin_m_per_m2 * far ** 2 + (params.lateral_margin_m or 0.0)
    if points.shape[:2] == intrinsics.shape:
        boxes = capsule_pixel_boxes(p_a, p_b, reach, intrinsics)
    else:
        boxes = np.tile([0, points.shape[0], 0, points.shape[1]], (len(radii), 1))
    pixel, counts = _box_candidates(points[..., 2], boxes, np.minimum(p_a[:, 2], p_b[:, 2]) - reach,
                                    np.maximum(p_a[:, 2], p_b[:, 2]) + reach)
    planes = [np.ravel(points[..., j]) for j in range(3)]  # views for depth_to_points' points
    x, y, z = (np.take(plane, pixel).astype(float) for plane in planes)  # float64, as capsule_clearances
    axis = p_b - p_a
    # Each candidate's capsule, one row per quantity: p_a (3), axis (3), 1/|axis|², radius, p_b (3).
    capsule = np.repeat(np.vstack([p_a.T, axis.T, _inverse_length2(axis), radii, p_b.T]), counts, axis=1)
    clearance = _segment_clearance(x, y, z, capsule[0:3], capsule[3:6], capsule[6], capsule[7])
    margin = params.margin_m
    if params.range_margin_m_per_m2:
        margin = margin + params.range_margin_m_per_m2 * np.square(z)
    flat_mask = mask.reshape(-1)  # a view: setting it sets mask
    if params.lateral_margin_m is None:
        flat_mask[pixel[clearance <= margin]] = True
    else:
        # A point within the lateral margin is the arm's (its stretch holds it); one beyond
        # margin + lateral cannot be (the stretch lies within margin of it): the ray test is
        # needed only in between, and only where no other capsule has taken the point already.
        on_arm = clearance <= params.lateral_margin_m
        flat_mask[pixel[on_arm]] = True
        between = np.flatnonzero(~on_arm & (clearance <= margin + params.lateral_margin_m))
        between = between[~flat_mask[pixel[between]]]
        pixel, capsule = pixel[between], capsule[:, between]
        near = np.column_stack([x[between], y[between], z[between]])
        ray_a, ray_b = _ray_stretch(near, params.margin_m + params.range_margin_m_per_m2 * np.square(near[:, 2]))
        gap = segment_segment_distance(ray_a, ray_b, capsule[0:3].T, capsule[8:11].T)
        flat_mask[pixel[gap <= capsule[7] + params.lateral_margin_m]] = True
    return _with_ring_behind(mask, points[..., 2]) if params.ring_behind_outline else mask


def _with_ring_behind(mask: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The mask (H, W) and the pixels next to it (8-neighbours) that lie behind a masked
    neighbour (a larger depth z (H, W); NaN never does)."""
    nearest = np.pad(np.where(mask, z, np.inf), 1, constant_values=np.inf)
    height, width = mask.shape
    in_front = np.min([nearest[1 + dv:1 + dv + height, 1 + du:1 + du + width]
                       for dv in (-1, 0, 1) for du in (-1, 0, 1) if dv or du], axis=0)
    with np.errstate(invalid="ignore"):
        return mask | (z > in_front)
