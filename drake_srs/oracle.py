"""The ground-truth oracle of a trial (issue 10, item 2): could *some* arm-angle path have kept
every link clear of the true objects, within the joint speed limits, while the flange followed
its task? Pure numpy over drake_srs.kinematics: no camera, no Drake.

Why: a campaign's contact rate means little unless the trials that no controller could have
saved are counted apart. The arm angle ψ is the arm's only freedom while the flange follows
its pose, so the question is a search over ψ(t):

1. Grid. At each sample time t_k (the monitor's), arm angles ψ_i = ψ0 + i·δψ around the whole
   circle (δψ = 2π/N ≤ psi_step_rad, so ψ0 is on the grid, index 0). A cell is feasible when
   solve_ik_batch solves it within the joint limits on the trial's global configuration.
2. Clearance. C[k, i] = min over the arm's collision capsules (arm.capsules, LINK order) and
   the objects of their signed distance: capsule-sphere and capsule-capsule exactly
   (segment-segment distance minus the radii), capsule-box by minimising the box's signed
   distance along the link's segment (convex), which over-reports by at most box_tolerance_m.
3. Dynamic programming. Moves are taken every dp_step_s (a whole number of samples): at 5 ms a
   0.5° cell is more than a 1 rad/s joint can move, so a per-sample DP could never leave ψ0.
   A move from cell i to cell i+d over one DP step sweeps ψ linearly in time; it is allowed
   when every joint's change between the end cells (at the two times) is at most v_max·Δt and,
   along the sweep (at the step's start time), every adjacent pair of cells passed satisfies
   |Δq|·|d| ≤ v_max·Δt (the same speed, cell by cell, so a joint that jumps between two cells
   inside the sweep is caught), and every cell swept is feasible. The move's clearance is the
   minimum of C over the cells swept and every sample inside the step: a conservative value
   for that move. A bottleneck DP (bottleneck_dp) gives the best achievable minimum clearance
   and its path; backward reachability gives the latest DP time at which the arm may still be
   holding ψ0 and yet avoid.

Exact vs approximate: the distances to spheres and capsules are exact; to boxes within
box_tolerance_m (never more clearance than the truth by more than that). The search is over
grid paths (ψ on the δψ grid at the DP times, linear in between), so best_min_clearance_m is a
lower bound of the continuous optimum up to grid resolution, conservative in each move.
Joints whose range exceeds a full turn (PA-10 E2, W2) are compared modulo 2π and their turn is
not tracked along a path: a path could wind such a joint past its limit, which a ψ sweep of a
held pose essentially never does (optimistic there, stated).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Optional, Sequence, Union

import numpy as np

from drake_srs.kinematics import PA10, Config, SrsArm, capsules_in_world, solve_ik_batch
from drake_srs.perception.self_filter import point_capsule_clearance

TWO_PI = 2.0 * math.pi
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


# ---------------------------------------------------------------------------------------------
# The objects' true geometry
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SphereObject:
    """A sphere (a hand): its centre in W at each oracle time, (K, 3) m, and its radius m."""

    centres: np.ndarray
    radius: float
    name: str = "sphere"


@dataclass(frozen=True)
class CapsuleObject:
    """A capsule (a forearm): its centre in W at each oracle time (K, 3) m, its radius m and its
    half-length m (of the segment, not counting the caps) along a fixed unit `axis` in W,
    vertical by default as drake_srs.systems.world.ObstacleMotion's Capsule(radius, length)
    (half_length = length / 2)."""

    centres: np.ndarray
    radius: float
    half_length: float
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    name: str = "capsule"


@dataclass(frozen=True)
class BoxObject:
    """A static box (a table, a shelf, a wall): its pose X_WB (4, 4) (its centre and axes) and
    its full size (3,) m along its own x, y, z."""

    X_WB: np.ndarray
    size: tuple[float, float, float]
    name: str = "box"


Object = Union[SphereObject, CapsuleObject, BoxObject]


# ---------------------------------------------------------------------------------------------
# Distances
# ---------------------------------------------------------------------------------------------

def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def segment_segment_distance(p1, q1, p2, q2) -> np.ndarray:
    """Exact distance (...) between the segments p1-q1 and p2-q2 (..., 3), broadcast; a segment
    may be a point (p == q). Closest points by Ericson's clamped solution (Real-Time Collision
    Detection, 5.1.9), vectorised."""
    p1, q1, p2, q2 = (np.asarray(x, dtype=float) for x in (p1, q1, p2, q2))
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    c, b = _dot(d1, r), _dot(d1, d2)
    eps = 1e-18
    point1, point2 = a <= eps, e <= eps
    a_safe, e_safe = np.where(point1, 1.0, a), np.where(point2, 1.0, e)
    denom = a * e - b * b
    general = denom > 1e-12 * np.maximum(a * e, eps)
    s = np.where(general, np.clip((b * f - c * e) / np.where(general, denom, 1.0), 0.0, 1.0), 0.0)
    t_raw = (b * s + f) / e_safe
    t = np.clip(t_raw, 0.0, 1.0)
    s = np.where(t_raw < 0.0, np.clip(-c / a_safe, 0.0, 1.0),
                 np.where(t_raw > 1.0, np.clip((b - c) / a_safe, 0.0, 1.0), s))
    # degenerate segments
    s = np.where(point1, 0.0, np.where(point2, np.clip(-c / a_safe, 0.0, 1.0), s))
    t = np.where(point2, 0.0, np.where(point1, np.clip(f / e_safe, 0.0, 1.0), t))
    gap = p1 + s[..., None] * d1 - p2 - t[..., None] * d2
    return np.linalg.norm(gap, axis=-1)


def point_box_signed_distance(p_B, half) -> np.ndarray:
    """Exact signed distance (...) of points p_B (..., 3), in the box's frame, to the solid box
    centred there with half-extents `half` (3,): positive outside, minus the depth inside."""
    excess = np.abs(p_B) - np.asarray(half, dtype=float)
    outside = np.linalg.norm(np.maximum(excess, 0.0), axis=-1)
    inside = np.minimum(excess.max(axis=-1), 0.0)
    return outside + inside


def segment_box_signed_distance(p_a, p_b, X_WB, size, tolerance_m: float = 1e-6) -> np.ndarray:
    """Signed distance (...) from the segments p_a-p_b (..., 3) in W to the solid box X_WB,
    size: the minimum over the segment of the box's signed distance (positive outside, minus
    the depth inside).

    The box's signed distance is convex and 1-Lipschitz, so along a segment of length L it is a
    convex function of the segment parameter; a golden-section search finds its minimum, and
    the value returned (the least of every value evaluated, ends included) is never below the
    true minimum and above it by at most tolerance_m (the final bracket times L)."""
    X_WB = np.asarray(X_WB, dtype=float)
    R, p = X_WB[:3, :3], X_WB[:3, 3]
    half = 0.5 * np.asarray(size, dtype=float)
    a = (np.asarray(p_a, dtype=float) - p) @ R  # R^T (p - p_WB), row-wise
    d = (np.asarray(p_b, dtype=float) - p) @ R - a
    length = float(np.max(np.linalg.norm(d, axis=-1), initial=0.0))

    def f(s):
        return point_box_signed_distance(a + s[..., None] * d, half)

    best = np.minimum(f(np.zeros(a.shape[:-1])), f(np.ones(a.shape[:-1])))
    if length <= tolerance_m:
        return best
    iterations = int(math.ceil(math.log(tolerance_m / length) / math.log(GOLDEN)))
    lo, hi = np.zeros(a.shape[:-1]), np.ones(a.shape[:-1])
    x1, x2 = hi - GOLDEN * (hi - lo), lo + GOLDEN * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(iterations):
        best = np.minimum(best, np.minimum(f1, f2))
        left = f1 <= f2  # the minimum is in [lo, x2]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        new_x1, new_x2 = hi - GOLDEN * (hi - lo), lo + GOLDEN * (hi - lo)
        # one of the two interior points is kept; evaluating both keeps the code short
        x1, x2 = new_x1, new_x2
        f1, f2 = f(x1), f(x2)
    return np.minimum(best, np.minimum(f1, f2))


def link_object_clearance(p_a, p_b, radii, obj: Object, k: np.ndarray, box_tolerance_m: float = 1e-6) -> np.ndarray:
    """Signed distance (T, N, L) between the arm's link capsules p_a-p_b (T, N, L, 3) with radii
    (L,) and one object at the oracle time indices k (T,)."""
    radii = np.asarray(radii, dtype=float)
    if isinstance(obj, BoxObject):
        return segment_box_signed_distance(p_a, p_b, obj.X_WB, obj.size, box_tolerance_m) - radii
    centres = np.asarray(obj.centres, dtype=float)[k][:, None, None, :]
    if isinstance(obj, SphereObject):
        return point_capsule_clearance(centres, p_a, p_b, radii) - obj.radius
    if isinstance(obj, CapsuleObject):
        offset = obj.half_length * np.asarray(obj.axis, dtype=float) / np.linalg.norm(obj.axis)
        return segment_segment_distance(p_a, p_b, centres - offset, centres + offset) - radii - obj.radius
    raise TypeError(f"unknown object type {type(obj).__name__}")


# ---------------------------------------------------------------------------------------------
# The bottleneck dynamic programme, on given grids
# ---------------------------------------------------------------------------------------------

class DpResult(NamedTuple):
    """What bottleneck_dp finds. best: the largest, over complete allowed paths from the start
    cell, of the path's minimum clearance (nodes and moves); -inf when no complete path exists.
    path: the cell index at each time of a best path (K,), None without one; offsets: its moves
    d (K-1,) (cell i to i+d, unwrapped). avoidable: some path keeps every clearance > 0.
    latest_hold: the largest k such that holding the start cell through times 0..k and then
    moving still avoids; None when not avoidable. reach_first_infeasible: the first time index
    at which no cell is reachable (None when the last time is reached)."""

    best: float
    path: Optional[np.ndarray]
    offsets: Optional[np.ndarray]
    avoidable: bool
    latest_hold: Optional[int]
    unreachable_from: Optional[int]


def bottleneck_dp(C, allowed, start: int = 0, W=None) -> DpResult:
    """Bottleneck DP over time × a circular grid of N cells.

    C (K, N): the clearance of each cell; -inf or NaN marks an infeasible cell (never entered).
    allowed (K-1, N, 2b+1) bool: allowed[k, i, b + d] says the move from cell i at time k to
    cell (i + d) mod N at time k + 1 is allowed, for d in -b..b. W (K-1, N, 2b+1), optional:
    each move's own clearance (e.g. the minimum over the cells it sweeps), +inf when omitted.
    A path's value is the minimum over its cells and moves; the DP maximises it (max-min), and
    the backward pass marks the cells from which some path keeps every value > 0."""
    C = np.asarray(C, dtype=float)
    K, N = C.shape
    allowed = np.asarray(allowed, dtype=bool)
    if allowed.ndim != 3 or allowed.shape[:2] != (K - 1, N) or allowed.shape[2] % 2 != 1:
        raise ValueError(f"allowed must have shape ({K - 1}, {N}, 2b+1), got {allowed.shape}")
    W = np.full(allowed.shape, np.inf) if W is None else np.asarray(W, dtype=float)
    if W.shape != allowed.shape:
        raise ValueError(f"W must have the shape of allowed {allowed.shape}, got {W.shape}")
    if not 0 <= start < N:
        raise ValueError(f"start cell {start} is outside 0..{N - 1}")
    feasible = np.isfinite(C) | (C == np.inf)
    C = np.where(feasible, C, -np.inf)
    b = allowed.shape[2] // 2
    order = np.array(sorted(range(-b, b + 1), key=lambda d: (abs(d), -d)))  # ties: smallest move
    cells = np.arange(N)
    source = (cells[None, :] - order[:, None]) % N  # (D, N): the source of target j by move d
    column = order + b
    reach = np.zeros((K, N), dtype=bool)
    V = np.full((K, N), -np.inf)
    parent = np.zeros((K, N), dtype=int)
    reach[0, start] = feasible[0, start]
    V[0, start] = C[0, start]
    unreachable_from = None if reach[0].any() else 0
    for k in range(K - 1):
        if unreachable_from is not None:
            break
        ok = allowed[k][source, column[:, None]] & reach[k][source] & feasible[k + 1][None, :]
        value = np.where(ok, np.minimum(V[k][source], W[k][source, column[:, None]]), -np.inf)
        pick = np.argmax(value, axis=0)  # the first of equals: the smallest move
        reach[k + 1] = ok.any(axis=0)
        V[k + 1] = np.where(reach[k + 1], np.minimum(value[pick, cells], C[k + 1]), -np.inf)
        parent[k + 1] = pick
        if not reach[k + 1].any():
            unreachable_from = k + 1
    if unreachable_from is not None:
        return DpResult(-np.inf, None, None, False, None, unreachable_from)
    end = int(np.argmax(np.where(reach[-1], V[-1], -np.inf)))
    best = float(V[-1, end])
    path, offsets = np.zeros(K, dtype=int), np.zeros(max(K - 1, 0), dtype=int)
    path[-1] = end
    for k in range(K - 1, 0, -1):
        d = order[parent[k, path[k]]]
        offsets[k - 1] = d
        path[k - 1] = (path[k] - d) % N
    # backward reachability through clear cells and clear moves
    good = np.zeros((K, N), dtype=bool)
    good[-1] = C[-1] > 0
    all_moves = np.arange(-b, b + 1)
    target = (cells[:, None] + all_moves[None, :]) % N  # (N, D)
    for k in range(K - 2, -1, -1):
        good[k] = (C[k] > 0) & (allowed[k] & (W[k] > 0) & good[k + 1][target]).any(axis=1)
    avoidable = bool(good[0, start])
    latest = None
    if avoidable:
        hold = C[0, start] > 0
        for k in range(K):
            if k > 0:
                hold = hold and allowed[k - 1, start, b] and W[k - 1, start, b] > 0 and C[k, start] > 0
            if not hold:
                break
            if good[k, start]:
                latest = k
    return DpResult(best, path, offsets, avoidable, latest, None)


# ---------------------------------------------------------------------------------------------
# The oracle
# ---------------------------------------------------------------------------------------------

class OracleVerdict(NamedTuple):
    """The oracle's answer for one trial.

    avoidable: some allowed ψ path keeps every link's clearance to every object > 0 at every
    time. best_min_clearance_m: the largest achievable minimum (over time) clearance, -inf when
    no path within the limits reaches the last time. best_path_psi (K,): a path achieving it,
    ψ at each of `times` (linear between DP times, wrapped to (-π, π]), None without one.
    latest_start_s: the latest DP time until which the arm may hold ψ0 and still avoid (the
    trial's last time when holding ψ0 avoids), None when not avoidable. reason: '' when
    avoidable, else why not. The grids, for inspection: times (K,), psi_grid (N,) (index 0 is
    ψ0), feasible (K, N), clearance (K, N) m (NaN where infeasible), link_clearance (K, N, L)
    (min over objects, per capsule of arm.capsules), object_clearance (K, N, M) (min over
    links), dp_times_s (the times the DP moves at)."""

    avoidable: bool
    best_min_clearance_m: float
    best_path_psi: Optional[np.ndarray]
    latest_start_s: Optional[float]
    reason: str
    times: np.ndarray
    psi_grid: np.ndarray
    feasible: np.ndarray
    clearance: np.ndarray
    link_clearance: np.ndarray
    object_clearance: np.ndarray
    dp_times_s: np.ndarray


def _wrap(angle):
    return np.mod(np.asarray(angle) + np.pi, TWO_PI) - np.pi


def _check_inputs(times, X_WE, objects):
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or len(times) == 0:
        raise ValueError(f"times must be a non-empty 1-D array, got shape {times.shape}")
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0):
        raise ValueError("times must be finite and strictly increasing")
    K = len(times)
    X_WE = np.asarray(X_WE, dtype=float)
    if X_WE.shape == (4, 4):
        X_WE = np.broadcast_to(X_WE, (K, 4, 4))
    if X_WE.shape != (K, 4, 4):
        raise ValueError(f"X_WE must have shape ({K}, 4, 4) (one flange pose per time) or (4, 4), got {X_WE.shape}")
    objects = list(objects)
    for m, obj in enumerate(objects):
        label = f"objects[{m}] ({getattr(obj, 'name', type(obj).__name__)})"
        if isinstance(obj, (SphereObject, CapsuleObject)):
            centres = np.asarray(obj.centres, dtype=float)
            if centres.shape != (K, 3):
                raise ValueError(f"{label}: centres must have shape ({K}, 3), one per time, got {centres.shape}")
            if not np.all(np.isfinite(centres)) or not obj.radius >= 0:
                raise ValueError(f"{label}: centres must be finite and radius >= 0")
            if isinstance(obj, CapsuleObject) and not (obj.half_length >= 0 and np.linalg.norm(obj.axis) > 0):
                raise ValueError(f"{label}: half_length must be >= 0 and axis non-zero")
        elif isinstance(obj, BoxObject):
            if np.shape(obj.X_WB) != (4, 4) or np.shape(obj.size) != (3,) or not np.all(np.asarray(obj.size) > 0):
                raise ValueError(f"{label}: X_WB must be (4, 4) and size (3,) > 0")
        else:
            raise ValueError(f"{label}: not a SphereObject, CapsuleObject or BoxObject")
    return times, X_WE, objects


def _joint_steps(arm: SrsArm, q_from, q_to) -> np.ndarray:
    """max over joints of |q_to - q_from| / v_max (the time the move needs), inf where either
    is NaN; joints whose range exceeds a turn compared modulo 2π."""
    dq = q_to - q_from
    turn = np.flatnonzero((arm.upper - arm.lower) > TWO_PI)
    dq[..., turn] = _wrap(dq[..., turn])
    need = np.abs(dq) / np.asarray(arm.v_max, dtype=float)
    return np.where(np.isnan(need).any(axis=-1), np.inf, np.where(np.isnan(need), 0.0, need).max(axis=-1))


def oracle(times, X_WE, objects: Sequence[Object], psi0: float, *, arm: SrsArm = PA10, config=Config(),
           psi_step_rad: float = math.radians(0.5), dp_step_s: float = 0.05, band_cells: Optional[int] = None,
           box_tolerance_m: float = 1e-6, chunk_cells: int = 40000) -> OracleVerdict:
    """The verdict of the trial whose flange follows X_WE (K, 4, 4) (or one held (4, 4)) at
    `times` (K,) s, starting at arm angle psi0, among `objects` (their geometry at those times).

    psi_step_rad: the largest ψ spacing (the grid is 2π/N ≤ it, anchored at psi0). dp_step_s:
    the time between DP moves (rounded to whole samples, at least one). band_cells: the largest
    |d| of a move in cells; None derives it from the velocity limits (the smallest |d| that no
    sweep at any time can make, so the band cuts nothing the limits allow). Raises ValueError
    naming the problem when inputs do not match or psi0 is infeasible at times[0]."""
    times, X_WE, objects = _check_inputs(times, X_WE, objects)
    if not psi_step_rad > 0:
        raise ValueError(f"psi_step_rad must be > 0, got {psi_step_rad}")
    if not np.isfinite(psi0):
        raise ValueError(f"psi0 must be finite, got {psi0}")
    K = len(times)
    N = int(math.ceil(TWO_PI / psi_step_rad - 1e-9))
    step = TWO_PI / N
    psi_grid = _wrap(psi0 + step * np.arange(N))
    # a held pose repeats: solve and place the capsules once per distinct pose
    poses, which = np.unique(X_WE.reshape(K, 16), axis=0, return_inverse=True)
    which = which.reshape(K)
    q_unique, ok_unique = solve_ik_batch(arm, poses.reshape(-1, 1, 4, 4), psi_grid[None, :], config)
    q, ok = q_unique[which], ok_unique[which]
    if not ok[0, 0]:
        raise ValueError(f"psi0 = {psi0:.6g} rad is infeasible for the flange pose at t = {times[0]:g} s "
                         f"on configuration {tuple(config)}")
    L = len(arm.capsules)
    link_clearance = np.full((K, N, L), np.inf)
    object_clearance = np.full((K, N, len(objects)), np.inf)
    rows = max(1, chunk_cells // N)
    for u0 in range(0, len(poses), rows):  # the capsules of each distinct pose, in chunks
        u = np.arange(u0, min(len(poses), u0 + rows))
        p_a, p_b, radii = capsules_in_world(arm, np.where(ok_unique[u, :, None], q_unique[u], 0.0))
        for m, obj in enumerate(objects):
            k = np.flatnonzero(np.isin(which, u))
            local = np.searchsorted(u, which[k])
            d = link_object_clearance(p_a[local], p_b[local], radii, obj, k, box_tolerance_m)
            link_clearance[k] = np.minimum(link_clearance[k], d)
            object_clearance[k, :, m] = d.min(axis=-1)
    clearance = np.where(ok, link_clearance.min(axis=-1) if L else np.inf, np.nan)
    link_clearance[~ok] = np.nan
    object_clearance[~ok] = np.nan

    # the DP times and their moves
    dt = float(np.median(np.diff(times))) if K > 1 else 1.0
    stride = max(1, int(round(dp_step_s / dt)))
    dp_index = np.arange(0, K, stride)
    if dp_index[-1] != K - 1:
        dp_index = np.append(dp_index, K - 1)
    Kd = len(dp_index)
    C_node = np.where(ok, clearance, -np.inf)[dp_index]
    allowed, W = _moves(arm, times, q, np.where(ok, clearance, -np.inf), dp_index, N, band_cells)
    result = bottleneck_dp(C_node, allowed, 0, W)

    def verdict(avoidable, best, path_psi, latest, reason):
        return OracleVerdict(avoidable, best, path_psi, latest, reason, times, psi_grid, ok, clearance,
                             link_clearance, object_clearance, times[dp_index])

    blocked = np.flatnonzero(~ok.any(axis=1))
    if blocked.size:
        return verdict(False, -np.inf, None, None, f"no feasible arm angle at t = {times[blocked[0]]:g} s")
    if result.path is None:
        return verdict(False, -np.inf, None, None,
                       f"no path within the joint speed limits reaches t = {times[dp_index[result.unreachable_from]]:g} s")
    unwrapped = psi0 + step * np.concatenate([[0], np.cumsum(result.offsets)])
    path_psi = _wrap(np.interp(times, times[dp_index], unwrapped))
    latest = None if result.latest_hold is None else float(times[dp_index[result.latest_hold]])
    reason = "" if result.avoidable else f"every path comes within contact: best min clearance {result.best:.4g} m"
    return verdict(result.avoidable, result.best, path_psi, latest, reason)


def _moves(arm, times, q, C, dp_index, N, band_cells):
    """allowed and W (Kd-1, N, 2b+1) of the DP moves (see the module's docstring)."""
    Kd = len(dp_index)
    if Kd < 2:
        return np.zeros((0, N, 1), dtype=bool), np.zeros((0, N, 1))
    start, stop = dp_index[:-1], dp_index[1:]
    dt = times[stop] - times[start]  # (Kd-1,)
    q_a, q_b = q[start], q[stop]  # (Kd-1, N, 7)
    # the clearance over each step's samples, per cell
    window = np.stack([C[a:b + 1].min(axis=0) for a, b in zip(start, stop)])  # (Kd-1, N)
    pair = _joint_steps(arm, q_a, np.roll(q_a, -1, axis=1))  # (Kd-1, N): cell m to m+1
    limit = N // 2 if band_cells is None else int(band_cells)
    columns_allowed, columns_W = {}, {}
    for sign in (1, -1):
        run_pair = np.zeros_like(window)
        run_min = window.copy()
        for d in range(0, limit + 1):
            if d > 0:
                # the pair crossed entering cell i + sign*d (from i + sign*(d-1))
                lower_cell = sign * (d - 1) if sign > 0 else sign * d
                run_pair = np.maximum(run_pair, np.roll(pair, -lower_cell, axis=1))
                run_min = np.minimum(run_min, np.roll(window, -sign * d, axis=1))
            interior = run_pair * d <= dt[:, None]
            end = _joint_steps(arm, q_a, np.roll(q_b, -sign * d, axis=1)) <= dt[:, None]
            columns_allowed[sign * d] = interior & end & np.isfinite(run_min)
            columns_W[sign * d] = run_min
            if band_cells is None and d > 0 and not interior.any():
                break
    b = max(abs(d) for d in columns_allowed)
    allowed = np.zeros((Kd - 1, N, 2 * b + 1), dtype=bool)
    W = np.full((Kd - 1, N, 2 * b + 1), -np.inf)
    for d, column in columns_allowed.items():
        allowed[:, :, b + d] = column
        W[:, :, b + d] = columns_W[d]
    return allowed, W
