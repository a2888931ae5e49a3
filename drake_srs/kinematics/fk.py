"""Forward kinematics of an S-R-S arm, vectorised over leading dimensions of q."""

from __future__ import annotations

import functools
import math

import numpy as np

from drake_srs.kinematics.arm import JOINT_AXES, SrsArm


def as_joint_array(q) -> np.ndarray:
    """q as a float array (..., 7); raises ValueError on a wrong shape or a non-finite entry."""
    q = np.asarray(q, dtype=float)
    if q.ndim == 0 or q.shape[-1] != 7:
        raise ValueError(f"joint positions must have shape (..., 7), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError("joint positions contain NaN or inf")
    return q


def _axis_rotations(q: np.ndarray) -> np.ndarray:
    """(..., 7, 3, 3): the rotation of each joint about its own axis (z or y)."""
    c, s = np.cos(q), np.sin(q)
    R = np.zeros(q.shape + (3, 3))
    for k, axis in enumerate(JOINT_AXES):
        i, j = (0, 1) if axis == "z" else (2, 0)  # the plane the axis rotates
        other = 3 - i - j
        R[..., k, i, i] = c[..., k]
        R[..., k, j, j] = c[..., k]
        R[..., k, i, j] = -s[..., k]
        R[..., k, j, i] = s[..., k]
        R[..., k, other, other] = 1.0
    return R


def link_poses(arm: SrsArm, q) -> np.ndarray:
    """(..., 9, 4, 4): poses in W of the base, links 1..7 (the link each joint moves) and the
    flange E."""
    q = as_joint_array(q)
    if q.shape == (7,):
        return _one_link_poses(arm, q.tobytes())
    joint = _axis_rotations(q)
    X = np.zeros(q.shape[:-1] + (9, 4, 4))
    X[..., :, 3, 3] = 1.0
    X[..., 0, :3, :3] = np.eye(3)
    R = np.broadcast_to(np.eye(3), q.shape[:-1] + (3, 3))
    p = np.zeros(q.shape[:-1] + (3,))
    p[..., 2] = arm.d_bs
    for k in range(7):
        if k == 3:  # E1 sits d_se above the shoulder along the upper arm
            p = p + arm.d_se * R[..., :, 2]
        elif k == 5:  # W1 sits d_ew beyond the elbow along the forearm
            p = p + arm.d_ew * R[..., :, 2]
        R = R @ joint[..., k, :, :]
        X[..., k + 1, :3, :3] = R
        X[..., k + 1, :3, 3] = p
    X[..., 8, :3, :3] = R
    X[..., 8, :3, 3] = p + arm.d_wf * R[..., :, 2]
    return X


@functools.lru_cache(maxsize=16)
def _one_link_poses(arm: SrsArm, q: bytes) -> np.ndarray:
    """link_poses of one configuration (its 7 float64s as bytes), computed once and remembered
    (read-only): the camera module asks for the same q's capsules, elbow and wrist several
    times a frame."""
    poses = np.array(_chain_on_floats(arm, np.frombuffer(q).tolist()))
    poses.flags.writeable = False
    return poses


def forward_kinematics(arm: SrsArm, q) -> np.ndarray:
    """X_WE (..., 4, 4): the pose of the tool flange in the base frame W."""
    q = as_joint_array(q)
    if q.shape == (7,):
        return np.array(_chain_on_floats(arm, q.tolist(), flange_only=True)[-1])
    return link_poses(arm, q)[..., 8, :, :]


def _pose_rows(x, y, z, p) -> list[list[float]]:
    return [[x[0], y[0], z[0], p[0]], [x[1], y[1], z[1], p[1]], [x[2], y[2], z[2], p[2]], [0.0, 0.0, 0.0, 1.0]]


def _chain_on_floats(arm: SrsArm, q: list[float], flange_only: bool = False) -> list[list[list[float]]]:
    """link_poses of one configuration on Python floats (the same chain, column by column), as
    nested lists; with flange_only, the flange's alone. One configuration at a time is how the
    camera module and the monitor ask, and there numpy's per-call cost is most of the work."""
    x, y, z = [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]  # the columns of R
    p = [0.0, 0.0, arm.d_bs]
    poses = [] if flange_only else [_pose_rows(x, y, z, [0.0, 0.0, 0.0])]
    for k, (axis, angle) in enumerate(zip(JOINT_AXES, q)):
        if k == 3:
            p = [a + arm.d_se * b for a, b in zip(p, z)]
        elif k == 5:
            p = [a + arm.d_ew * b for a, b in zip(p, z)]
        c, s = math.cos(angle), math.sin(angle)
        if axis == "z":  # R Rz: x' = c x + s y, y' = c y - s x
            x, y = [c * a + s * b for a, b in zip(x, y)], [c * b - s * a for a, b in zip(x, y)]
        else:  # R Ry: z' = c z + s x, x' = c x - s z
            z, x = [c * a + s * b for a, b in zip(z, x)], [c * b - s * a for a, b in zip(z, x)]
        if not flange_only:
            poses.append(_pose_rows(x, y, z, p))
    poses.append(_pose_rows(x, y, z, [a + arm.d_wf * b for a, b in zip(p, z)]))
    return poses


def shoulder_position(arm: SrsArm) -> np.ndarray:
    """p_WS (3,): the shoulder centre, fixed on the S1 axis."""
    return np.array([0.0, 0.0, arm.d_bs])


def elbow_position(arm: SrsArm, q) -> np.ndarray:
    """p_WElbow (..., 3): the elbow centre (the E1 joint origin)."""
    return link_poses(arm, q)[..., 4, :3, 3]


def wrist_position(arm: SrsArm, q) -> np.ndarray:
    """p_WW (..., 3): the wrist centre (the W1 joint origin)."""
    return link_poses(arm, q)[..., 6, :3, 3]


def capsules_in_world(arm: SrsArm, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The arm's collision capsules at q: segment ends p_a, p_b (..., K, 3) in W and radii (K,)
    (read-only for one configuration, which is remembered as link_poses is). Each end is the
    link's origin plus its offset along the link's three axes, written as three scaled columns
    (numpy's general einsum is slower at these sizes)."""
    q = as_joint_array(q)
    if q.shape == (7,):
        return _one_capsules(arm, q.tobytes())
    return _capsules(arm, link_poses(arm, q))


@functools.lru_cache(maxsize=16)
def _one_capsules(arm: SrsArm, q: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    capsules = _capsules(arm, _one_link_poses(arm, q))
    for array in capsules:
        array.flags.writeable = False
    return capsules


def _capsules(arm: SrsArm, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """capsules_in_world from the link poses X (..., 9, 4, 4)."""
    links, p_a, p_b, radii = _capsule_layout(arm)
    X = X[..., links, :, :]
    R, p = X[..., :3, :3], X[..., :3, 3]
    ends = [p + R[..., 0] * offset[:, 0:1] + R[..., 1] * offset[:, 1:2] + R[..., 2] * offset[:, 2:3]
            for offset in (p_a, p_b)]
    return ends[0], ends[1], radii.copy()


@functools.lru_cache(maxsize=16)
def _capsule_layout(arm: SrsArm) -> tuple[list[int], np.ndarray, np.ndarray, np.ndarray]:
    """Each capsule's link, its ends' offsets p_a, p_b (K, 3) in the link's frame, its radius (K,)."""
    return ([c.link for c in arm.capsules], np.array([c.p_a for c in arm.capsules]),
            np.array([c.p_b for c in arm.capsules]), np.array([c.radius for c in arm.capsules]))


def rotation_error(R_desired: np.ndarray, R: np.ndarray) -> float:
    """The angle (rad) of R_desiredᵀ R, accurate near zero (acos of the trace is not)."""
    E = R_desired.T @ R
    skew = np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
    return float(np.arctan2(np.linalg.norm(skew) / 2, (np.trace(E) - 1) / 2))
