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
   distance along the link's segment (convex: exact when the minimum is at an end, else a
   golden-section search that over-reports by at most box_tolerance_m). The capsules are
   placed from the shoulder, elbow and wrist centres (the elbow from θ1, θ2; the wrist and the
   flange's axis from the pose), the links' z axes being S→E, E→W and the flange's.
3. Dynamic programming. Moves are taken every dp_step_s (a whole number of samples): at 5 ms a
   0.5° cell is more than a 1 rad/s joint can move, so a per-sample DP could never leave ψ0.
   A move from cell i to cell i+d over one DP step sweeps ψ linearly in time; it is allowed
   when every joint's change between the end cells (at the two times) is at most v_max·Δt and,
   along the sweep (at the step's start time), every adjacent pair of cells passed satisfies
   |Δq|·|d| ≤ v_max·Δt (the same speed, cell by cell, so a joint that jumps between two cells
   inside the sweep is caught), and every cell swept is feasible. The move's clearance is the
   minimum of C over the cells swept and every sample inside the step (the step's window): a
   conservative value for that move. A bottleneck DP (bottleneck_dp) gives the best achievable
   minimum clearance and its path; backward reachability gives the latest DP time at which the
   arm may still be holding ψ0 and yet avoid.

Speed, without changing the verdict. Only the capsules that move with ψ (upper arm, elbow,
forearm) are measured per cell; the others once per time. They are measured exactly at the DP
times and along ψ0; a window's minimum is bounded in between: below by each sample's nearest
DP time's value minus how far the objects, the elbow and the wrist moved since (every distance
is 1-Lipschitz in them), above by its ends' values. A bottleneck value only depends on which
side of the best (and of 0) each element lies, so the oracle measures exactly every window
whose bounds meet the interval the best lies in (the DP's best on the upper bounds, the value
on the lower bounds of its path) or straddle 0, solves on the lower bounds, and repeats until
no bound is undecided: the verdict (avoidable, best_min_clearance_m, latest_start_s) is the
one of the fully measured grid (exact_grid=True measures every cell; tests compare the two).
The returned clearance grid is exact where `exact`, a lower bound elsewhere.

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
from drake_srs.perception.self_filter import point_capsule_clearance, segment_segment_distance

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
    """A box (a table, a shelf, a wall, a crate): its pose X_WB (4, 4) (its centre and axes) and
    its full size (3,) m along its own x, y, z. Static unless `centres` (K, 3) m gives its centre
    in W at each oracle time (then X_WB gives only its axes), as drake_srs.systems.world moves a
    box obstacle: translated through waypoints, its axes fixed."""

    X_WB: np.ndarray
    size: tuple[float, float, float]
    name: str = "box"
    centres: Optional[np.ndarray] = None


Object = Union[SphereObject, CapsuleObject, BoxObject]


# ---------------------------------------------------------------------------------------------
# Distances
# ---------------------------------------------------------------------------------------------

def point_box_signed_distance(p_B, half) -> np.ndarray:
    """Exact signed distance (...) of points p_B (..., 3), in the box's frame, to the solid box
    centred there with half-extents `half` (3,): positive outside, minus the depth inside."""
    return _box_distance(np.asarray(p_B, dtype=float), np.asarray(half, dtype=float))


def _box_distance(p, half, d=None):
    """point_box_signed_distance of p (..., 3); with d (..., 3) also its derivative along d
    (a subgradient's where the distance has a kink: inside, on an edge), as a pair. Written per
    coordinate: numpy's reductions over a last axis of 3 are slow."""
    excess = [np.abs(p[..., j]) - half[j] for j in range(3)]
    out = [np.maximum(x, 0.0) for x in excess]
    outside = np.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])
    deepest = np.maximum(np.maximum(excess[0], excess[1]), excess[2])
    value = outside + np.minimum(deepest, 0.0)
    if d is None:
        return value
    along = [np.sign(p[..., j]) * d[..., j] for j in range(3)]
    slope_out = (out[0] * along[0] + out[1] * along[1] + out[2] * along[2]) / np.where(outside > 0, outside, 1.0)
    slope_in = np.where(excess[0] == deepest, along[0], np.where(excess[1] == deepest, along[1], along[2]))
    return value, np.where(outside > 0, slope_out, slope_in)


def segment_box_signed_distance(p_a, p_b, X_WB, size, tolerance_m: float = 1e-6) -> np.ndarray:
    """Signed distance (...) from the segments p_a-p_b (..., 3) in W to the solid box X_WB,
    size: the minimum over the segment of the box's signed distance (positive outside, minus
    the depth inside). See _segment_box_in_frame."""
    X_WB = np.asarray(X_WB, dtype=float)
    return _segment_box_in_frame(*_in_box_frame(p_a, p_b, X_WB[:3, :3], X_WB[:3, 3]), size, tolerance_m)


