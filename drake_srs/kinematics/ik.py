"""Shimizu's analytic inverse kinematics of an S-R-S arm with joint limits (IEEE T-RO 2008):
the seven joints at one arm angle ψ, and ψ of given joints.

From the pose's geometry (pose.py: the entries of R_03(ψ) and R_47(ψ)) every joint is a
closed-form function of ψ: θ2, θ6 of cosine type, θ1, θ3, θ5, θ7 of tangent type (_spherical),
θ4 fixed by the pose. _into_limits then picks each joint's turn within its limits, for one pose
at one arm angle (solve_ik, the robot module's tick, on Python floats) and for many at once
(solve_ik_batch, and the feasible arm angles' tests, on arrays).
"""

from __future__ import annotations

import math

import numpy as np

from drake_srs.kinematics.arm import SrsArm
from drake_srs.kinematics.fk import as_joint_array
from drake_srs.kinematics.pose import (
    LIMIT_TOLERANCE,
    TWO_PI,
    Config,
    PoseCoefficients,
    _ArrayMath,
    _as_config,
    _axis_frame,
    _dot,
    _entry_values,
    _Geometry,
    _limits,
    _Limits,
    _one_pose,
    _pose_bytes,
    _ScalarMath,
    one_pose_coefficients,
    pose_coefficients,
)

SINGULAR_SIN = 1e-7
"""Within this |sin θ2| (|sin θ6|) of the shoulder (wrist) singularity the two branches of
θ2 (θ6) meet; near full stretch sin θ2 carries noise of ~1e-8."""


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


def _joint_values(coeffs: PoseCoefficients, psi, config: Config) -> list[np.ndarray]:
    """The seven joint angles at arm angles psi, each in (-π, π], on this configuration, from
    PoseCoefficients of arrays (14, 3, ...) computed all at once: seven arrays (...)."""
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
    return [a[0], b[0], c[0], theta4, a[1], b[1], c[1]]


_ROUND = 1.5 * 2.0**52
"""(x + _ROUND) - _ROUND is x rounded to the nearest integer, half to even, for |x| < 2^51 (as
np.rint), in two additions that floats and arrays share. Beyond (a joint 1e16 rad from near) it
may be a turn off: far outside any limit, as np.rint's turn would be."""
_NO_NEAR = (None,) * 7


def _into_limits(joints, limits: _Limits, near=None, max_step: float = math.inf):
    """The joint limits, written once: for the seven joints of one solution (floats: solve_ik)
    or of many (arrays over the same leading dimensions: solve_ik_batch, and the tests of the
    feasible arm angles), in the same arithmetic.

    Each joint θ, in [-π, π] as _joints and _joint_values give it, becomes θ + 2πk: the turn
    nearest `near` (seven floats or arrays) when that is given, else θ itself; and where that is
    outside the limits, one turn inward. Returns the seven values and whether every one is
    within the limits and, with `near`, at most max_step from it (a bool, or an array over the
    leading dimensions). The turn inward is taken only where it can succeed, which saves the
    hot path its arithmetic: without `near`, on the joints whose limits reach past ±π; with it,
    where max_step allows a joint π from near (a turn from the nearest puts it that far)."""
    lower, upper, beyond_pi = limits
    values, ok = [], True
    if near is None:
        near, turning = _NO_NEAR, beyond_pi
    else:
        turning = (max_step >= 3.0,) * 7  # 3 < π, with room for the rounding of θ + 2πk
    for theta, lo, hi, turn, reference in zip(joints, lower, upper, turning, near):
        if reference is not None:
            theta = theta + TWO_PI * ((reference - theta) / TWO_PI + _ROUND - _ROUND)
        if turn:
            theta = theta + TWO_PI * (theta < lo) - TWO_PI * (theta > hi)
        ok = ok & (lo <= theta) & (theta <= hi)
        if reference is not None:
            ok = ok & (abs(theta - reference) <= max_step)
        values.append(theta)
    return values, ok


def solve_ik_batch(arm: SrsArm, X_WE, psi, config=Config(), q_near=None) -> tuple[np.ndarray, np.ndarray]:
    """Joint positions for flange poses X_WE (..., 4, 4) at arm angles psi (broadcast against
    the poses' leading dimensions), on the global configuration `config`.

    Returns q (..., 7) and ok (...): ok is False (and q NaN) where the pose is unreachable or a
    joint would leave its limits. Joints whose range reaches past ±π take the turn nearest
    q_near (..., 7) when it is given, else the value in (-π, π] where that is within limits.
    """
    config = _as_config(config)
    X_WE = np.asarray(X_WE, dtype=float)
    if X_WE.shape == (4, 4):
        coeffs = one_pose_coefficients(arm, X_WE.tobytes(), config.elbow)
    else:
        coeffs = pose_coefficients(arm, X_WE, config.elbow)
    return _solve_batch(arm, coeffs, _as_angles(psi), config, q_near)


def _solve_batch(arm, coeffs, psi, config, q_near=None):
    near = None if q_near is None else list(np.moveaxis(np.asarray(q_near, dtype=float), -1, 0))
    q, ok = _into_limits(_joint_values(coeffs, psi, config), _limits(arm, LIMIT_TOLERANCE), near)
    ok = ok & coeffs.reachable
    return np.where(ok[..., None], np.stack(np.broadcast_arrays(*q), axis=-1), np.nan), ok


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
    near = None if q_near is None else _one_configuration(q_near)
    q, ok = _into_limits(_joints(geometry, psi, config), geometry.limits, near, max_step)
    return np.array(q) if ok else None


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

