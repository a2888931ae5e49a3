"""One flange pose's geometry: what the IK, the feasible arm angles and the redundancy circle
share, computed once per pose.

Shimizu's analytic IK (IEEE T-RO 2008) starts from the pose alone: the wrist centre, the elbow
angle θ4 (law of cosines) and the frame of the shoulder→wrist axis (_axis_frame), in which the
shoulder and wrist rotations are affine in (sin ψ, cos ψ) of the arm angle ψ:
R_03(ψ) = A_s sin ψ + B_s cos ψ + C_s and R_47(ψ) = A_w sin ψ + B_w cos ψ + C_w (_coefficients,
reduced to the entries in ENTRIES; _entry_values evaluates the same entries at one ψ). One pose is
computed on Python floats and remembered (_one_pose), since the arm-angle controller and the IK
of a tick ask for the same pose; many poses at once are numpy arrays. The math of both is
written once, through the `xp` argument (_ScalarMath or _ArrayMath). What every user of a pose
takes is here too: Config (the global configuration), the checks of a pose (_pose) and the
arm's joint limits as the IK widens them (_limits).

Internally the shoulder and wrist rotations are those of the standard DH table (pa10.md):
R_03 = Rz θ1 Rx(-π/2) Rz θ2 Rx(π/2) Rz θ3 Rx(-π/2), R_34 = Rz θ4 Rx(π/2),
R_47 = Rz θ5 Rx(-π/2) Rz θ6 Rx(π/2) Rz θ7; frame 7 is the flange frame E.
"""

from __future__ import annotations

import functools
import math
import struct
from itertools import product
from typing import NamedTuple

import numpy as np

from drake_srs.kinematics.arm import SrsArm
from drake_srs.kinematics.fk import as_joint_array

TWO_PI = 2.0 * np.pi
LIMIT_TOLERANCE = 1e-7
"""rad: a joint this close outside its limit counts as within it (it is not clipped, so the
pose stays exact). It is above the ~1e-8 rad to which joints are defined near full stretch."""
ORTHONORMAL_TOLERANCE = 1e-6


class _Limits(NamedTuple):
    """An arm's joint limits widened by a tolerance: the seven lower and upper bounds (floats),
    and whether each joint's limits reach past ±π: only such a joint can take another turn into
    them from a value in [-π, π], where the IK puts every joint before it picks the turn."""

    lower: tuple
    upper: tuple
    beyond_pi: tuple


@functools.lru_cache(maxsize=64)
def _limits(arm: SrsArm, tolerance: float) -> _Limits:
    lower = tuple(lo - tolerance for lo in arm.q_lower)
    upper = tuple(hi + tolerance for hi in arm.q_upper)
    return _Limits(lower, upper, tuple(not -math.pi < lo < hi < math.pi for lo, hi in zip(lower, upper)))


class Config(NamedTuple):
    """A global configuration: the signs (+1 or -1) of θ2 (shoulder), θ4 (elbow), θ6 (wrist)."""

    shoulder: int = 1
    elbow: int = 1
    wrist: int = 1


ALL_CONFIGS = tuple(Config(*signs) for signs in product((1, -1), repeat=3))


def config_of(q) -> Config:
    """The global configuration of joint positions q (7,); a zero angle counts as +1."""
    q = as_joint_array(q)
    if q.ndim != 1:
        raise ValueError(f"config_of takes one configuration (7,), got {q.shape}")
    return Config(*(1 if q[k] >= 0 else -1 for k in (1, 3, 5)))


_CONFIGS = {config: config for config in ALL_CONFIGS}


def _as_config(config) -> Config:
    try:
        return _CONFIGS[config]  # the common case, a valid Config or tuple, without a check
    except (KeyError, TypeError):
        pass
    config = Config(*config)
    if any(s not in (1, -1) for s in config):
        raise ValueError(f"a configuration is three signs, each +1 or -1, got {tuple(config)}")
    return config


class _ScalarMath:
    """The math the IK needs, on Python floats: one pose and one arm angle, fast in CPython."""

    sqrt, hypot, sin, cos, acos, atan2 = map(staticmethod, (math.sqrt, math.hypot, math.sin, math.cos, math.acos,
                                                            math.atan2))

    @staticmethod
    def clip(x, lo, hi):  # min(hi, max(lo, x)), without the builtins' cost
        return lo if not x >= lo else hi if x > hi else x

    @staticmethod
    def select(condition, a, b):
        return a if condition else b


