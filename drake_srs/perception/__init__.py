"""The camera module's math in pure numpy (no pydrake): the SR4000 error model, the jump-edge
filter, the self filter, the cube-world, the nearest-obstacle search and the conservative obstacle points, and the pipeline that
chains them on one frame. reference.py holds a slow, paper-faithful cube-world for tests."""

from drake_srs.perception.camera import CameraIntrinsics, depth_to_points, pixel_rays
from drake_srs.perception.conservative import ConservativeObstacles, ConservativeParams, conservative_obstacles
from drake_srs.perception.cubeworld import CubeWorld, CubeWorldParams, build_cube_world, grid_points
from drake_srs.perception.frames import as_pose, inverse_pose, transform_points
from drake_srs.perception.jump_edge import JumpEdgeParams, jump_edge_filter
from drake_srs.perception.obstacle import Obstacle, ObstacleParams, nearest_obstacle, nearest_to
from drake_srs.perception.pipeline import FrameResult, PerceptionParams, process_frame, process_points
from drake_srs.perception.self_filter import (
    SelfFilterParams,
    arm_capsules_in_camera,
    arm_mask,
    capsule_clearance,
)
from drake_srs.perception.sr4000 import Sr4000Params, apply_sr4000_errors, fixed_pattern_offsets, noise_sigma

__all__ = [
    "CameraIntrinsics", "depth_to_points", "pixel_rays",
    "ConservativeObstacles", "ConservativeParams", "conservative_obstacles",
    "CubeWorld", "CubeWorldParams", "build_cube_world", "grid_points",
    "as_pose", "inverse_pose", "transform_points",
    "JumpEdgeParams", "jump_edge_filter",
    "Obstacle", "ObstacleParams", "nearest_obstacle", "nearest_to",
    "FrameResult", "PerceptionParams", "process_frame", "process_points",
    "SelfFilterParams", "arm_capsules_in_camera", "arm_mask", "capsule_clearance",
    "Sr4000Params", "apply_sr4000_errors", "fixed_pattern_offsets", "noise_sigma",
]
