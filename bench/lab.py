"""The lab scene the camera benches look at (not a bench itself).

room.sdf's floor and four walls (3 m from the base; its table is left out, render_depth has no
boxes), the PA-10 at a fixed configuration and a sphere (a hand) beside its elbow, seen by a
camera 2.1 m from the elbow; ray cast ideal, then passed through the SR4000 error model (noise,
mixed pixels, invalid pixels) with a seeded generator. Also the module's parameters for the
benches and the module with the paper-faithful reference cube-world in place of ours.
"""

from __future__ import annotations

import numpy as np

from drake_srs.kinematics import PA10, capsules_in_world, elbow_position
from drake_srs.perception import (
    CameraIntrinsics,
    CubeWorldParams,
    JumpEdgeParams,
    Sr4000Params,
    apply_sr4000_errors,
    arm_mask,
    depth_to_points,
    jump_edge_filter,
    nearest_obstacle,
)
from drake_srs.perception.reference import reference_cube_world
from drake_srs.perception.scenes import look_at, render_depth

SEED = 0
N_FRAMES = 10
"""Distinct noisy frames per resolution; each timing cycles through them."""

SR4000 = CameraIntrinsics()
VGA = CameraIntrinsics(640, 480, SR4000.fov_y)
CUBE_WORLD = CubeWorldParams(cube_size_m=0.10, min_points=20, range_of_view_m=8.0, pixel_stride=1)
JUMP_EDGE = JumpEdgeParams()
CHILDREN_SEARCHED = 25
"""The paper's CS for its timings (the reference's kd-tree leaf size)."""
SR4000_ERRORS = Sr4000Params()
REFLECTIVITY = 0.8
"""Light-coloured walls and arm."""

Q = np.array([0.3, 0.6, 0.0, 1.2, 0.0, 0.5, 0.0])
CAMERA_POSITION_W = np.array([2.2, 0.5, 1.2])
CAMERA_TARGET_W = np.array([0.0, 0.0, 0.6])
X_WC = look_at(CAMERA_POSITION_W, CAMERA_TARGET_W)
ROOM_HALF_WIDTH_M = 3.0
"""The inner faces of room.sdf's walls."""
ROOM_PLANES = [([0.0, 0.0, 0.0], [0.0, 0.0, 1.0])] + [
    (-ROOM_HALF_WIDTH_M * np.array(n), n) for n in ([1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0])
]
OBSTACLE_RADIUS_M = 0.08
P_WObstacle = elbow_position(PA10, Q) + [0.0, 0.3, 0.0]


def scene() -> dict:
    """The scene's facts, for the JSON."""
    return {
        "camera_position_W": CAMERA_POSITION_W.tolist(), "camera_target_W": CAMERA_TARGET_W.tolist(),
        "q": Q.tolist(), "obstacle_W": P_WObstacle.tolist(), "obstacle_radius_m": OBSTACLE_RADIUS_M,
        "reflectivity": REFLECTIVITY, "frames": N_FRAMES, "seed": SEED,
    }


def parameters() -> dict:
    return {
        "cube_size_m": CUBE_WORLD.cube_size_m, "min_points": CUBE_WORLD.min_points,
        "range_of_view_m": CUBE_WORLD.range_of_view_m, "pixel_stride": CUBE_WORLD.pixel_stride,
        "children_searched": CHILDREN_SEARCHED,
    }


def ideal(intrinsics: CameraIntrinsics) -> np.ndarray:
    """The ideal ray-cast z-depth of the lab scene."""
    return render_depth(
        intrinsics, X_WC, planes=ROOM_PLANES, spheres=[(P_WObstacle, OBSTACLE_RADIUS_M)],
        capsules=capsules_in_world(PA10, Q),
    )


def frames(ideal_depth: np.ndarray, intrinsics: CameraIntrinsics, rng: np.random.Generator) -> list:
    """N_FRAMES (depth, amplitude): the ideal frame measured N_FRAMES times by the SR4000 error
    model, as a camera stream of a still scene."""
    return [apply_sr4000_errors(ideal_depth, intrinsics, SR4000_ERRORS, rng, REFLECTIVITY) for _ in range(N_FRAMES)]


def reference_module(depth, amplitude, intrinsics):
    """The whole module with the reference cube-world in place of ours."""
    points = depth_to_points(depth, intrinsics)
    keep = jump_edge_filter(points, JUMP_EDGE, amplitude) & ~arm_mask(points, X_WC, Q, intrinsics=intrinsics)
    cubes = reference_cube_world(points, keep, CUBE_WORLD, intrinsics, CHILDREN_SEARCHED)
    return nearest_obstacle(cubes, X_WC, Q)