class _ArrayMath:
    """The same math on numpy arrays: many poses or many arm angles at once (ufuncs only, as
    their wrappers cost more than the arithmetic on the small arrays of one pose)."""

    sqrt, hypot, sin, cos, acos, atan2, select = np.sqrt, np.hypot, np.sin, np.cos, np.arccos, np.arctan2, np.where

    @staticmethod
    def clip(x, lo, hi):
        return np.minimum(np.maximum(x, lo), hi)


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _dots(x, r0, r1, r2):
    """(x·r0, x·r1, x·r2), in one call."""
    x0, x1, x2 = x
    return (x0 * r0[0] + x1 * r0[1] + x2 * r0[2], x0 * r1[0] + x1 * r1[1] + x2 * r1[2],
            x0 * r2[0] + x1 * r2[1] + x2 * r2[2])


class PoseCoefficients(NamedTuple):
    """The part of the IK that depends on the pose only, shared by every arm angle: what the
    batched IK and the feasible arm angles work from.

    entries: fourteen (a, b, c), each the entry a·sin ψ + b·cos ψ + c of R_03(ψ) (S) or
    R_47(ψ) (W), shoulder and wrist side by side (see ENTRIES); a (14, 3, ...) array for many
    poses. theta4: the elbow angle. reachable: whether the wrist centre can be reached with θ4
    within its limits.
    """

    entries: tuple
    theta4: object
    reachable: object


ENTRIES = (
    ("-S11", "W12"),  # sin θ1·sin θ2, sin θ5·sin θ6: numerators of tan θ1, tan θ5
    ("-S01", "W02"),  # cos θ1·sin θ2, cos θ5·sin θ6: their denominators
    ("-S21", "W22"),  # cos θ2, cos θ6
    ("S00", "W00"),  # first columns, from which θ3 and θ7 follow given the other two joints
    ("S10", "W10"),
    ("S20", "W20"),  # -sin θ2·cos θ3, -sin θ6·cos θ7: minus the denominators of tan θ3, tan θ7
    ("S22", "W21"),  # sin θ2·sin θ3, sin θ6·sin θ7: numerators of tan θ3, tan θ7
)
"""The entries of R_03 and R_47 the joints are read from, in the order of
PoseCoefficients.entries (row by row: shoulder, then wrist)."""


def _axis_frame(arm: SrsArm, x_sw, length, c4, s4, xp):
    """The frame of the shoulder→wrist axis: its unit vector u, the unit vector n square to it
    in the vertical plane through it (towards a larger inclination β from the S1 axis) and
    k = u × n (horizontal); and cos α, sin α of the angle α from u to the upper arm (signed
    like θ4). The reference shoulder rotation R_03^o (θ3 = 0: the arm plane vertical, θ1 the
    wrist's azimuth, θ2 = β - α) has the columns sin α·u + cos α·n, -cos α·u + sin α·n and k.
    On the S1 axis (the algorithmic singularity) the azimuth is taken as 0."""
    u = (x_sw[0] / length, x_sw[1] / length, x_sw[2] / length)
    horizontal = xp.sqrt(x_sw[0] ** 2 + x_sw[1] ** 2)
    on_axis = horizontal <= 1e-12 * length
    safe = xp.select(on_axis, 1.0, horizontal)
    c1, s1 = xp.select(on_axis, 1.0, x_sw[0] / safe), xp.select(on_axis, 0.0, x_sw[1] / safe)
    cos_b, sin_b = x_sw[2] / length, horizontal / length
    n, k = (c1 * cos_b, s1 * cos_b, -sin_b), (-s1, c1, 0.0 * c1)
    return u, n, k, (arm.d_se + arm.d_ew * c4) / length, arm.d_ew * s4 / length


class _Geometry(NamedTuple):
    """What the IK needs of a pose (floats for one, arrays over many), before it is reduced to
    PoseCoefficients: the axis frame u, n, k with cos α, sin α (see _axis_frame); cos γ, sin γ
    of γ = θ4 - α; the flange's axes r0, r1, r2 in that frame, U = (u·r0, u·r1, u·r2) and
    likewise N and K; θ4; whether the pose is reachable, and whether its wrist centre is within
    the arm's reach (which is what the redundancy circle needs); and the arm's limits widened by
    LIMIT_TOLERANCE, against which θ4 is tested here and the other joints in ik.py."""

    u: tuple
    n: tuple
    k: tuple
    cos_a: object
    sin_a: object
    cos_g: object
    sin_g: object
    U: tuple
    N: tuple
    K: tuple
    theta4: object
    reachable: object
    in_reach: object
    limits: _Limits


