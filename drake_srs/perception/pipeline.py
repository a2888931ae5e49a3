"""The camera module's processing of one frame: depth -> points -> jump-edge filter and self filter
(pixel masks) -> cube-world of the kept points -> nearest obstacle near the elbow, in W."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from drake_srs.kinematics.arm import PA10, SrsArm
from drake_srs.kinematics.fk import elbow_position
from drake_srs.perception.camera import CameraIntrinsics, depth_to_points
from drake_srs.perception.conservative import ConservativeObstacles, ConservativeParams, conservative_obstacles
from drake_srs.perception.cubeworld import CubeWorld, CubeWorldParams, build_cube_world
from drake_srs.perception.frames import as_configuration, as_pose, inverse_pose, transform_points
from drake_srs.perception.jump_edge import JumpEdgeParams, jump_edge_filter
from drake_srs.perception.obstacle import ObstacleParams, nearest_to
from drake_srs.perception.self_filter import SelfFilterParams, arm_mask


@dataclass(frozen=True)
class PerceptionParams:
    """Everything the camera module's processing takes."""

    intrinsics: CameraIntrinsics = field(default_factory=CameraIntrinsics)
    jump_edge: JumpEdgeParams = field(default_factory=JumpEdgeParams)
    cube_world: CubeWorldParams = field(default_factory=CubeWorldParams)
    self_filter: SelfFilterParams = field(default_factory=SelfFilterParams)
    obstacle: ObstacleParams = field(default_factory=ObstacleParams)
    conservative: ConservativeParams | None = None
    """None: the paper's obstacle (the cube nearest the elbow); else the conservative balls for
    every link (perception.conservative_obstacles) too."""


@dataclass(frozen=True, eq=False)
class FrameResult:
    """The nearest obstacle (`found`, `p_WO` (3,) NaN when not found, `distance_m` from the
    elbow centre, inf when not found) and the intermediate products, for plots and tests:
    `points_C` (H, W, 3), `jump_edge_keep` (H, W) from the jump-edge filter, `arm` (H, W) the
    arm's pixels, `keep` = jump_edge_keep and not arm, `free_cubes` (the cube-world of the kept
    points) and `cubes` (the cube-world with the arm, as the paper's Fig 5a; built on first use,
    outside the module's cycle); `conservative`, the conservative balls when
    params.conservative is set."""

    found: bool
    p_WO: np.ndarray
    distance_m: float
    points_C: np.ndarray
    jump_edge_keep: np.ndarray
    arm: np.ndarray
    keep: np.ndarray
    free_cubes: CubeWorld
    cube_world_params: CubeWorldParams
    conservative: ConservativeObstacles | None = None

    @cached_property
    def cubes(self) -> CubeWorld:
        return build_cube_world(self.points_C, self.jump_edge_keep, self.cube_world_params)


def process_points(
    points_C, X_WC, q, *, arm: SrsArm = PA10, params: PerceptionParams | None = None, amplitude=None
) -> FrameResult:
    """process_frame on organised points (H, W, 3) in C (NaN = invalid), for cameras that report
    points rather than a pinhole depth image, such as the real SR4000 frames (their x, y, z per
    pixel, converted to Drake's axes). The self filter tests each capsule only on the pixels of
    its box projected with params.intrinsics (exact for a pinhole of those intrinsics; points of
    another shape are all tested)."""
    params = params or PerceptionParams()
    points = np.asarray(points_C)
    if points.ndim != 3 or points.shape[2] != 3 or not np.issubdtype(points.dtype, np.floating):
        raise ValueError(f"points_C must be floating-point (H, W, 3), got {points.dtype} {points.shape}")
    X_WC = as_pose(X_WC)
    q = as_configuration(q)
    p_CElbow = transform_points(inverse_pose(X_WC), elbow_position(arm, q))
    jump_edge_keep = jump_edge_filter(points, params.jump_edge, amplitude)
    on_arm = arm_mask(points, X_WC, q, arm=arm, intrinsics=params.intrinsics, params=params.self_filter)
    keep = jump_edge_keep & ~on_arm
    free = build_cube_world(points, keep, params.cube_world, octants=params.conservative is not None)
    obstacle = nearest_to(free, p_CElbow, X_WC, params.obstacle)
    conservative = None if params.conservative is None else conservative_obstacles(
        free, X_WC, q, arm=arm, params=params.conservative)
    return FrameResult(obstacle.found, obstacle.p_WO, obstacle.distance_m, points, jump_edge_keep, on_arm, keep, free,
                       params.cube_world, conservative)


def process_frame(
    depth_m, X_WC, q, *, arm: SrsArm = PA10, params: PerceptionParams | None = None, amplitude=None
) -> FrameResult:
    """The nearest obstacle to the elbow seen in one z-depth image (H, W) in metres from a camera
    at X_WC (4x4, C in W) with the arm at q (7,). `amplitude` (H, W), when given, gates pixels
    (JumpEdgeParams.min_amplitude). Bad frames (all NaN, all zero, all beyond range, empty
    scene) give found=False; a wrong shape or dtype, a NaN in q or a non-rigid X_WC raise
    ValueError."""
    params = params or PerceptionParams()
    points = depth_to_points(depth_m, params.intrinsics)
    return process_points(points, X_WC, q, arm=arm, params=params, amplitude=amplitude)
