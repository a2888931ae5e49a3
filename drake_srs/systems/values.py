"""The values the camera systems' abstract ports carry, made in one place: images as
ImageDepth32F (H x W, metres; NaN where invalid), any Python object (organised points as an
(H, W, 3) float32 array in C, masks as (H, W) bool arrays, cube-worlds as perception.CubeWorld),
and camera poses given as RigidTransform or 4x4."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.sensors import ImageDepth32F

from drake_srs.perception import CameraIntrinsics, as_pose


def pose_matrix(X_WC) -> np.ndarray:
    """X_WC (RigidTransform or 4x4) as a validated 4x4 array."""
    return as_pose(X_WC.GetAsMatrix4() if isinstance(X_WC, RigidTransform) else X_WC)


def image_value(intrinsics: CameraIntrinsics) -> AbstractValue:
    """An ImageDepth32F of the camera's size."""
    return AbstractValue.Make(ImageDepth32F(intrinsics.width, intrinsics.height))


def object_value(example) -> AbstractValue:
    """An AbstractValue holding any Python object, initially `example`."""
    value = AbstractValue.Make(object())
    value.set_value(example)
    return value