def _in_box_frame(p_a, p_b, R_WB, p_WB):
    """The segments' start a and direction d (..., 3) in the box's frame (p_WB broadcasts)."""
    a = (np.asarray(p_a, dtype=float) - p_WB) @ R_WB  # R^T (p - p_WB), row-wise
    return a, (np.asarray(p_b, dtype=float) - p_WB) @ R_WB - a


def _segment_box_ends(a, d, half):
    """The box's signed distance at the segments' ends and its slopes there (along d): the
    minimum is at an end (exactly, by convexity) unless the slope at s = 0 is < 0 and the one
    at s = 1 is > 0 (`interior`)."""
    f0, slope0 = _box_distance(a, half, d)
    f1, slope1 = _box_distance(a + d, half, d)
    return f0, slope0, f1, slope1, (slope0 < 0) & (slope1 > 0)


def _segment_box_in_frame(a, d, size, tolerance_m: float) -> np.ndarray:
    """min over s in [0, 1] of the signed distance of a + s d (box frame) to the box of `size`.

    The box's signed distance is convex and 1-Lipschitz, so along a segment of length L it is a
    convex function of the segment parameter: its minimum is at an end when the slope there
    points inward (exact), else a golden-section search finds it, and the value returned (the
    least of every value evaluated, ends included) is never below the true minimum and above it
    by at most tolerance_m (the final bracket times L)."""
    half = 0.5 * np.asarray(size, dtype=float)
    a, d = np.broadcast_arrays(a, d)
    f0, _, f1, _, interior = _segment_box_ends(a, d, half)
    best = np.array(np.minimum(f0, f1))  # an array even for one segment: written below
    interior &= np.linalg.norm(d, axis=-1) > tolerance_m
    if not interior.any():
        return best
    a, d = a[interior], d[interior]
    length = float(np.max(np.linalg.norm(d, axis=-1)))

    def f(s):
        return _box_distance(a + s[..., None] * d, half)

    iterations = int(math.ceil(math.log(tolerance_m / length) / math.log(GOLDEN)))
    lo, hi = np.zeros(len(a)), np.ones(len(a))
    x1, x2 = hi - GOLDEN * (hi - lo), lo + GOLDEN * (hi - lo)
    f1, f2 = f(x1), f(x2)
    found = np.minimum(best[interior], np.minimum(f1, f2))
    for _ in range(iterations):
        left = f1 <= f2  # the minimum is in [lo, x2]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        # the kept interior point is the other one's golden partner: one new value a step
        x_new = np.where(left, hi - GOLDEN * (hi - lo), lo + GOLDEN * (hi - lo))
        f_new = f(x_new)
        found = np.minimum(found, f_new)
        x1, x2 = np.where(left, x_new, x2), np.where(left, x1, x_new)
        f1, f2 = np.where(left, f_new, f2), np.where(left, f1, f_new)
    best[interior] = found
    return best


def _segment_box_bounds(a, d, size):
    """A lower and an upper bound (...) of _segment_box_in_frame's value from the ends: the
    value itself (twice) where the minimum is at an end; else above the smaller end value (the
    search returns at most it), below the larger of the midpoint's value minus half the length
    (1-Lipschitz) and the meeting of the two ends' tangents (convex)."""
    half = 0.5 * np.asarray(size, dtype=float)
    a, d = np.broadcast_arrays(a, d)
    f0, slope0, f1, slope1, interior = _segment_box_ends(a, d, half)
    upper = np.minimum(f0, f1)
    middle = _box_distance(a + 0.5 * d, half) - 0.5 * np.linalg.norm(d, axis=-1)
    gap = np.where(interior, slope1 - slope0, 1.0)
    s = np.clip((f0 - f1 + slope1) / gap, 0.0, 1.0)  # where f0 + s·slope0 = f1 + (s - 1)·slope1
    lower = np.where(interior, np.maximum(middle, f0 + s * slope0), upper)
    return lower, upper


def _box_pose(obj: BoxObject, k):
    """The box's axes R_WB (3, 3) and its centre at the oracle time indices k, (..., 3)
    broadcasting against the segments (T, N, L, 3) of link_object_clearance."""
    X_WB = np.asarray(obj.X_WB, dtype=float)
    if obj.centres is None:
        return X_WB[:3, :3], X_WB[:3, 3]
    return X_WB[:3, :3], np.asarray(obj.centres, dtype=float)[k][:, None, None, :]


def link_object_clearance(p_a, p_b, radii, obj: Object, k: np.ndarray, box_tolerance_m: float = 1e-6) -> np.ndarray:
    """Signed distance (T, N, L) between the arm's link capsules p_a-p_b (T, N, L, 3) with radii
    (L,) and one object at the oracle time indices k (T,)."""
    radii = np.asarray(radii, dtype=float)
    if isinstance(obj, BoxObject):
        a, d = _in_box_frame(p_a, p_b, *_box_pose(obj, k))
        return _segment_box_in_frame(a, d, obj.size, box_tolerance_m) - radii
    centres = np.asarray(obj.centres, dtype=float)[k][:, None, None, :]
    if isinstance(obj, SphereObject):
        return point_capsule_clearance(centres, p_a, p_b, radii) - obj.radius
    if isinstance(obj, CapsuleObject):
        offset = obj.half_length * np.asarray(obj.axis, dtype=float) / np.linalg.norm(obj.axis)
        return segment_segment_distance(p_a, p_b, centres - offset, centres + offset) - radii - obj.radius
    raise TypeError(f"unknown object type {type(obj).__name__}")


