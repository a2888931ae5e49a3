"""Rigid poses as 4x4 arrays: validation and the transforms the camera module needs."""

from __future__ import annotations

import numpy as np

from drake_srs.kinematics.fk import as_joint_array

_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])
_IDENTITY = np.eye(3)


def as_pose(X_AB, name: str = "X_WC", tolerance: float = 1e-6) -> np.ndarray:
    """X_AB as a float (4, 4) array, or ValueError if it is not a finite rigid transform
    (orthonormal rotation with det +1 to `tolerance`, last row 0 0 0 1)."""
    X = np.asarray(X_AB, dtype=float)
    if X.shape != (4, 4):
        raise ValueError(f"{name} must be a 4x4 pose, got shape {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError(f"{name} contains NaN or inf")
    if np.abs(X[3] - _LAST_ROW).max() > tolerance:
        raise ValueError(f"{name} last row must be [0, 0, 0, 1], got {X[3]}")
    R = X[:3, :3]
    if np.abs(R.T @ R - _IDENTITY).max() > tolerance or np.linalg.det(R) < 0:
        raise ValueError(f"{name} rotation is not a proper rotation matrix")
    return X


def as_configuration(q) -> np.ndarray:
    """q as a float (7,) array, or ValueError for another shape or a NaN/inf entry."""
    q = as_joint_array(q)
    if q.shape != (7,):
        raise ValueError(f"q must have shape (7,), one configuration, got {q.shape}")
    return q


def inverse_pose(X_AB: np.ndarray) -> np.ndarray:
    """X_BA from a rigid X_AB (transpose of the rotation, no general matrix inverse)."""
    X_BA = np.eye(4)
    R_BA = X_AB[:3, :3].T
    X_BA[:3, :3] = R_BA
    X_BA[:3, 3] = -R_BA @ X_AB[:3, 3]
    return X_BA


def transform_points(X_AB: np.ndarray, p_B: np.ndarray) -> np.ndarray:
    """p_A (..., 3) = X_AB * p_B (..., 3)."""
    return p_B @ X_AB[:3, :3].T + X_AB[:3, 3]
