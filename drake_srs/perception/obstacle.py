"""The nearest obstacle: the arm-free cube nearest the elbow, sent to the robot module in W."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_srs.kinematics.arm import PA10, SrsArm
from drake_srs.kinematics.fk import elbow_position
from drake_srs.perception.cubeworld import CubeWorld
from drake_srs.perception.frames import as_configuration, as_pose, inverse_pose, transform_points


@dataclass(frozen=True)
class ObstacleParams:
    """Parameters of the nearest-obstacle search."""

    search_distance_m: float = 1.0
    """Only cubes whose centroid is within this of the elbow centre count as obstacles."""
    min_height_m: float = 0.05
    """Only cubes whose centroid is at least this high in W count: the floor the arm stands on
    is not an obstacle (-inf counts everything)."""

    def __post_init__(self):
        if not self.search_distance_m > 0:
            raise ValueError(f"search_distance_m must be > 0, got {self.search_distance_m}")


@dataclass(frozen=True, eq=False)
class Obstacle:
    """The nearest obstacle: `p_WO` (3,) the cube centroid in W (NaN when not `found`),
    `distance_m` from the elbow centre (inf when not found), `index` into the cubes (-1)."""

    found: bool
    p_WO: np.ndarray
    distance_m: float
    index: int

    @classmethod
    def none(cls) -> "Obstacle":
        return cls(False, np.full(3, np.nan), np.inf, -1)


def nearest_to(
    cubes: CubeWorld, p_CElbow: np.ndarray, X_WC: np.ndarray, params: ObstacleParams = ObstacleParams()
) -> Obstacle:
    """The cube whose centroid is nearest p_CElbow (3,) within the search distance, with its
    centroid reported in W through the (validated) camera pose X_WC."""
    if len(cubes) == 0:
        return Obstacle.none()
    distance = np.linalg.norm(cubes.centroids - p_CElbow, axis=1)
    height_W = cubes.centroids @ X_WC[2, :3] + X_WC[2, 3]
    distance[height_W < params.min_height_m] = np.inf
    nearest = int(np.argmin(distance))
    if not distance[nearest] <= params.search_distance_m:
        return Obstacle.none()
    return Obstacle(True, transform_points(X_WC, cubes.centroids[nearest]), float(distance[nearest]), nearest)


def nearest_obstacle(
    cubes: CubeWorld, X_WC, q, *, arm: SrsArm = PA10, params: ObstacleParams = ObstacleParams()
) -> Obstacle:
    """The cube of `cubes` (in C, camera at X_WC; built from the points off the arm) whose
    centroid is nearest the elbow at q, if within the search distance."""
    X_WC = as_pose(X_WC)
    p_CElbow = transform_points(inverse_pose(X_WC), elbow_position(arm, as_configuration(q)))
    return nearest_to(cubes, p_CElbow, X_WC, params)
