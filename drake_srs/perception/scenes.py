"""Ideal depth images of simple scenes by ray casting in numpy (planes, spheres, capsules), so the
perception stages can be tested and timed without a renderer. Geometry is given in W."""

from __future__ import annotations

import numpy as np

from drake_srs.perception.camera import CameraIntrinsics, pixel_rays
from drake_srs.perception.frames import as_pose, inverse_pose, transform_points


def look_at(p_WC, target_W, up_W=(0.0, 0.0, 1.0)) -> np.ndarray:
    """X_WC of a camera at p_WC whose optical axis (+z of C) points at target_W, with +y of C
    (image down) as close to -up_W as the axis allows."""
    p_WC = np.asarray(p_WC, dtype=float)
    z = np.asarray(target_W, dtype=float) - p_WC
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up_W, dtype=float))  # image right
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("look_at: the view direction is parallel to up_W")
    x /= np.linalg.norm(x)
    X_WC = np.eye(4)
    X_WC[:3, :3] = np.column_stack([x, np.cross(z, x), z])  # y = z x x: image down
    X_WC[:3, 3] = p_WC
    return X_WC


def _ray_sphere(rays: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Smallest positive ray parameter t (N, K) of rays (N, 3) from the origin hitting spheres
    (K, 3), (K,); inf where missed."""
    b = rays @ centres.T  # (N, K)
    a = np.einsum("nj,nj->n", rays, rays)[:, None]
    c = np.einsum("kj,kj->k", centres, centres) - radii**2
    disc = b * b - a * c
    with np.errstate(invalid="ignore"):
        root = np.sqrt(disc)
        t = np.where((b - root) > 0, (b - root), b + root) / a
    return np.where((disc >= 0) & (t > 0), t, np.inf)


def _ray_cylinder(rays: np.ndarray, p_a: np.ndarray, p_b: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Smallest positive t (N, K) where rays from the origin hit the side of the finite cylinders
    p_a-p_b of radii; inf where missed."""
    axis = p_b - p_a
    length = np.linalg.norm(axis, axis=1)
    u = axis / np.where(length > 0, length, 1.0)[:, None]
    ray_along = rays @ u.T  # (N, K)
    origin_rel = -p_a  # the origin relative to p_a, (K, 3)
    origin_along = np.einsum("kj,kj->k", origin_rel, u)
    d_perp = rays[:, None, :] - ray_along[..., None] * u[None]
    o_perp = origin_rel - origin_along[:, None] * u
    a = np.einsum("nkj,nkj->nk", d_perp, d_perp)
    b = np.einsum("nkj,kj->nk", d_perp, o_perp)
    c = np.einsum("kj,kj->k", o_perp, o_perp) - radii**2
    disc = b * b - a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.sqrt(disc)
        t_near, t_far = (-b - root) / a, (-b + root) / a
        t = np.where(t_near > 0, t_near, t_far)
        s = origin_along + t * ray_along
    hit = (disc >= 0) & (t > 0) & (s >= 0) & (s <= length) & (length > 0)
    return np.where(hit, t, np.inf)


def render_depth(
    intrinsics: CameraIntrinsics,
    X_WC,
    *,
    planes=(),
    spheres=(),
    capsules=None,
    max_depth_m: float = np.inf,
) -> np.ndarray:
    """(H, W) float32 z-depth of the nearest surface, inf where nothing is hit (Drake's too-far).

    planes: (point_W, normal_W) pairs; spheres: (centre_W, radius) pairs; capsules: (p_a (K, 3),
    p_b (K, 3), radii (K,)) in W, as kinematics.capsules_in_world returns them.
    """
    X_CW = inverse_pose(as_pose(X_WC))
    rays = pixel_rays(intrinsics).reshape(-1, 3).astype(np.float64)  # z = 1, so t is z-depth
    t = np.full(len(rays), np.inf)
    for point_W, normal_W in planes:
        n_C = X_CW[:3, :3] @ np.asarray(normal_W, dtype=float)
        p_C = transform_points(X_CW, np.asarray(point_W, dtype=float))
        with np.errstate(divide="ignore", invalid="ignore"):
            t_plane = (p_C @ n_C) / (rays @ n_C)
        t = np.minimum(t, np.where(t_plane > 0, t_plane, np.inf))
    if spheres:
        centres = transform_points(X_CW, np.array([c for c, _ in spheres], dtype=float))
        radii = np.array([r for _, r in spheres], dtype=float)
        t = np.minimum(t, _ray_sphere(rays, centres, radii).min(axis=1))
    if capsules is not None:
        p_a, p_b, radii = (np.asarray(v, dtype=float) for v in capsules)
        p_a, p_b = transform_points(X_CW, p_a), transform_points(X_CW, p_b)
        ends = np.concatenate([p_a, p_b])
        t = np.minimum(t, _ray_sphere(rays, ends, np.concatenate([radii, radii])).min(axis=1))
        t = np.minimum(t, _ray_cylinder(rays, p_a, p_b, radii).min(axis=1))
    t = np.where(t <= max_depth_m, t, np.inf)
    return t.reshape(intrinsics.shape).astype(np.float32)