def object_surface_point(points, obj: Object, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The object's surface point nearest each of `points` (..., 3) at oracle time index k, and
    the points' signed distance to it (...): exact for every shape (a point inside a box goes
    to its nearest face)."""
    points = np.asarray(points, dtype=float)
    if isinstance(obj, BoxObject):
        R_WB, p_WB = _box_pose(obj, np.array([k]))
        p_WB = np.reshape(p_WB, 3)
        local = (points - p_WB) @ R_WB
        half = 0.5 * np.asarray(obj.size, dtype=float)
        surface = np.clip(local, -half, half)
        inside = np.all(np.abs(local) < half, axis=-1)
        if inside.any():  # to the nearest face
            gap = half - np.abs(local)
            axis = np.argmin(gap, axis=-1)
            face = np.take_along_axis(np.copysign(half, local), axis[..., None], axis=-1)
            pushed = local.copy()
            np.put_along_axis(pushed, axis[..., None], face, axis=-1)
            surface = np.where(inside[..., None], pushed, surface)
        return surface @ R_WB.T + p_WB, _box_distance(local, half)
    centre = np.asarray(obj.centres, dtype=float)[k]
    if isinstance(obj, CapsuleObject):
        axis = np.asarray(obj.axis, dtype=float) / np.linalg.norm(obj.axis)
        along = np.clip((points - centre) @ axis, -obj.half_length, obj.half_length)
        centre = centre + along[..., None] * axis
    elif not isinstance(obj, SphereObject):
        raise TypeError(f"unknown object type {type(obj).__name__}")
    offset = points - centre
    distance = np.linalg.norm(offset, axis=-1)
    unit = offset / np.maximum(distance, 1e-12)[..., None]
    return centre + obj.radius * unit, distance - obj.radius


def _link_object_bounds(p_a, p_b, radii, obj: Object, k: np.ndarray):
    """A lower and an upper bound (T, N, L) of link_object_clearance's value: the value itself
    (twice) for spheres and capsules, _segment_box_bounds for boxes."""
    if not isinstance(obj, BoxObject):
        exact = link_object_clearance(p_a, p_b, radii, obj, k)
        return exact, exact
    lower, upper = _segment_box_bounds(*_in_box_frame(p_a, p_b, *_box_pose(obj, k)), obj.size)
    return lower - radii, upper - radii


def _object_centres(obj: Object, K: int) -> np.ndarray:
    """The object's reference point at each time (K, 3): it moves rigidly with it."""
    if isinstance(obj, BoxObject) and obj.centres is None:
        return np.broadcast_to(np.asarray(obj.X_WB, dtype=float)[:3, 3], (K, 3))
    return np.asarray(obj.centres, dtype=float)


# ---------------------------------------------------------------------------------------------
# The bottleneck dynamic programme, on given grids
# ---------------------------------------------------------------------------------------------

def _forward(C, feasible, allowed, start, W):
    """bottleneck_dp's forward pass: the move order (ties: the smallest move first), the best
    value V (K, N) of a path to each cell, the index in that order of its last move `parent`,
    `reach` (K, N) and the first time with no reachable cell (None when the last is reached)."""
    K, N = C.shape
    b = allowed.shape[2] // 2
    order = np.array(sorted(range(-b, b + 1), key=lambda d: (abs(d), -d)))
    cells = np.arange(N)
    source = (cells[None, :] - order[:, None]) % N  # (D, N): the source of target j by move d
    column = order + b
    into = allowed[:, source, column[:, None]] & feasible[1:, None, :]  # (K-1, D, N): the moves into each cell
    into_W = np.where(into, W[:, source, column[:, None]], -np.inf)
    reach = np.zeros((K, N), dtype=bool)
    V = np.full((K, N), -np.inf)
    parent = np.zeros((K, N), dtype=int)
    reach[0, start] = feasible[0, start]
    V[0, start] = C[0, start]
    if not reach[0].any():
        return order, V, parent, reach, 0
    for k in range(K - 1):
        reach[k + 1] = (into[k] & reach[k][source]).any(axis=0)
        if not reach[k + 1].any():
            return order, V, parent, reach, k + 1
        value = np.minimum(V[k][source], into_W[k])  # -inf from an unreached source or a move not allowed
        pick = np.argmax(value, axis=0)  # the first of equals: the smallest move
        V[k + 1] = np.where(reach[k + 1], np.minimum(value[pick, cells], C[k + 1]), -np.inf)
        parent[k + 1] = pick
    return order, V, parent, reach, None


