"""Shimizu's analytic inverse kinematics of an S-R-S arm with joint limits (IEEE T-RO 2008).

For a flange pose X_WE the shoulder and wrist rotations are affine in (sin ψ, cos ψ) of the
arm angle ψ:  R_03(ψ) = A_s sin ψ + B_s cos ψ + C_s  and  R_47(ψ) = A_w sin ψ + B_w cos ψ + C_w.
Every joint is then a closed-form function of ψ: θ2, θ6 of cosine type, θ1, θ3, θ5, θ7 of
tangent type, θ4 fixed by the pose. The feasible arm angles follow in closed form from the ψ
at which each joint meets a limit (roots of a·sin ψ + b·cos ψ + c = 0) and from the singular
arm angles (θ2 or θ6 = 0), the circle being cut there and each arc tested once. One pose at
one arm angle (solve_ik, the robot module's tick) evaluates the entries it needs straight from
the pose's geometry (_Geometry), which is computed on Python floats once per pose and
remembered: the arm-angle controller and the IK of a tick share it.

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
INTERVAL_TOLERANCE = 0.5 * LIMIT_TOLERANCE
"""rad: the limits' widening in the interval analysis (its cuts and its tests of each arc): half
of solve_ik's, so the intervals take in a joint that touches its limit where its departure
from it is second order, yet their ends still solve."""
SINGULAR_SIN = 1e-7
"""Within this |sin θ2| (|sin θ6|) of the shoulder (wrist) singularity the two branches of
θ2 (θ6) meet; near full stretch sin θ2 carries noise of ~1e-8."""
SINGULAR_TOLERANCE = 1e-12
"""How close to ±1 the cosine of θ2 or θ6 may come for ψ to count as a singular arm angle."""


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


def _one_configuration(q) -> list[float]:
    """q (7,) as a list of floats, checked as as_joint_array checks it (without its numpy
    calls, which cost more than the IK's loop over the seven joints)."""
    q = np.asarray(q, dtype=float)
    if q.shape != (7,):
        raise ValueError(f"one configuration of joint positions must have shape (7,), got {q.shape}")
    values = q.tolist()
    if not all(map(math.isfinite, values)):
        raise ValueError("joint positions contain NaN or inf")
    return values


def _as_angles(psi) -> np.ndarray:
    psi = np.asarray(psi, dtype=float)
    if not np.all(np.isfinite(psi)):
        raise ValueError("the arm angle contains NaN or inf")
    return psi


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
    the arm's reach (which is what the redundancy circle needs)."""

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
    reachable = in_reach & (theta4 >= arm.q_lower[3] - LIMIT_TOLERANCE) & (theta4 <= arm.q_upper[3] + LIMIT_TOLERANCE)
    u, n, k, cos_a, sin_a = _axis_frame(arm, (x, y, z), xp.sqrt(length_sq) + 1e-300, c4, s4, xp)
    r0, r1, r2 = (R00, R10, R20), (R01, R11, R21), (R02, R12, R22)
    U, N, K = _dots(u, r0, r1, r2), _dots(n, r0, r1, r2), _dots(k, r0, r1, r2)
    return _Geometry(u, n, k, cos_a, sin_a, c4 * cos_a + s4 * sin_a, s4 * cos_a - c4 * sin_a, U, N, K, theta4,
                     reachable, in_reach)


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


def _spherical(n, d, cos_b, x0, x1, x2, sign, xp):
    """The angles (a, b, c) of a spherical joint R = Rz(a) Ry(b) Rz(c) Rx(·) on the branch
    sign(b) = sign: a = atan2(n, d) and b = sign·atan2(|sin b|, cos b), with (n, d) =
    sin b·(sin a, cos a); then c from R's first column (x0, x1, x2) given a and b, so that R
    comes back exactly even at the singularity b = 0, where only a + c is defined: within
    SINGULAR_SIN of it a is set by noise, so there a = c = (a + c)/2, which keeps both inside
    any limits that span ±π/2 and meets R to within π·SINGULAR_SIN."""
    sin_b = xp.hypot(n, d)
    a = xp.select(sin_b < SINGULAR_SIN, 0.5 * xp.atan2(x1, x0), xp.atan2(sign * n, sign * d))
    b = sign * xp.atan2(sin_b, cos_b)
    ca, sa, cb, sb = xp.cos(a), xp.sin(a), xp.cos(b), xp.sin(b)
    c = xp.atan2(ca * x1 - sa * x0, cb * (ca * x0 + sa * x1) - sb * x2)
    return a, b, c


def _joints(g: _Geometry, psi: float, config: Config) -> list[float]:
    """The seven joint angles of one pose at arm angle psi, each in (-π, π], on this
    configuration (floats)."""
    v = _entry_values(g, math.sin(psi), math.cos(psi))
    return [*_spherical(*v[0::2], config.shoulder, _ScalarMath), g.theta4,
            *_spherical(*v[1::2], config.wrist, _ScalarMath)]


def _joint_values(coeffs: PoseCoefficients, psi, config: Config) -> np.ndarray:
    """The seven joint angles (..., 7) at arm angles psi, each in (-π, π], on this
    configuration, from PoseCoefficients of arrays (14, 3, ...) computed all at once."""
    s, c = np.sin(psi), np.cos(psi)
    entries = coeffs.entries
    extra = np.ndim(psi) - (entries.ndim - 2)  # the arm angles' own leading dimensions
    if extra > 0:
        entries = entries.reshape(entries.shape[:2] + (1,) * extra + entries.shape[2:])
    v = entries[:, 0] * s + entries[:, 1] * c + entries[:, 2]  # (14, ...)
    v = v.reshape((7, 2) + v.shape[1:])  # shoulder and wrist side by side: both at once
    signs = np.array([config.shoulder, config.wrist]).reshape((2,) + (1,) * (v.ndim - 2))
    a, b, c = _spherical(*v[:6], signs, _ArrayMath)
    theta4 = np.broadcast_to(coeffs.theta4, a.shape[1:])
    return np.stack([a[0], b[0], c[0], theta4, a[1], b[1], c[1]], axis=-1)


def _into_limits(theta, lo, hi, near, tolerance=LIMIT_TOLERANCE):
    """Elementwise on arrays: the value θ + 2πk inside [lo, hi] (the turn nearest `near` if
    given, else θ itself where it is inside, else one turn inward), and whether it is within
    the limits (to `tolerance`)."""
    if near is not None:
        theta = theta + TWO_PI * np.rint((near - theta) / TWO_PI)
    theta = theta + TWO_PI * (theta < lo - tolerance) - TWO_PI * (theta > hi + tolerance)
    return theta, (theta >= lo - tolerance) & (theta <= hi + tolerance)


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


def solve_ik_batch(arm: SrsArm, X_WE, psi, config=Config(), q_near=None) -> tuple[np.ndarray, np.ndarray]:
    """Joint positions for flange poses X_WE (..., 4, 4) at arm angles psi (broadcast against
    the poses' leading dimensions), on the global configuration `config`.

    Returns q (..., 7) and ok (...): ok is False (and q NaN) where the pose is unreachable or a
    joint would leave its limits. Joints whose range reaches past ±π take the turn nearest
    q_near (..., 7) when it is given, else the value in (-π, π] where that is within limits.
    """
    config = _as_config(config)
    coeffs = pose_coefficients(arm, X_WE, config.elbow)
    return _solve_batch(arm, coeffs, _as_angles(psi), config, q_near)


def _solve_batch(arm, coeffs, psi, config, q_near=None):
    theta = _joint_values(coeffs, psi, config)
    near = None if q_near is None else np.asarray(q_near, dtype=float)
    q, ok = _into_limits(theta, arm.lower, arm.upper, near)
    ok = ok.all(axis=-1) & coeffs.reachable
    return np.where(ok[..., None], q, np.nan), ok


def solve_ik(arm: SrsArm, X_WE, psi: float, config=Config(), q_near=None, max_step: float = math.inf):
    """q (7,) reaching the flange pose X_WE (4, 4) at arm angle psi within the joint limits, or
    None where that pose, arm angle and configuration have no solution within the limits
    (an unreachable pose included). q_near picks the turn of joints whose range exceeds ±π;
    a solution with a joint more than max_step (rad) from q_near counts as none."""
    if not isinstance(psi, float) and np.ndim(psi) != 0:
        raise ValueError("solve_ik takes one pose (4, 4) and one arm angle; use solve_ik_batch")
    pose = _pose_bytes(X_WE, "solve_ik")
    psi = float(psi)
    if not math.isfinite(psi):
        raise ValueError("the arm angle is NaN or inf")
    config = _as_config(config)
    geometry = _one_pose(arm, pose, config.elbow)
    if not geometry.reachable:
        return None
    near = (None,) * 7 if q_near is None else _one_configuration(q_near)
    q = []
    for theta, lo, hi, reference in zip(_joints(geometry, psi, config), arm.q_lower, arm.q_upper, near):
        # _into_limits on floats, inlined: this loop is the hot path of the robot module
        if reference is not None and abs(reference - theta) > math.pi:  # else theta is the nearest turn
            theta += TWO_PI * round((reference - theta) / TWO_PI)
        lo, hi = lo - LIMIT_TOLERANCE, hi + LIMIT_TOLERANCE
        if theta < lo:
            theta += TWO_PI
        elif theta > hi:
            theta -= TWO_PI
        if not lo <= theta <= hi or (reference is not None and abs(theta - reference) > max_step):
            return None
        q.append(theta)
    return np.array(q)


def arm_angle(arm: SrsArm, q):
    """ψ (...) of joint positions q (..., 7): the rotation about the shoulder→wrist axis that
    carries the reference shoulder rotation R_03^o (θ3 = 0) onto the actual one, read from
    q(ψ) = cos ψ·n + sin ψ·k = cos α·R_03 x + sin α·R_03 y (see _coefficients). One
    configuration is computed on Python floats (the monitor asks for one at a time)."""
    q = as_joint_array(q)
    if q.shape == (7,):
        return _arm_angle_of(arm, *q[:4].tolist(), _ScalarMath)
    return _arm_angle_of(arm, q[..., 0], q[..., 1], q[..., 2], q[..., 3], _ArrayMath)


def _arm_angle_of(arm: SrsArm, t1, t2, t3, t4, xp):
    """arm_angle from θ1..θ4 (floats with xp = _ScalarMath, arrays with _ArrayMath), with the
    first two columns x, y of R_03 written out: the upper arm is -y, the forearm s4·x - c4·y."""
    c1, s1, c2, s2, c3, s3 = xp.cos(t1), xp.sin(t1), xp.cos(t2), xp.sin(t2), xp.cos(t3), xp.sin(t3)
    c4, s4 = xp.cos(t4), xp.sin(t4)
    x = (c1 * c2 * c3 - s1 * s3, s1 * c2 * c3 + s3 * c1, -s2 * c3)
    y = (-s2 * c1, -s1 * s2, -c2)
    along_y, along_x = -(arm.d_se + arm.d_ew * c4), arm.d_ew * s4
    x_sw = tuple(along_y * b + along_x * a for a, b in zip(x, y))
    _, n, k, cos_a, sin_a = _axis_frame(arm, x_sw, xp.sqrt(_dot(x_sw, x_sw)), c4, s4, xp)
    turned = tuple(cos_a * a + sin_a * b for a, b in zip(x, y))
    return xp.atan2(_dot(turned, k), _dot(turned, n))


def _cosine_bounds(lower: float, upper: float, sign: int) -> tuple[float, float]:
    """The range of cos θ for θ = sign·acos(f) within [lower, upper]."""
    lo, hi = (lower, upper) if sign > 0 else (-upper, -lower)
    return np.cos(min(hi, np.pi)), np.cos(max(lo, 0.0))


TANGENT_JOINTS = ((0, 0, 2, 1.0), (2, 12, 10, -1.0), (4, 1, 3, 1.0), (6, 13, 11, -1.0))
"""(joint, numerator entry, denominator entry, its sign) of the tangent-type joints."""
COSINE_JOINTS = ((1, 4), (5, 5))
"""(joint, entry of its cosine) of the cosine-type joints θ2 and θ6."""


@functools.lru_cache(maxsize=64)
def _limit_equations(arm: SrsArm, config: Config):
    """What the limits of `arm` on `config` ask of the entries, as index arrays and constants:
    a tangent-type joint meets a limit L (or L ± π) where n·cos L - d·sin L = 0 (joints whose
    range is a full turn never leave it); a cosine-type joint meets one where its cosine
    equals a bound of the range the limits allow on this configuration. The limits are widened
    by INTERVAL_TOLERANCE."""
    widen = INTERVAL_TOLERANCE
    rows = [(num, den, sign, limit) for joint, num, den, sign in TANGENT_JOINTS
            if arm.upper[joint] - arm.lower[joint] < TWO_PI
            for limit in (arm.q_lower[joint] - widen, arm.q_upper[joint] + widen)]
    num, den, sign, limit = (np.array(v) for v in zip(*rows)) if rows else (np.zeros(0, int),) * 2 + (np.zeros(0),) * 2
    signs = {1: config.shoulder, 5: config.wrist}
    cosines = [(entry, bound) for joint, entry in COSINE_JOINTS
               for bound in _cosine_bounds(arm.q_lower[joint] - widen, arm.q_upper[joint] + widen,
                                           signs[joint]) if abs(bound) < 1.0]
    cosine_entries, bounds = (np.array(v) for v in zip(*cosines)) if cosines else (np.zeros(0, int), np.zeros(0))
    return num, den, np.cos(limit), sign * np.sin(limit), cosine_entries, bounds


def _critical_angles(arm: SrsArm, entries: np.ndarray, config: Config):
    """Where the feasibility of a joint can change: the arm angles at which a joint meets a
    limit, and the singular arm angles (θ2 or θ6 = 0 or ±π, where θ1, θ3 or θ5, θ7 jump).

    entries: PoseCoefficients.entries of one pose or N poses, an array (14, 3, ...). Returns
    angles (..., M) in [-π, π), NaN where an equation has no root, and singular (..., M)."""
    numerators, denominators, cos_limit, sin_limit, cosine_entries, bounds = _limit_equations(arm, config)
    shape = (-1,) + (1,) * (entries.ndim - 1)
    tangent_rows = entries[numerators] * cos_limit.reshape(shape) - entries[denominators] * sin_limit.reshape(shape)
    cosine_rows = entries[cosine_entries]
    cosine_rows[:, 2] -= bounds.reshape(shape[:1] + shape[2:])
    # The last two rows are cos θ2 and cos θ6 themselves, = r·cos(ψ - φ) + c: they reach ±1
    # (a singular arm angle) only at their extremes ψ = φ and φ + π.
    rows = np.concatenate([tangent_rows, cosine_rows, entries[4:6]])  # (K + 2, 3, ...)
    a, b, c = rows[:, 0], rows[:, 1], rows[:, 2]
    r, phi = np.hypot(a, b), np.arctan2(a, b)  # a·sin ψ + b·cos ψ = r·cos(ψ - φ)
    m = -c[:-2] / np.maximum(r[:-2], 1e-300)
    half = np.arccos(np.minimum(np.maximum(m, -1.0), 1.0))
    angles = np.concatenate([phi[:-2] - half, phi[:-2] + half, phi[-2:], phi[-2:] + np.pi])
    singular = np.zeros(angles.shape, dtype=bool)
    singular[-4:-2] = c[-2:] + r[-2:] >= 1.0 - SINGULAR_TOLERANCE
    singular[-2:] = c[-2:] - r[-2:] <= -1.0 + SINGULAR_TOLERANCE
    no_root = np.abs(m) > 1.0 + 1e-12  # a limit just touched is a (double) root; r = 0 has none
    present = np.concatenate([~no_root, ~no_root, singular[-4:]])
    angles = np.where(present, (angles + np.pi) % TWO_PI - np.pi, np.nan)
    axes = tuple(range(1, angles.ndim)) + (0,)
    return angles.transpose(axes), singular.transpose(axes)


def _intervals_on_circle(cuts: np.ndarray, singular: np.ndarray, feasible: np.ndarray) -> list[tuple[float, float]]:
    """Joins the arcs between sorted cut angles into maximal feasible intervals.

    Arc j runs from cuts[j] to the next cut (the last one wraps round to cuts[0] + 2π);
    feasible[j] says whether it is feasible. Neighbouring feasible arcs merge unless the cut
    between them is a singular arm angle. Intervals come out as (lo, hi) with lo in [-π, π)
    and lo < hi <= lo + 2π; the whole circle is (-π, π).
    """
    cuts, singular, feasible = cuts.tolist(), singular.tolist(), feasible.tolist()  # (floats: a short loop)
    n = len(cuts)
    boundaries = [j for j in range(n) if singular[j] or feasible[j] != feasible[j - 1]]
    if not boundaries:
        return [(-math.pi, math.pi)] if feasible[0] else []
    is_boundary = set(boundaries)
    intervals = []
    first = boundaries[0]
    start = None
    for step in range(n):
        j = (first + step) % n
        lo = cuts[j] + (TWO_PI if j < first else 0.0)
        if start is not None and j in is_boundary:
            intervals.append((start, lo))
            start = None
        if feasible[j] and start is None:
            start = lo
    if start is not None:
        intervals.append((start, cuts[first] + TWO_PI))
    return [((lo + math.pi) % TWO_PI - math.pi, (lo + math.pi) % TWO_PI - math.pi + hi - lo) for lo, hi in intervals]


def _feasible_arcs(arm: SrsArm, coeffs: PoseCoefficients, config: Config):
    """The critical angles of one pose (or N), sorted, and whether the arc from each to the next
    is feasible: each arc is tested once, at its midpoint, since feasibility changes only at the
    critical angles. Returns angles, singular, feasible (..., M) and count (...) of angles."""
    entries = np.asarray(coeffs.entries)
    angles, singular = _critical_angles(arm, entries, config)
    order = np.argsort(angles, axis=-1)  # NaN sorts last
    angles = np.take_along_axis(angles, order, axis=-1)
    singular = np.take_along_axis(singular, order, axis=-1)
    count = (~np.isnan(angles)).sum(axis=-1)
    wrapped = np.concatenate([angles[..., 1:], angles[..., :1]], axis=-1)
    following = np.where(np.arange(1, angles.shape[-1] + 1) < count[..., None], wrapped, angles[..., :1] + TWO_PI)
    middle = 0.5 * (angles + following)
    middle[np.isnan(middle)] = 0.0  # a pose with no critical angle: test the circle at 0
    theta4, reachable = coeffs.theta4, coeffs.reachable
    if np.ndim(theta4) > 0:  # N poses: one row of midpoints per pose
        entries, theta4, reachable = entries[..., None], theta4[:, None], reachable[:, None]
    theta = _joint_values(PoseCoefficients(entries, theta4, reachable), middle, config)
    _, within = _into_limits(theta, arm.lower, arm.upper, None, INTERVAL_TOLERANCE)
    return angles, singular, within.all(axis=-1) & reachable, count


def feasible_arm_angles_batch(arm: SrsArm, X_WE, config=Config()) -> list:
    """feasible_arm_angles for poses X_WE (N, 4, 4): a list of N interval lists."""
    config = _as_config(config)
    if np.ndim(X_WE) != 3:
        raise ValueError(f"feasible_arm_angles_batch takes poses (N, 4, 4), got {np.shape(X_WE)}")
    coeffs = pose_coefficients(arm, X_WE, config.elbow)
    angles, singular, feasible, count = _feasible_arcs(arm, coeffs, config)
    return [
        _intervals_on_circle(angles[i, :n], singular[i, :n], feasible[i, : max(n, 1)]) if coeffs.reachable[i] else []
        for i, n in enumerate(count.tolist())
    ]


def feasible_arm_angles(arm: SrsArm, X_WE, config=Config()) -> list[tuple[float, float]]:
    """The arm angles at which the flange pose X_WE (4, 4) has a solution on `config` with every
    joint within its limits, as closed intervals (lo, hi) in radians, computed in closed form.

    lo lies in [-π, π) and lo < hi <= lo + 2π: an interval through ±π comes out once, with
    hi > π; the whole circle is (-π, π). Intervals are cut at singular arm angles, where θ1
    and θ3 (or θ5 and θ7) jump by π: the arm cannot move continuously through them. An
    unreachable pose gives [].
    """
    pose = _pose_bytes(X_WE, "feasible_arm_angles")
    config = _as_config(config)
    geometry = _one_pose(arm, pose, config.elbow)
    if not geometry.reachable:
        return []
    angles, singular, feasible, count = _feasible_arcs(arm, _coefficients(geometry, _ScalarMath), config)
    n = int(count)
    return _intervals_on_circle(angles[:n], singular[:n], feasible[: max(n, 1)])


def in_intervals(intervals, psi: float, tolerance: float = 0.0) -> bool:
    """Whether arm angle psi lies in one of the intervals (as returned by feasible_arm_angles)."""
    for lo, hi in intervals:
        offset = (psi - lo) % TWO_PI
        if offset <= hi - lo + tolerance or offset >= TWO_PI - tolerance:
            return True
    return False


class RedundancyCircle(NamedTuple):
    """The circle the elbow moves on while the flange holds its pose: its centre (3,) on the
    shoulder→wrist axis u (3,) and radius r (m), with the elbow p_elbow (3,) at an arm angle ψ
    and its tangent ∂p_E/∂ψ = u × (p_elbow - centre) (3,), of length r."""

    centre: np.ndarray
    u: np.ndarray
    radius: float
    p_elbow: np.ndarray
    tangent: np.ndarray


def redundancy_circle(arm: SrsArm, X_WE, psi: float, config=Config()) -> RedundancyCircle | None:
    """The redundancy circle of flange pose X_WE (4, 4) on `config`, with the elbow at arm angle
    psi: the reference elbow (the θ3 = 0 plane, as in the IK) turned by ψ about u. None when the
    wrist centre is out of reach."""
    geometry = _one_pose(arm, _pose_bytes(X_WE, "redundancy_circle"), _as_config(config).elbow)
    if not geometry.in_reach:
        return None
    centre, p_elbow, tangent, radius = _circle_at(arm, geometry, psi)
    return RedundancyCircle(np.array(centre), np.array(geometry.u), radius, np.array(p_elbow), np.array(tangent))


def elbow_on_circle(arm: SrsArm, X_WE, psi: float, config=Config()):
    """redundancy_circle's p_elbow and tangent as 3-tuples of floats, and its radius (m): the
    part the arm-angle controller needs each tick, without arrays. None out of reach."""
    geometry = _one_pose(arm, _pose_bytes(X_WE, "elbow_on_circle"), _as_config(config).elbow)
    if not geometry.in_reach:
        return None
    _, p_elbow, tangent, radius = _circle_at(arm, geometry, psi)
    return p_elbow, tangent, radius


def _circle_at(arm: SrsArm, g: _Geometry, psi: float):
    """The redundancy circle's centre, the elbow on it at arm angle psi and its tangent
    (3-tuples of floats), and its radius. The upper arm, d_se long, points along
    cos α·u - sin α·q(ψ) from the shoulder (see _coefficients): the elbow is centre + cos ψ·v +
    sin ψ·w with v = -d_se sin α·n and w = u × v = -d_se sin α·k."""
    along, across = arm.d_se * g.cos_a, -arm.d_se * g.sin_a
    u, n, k = g.u, g.n, g.k
    centre = (along * u[0], along * u[1], arm.d_bs + along * u[2])
    v, w = (across * n[0], across * n[1], across * n[2]), (across * k[0], across * k[1], across * k[2])
    c, s = math.cos(psi), math.sin(psi)
    p_elbow = (centre[0] + c * v[0] + s * w[0], centre[1] + c * v[1] + s * w[1], centre[2] + c * v[2] + s * w[2])
    return centre, p_elbow, (c * w[0] - s * v[0], c * w[1] - s * v[1], c * w[2] - s * v[2]), abs(across)
