"""The feasible arm angles: the arcs of the arm-angle circle on which a flange pose has a
solution with every joint within its limits, in closed form.

Each entry of R_03(ψ) and R_47(ψ) is a·sin ψ + b·cos ψ + c (pose.py), so a joint meets a limit
at the roots of one such equation (_limit_equations, _critical_angles): a tangent-type joint
θ = atan2(n, d) meets L where n·cos L - d·sin L = 0, a cosine-type one where its cosine equals
the bound. The singular arm angles (θ2 or θ6 = 0, where θ1, θ3 or θ5, θ7 jump by π) cut the
circle too. Feasibility changes only at these cuts, so each arc between them is tested once, at
its midpoint, with the IK's own joint values and limit handling (ik.py), and neighbouring
feasible arcs join into intervals (_intervals_on_circle).

The analysis widens the limits by INTERVAL_TOLERANCE, less than solve_ik's LIMIT_TOLERANCE, so
that every arm angle inside an interval solves despite the rounding in which the two
computations of a joint differ. The price is a bound, not an exactness: an arm angle is left out
only where some joint is more than INTERVAL_TOLERANCE beyond its limit, yet solve_ik accepts up
to LIMIT_TOLERANCE. Where a joint hardly moves with ψ (the elbow all but straight, so that the
redundancy circle is tiny), the arm angles at which it is between the two can span a wide arc
(in the examples of tests/test_kinematics.py, a shoulder joint at its limit with the elbow
within 2e-3 rad of straight: arcs of 9 mrad, and of 1.5 rad with the elbow straight). Any
widening short of solve_ik's own leaves such a band; solve_ik's own would put arm angles just
inside the ends that rounding makes solve_ik refuse, which is the side that must not fail.
Apart from that band, the two disagree only within SINGULAR_SIN of the shoulder or wrist
singularity, where solve_ik splits θ1 and θ3 (θ5 and θ7) evenly and the cuts keep atan2: arcs
that are tiny unless the arm is all but stretched along the S1 axis.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from drake_srs.kinematics.arm import SrsArm
from drake_srs.kinematics.ik import _into_limits, _joint_values, _joints
from drake_srs.kinematics.pose import (
    LIMIT_TOLERANCE,
    TWO_PI,
    Config,
    PoseCoefficients,
    _as_config,
    _coefficients,
    _limits,
    _one_pose,
    _pose_bytes,
    _ScalarMath,
    pose_coefficients,
)

INTERVAL_TOLERANCE = 0.5 * LIMIT_TOLERANCE
"""rad: the limits' widening in the interval analysis (its cuts and its tests of each arc): half
of solve_ik's, so the intervals take in a joint that touches its limit where its departure
from it is second order, yet their ends still solve. The intervals leave out an arm angle only
where a joint is beyond its limit by more than this (see the module's docstring)."""
SINGULAR_TOLERANCE = 1e-12
"""How close to ±1 the cosine of θ2 or θ6 may come for ψ to count as a singular arm angle."""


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


@functools.lru_cache(maxsize=64)
def _limit_rows(arm: SrsArm, config: Config):
    """_limit_equations as Python floats, for one pose: the tangent-type rows (numerator entry,
    denominator entry, cos L, sign·sin L) and the cosine-type ones (entry, bound)."""
    numerators, denominators, cos_limit, sin_limit, cosine_entries, bounds = _limit_equations(arm, config)
    return (list(zip(numerators.tolist(), denominators.tolist(), cos_limit.tolist(), sin_limit.tolist())),
            list(zip(cosine_entries.tolist(), bounds.tolist())))


def _wrapped(angle: float) -> float:
    return (angle + math.pi) % TWO_PI - math.pi


def _critical_angles_one(arm: SrsArm, entries, config: Config) -> list[tuple[float, bool]]:
    """_critical_angles of one pose, its fourteen entries (a, b, c) as Python floats, in the same
    arithmetic: each root as (angle in [-π, π), singular), unsorted."""
    tangent, cosine = _limit_rows(arm, config)
    rows = [tuple(n * cos_limit - d * sin_limit for n, d in zip(entries[num], entries[den]))
            for num, den, cos_limit, sin_limit in tangent]
    rows += [(entries[entry][0], entries[entry][1], entries[entry][2] - bound) for entry, bound in cosine]
    rows += entries[4:6]  # cos θ2, cos θ6 = r·cos(ψ - φ) + c: ±1 (singular) only at φ and φ + π
    a, b, c = np.array(rows).T
    # numpy's hypot, arctan2 and arccos, not math's (they round otherwise): the batch's angles.
    r, phi = np.hypot(a, b), np.arctan2(a, b)
    m = -c[:-2] / np.maximum(r[:-2], 1e-300)
    half = np.arccos(np.minimum(np.maximum(m, -1.0), 1.0))
    cuts = []
    for phi_k, half_k, m_k in zip(phi[:-2].tolist(), half.tolist(), m.tolist()):
        if abs(m_k) <= 1.0 + 1e-12:  # a limit just touched is a (double) root; r = 0 has none
            cuts += [(_wrapped(phi_k - half_k), False), (_wrapped(phi_k + half_k), False)]
    for phi_k, c_k, r_k in zip(phi[-2:].tolist(), c[-2:].tolist(), r[-2:].tolist()):
        if c_k + r_k >= 1.0 - SINGULAR_TOLERANCE:
            cuts.append((_wrapped(phi_k), True))
        if c_k - r_k <= -1.0 + SINGULAR_TOLERANCE:
            cuts.append((_wrapped(phi_k + math.pi), True))
    return cuts


def _feasible_arcs_one(arm: SrsArm, geometry, config: Config):
    """_feasible_arcs of one reachable pose (its _Geometry) on Python floats: the cuts sorted,
    whether each is singular, and whether the arc from each to the next is feasible (without a
    cut, the one arc: the circle tested at 0), each arc tested at its midpoint with solve_ik's
    joint values. For one pose numpy's per-call cost would be most of the work."""
    cuts = sorted(_critical_angles_one(arm, _coefficients(geometry, _ScalarMath).entries, config))
    angles = [angle for angle, _ in cuts]
    middles = [0.5 * (a + b) for a, b in zip(angles, angles[1:] + [angles[0] + TWO_PI])] if cuts else [0.0]
    limits = _limits(arm, INTERVAL_TOLERANCE)
    return angles, [singular for _, singular in cuts], [_into_limits(_joints(geometry, m, config), limits)[1]
                                                       for m in middles]


def _intervals_on_circle(cuts: np.ndarray, singular: np.ndarray, feasible: np.ndarray) -> list[tuple[float, float]]:
    """Joins the arcs between sorted cut angles into maximal feasible intervals.

    Arc j runs from cuts[j] to the next cut (the last one wraps round to cuts[0] + 2π);
    feasible[j] says whether it is feasible. Neighbouring feasible arcs merge unless the cut
    between them is a singular arm angle. Intervals come out as (lo, hi) with lo in [-π, π)
    and lo < hi <= lo + 2π; the whole circle is (-π, π).
    """
    cuts, singular, feasible = (np.asarray(x).tolist() for x in (cuts, singular, feasible))  # floats: a short loop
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
    """The critical angles of N poses (coeffs of arrays over N), sorted, and whether the arc from
    each to the next is feasible: each arc is tested once, at its midpoint, since feasibility
    changes only at the critical angles (one pose: _feasible_arcs_one). Returns angles,
    singular, feasible (N, M) and count (N,) of angles."""
    entries = coeffs.entries
    angles, singular = _critical_angles(arm, entries, config)
    order = np.argsort(angles, axis=-1)  # NaN sorts last
    angles = np.take_along_axis(angles, order, axis=-1)
    singular = np.take_along_axis(singular, order, axis=-1)
    count = (~np.isnan(angles)).sum(axis=-1)
    wrapped = np.concatenate([angles[..., 1:], angles[..., :1]], axis=-1)
    following = np.where(np.arange(1, angles.shape[-1] + 1) < count[..., None], wrapped, angles[..., :1] + TWO_PI)
    middle = 0.5 * (angles + following)
    middle[np.isnan(middle)] = 0.0  # a pose with no critical angle: test the circle at 0
    reachable = coeffs.reachable[:, None]  # one row of midpoints per pose
    theta = _joint_values(PoseCoefficients(entries[..., None], coeffs.theta4[:, None], reachable), middle, config)
    _, within = _into_limits(theta, _limits(arm, INTERVAL_TOLERANCE))
    return angles, singular, within & reachable, count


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

    Conservative by a bound: every arm angle inside solves with solve_ik; one left out has a
    joint more than INTERVAL_TOLERANCE beyond its limit, which solve_ik may still accept (it
    allows LIMIT_TOLERANCE). The module's docstring says where else the two may disagree.
    """
    pose = _pose_bytes(X_WE, "feasible_arm_angles")
    config = _as_config(config)
    geometry = _one_pose(arm, pose, config.elbow)
    if not geometry.reachable:
        return []
    return _intervals_on_circle(*_feasible_arcs_one(arm, geometry, config))


def in_intervals(intervals, psi: float, tolerance: float = 0.0) -> bool:
    """Whether arm angle psi lies in one of the intervals (as returned by feasible_arm_angles)."""
    for lo, hi in intervals:
        offset = (psi - lo) % TWO_PI
        if offset <= hi - lo + tolerance or offset >= TWO_PI - tolerance:
            return True
    return False
