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
    """A cube is the arm's when its centroid is within capsule radius + margin of a capsule axis."""

    enabled: bool = True
    margin_m: float = 0.05
    """Covers range noise and the centroid of a cube that also holds a little background; an
    obstacle surface 10 cm from a link keeps its cubes."""


def capsule_clearance(points: np.ndarray, p_a: np.ndarray, p_b: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(N,): the smallest distance from each point (N, 3) to the surface of K capsules (segments
    p_a-p_b (K, 3) swept by radii (K,)); negative inside a capsule."""
    points = np.asarray(points, dtype=float)
    axis = p_b - p_a
    length2 = np.einsum("kj,kj->k", axis, axis)
    inverse_length2 = np.divide(1.0, length2, out=np.zeros_like(length2), where=length2 > 0)
    # One (N, K) array per coordinate: cheaper than (N, K, 3) einsums at these sizes.
    rel = [points[:, j, None] - p_a[None, :, j] for j in range(3)]
    t = (rel[0] * axis[:, 0] + rel[1] * axis[:, 1] + rel[2] * axis[:, 2]) * inverse_length2
    np.clip(t, 0.0, 1.0, out=t)  # t = 0 for a sphere (p_a == p_b)
    distance2 = sum(np.square(rel[j] - t * axis[:, j]) for j in range(3))
    return (np.sqrt(distance2) - radii).min(axis=1)


def arm_capsules_in_camera(X_WC, q, arm: SrsArm = PA10):
    """The arm's capsules at q in C: p_a, p_b (K, 3) and radii (K,). Validates X_WC and q."""
    X_CW = inverse_pose(as_pose(X_WC))
    p_a, p_b, radii = capsules_in_world(arm, as_configuration(q))
    return transform_points(X_CW, p_a), transform_points(X_CW, p_b), radii


def cubes_off_capsules(cubes: CubeWorld, capsules_C, params: SelfFilterParams = SelfFilterParams()) -> CubeWorld:
    """The cubes whose centroid is farther than radius + margin from every capsule (p_a, p_b,
    radii) given in the cubes' frame."""
    if not params.enabled or len(cubes) == 0:
        return cubes
    return cubes.select(capsule_clearance(cubes.centroids, *capsules_C) > params.margin_m)


def remove_arm_cubes(
    cubes: CubeWorld, X_WC, q, *, arm: SrsArm = PA10, params: SelfFilterParams = SelfFilterParams()
) -> CubeWorld:
    """The cubes of `cubes` (in C, camera at X_WC) that are not the arm at configuration q."""
    return cubes_off_capsules(cubes, arm_capsules_in_camera(X_WC, q, arm), params)
