"""What one camera could see of the true scene: for a link near an object, whether the object's
point nearest the link was in the camera's view, or hidden from it. Pure numpy over
drake_srs.oracle's objects and distances (no Drake).

Why: a single camera cannot report what it cannot see (an object behind the arm, a table
behind another table), so perception_check counts the frames whose nearest true point was
hidden apart from those in which the perception misjudged what it could see.

- Witness: the surface point of the object nearest a link that lies nearest it (the link's
  capsule segments sampled every few mm, SEGMENT_SAMPLES; at the nearest sample,
  oracle.object_surface_point, exact).
- Covered: the witness lies in the camera's image (CameraView: the pinhole's field of view and
  the cube-world's range along the optical axis), the ray from the camera towards it meets no
  part of the arm, and it meets nothing else more than occlusion_depth + TOLERANCE_M in front of
  the witness. The perception sees the first surface on that ray, and counts the space behind
  it as occupied for occlusion_depth (Flacco's shadow; 0 for the paper's extraction). The arm's own pixels and what
  they hide are never obstacles, so a witness behind the arm is hidden, and so is one seen
  just beside it: the arm counts grown by arm_margin_m, as the self filter removes every pixel
  whose ray passes that near a link (its lateral margin) and the jump-edge filter the ring of
  pixels at the arm's silhouette.
- Each test is exact (segment distances to capsules and spheres, drake_srs.oracle's; the slab
  test for boxes): the ray from the camera to the witness (less BLOCK_END_M)
  against the grown arm, and the ray short of the witness by occlusion_depth + TOLERANCE_M
  against every object and the room.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from drake_srs.oracle import BoxObject, Object, link_object_clearance, object_surface_point
from drake_srs.perception.self_filter import segment_segment_distance

SEGMENT_SAMPLES = 65
"""Samples along each capsule's segment for its witness (a 0.45 m forearm: 7 mm apart, its ends and
middle among them)."""
TOLERANCE_M = 0.02
"""m: how far in front of a witness its ray may meet another surface and still see it (the
perception check's 2 cm)."""
BLOCK_END_M = 0.001
"""m: the end of the ray at its witness that no arm counts as blocking (the witness's own point)."""


class CameraView(NamedTuple):
    """The camera's pose X_WC (4, 4; +z the optical axis), tan of half its horizontal and
    vertical fields of view, and the farthest depth (m, along +z) the perception uses."""

    X_WC: np.ndarray
    tan_half_fov_x: float
    tan_half_fov_y: float
    range_m: float = math.inf

    @classmethod
    def of(cls, X_WC, fov_x_rad: float, fov_y_rad: float, range_m: float = math.inf) -> "CameraView":
        return cls(np.asarray(X_WC, dtype=float), math.tan(fov_x_rad / 2), math.tan(fov_y_rad / 2), float(range_m))

    @classmethod
    def unbounded(cls, camera_W) -> "CameraView":
        """A camera at camera_W (3,) that sees every way, as far as any surface lets it."""
        X_WC = np.eye(4)
        X_WC[:3, 3] = camera_W
        return cls(X_WC, math.inf, math.inf)

    def in_view(self, p_W) -> np.ndarray:
        """(...) bool: which points (..., 3) lie in the image and within range."""
        p_W = np.asarray(p_W, dtype=float)
        if math.isinf(self.tan_half_fov_x) and math.isinf(self.tan_half_fov_y) and math.isinf(self.range_m):
            return np.ones(p_W.shape[:-1], dtype=bool)
        p_C = (p_W - self.X_WC[:3, 3]) @ self.X_WC[:3, :3]
        x, y, z = p_C[..., 0], p_C[..., 1], p_C[..., 2]
        return ((z > 0.0) & (z <= self.range_m) & (np.abs(x) <= self.tan_half_fov_x * z)
                & (np.abs(y) <= self.tan_half_fov_y * z))


def witnesses(p_a, p_b, radii, objects: Sequence[Object], k: int) -> tuple[np.ndarray, np.ndarray]:
    """For each capsule p_a-p_b (K, 3) with radii (K,), the point (K, 3) of the nearest of
    `objects` (at oracle time index k) nearest it, and its clearance to it (K,) m (within the
    sampling's resolution; inf and NaN points without an object)."""
    p_a = np.asarray(p_a, dtype=float)
    samples = p_a + np.linspace(0.0, 1.0, SEGMENT_SAMPLES)[:, None, None] * (np.asarray(p_b, dtype=float) - p_a)
    best_point = np.full(p_a.shape, np.nan)
    best = np.full(len(p_a), np.inf)
    capsules = np.arange(len(p_a))
    for obj in objects:
        surface, distance = object_surface_point(samples, obj, k)  # (S, K, 3), (S, K)
        nearest = np.argmin(distance, axis=0)
        clearance = distance[nearest, capsules] - radii
        nearer = clearance < best
        best = np.where(nearer, clearance, best)
        best_point[nearer] = surface[nearest, capsules][nearer]
    return best_point, best


def covered(view: CameraView, witnesses, arm_p_a, arm_p_b, arm_radii, objects: Sequence[Object], k: int,
            occlusion_depth_m: float, arm_margin_m: float = 0.0) -> np.ndarray:
    """(P,) bool: which witnesses (P, 3) the perception could report, the arm's capsules
    arm_p_a-arm_p_b (K, 3) with radii (K,) grown by arm_margin_m, `objects` everything else
    the rays may meet, at oracle time index k (see the module docstring)."""
    witnesses = np.asarray(witnesses, dtype=float).reshape(-1, 3)
    if not len(witnesses):
        return np.zeros(0, dtype=bool)
    camera_W = view.X_WC[:3, 3]
    ray = witnesses - camera_W
    length = np.linalg.norm(ray, axis=1)
    unit = ray / np.maximum(length, 1e-12)[:, None]
    near_end = camera_W + np.maximum(length - BLOCK_END_M, 0.0)[:, None] * unit
    grown = np.asarray(arm_radii) + arm_margin_m
    arm = segment_segment_distance(camera_W, near_end[:, None, :], arm_p_a, arm_p_b) - grown
    seen = view.in_view(witnesses) & np.all(arm > 0.0, axis=1)
    short = camera_W + np.maximum(length - occlusion_depth_m - TOLERANCE_M, 0.0)[:, None] * unit
    start = np.broadcast_to(camera_W, short.shape)
    for obj in objects:
        if not seen.any():
            break
        if isinstance(obj, BoxObject):
            seen &= ~segment_enters_box(start, short, obj, k)
        else:
            seen &= link_object_clearance(start[None, None], short[None, None], np.zeros(len(short)), obj,
                                          np.array([k]))[0, 0] > 0.0
    return seen


def segment_enters_box(p_a, p_b, box: BoxObject, k: int) -> np.ndarray:
    """(P,) bool: whether the segments p_a-p_b (P, 3) pass through the box's interior at oracle
    time index k (the slab test: the stretches of the segment inside each pair of faces meet)."""
    X_WB = np.asarray(box.X_WB, dtype=float)
    centre = X_WB[:3, 3] if box.centres is None else np.asarray(box.centres, dtype=float)[k]
    a = (np.asarray(p_a, dtype=float) - centre) @ X_WB[:3, :3]
    d = (np.asarray(p_b, dtype=float) - centre) @ X_WB[:3, :3] - a
    half = 0.5 * np.asarray(box.size, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = (-half - a) / d, (half - a) / d
    flat = d == 0.0  # parallel to a pair of faces: inside them throughout, or never
    inside = np.abs(a) < half
    enter = np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(t0, t1)).max(axis=1)
    leave = np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(t0, t1)).min(axis=1)
    return (np.maximum(enter, 0.0) < np.minimum(leave, 1.0))