def _backtrack(order, parent, end):
    """The path (K,) ending at cell `end` of _forward's parents, and its moves (K-1,)."""
    K, N = parent.shape
    path, offsets = np.zeros(K, dtype=int), np.zeros(max(K - 1, 0), dtype=int)
    path[-1] = end
    for k in range(K - 1, 0, -1):
        d = order[parent[k, path[k]]]
        offsets[k - 1] = d
        path[k - 1] = (path[k] - d) % N
    return path, offsets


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
    order, V, parent, reach, unreachable_from = _forward(C, feasible, allowed, start, W)
    if unreachable_from is not None:
        return DpResult(-np.inf, None, None, False, None, unreachable_from)
    cells = np.arange(N)
    end = int(np.argmax(np.where(reach[-1], V[-1], -np.inf)))
    best = float(V[-1, end])
    path, offsets = _backtrack(order, parent, end)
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
# The arm's capsules, placed from the shoulder, elbow and wrist centres
# ---------------------------------------------------------------------------------------------

class _Placement(NamedTuple):
    """Where one capsule sits: its ends are origin + s·axis for s = s_a, s_b, the origin and the
    axis being those of its link. `link` picks them: 0 the base (at W's origin, along W's z),
    1 S1 (at the shoulder S, along W's z), 2-3 S2, S3 (at S, along S→E), 4-5 E1, E2 (at the
    elbow E, along E→W), 6-7 W1, W2 (at the wrist W, along the flange's z)."""

    link: int
    s_a: float
    s_b: float
    radius: float


def _placements(arm: SrsArm) -> list[_Placement]:
    """The arm's capsules (arm.capsules order) as placements. The links' z axes are those of
    _Placement because the joints alternate z, y, z, y, z, y, z: S3 does not turn S2's z, E2
    not E1's, W2 not W1's. Raises ValueError for a capsule off its link's z axis (other than
    the base's, fixed in W), which would need the links' full frames."""
    placements = []
    for index, capsule in enumerate(arm.capsules):
        if capsule.link > 0 and any(abs(v) > 1e-12 for v in (*capsule.p_a[:2], *capsule.p_b[:2])):
            raise ValueError(f"the oracle places capsules along their link's z axis; capsule {index} "
                             f"(link {capsule.link}) is off it: p_a {capsule.p_a}, p_b {capsule.p_b}")
        placements.append(_Placement(capsule.link, capsule.p_a[2], capsule.p_b[2], capsule.radius))
    return placements


def _moves_with_elbow(placement: _Placement) -> bool:
    """Whether the capsule moves when ψ does (the flange held): it is on S2..E2 and not the
    shoulder centre itself."""
    return 2 <= placement.link <= 5 and not (placement.link <= 3 and placement.s_a == placement.s_b == 0.0)


def _capsule_ends(arm: SrsArm, placements, p_E, p_W, z_flange):
    """The ends p_a, p_b (..., L, 3) of the placed capsules for elbow centres p_E, wrist
    centres p_W and flange z axes z_flange (each (..., 3), broadcast; p_E may be None when no
    capsule needs it)."""
    p_S = np.array([0.0, 0.0, arm.d_bs])
    z_W = np.array([0.0, 0.0, 1.0])
    ends = ([], [])
    for placement in placements:
        if placement.link == 0:
            origin, axis = np.zeros(3), z_W
        elif placement.link == 1:
            origin, axis = p_S, z_W
        elif placement.link <= 3:  # the shoulder centre itself needs no elbow
            origin, axis = p_S, np.zeros(3) if placement.s_a == placement.s_b == 0.0 else (p_E - p_S) / arm.d_se
        elif placement.link <= 5:
            origin, axis = p_E, (p_W - p_E) / arm.d_ew
        else:
            origin, axis = p_W, z_flange
        for end, s in zip(ends, (placement.s_a, placement.s_b)):
            end.append(origin + s * axis)
    shape = np.broadcast_shapes(*(np.shape(x) for x in ends[0] + ends[1]))
    return tuple(np.stack([np.broadcast_to(x, shape) for x in end], axis=-2) for end in ends)


