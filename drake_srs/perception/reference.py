"""A paper-faithful, deliberately slow cube-world (section 3.3), to check cubeworld.py against.

As in the paper: enumerate the cube centres of the lattice in the camera's viewing pyramid up to
the range of view (eq 1: ~1e5 cubes for 45 deg, 8 m, 10 cm), put them in a kd-tree, search the
nearest cube for every point, count, and keep cubes with >= NP points. scipy is imported inside
the function: it is a test and bench dependency, not a runtime one.
"""

from __future__ import annotations

import math

import numpy as np

from drake_srs.perception.camera import CameraIntrinsics
from drake_srs.perception.cubeworld import CubeWorld, CubeWorldParams, grid_points

_TIE_M = 1e-9
"""Two cube centres nearer than this to being equally far from a point are a tie."""


def pyramid_cube_indices(intrinsics: CameraIntrinsics, params: CubeWorldParams) -> np.ndarray:
    """(M, 3) lattice indices of every cube that meets the viewing pyramid |x| <= z tan(fov_x/2),
    |y| <= z tan(fov_y/2), 0 < z < range. A cube that meets it only with a corner still counts:
    a point in that corner must find its own cube's centre as the nearest one."""
    size = params.cube_size_m
    tan_x = math.tan(intrinsics.fov_x / 2.0)
    tan_y = math.tan(intrinsics.fov_y / 2.0)
    k = np.arange(0, math.ceil(params.range_of_view_m / size))
    z_far = (k + 1) * size  # the far face of the layer bounds x and y in the layer
    indices = []
    for layer, far in zip(k, z_far):
        i_max = math.floor(far * tan_x / size)
        j_max = math.floor(far * tan_y / size)
        i, j = np.meshgrid(np.arange(-i_max - 1, i_max + 1), np.arange(-j_max - 1, j_max + 1), indexing="ij")
        indices.append(np.stack([i.ravel(), j.ravel(), np.full(i.size, layer)], axis=1))
    return np.concatenate(indices)


def reference_cube_world(
    points_C,
    keep=None,
    params: CubeWorldParams = CubeWorldParams(),
    intrinsics: CameraIntrinsics = CameraIntrinsics(),
    children_searched: int = 20,
) -> CubeWorld:
    """The occupied cubes by kd-tree search over the enumerated pyramid cubes, same points as
    build_cube_world (grid_points). `children_searched` is the paper's CS; it becomes the
    kd-tree's leafsize (how many centres a leaf holds and is scanned point by point), which, like
    CS, changes the search time and not the result: scipy's cKDTree has no Best-Bin-First, its
    search is exact (eps = 0). Ties (a point on a face) go to the half-open lattice cube that
    contains the point. Points outside the pyramid of `intrinsics` would be assigned to a
    wrong cube, so they raise ValueError: pass the intrinsics of the camera that saw them."""
    from scipy.spatial import cKDTree

    points = grid_points(points_C, keep, params)
    size = params.cube_size_m
    tan_x = math.tan(intrinsics.fov_x / 2.0)
    tan_y = math.tan(intrinsics.fov_y / 2.0)
    outside = (np.abs(points[:, 0]) > points[:, 2] * tan_x) | (np.abs(points[:, 1]) > points[:, 2] * tan_y)
    if np.any(outside):
        raise ValueError(f"{int(outside.sum())} points lie outside the viewing pyramid of {intrinsics}")
    cube_indices = pyramid_cube_indices(intrinsics, params)
    if len(points) == 0:
        return CubeWorld.empty(size)
    tree = cKDTree((cube_indices + 0.5) * size, leafsize=children_searched)
    distance, nearest = tree.query(points, k=2, eps=0.0)
    nearest = nearest[:, 0]
    # A point on a cube face is as near two centres (to rounding); the lattice's cubes are
    # half-open, [i SC, (i + 1) SC), so such a point goes to the cube floor(p / SC) names.
    tie = np.flatnonzero(distance[:, 1] - distance[:, 0] <= _TIE_M)
    if len(tie):
        position = {tuple(index): k for k, index in enumerate(cube_indices.tolist())}
        floors = np.floor(points[tie] / size).astype(np.int64)
        nearest[tie] = [position[tuple(index)] for index in floors.tolist()]
    counts = np.bincount(nearest, minlength=len(cube_indices))
    occupied = np.flatnonzero(counts >= params.min_points)
    order = np.lexsort(cube_indices[occupied].T[::-1])  # by x, then y, then z index, as CubeWorld
    occupied = occupied[order]
    sums = np.stack([np.bincount(nearest, weights=points[:, k], minlength=len(cube_indices)) for k in range(3)], 1)
    indices = cube_indices[occupied]
    return CubeWorld(indices, (indices + 0.5) * size, sums[occupied] / counts[occupied, None], counts[occupied], size)