def _geometry(arm: SrsArm, rows, elbow_sign, xp) -> _Geometry:
    """The _Geometry of poses given by the entries of their first three rows (see _pose).

    The wrist centre lies d_wf back along the flange's z axis; the law of cosines gives θ4
    (cos θ4 to 1e-12 within [-1, 1] when the wrist centre is within reach, sin θ4 with the
    elbow's sign). A pose is unreachable when the wrist centre is farther than d_se + d_ew or
    nearer than |d_se - d_ew| from the shoulder, or when θ4 is outside E1's limits.
    """
    R00, R01, R02, p0, R10, R11, R12, p1, R20, R21, R22, p2 = rows
    x, y, z = p0 - arm.d_wf * R02, p1 - arm.d_wf * R12, p2 - arm.d_wf * R22 - arm.d_bs  # shoulder → wrist
    length_sq = x * x + y * y + z * z
    cos4 = (length_sq - arm.d_se**2 - arm.d_ew**2) / (2.0 * arm.d_se * arm.d_ew)
    in_reach = abs(cos4) <= 1.0 + 1e-12
    c4 = xp.clip(cos4, -1.0, 1.0)
    s4 = elbow_sign * xp.sqrt(1.0 - c4 * c4)
    theta4 = elbow_sign * xp.acos(c4)  # c4 is within [-1, 1]
    limits = _limits(arm, LIMIT_TOLERANCE)
    reachable = in_reach & (theta4 >= limits.lower[3]) & (theta4 <= limits.upper[3])
    u, n, k, cos_a, sin_a = _axis_frame(arm, (x, y, z), xp.sqrt(length_sq) + 1e-300, c4, s4, xp)
    r0, r1, r2 = (R00, R10, R20), (R01, R11, R21), (R02, R12, R22)
    U, N, K = _dots(u, r0, r1, r2), _dots(n, r0, r1, r2), _dots(k, r0, r1, r2)
    return _Geometry(u, n, k, cos_a, sin_a, c4 * cos_a + s4 * sin_a, s4 * cos_a - c4 * sin_a, U, N, K, theta4,
                     reachable, in_reach, limits)