def _elbow_lipschitz(arm: SrsArm, placements) -> tuple[float, float]:
    """(A, B): every point of the elbow-moving capsules moves by at most A·|ΔE| + B·|ΔW| when
    the elbow centre moves by ΔE and the wrist centre by ΔW (the points are affine in E, W)."""
    A = B = 0.0
    for placement in placements:
        for s in (placement.s_a, placement.s_b):
            if placement.link <= 3:
                A = max(A, abs(s) / arm.d_se)
            else:
                A, B = max(A, abs(1.0 - s / arm.d_ew)), max(B, abs(s / arm.d_ew))
    return A, B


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
    ψ0), feasible (K, N), clearance (K, N) m (NaN where infeasible; exact where `exact`, a lower
    bound elsewhere), link_clearance (K, N, L) (min over objects, per capsule of arm.capsules)
    and object_clearance (K, N, M) (min over links), both only with exact_grid (else None),
    dp_times_s (the times the DP moves at), exact (K, N) bool: where clearance is exact (every
    cell with exact_grid; else at least the ψ0 column and every cell whose value could matter)."""

    avoidable: bool
    best_min_clearance_m: float
    best_path_psi: Optional[np.ndarray]
    latest_start_s: Optional[float]
    reason: str
    times: np.ndarray
    psi_grid: np.ndarray
    feasible: np.ndarray
    clearance: np.ndarray
    link_clearance: Optional[np.ndarray]
    object_clearance: Optional[np.ndarray]
    dp_times_s: np.ndarray
    exact: np.ndarray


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
            if obj.centres is not None and (np.shape(obj.centres) != (K, 3) or not np.all(np.isfinite(obj.centres))):
                raise ValueError(f"{label}: box centres must be finite with shape ({K}, 3), one per time, "
                                 f"got {np.shape(obj.centres)}")
        else:
            raise ValueError(f"{label}: not a SphereObject, CapsuleObject or BoxObject")
    return times, X_WE, objects


def oracle(times, X_WE, objects: Sequence[Object], psi0: float, *, arm: SrsArm = PA10, config=Config(),
           psi_step_rad: float = math.radians(0.5), dp_step_s: float = 0.05, band_cells: Optional[int] = None,
           box_tolerance_m: float = 1e-6, chunk_cells: int = 40000, exact_grid: bool = False) -> OracleVerdict:
    """The verdict of the trial whose flange follows X_WE (K, 4, 4) (or one held (4, 4)) at
    `times` (K,) s, starting at arm angle psi0, among `objects` (their geometry at those times).

    psi_step_rad: the largest ψ spacing (the grid is 2π/N ≤ it, anchored at psi0). dp_step_s:
    the time between DP moves (rounded to whole samples, at least one). band_cells: the largest
    |d| of a move in cells; None derives it from the velocity limits (the smallest |d| that no
    sweep at any time can make, so the band cuts nothing the limits allow). exact_grid: compute
    every cell's clearance exactly (and the per-link and per-object grids): the same verdict,
    slower. chunk_cells: the most cells measured at once (memory). Raises ValueError naming the
    problem when inputs do not match or psi0 is infeasible at times[0]."""
    times, X_WE, objects = _check_inputs(times, X_WE, objects)
    if not psi_step_rad > 0:
        raise ValueError(f"psi_step_rad must be > 0, got {psi_step_rad}")
    if not np.isfinite(psi0):
        raise ValueError(f"psi0 must be finite, got {psi0}")
    placements = _placements(arm)
    K = len(times)
    N = int(math.ceil(TWO_PI / psi_step_rad - 1e-9))
    step = TWO_PI / N
    psi_grid = _wrap(psi0 + step * np.arange(N))
    # a held pose repeats: solve once per distinct pose
    poses, which = np.unique(X_WE.reshape(K, 16), axis=0, return_inverse=True)
    which = which.reshape(K)
    poses = poses.reshape(-1, 4, 4)
    q_unique, ok_unique = solve_ik_batch(arm, poses[:, None], psi_grid[None, :], config)
    ok = ok_unique[which]
    if not ok[0, 0]:
        raise ValueError(f"psi0 = {psi0:.6g} rad is infeasible for the flange pose at t = {times[0]:g} s "
                         f"on configuration {tuple(config)}")
    dt = float(np.median(np.diff(times))) if K > 1 else 1.0
    stride = max(1, int(round(dp_step_s / dt)))
    dp_index = np.arange(0, K, stride)
    if dp_index[-1] != K - 1:
        dp_index = np.append(dp_index, K - 1)
    grid = _Grid(arm, placements, objects, times, poses, which, q_unique, ok, dp_index, box_tolerance_m, chunk_cells,
                 exact_grid or K == 1)
    allowed, b = _kinematic_moves(arm, times, q_unique, which, dp_index, N, band_cells)
    allowed &= _swept(grid.window_feasible, b, np.logical_and)
    # The true best lies between the DP's best on the upper bounds and the value on the lower
    # bounds of its path; measure every window that could decide it, then solve on the lower
    # bounds; repeat while a window's bounds still meet the new interval.
    best_lower, best_upper = _best_bounds(grid, ok[dp_index], allowed, b)
    while True:
        grid.measure(grid.undecided(best_lower, best_upper))
        C_node = np.where(ok, grid.clearance, -np.inf)[dp_index]
        result = bottleneck_dp(C_node, allowed, 0, _swept(grid.window_lower, b, np.minimum))
        if not grid.undecided(result.best, best_upper).any():  # (an older best_upper: a wider test)
            break
        best_lower, best_upper = result.best, _best_bounds(grid, ok[dp_index], allowed, b)[1]

    def verdict(avoidable, best, path_psi, latest, reason):
        return OracleVerdict(avoidable, best, path_psi, latest, reason, times, psi_grid, ok, grid.clearance,
                             grid.link_clearance, grid.object_clearance, times[dp_index], grid.exact)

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


def _best_bounds(grid, feasible, allowed, b) -> tuple[float, float]:
    """A lower and an upper bound of the DP's best: the best on the windows' upper bounds,
    and the value on their lower bounds of the path achieving it (-inf, -inf without a path).
    Nodes need no bound of their own: each is a sample of its moves' windows."""
    W_upper, W_lower = _swept(grid.window_upper, b, np.minimum), _swept(grid.window_lower, b, np.minimum)
    order, V, parent, _, unreachable_from = _forward(np.where(feasible, np.inf, -np.inf), feasible, allowed, 0, W_upper)
    if unreachable_from is not None:
        return -np.inf, -np.inf
    path, offsets = _backtrack(order, parent, int(np.argmax(V[-1])))
    lower = W_lower[np.arange(len(offsets)), path[:-1], b + offsets].min(initial=np.inf)
    return float(lower), float(V[-1].max())


