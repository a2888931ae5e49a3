"""The self filter (paper Fig 5): delete the cubes that are the arm itself, using the joint angles
the camera module receives, so the arm is not its own obstacle."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_srs.kinematics.arm import PA10, SrsArm
from drake_srs.kinematics.fk import capsules_in_world
from drake_srs.perception.cubeworld import CubeWorld
from drake_srs.perception.frames import as_configuration, as_pose, inverse_pose, transform_points


@dataclass(frozen=True)
class SelfFilterParams:
    """A point is the arm's when it is within radius + margin of a capsule axis; a cube left
    with fewer than NP points that are not the arm's is the arm's."""

    enabled: bool = True
    margin_m: float = 0.05
    """Covers range noise and mixed pixels on the arm's outline; an obstacle surface 10 cm from
    a link keeps its cubes."""


def capsule_clearances(points: np.ndarray, p_a: np.ndarray, p_b: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(N, K): the distance from each point (N, 3) to the surface of each of K capsules
    (segments p_a-p_b (K, 3) swept by radii (K,)); negative inside a capsule."""
    points = np.asarray(points, dtype=float)
    axis = p_b - p_a
    length2 = np.einsum("kj,kj->k", axis, axis)
    inverse_length2 = np.divide(1.0, length2, out=np.zeros_like(length2), where=length2 > 0)
    # One (N, K) array per coordinate: cheaper than (N, K, 3) einsums at these sizes.
    rel = [points[:, j, None] - p_a[None, :, j] for j in range(3)]
    t = (rel[0] * axis[:, 0] + rel[1] * axis[:, 1] + rel[2] * axis[:, 2]) * inverse_length2
    np.minimum(np.maximum(t, 0.0, out=t), 1.0, out=t)  # t = 0 for a sphere (p_a == p_b)
    distance2 = sum(np.square(rel[j] - t * axis[:, j]) for j in range(3))
    return np.sqrt(distance2) - radii


def capsule_clearance(points: np.ndarray, p_a: np.ndarray, p_b: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(N,): the smallest distance from each point (N, 3) to the surface of the K capsules."""
    return capsule_clearances(points, p_a, p_b, radii).min(axis=1)


def _pair_clearance(points, capsule, p_a, p_b, radii) -> np.ndarray:
    """The distance from points[i] (N, 3) to the surface of capsule[i] (N,) alone."""
    x, y, z = points.T
    a, axis = p_a[capsule].T, (p_b - p_a)[capsule].T
    rx, ry, rz = x - a[0], y - a[1], z - a[2]
    length2 = axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]
    t = (rx * axis[0] + ry * axis[1] + rz * axis[2]) / np.where(length2 > 0, length2, 1.0)
    np.minimum(np.maximum(t, 0.0, out=t), 1.0, out=t)
    rx -= t * axis[0]
    ry -= t * axis[1]
    rz -= t * axis[2]
    return np.sqrt(rx * rx + ry * ry + rz * rz) - radii[capsule]


def arm_capsules_in_camera(X_WC, q, arm: SrsArm = PA10):
    """The arm's capsules at q in C: p_a, p_b (K, 3) and radii (K,). Validates X_WC and q."""
    X_CW = inverse_pose(as_pose(X_WC))
    p_a, p_b, radii = capsules_in_world(arm, as_configuration(q))
    return transform_points(X_CW, p_a), transform_points(X_CW, p_b), radii


def cubes_off_capsules(cubes: CubeWorld, capsules_C, params: SelfFilterParams = SelfFilterParams()) -> CubeWorld:
    """The cube-world without the points within radius + margin of a capsule (p_a, p_b, radii,
    in the cubes' frame), recounted: cubes left with fewer than NP points go. A point is tested
    only against the capsules within margin + half a cube diagonal of its cube's centre: no
    point of a cube can be nearer a capsule than that."""
    if not params.enabled or len(cubes) == 0:
        return cubes
    reach = params.margin_m + cubes.cube_size * np.sqrt(3.0) / 2
    near = capsule_clearances(cubes.centres, *capsules_C) <= reach  # (M, K)
    if not near.any():
        return cubes
    point, capsule = np.nonzero(near[cubes.point_cube])
    close = _pair_clearance(cubes.points[point], capsule, *capsules_C) <= params.margin_m
    on_arm = np.zeros(len(cubes.points), dtype=bool)
    on_arm[point[close]] = True
    return cubes.without_points(on_arm)


def remove_arm_cubes(
    cubes: CubeWorld, X_WC, q, *, arm: SrsArm = PA10, params: SelfFilterParams = SelfFilterParams()
) -> CubeWorld:
    """The cubes of `cubes` (in C, camera at X_WC) that are not the arm at configuration q."""
    return cubes_off_capsules(cubes, arm_capsules_in_camera(X_WC, q, arm), params)