def _coefficients(g: _Geometry, xp) -> PoseCoefficients:
    """Shimizu's A, B, C, reduced to the entries the joint angles are read from (ENTRIES):
    each entry of R_03(ψ) and R_47(ψ) is a·sin ψ + b·cos ψ + c.

    R_03(ψ) = Rot(u, ψ) R_03^o turns n into q(ψ) = cos ψ·n + sin ψ·k, so its columns are
    sin α·u + cos α·q, -cos α·u + sin α·q and cos ψ·k - sin ψ·n (see _axis_frame). Those of
    R_04 = R_03 R_34 are -sin γ·u + cos γ·q, cos ψ·k - sin ψ·n and cos γ·u + sin γ·q, and entry
    (i, j) of R_47 = R_04ᵀ R_07 is column i of R_04 dotted with the flange's axis r_j.
    """
    u, n, k, cos_a, sin_a, cos_g, sin_g, (U0, U1, U2), (N0, N1, N2), (K0, K1, K2) = g[:10]
    entries = [  # in the order of ENTRIES
        (-sin_a * k[1], -sin_a * n[1], cos_a * u[1]), (-N2, K2, 0.0),
        (-sin_a * k[0], -sin_a * n[0], cos_a * u[0]), (cos_g * K2, cos_g * N2, -sin_g * U2),
        (-sin_a * k[2], -sin_a * n[2], cos_a * u[2]), (sin_g * K2, sin_g * N2, cos_g * U2),
        (cos_a * k[0], cos_a * n[0], sin_a * u[0]), (cos_g * K0, cos_g * N0, -sin_g * U0),
        (cos_a * k[1], cos_a * n[1], sin_a * u[1]), (-N0, K0, 0.0),
        (cos_a * k[2], cos_a * n[2], sin_a * u[2]), (sin_g * K0, sin_g * N0, cos_g * U0),
        (-n[2], k[2], 0.0), (sin_g * K1, sin_g * N1, cos_g * U1),
    ]
    if xp is _ArrayMath:
        entries = np.asarray(np.broadcast_arrays(*(x for abc in entries for x in abc)))
        entries = entries.reshape((len(entries) // 3, 3) + np.shape(g.theta4))
    return PoseCoefficients(entries, g.theta4, g.reachable)


def _entry_values(g: _Geometry, s, c) -> list:
    """The values at the arm angle with sin ψ = s and cos ψ = c of the first twelve ENTRIES
    (those the joints are read from), straight from the columns of R_03(ψ) and R_04(ψ) (see
    _coefficients): for one arm angle that takes half the arithmetic of a·sin ψ + b·cos ψ + c."""
    u, n, k, cos_a, sin_a, cos_g, sin_g, U, N, K = g[:10]
    q = (c * n[0] + s * k[0], c * n[1] + s * k[1], c * n[2] + s * k[2])
    q_r0, q_r2 = c * N[0] + s * K[0], c * N[2] + s * K[2]
    return [
        cos_a * u[1] - sin_a * q[1], c * K[2] - s * N[2],
        cos_a * u[0] - sin_a * q[0], cos_g * q_r2 - sin_g * U[2],
        cos_a * u[2] - sin_a * q[2], sin_g * q_r2 + cos_g * U[2],
        cos_a * q[0] + sin_a * u[0], cos_g * q_r0 - sin_g * U[0],
        cos_a * q[1] + sin_a * u[1], c * K[0] - s * N[0],
        cos_a * q[2] + sin_a * u[2], sin_g * q_r0 + cos_g * U[0],
    ]


def _pose(X_WE, xp):
    """Checks poses X_WE and returns the entries of their first three rows (R00, R01, R02, p0,
    R10, ..., p2): 12 floats for _ScalarMath, where X_WE is one pose's 16 float64s as bytes
    (row by row), or 12 arrays over the leading dimensions of poses X_WE (..., 4, 4)."""
    if xp is _ScalarMath:
        f = struct.unpack("16d", X_WE)
        finite = all(map(math.isfinite, f))
        bottom = max(abs(f[12]), abs(f[13]), abs(f[14]), abs(f[15] - 1.0)) if finite else 0.0
        rows = f[:12]
    else:
        X = np.asarray(X_WE, dtype=float)
        if X.ndim < 2 or X.shape[-2:] != (4, 4):
            raise ValueError(f"a pose must have shape (..., 4, 4), got {X.shape}")
        finite = np.isfinite(X).all()
        bottom = np.abs(X[..., 3, :] - (0.0, 0.0, 0.0, 1.0)).max() if finite else 0.0
        rows = tuple(X[..., i, j] for i in range(3) for j in range(4))
    if not finite:
        raise ValueError("the pose contains NaN or inf")
    if bottom > ORTHONORMAL_TOLERANCE:
        raise ValueError("the pose's last row must be [0, 0, 0, 1]")
    a0, b0, c0, _, a1, b1, c1, _, a2, b2, c2, _ = rows  # the rotation's columns a, b, c
    residuals = (a0 * a0 + a1 * a1 + a2 * a2 - 1.0, b0 * b0 + b1 * b1 + b2 * b2 - 1.0,
                 c0 * c0 + c1 * c1 + c2 * c2 - 1.0, a0 * b0 + a1 * b1 + a2 * b2, a0 * c0 + a1 * c1 + a2 * c2,
                 b0 * c0 + b1 * c1 + b2 * c2)
    det = (a1 * b2 - a2 * b1) * c0 + (a2 * b0 - a0 * b2) * c1 + (a0 * b1 - a1 * b0) * c2
    if xp is _ScalarMath:
        worst, reflection = max(map(abs, residuals)), det < 0
    else:
        worst, reflection = np.max(np.abs(residuals)), np.any(det < 0)
    if worst > ORTHONORMAL_TOLERANCE:
        raise ValueError(f"the pose's rotation is not orthonormal (RᵀR - I off by {worst:.3g})")
    if reflection:
        raise ValueError("the pose's rotation is a reflection (determinant -1)")
    return rows


@functools.lru_cache(maxsize=1024)
def _one_pose(arm: SrsArm, pose: bytes, elbow_sign: int) -> _Geometry:
    """The _Geometry of one pose (its 16 float64s as bytes), computed once and remembered: a
    robot that holds its flange pose asks for the same pose every tick, and within a tick the
    controller (the redundancy circle, the feasible interval) and the IK ask for the same one."""
    return _geometry(arm, _pose(pose, _ScalarMath), elbow_sign, _ScalarMath)


def _pose_bytes(X_WE, caller: str) -> bytes:
    """One pose (4, 4) as the key of _one_pose."""
    X = np.asarray(X_WE, dtype=float)
    if X.shape != (4, 4):
        raise ValueError(f"{caller} takes one pose (4, 4), got shape {X.shape}")
    return X.tobytes()


def pose_coefficients(arm: SrsArm, X_WE, elbow_sign=1) -> PoseCoefficients:
    """The pose-only part of the IK for poses X_WE (..., 4, 4) (arrays over the leading
    dimensions), shared by every arm angle solve_ik_batch evaluates."""
    return _coefficients(_geometry(arm, _pose(X_WE, _ArrayMath), elbow_sign, _ArrayMath), _ArrayMath)


@functools.lru_cache(maxsize=64)
def one_pose_coefficients(arm: SrsArm, pose: bytes, elbow_sign: int) -> PoseCoefficients:
    """pose_coefficients of one pose (its 16 float64s as bytes), computed once and remembered
    (read-only): the whole-arm planner solves each camera frame's pose at its grid of arm
    angles and, a frame later, at the arm angle the flange's own motion is measured at. From
    the pose's geometry on Python floats (_one_pose, which solve_ik and feasible_arm_angles
    share): numpy's per-call cost is most of the work on one pose."""
    coeffs = _coefficients(_one_pose(arm, pose, elbow_sign), _ScalarMath)
    entries = np.array(coeffs.entries, dtype=float)
    entries.flags.writeable = False
    return PoseCoefficients(entries, coeffs.theta4, coeffs.reachable)