ROUNDING_M = 1e-12
"""Taken off every lower bound, so that rounding cannot lift one above the exact value."""


class _Grid:
    """The clearance grid (K, N) and its DP windows (one per DP step: the samples from its start
    to its stop, both included), computed only as exactly as the verdict needs.

    The capsules that do not move with ψ (the base, the shoulder, the wrist) are measured
    exactly at every sample, once per time. The others (upper arm, elbow, forearm) exactly at
    the DP times and at every sample of the ψ0 column; between DP times a sample's clearance is
    bounded below by its nearest DP time's minus how far the objects and the elbow and wrist
    centres moved since (distances are 1-Lipschitz in both), and a window's minimum above by its
    ends' (boxes: bounds at the DP times too, _segment_box_bounds). undecided() says which
    windows' bounds could be on the wrong side of the best or of 0; measure() measures them."""

    def __init__(self, arm, placements, objects, times, poses, which, q_unique, ok, dp_index, box_tolerance_m,
                 chunk_cells, exact_grid):
        K, N = ok.shape
        self.objects, self.which, self.ok, self.dp_index = objects, which, ok, dp_index
        self.box_tolerance_m, self.chunk_cells = box_tolerance_m, chunk_cells
        self.arm = arm
        moving = np.array([_moves_with_elbow(p) for p in placements], dtype=bool)
        self.elbow_placements = [p for p, m in zip(placements, moving) if m]
        fixed_placements = [p for p, m in zip(placements, moving) if not m]
        self.elbow_radii = np.array([p.radius for p in self.elbow_placements])
        # the skeleton: the wrist centre and the flange's z axis per distinct pose, the elbow
        # centre per pose and cell (S2's z axis from θ1, θ2, NaN where infeasible)
        z_flange = poses[:, :3, 2]
        self.p_W = poses[:, :3, 3] - arm.d_wf * z_flange
        self.z_flange = z_flange
        t1, t2 = q_unique[..., 0], q_unique[..., 1]
        self.p_E = np.stack([np.cos(t1) * np.sin(t2), np.sin(t1) * np.sin(t2), np.cos(t2)], axis=-1) * arm.d_se
        self.p_E[..., 2] += arm.d_bs
        # the fixed capsules, exactly at every time: (K, M, Lf)
        p_a, p_b = _capsule_ends(arm, fixed_placements, None, self.p_W[which], z_flange[which])
        fixed_radii = np.array([p.radius for p in fixed_placements])
        every = np.arange(K)
        fixed = np.stack([link_object_clearance(p_a[:, None], p_b[:, None], fixed_radii, obj, every, box_tolerance_m)[:, 0]
                          for obj in objects], axis=1) if objects else np.full((K, 0, len(fixed_placements)), np.inf)
        self.fixed_row = fixed.min(axis=(1, 2), initial=np.inf)  # (K,)
        self.window_fixed = self._window_min(self.fixed_row[:, None])[:, 0]
        self.window_feasible = self._window_min(ok.astype(np.int8)) > 0
        self.exact = np.zeros((K, N), dtype=bool)
        if exact_grid:
            rows, cells = np.divmod(np.arange(K * N), N)
            per_link = self._elbow_exact(rows, cells, per_link=True)  # (K N, M, Le)
            elbow = per_link.min(axis=1, initial=np.inf).min(axis=1, initial=np.inf).reshape(K, N)
            link = np.empty((K, N, len(placements)))
            link[..., ~moving] = fixed.min(axis=1, initial=np.inf)[:, None, :]
            link[..., moving] = per_link.min(axis=1, initial=np.inf).reshape(K, N, -1)
            by_object = np.minimum(fixed.min(axis=2, initial=np.inf)[:, None, :],
                                   per_link.min(axis=2, initial=np.inf).reshape(K, N, -1))
            self.link_clearance = np.where(ok[..., None], link, np.nan)
            self.object_clearance = np.where(ok[..., None], by_object, np.nan)
            self.exact[:] = True
            self.clearance = np.where(ok, np.minimum(self.fixed_row[:, None], elbow), np.nan)
            self.window_lower = self.window_upper = self._windows_of(self.clearance)
            return
        self.link_clearance = self.object_clearance = None
        # bounds between the DP times, from each sample's nearest DP time
        nearest = np.abs(every[:, None] - dp_index[None, :]).argmin(axis=1)  # ties: the earlier
        reference = dp_index[nearest]
        rows, cells = np.divmod(np.arange(len(dp_index) * N), N)
        rows = dp_index[rows]
        lower, upper = self._elbow_bounds(rows, cells)  # (Kd N, M)
        lower, upper = lower.reshape(len(dp_index), N, -1), upper.reshape(len(dp_index), N, -1)
        moved = np.stack([np.linalg.norm(c - c[reference], axis=-1) for c in
                          (_object_centres(obj, K) for obj in objects)], axis=-1) if objects else np.zeros((K, 0))
        bound = (lower[nearest] - moved[:, None, :]).min(axis=-1, initial=np.inf)  # (K, N)
        if len(poses) > 1:  # the flange moves: so do the elbow and the wrist
            A, B = _elbow_lipschitz(arm, self.elbow_placements)
            p_E = self.p_E[which]
            bound -= (A * np.linalg.norm(p_E - p_E[reference], axis=-1)
                      + B * np.linalg.norm(self.p_W[which] - self.p_W[which[reference]], axis=-1)[:, None])
        bound = np.nan_to_num(bound - ROUNDING_M, nan=-np.inf)  # NaN: the nearest DP time's cell is infeasible
        bound[dp_index] = lower.min(axis=-1, initial=np.inf)
        self.clearance = np.where(ok, np.minimum(self.fixed_row[:, None], bound), np.nan)
        ends = upper.min(axis=-1, initial=np.inf)
        self.window_lower = self._windows_of(self.clearance)
        self.window_upper = np.where(self.window_feasible,
                                     np.minimum(self.window_fixed[:, None], np.minimum(ends[:-1], ends[1:])), -np.inf)
        if not any(isinstance(obj, BoxObject) for obj in objects):  # the DP times' values are exact already
            self.exact[dp_index] = True
        start_column = np.zeros(self.window_lower.shape, dtype=bool)
        start_column[:, 0] = True
        self.measure(start_column)

    def _window_min(self, values):
        """The minimum over each window's samples (Kd-1, ...) of values (K, ...)."""
        start, stop = self.dp_index[:-1], self.dp_index[1:]
        return np.minimum(np.minimum.reduceat(values, start, axis=0)[:len(start)], values[stop])

    def _windows_of(self, clearance):
        """Each window's minimum of the clearance grid, -inf where a sample is infeasible."""
        return np.where(self.window_feasible, self._window_min(np.where(self.ok, clearance, -np.inf)), -np.inf)

    def _elbow_ends(self, rows, cells):
        u = self.which[rows]
        return _capsule_ends(self.arm, self.elbow_placements, self.p_E[u, cells], self.p_W[u], self.z_flange[u])

    def _elbow_exact(self, rows, cells, per_link=False):
        """The elbow-moving capsules' exact clearance at the cells (rows, cells) (n,): (n,), the
        minimum over objects and capsules, or (n, M, Le) with per_link."""
        out = []
        for chunk in range(0, len(rows), self.chunk_cells):
            k, i = rows[chunk:chunk + self.chunk_cells], cells[chunk:chunk + self.chunk_cells]
            p_a, p_b = self._elbow_ends(k, i)
            d = np.stack([link_object_clearance(p_a[:, None], p_b[:, None], self.elbow_radii, obj, k,
                                                self.box_tolerance_m)[:, 0] for obj in self.objects], axis=1) \
                if self.objects else np.full((len(k), 0, len(self.elbow_radii)), np.inf)
            out.append(d if per_link else d.min(axis=(1, 2), initial=np.inf))
        return np.concatenate(out) if out else np.zeros((0,) if not per_link else (0, len(self.objects), 0))

    def _elbow_bounds(self, rows, cells):
        """Lower and upper bounds (n, M) of the elbow-moving capsules' clearance to each object
        at the cells (rows, cells): exact for spheres and capsules."""
        p_a, p_b = self._elbow_ends(rows, cells)
        bounds = [_link_object_bounds(p_a[:, None], p_b[:, None], self.elbow_radii, obj, rows) for obj in self.objects]
        if not bounds:
            return np.full((len(rows), 0), np.inf), np.full((len(rows), 0), np.inf)
        return (np.stack([lo[:, 0].min(axis=-1, initial=np.inf) for lo, _ in bounds], axis=1),
                np.stack([hi[:, 0].min(axis=-1, initial=np.inf) for _, hi in bounds], axis=1))

    def undecided(self, best_lower: float, best_upper: float) -> np.ndarray:
        """(Kd-1, N) bool: the feasible windows, not measured exactly, whose bounds meet
        [best_lower, best_upper] (the DP's best on the lower and on the upper bounds, between
        which the true best lies) or straddle 0: their bound could be on the wrong side of the
        best or of 0."""
        lower, upper = self.window_lower, self.window_upper
        return self.window_feasible & (lower < upper) & (((lower <= best_upper) & (best_lower <= upper))
                                                         | ((lower <= 0) & (0 < upper)))

    def measure(self, windows):
        """Measures every sample of the windows (Kd-1, N) bool exactly; their bounds become the
        exact minimum."""
        if not windows.any():
            return
        w, cells = np.nonzero(windows)
        start, stop = self.dp_index[w], self.dp_index[w + 1]
        lengths = stop - start + 1
        first = np.cumsum(lengths) - lengths
        rows = np.repeat(start, lengths) + np.arange(lengths.sum()) - np.repeat(first, lengths)
        cells = np.repeat(cells, lengths)
        values = np.minimum(self.fixed_row[rows], self._elbow_exact(rows, cells))
        self.clearance[rows, cells] = np.where(self.ok[rows, cells], values, np.nan)
        self.exact[rows, cells] = True
        minimum = np.minimum.reduceat(np.where(self.ok[rows, cells], values, -np.inf), first)
        self.window_lower[windows] = self.window_upper[windows] = np.where(self.window_feasible[windows], minimum, -np.inf)


