"""The pinhole depth camera: intrinsics as Drake defines them, and depth image -> organised points.

Frame C follows Drake: +z along the optical axis, +x right, +y down in the image. Depth images
are Drake's: z-depth in metres, NaN or ±inf where invalid, 0 where too close.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics built like Drake's `CameraInfo(width, height, fov_y)`.

    Square pixels, fy = height / (2 tan(fov_y / 2)), fx = fy, principal point at the image
    centre in Drake's pixel-centre convention: cx = width/2 - 0.5, cy = height/2 - 0.5.
    The defaults are the SR4000: 176 x 144 pixels, 34.6 deg vertical field of view.
    """

    width: int = 176
    height: int = 144
    fov_y: float = math.radians(34.6)

    def __post_init__(self):
        if not (int(self.width) == self.width > 0 and int(self.height) == self.height > 0):
            raise ValueError(f"image size must be positive integers, got {self.width} x {self.height}")
        if not (0 < self.fov_y < math.pi):
            raise ValueError(f"fov_y must be in (0, pi) rad, got {self.fov_y}")

    @property
    def fy(self) -> float:
        return self.height / (2.0 * math.tan(self.fov_y / 2.0))

    @property
    def fx(self) -> float:
        return self.fy

    @property
    def cx(self) -> float:
        return self.width / 2.0 - 0.5

    @property
    def cy(self) -> float:
        return self.height / 2.0 - 0.5

    @property
    def fov_x(self) -> float:
        return 2.0 * math.atan(self.width / (2.0 * self.fx))

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width): the shape of a depth image from this camera."""
        return (self.height, self.width)


@lru_cache(maxsize=16)
def pixel_rays(intrinsics: CameraIntrinsics) -> np.ndarray:
    """(H, W, 3) float32, read-only: each pixel's ray in C scaled to z = 1, so that a point is
    z-depth times its ray. Cached because every frame of one camera uses the same rays. Stored
    plane by plane (x, y, z each contiguous), like the points of depth_to_points."""
    v, u = np.mgrid[0 : intrinsics.height, 0 : intrinsics.width]
    planes = np.empty((3,) + intrinsics.shape, dtype=np.float32)
    planes[0] = (u - intrinsics.cx) / intrinsics.fx
    planes[1] = (v - intrinsics.cy) / intrinsics.fy
    planes[2] = 1.0
    planes.flags.writeable = False
    return np.moveaxis(planes, 0, 2)


def validate_depth(depth_m, intrinsics: CameraIntrinsics, name: str = "depth image") -> np.ndarray:
    """The depth image as an array, or ValueError if its shape is not (H, W) of the intrinsics or
    its dtype is not floating point (integer images are usually millimetres: convert them)."""
    depth = np.asarray(depth_m)
    if depth.ndim != 2 or depth.shape != intrinsics.shape:
        raise ValueError(
            f"{name} must have shape (height, width) = {intrinsics.shape}, got {depth.shape}"
        )
    if not np.issubdtype(depth.dtype, np.floating):
        raise ValueError(
            f"{name} must be floating-point metres of shape {intrinsics.shape} (float32 like "
            f"Drake's depth images), got dtype {depth.dtype}"
        )
    return depth


def depth_to_points(depth_m, intrinsics: CameraIntrinsics = CameraIntrinsics()) -> np.ndarray:
    """(H, W, 3) points in C from a z-depth image, organised like the image, NaN where the depth
    is NaN, ±inf or <= 0 (Drake's invalid, too-far and too-close pixels). float32 in, float32 out;
    float64 in, float64 out. The array is stored plane by plane (its x, y and z are each
    contiguous), which is what the filters downstream read fastest."""
    depth = validate_depth(depth_m, intrinsics)
    dtype = np.float64 if depth.dtype == np.float64 else np.float32
    planes = np.empty((3,) + depth.shape, dtype)
    z = planes[2]
    z[...] = depth
    z[~((depth > 0) & (depth < np.inf))] = np.nan  # few pixels: cheaper than a full np.where
    rays = pixel_rays(intrinsics)
    np.multiply(z, rays[..., 0], out=planes[0])
    np.multiply(z, rays[..., 1], out=planes[1])
    return planes.transpose(1, 2, 0)