def _swept(values, b, reduce):
    """(Kd-1, N, 2b+1): for each window's cell i and move d in -b..b, reduce (np.minimum,
    np.logical_and) of values (Kd-1, N) over the cells i, i±1, ..., i+d it sweeps (mod N)."""
    N = values.shape[1]
    out = np.empty(values.shape + (2 * b + 1,), dtype=values.dtype)
    out[:, :, b] = values
    around = np.concatenate([values[:, N - b:], values, values[:, :b]], axis=1) if b else values  # cell i at b + i
    for sign in (1, -1):
        run = values
        for d in range(1, b + 1):
            run = reduce(run, around[:, b + sign * d:b + sign * d + N])
            out[:, :, b + sign * d] = run
    return out


def _joint_steps(arm: SrsArm, q_from, q_to) -> np.ndarray:
    """max over joints of |q_to - q_from| / v_max (the time the move needs) for joint-major q
    (7, ...), NaN where either is NaN (no move compares below a time); joints whose range
    exceeds a turn compared modulo 2π. A joint at a time: numpy reduces a last axis of 7 slowly."""
    turns = (arm.upper - arm.lower) > TWO_PI
    need = None
    for joint, (v_max, turn) in enumerate(zip(arm.v_max, turns)):
        dq = q_to[joint] - q_from[joint]
        step = np.abs(dq - TWO_PI * np.rint(dq / TWO_PI) if turn else dq) / v_max  # (np.mod is slower)
        need = step if need is None else np.maximum(need, step)  # NaN stays NaN
    return need


def _kinematic_moves(arm, times, q_unique, which, dp_index, N, band_cells):
    """allowed (Kd-1, N, 2b+1) of the DP moves by the joint speed limits (see the module's
    docstring; the sweep's feasibility is the caller's) and b. Steps between the same two
    poses in the same time (a held pose: every step) are checked once."""
    Kd = len(dp_index)
    if Kd < 2:
        return np.zeros((0, N, 1), dtype=bool), 0
    start, stop = dp_index[:-1], dp_index[1:]
    steps, step_of = np.unique(np.stack([which[start], which[stop], times[stop] - times[start]], axis=1),
                               axis=0, return_inverse=True)
    joint_major = np.moveaxis(q_unique, -1, 0)
    q_a, q_b = joint_major[:, steps[:, 0].astype(int)], joint_major[:, steps[:, 1].astype(int)]  # (7, S, N)
    dt = steps[:, 2][:, None]
    pair = _joint_steps(arm, q_a, np.roll(q_a, -1, axis=2))  # (S, N): cell m to m+1
    limit = N // 2 if band_cells is None else int(band_cells)
    columns = {}
    for sign in (1, -1):
        run_pair = np.zeros(pair.shape)
        for d in range(0, limit + 1):
            if d > 0:  # the pair crossed entering cell i + sign*d (from i + sign*(d-1))
                run_pair = np.maximum(run_pair, np.roll(pair, -(sign * (d - 1) if sign > 0 else sign * d), axis=1))
            interior = run_pair * d <= dt
            columns[sign * d] = interior & (_joint_steps(arm, q_a, np.roll(q_b, -sign * d, axis=2)) <= dt)
            if band_cells is None and d > 0 and not interior.any():
                break
    b = max(abs(d) for d in columns)
    allowed = np.zeros((len(steps), N, 2 * b + 1), dtype=bool)
    for d, column in columns.items():
        allowed[:, :, b + d] = column
    return allowed[step_of.reshape(-1)], b
