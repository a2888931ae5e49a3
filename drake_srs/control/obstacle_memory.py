"""Obstacle memory for the whole-arm law: for every link, the nearest obstacle ball a frame
showed stays with the law for memory_s after the frames stop showing it.

Why: near the arm an obstacle leaves the camera's view exactly when it matters. The self
filter removes the pixels within its margin of the arm, and the arm itself hides what comes at
it from the side away from the camera. A frame without the obstacle is no evidence that it
left (a ToF camera sees surfaces, not free space, and the arm's own shadow is never seen).

The memory holds one ball per capsule (arm.capsules order): of the frame's balls and the
remembered ones, the nearest to that capsule with the arm where it is now. A remembered ball is
recalled moved on since the last recall, at the nearest tracked obstacle's velocity now where
it was that obstacle's, that velocity is known and it brings the ball at the arm no slower than
its own (a hand that speeds up takes what is remembered of it along), else at the velocity it
had. The nearest tracked obstacle now may be another one: as a hand vanished beside the arm, a
still box beyond it became the nearest, the hand's ball, recalled at the box's velocity, stood
still 3 cm from the forearm, ψ set off unbraked, and the hand hit the forearm as it moved. The
ball's motion is the velocity integrated frame by frame, not today's velocity times its age (a
hand seen at rest that sets off later would otherwise be recalled as far ahead of itself as it
would have gone had it moved all along: 10-20 cm, an arm braked for a phantom). It never
comes closer to the arm than touching it where it was seen: a hand that vanishes beside the
elbow has stopped there or touched, it has not flown on through the arm (extrapolated on, the
remembered hand crossed the arm and ψ turned back into the real one, held 2 cm away). It is
forgotten memory_s after it was last seen, and a capsule's ball is replaced as soon as a frame
shows one at least as near.

The tracked obstacle's velocity is remembered too (held_velocity): the tracker restarts its
estimate, and knows no velocity for two frames, whenever the obstacle's centroid jumps, which it
does near the arm as the self filter takes part of the hand; a restart is no evidence that the
hand stopped, so its last known velocity holds for memory_s (a hand at 1 m/s had counted as
still for the last 60 ms before it hit the forearm, and the arm had not braked).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from drake_srs.control.whole_arm import ObstaclePoints, capsule_clearance, capsule_ends
from drake_srs.kinematics import Config, SrsArm, redundancy_circle


class ObstacleMemory(NamedTuple):
    """One ball per capsule (K of them): centre p_W (K, 3) in W at time moved_at (K,) s (when
    it was seen, or last recalled), radius (K,), velocity v_W (K, 3) (as seen, or as last
    recalled), whether it was the nearest tracked obstacle's (K,) bool (recall renews its
    velocity), whether it may move (K,) bool (ObstaclePoints.movable), the frame time it was
    seen (K,) s (NaN where a capsule has none), and how far it may still be moved on towards
    the arm (K,) m along the unit normal (K, 3) away from the arm's nearest point when it was
    seen (its least clearance to the arm then, less what it has come since)."""

    p_W: np.ndarray
    radius: np.ndarray
    v_W: np.ndarray
    tracked: np.ndarray
    movable: np.ndarray
    seen_at: np.ndarray
    allowance_m: np.ndarray
    normal: np.ndarray
    moved_at: np.ndarray

    @classmethod
    def empty(cls, capsules: int) -> "ObstacleMemory":
        return cls(np.zeros((capsules, 3)), np.zeros(capsules), np.zeros((capsules, 3)), np.zeros(capsules, bool),
                   np.zeros(capsules, bool), np.full(capsules, np.nan), np.zeros(capsules), np.zeros((capsules, 3)),
                   np.full(capsules, np.nan))


class HeldVelocity(NamedTuple):
    """The tracked obstacle's last known velocity v_W (3,) (m/s in W; NaN: none yet) and the
    frame time it was known at (s; NaN: none)."""

    v_W: np.ndarray
    known_at: float

    @classmethod
    def none(cls) -> "HeldVelocity":
        return cls(np.full(3, np.nan), float("nan"))


def held_velocity(held: HeldVelocity, velocity_now, time_s: float, memory_s: float):
    """The tracked obstacle's velocity (3,) at frame time time_s (the tracker's, velocity_now,
    where it knows it; else the last known, at most memory_s old; else NaN) and the memory
    after the frame."""
    velocity_now = np.asarray(velocity_now, dtype=float).reshape(3)
    if np.all(np.isfinite(velocity_now)):
        return velocity_now, HeldVelocity(velocity_now, float(time_s))
    if time_s - held.known_at <= memory_s:
        return held.v_W, held
    return np.full(3, np.nan), held


class Recalled(NamedTuple):
    """The balls recall gives (moved on to the recall's time), the memory row of each and how
    far each may still come towards the arm (m)."""

    points: ObstaclePoints
    rows: np.ndarray
    allowance_m: np.ndarray = np.zeros(0)


_SAME_SPEED_M_S = 1e-9
"""m/s: a ball's own velocity is kept over the tracked obstacle's only where it comes at the arm
faster by more than this (rounding: a tie takes the tracker's, the newer estimate)."""


def recall(memory: ObstacleMemory, time_s: float, memory_s: float, tracked_velocity=None) -> Recalled:
    """The remembered balls seen before time_s (a frame's own balls are its own) and at most
    memory_s before, each moved on since it was last moved (no nearer the arm than its
    allowance_m allows): the tracked obstacle's at tracked_velocity (3,) (its velocity now;
    None or NaN: unknown) unless their own comes at the arm faster, the others at their own;
    one per ball, however many capsules keep it."""
    age = time_s - memory.seen_at
    keep = np.flatnonzero(np.isfinite(age) & (age > 0.0) & (age <= memory_s))
    if not len(keep):
        return Recalled(ObstaclePoints.none(), np.zeros(0, dtype=int))
    first = {}  # a ball kept by several capsules is one ball: its first row (a few rows: a dict)
    for row, key in zip(keep.tolist(), np.column_stack([memory.p_W[keep], memory.seen_at[keep]]).tolist()):
        first.setdefault(tuple(key), row)
    rows = np.array(list(first.values()), dtype=int)
    velocity = memory.v_W[rows]
    if tracked_velocity is not None and np.all(np.isfinite(tracked_velocity)):
        renewed = np.where(memory.tracked[rows, None], np.asarray(tracked_velocity, dtype=float), velocity)
        own_faster = np.einsum("ij,ij->i", renewed - velocity, memory.normal[rows]) > _SAME_SPEED_M_S
        velocity = np.where(own_faster[:, None], velocity, renewed)
    shift = np.maximum(time_s - memory.moved_at[rows], 0.0)[:, None] * velocity
    towards = -np.einsum("ij,ij->i", shift, memory.normal[rows])  # how far it came at the arm
    allowance = np.maximum(memory.allowance_m[rows], 0.0)
    scale = np.minimum(1.0, allowance / np.maximum(towards, 1e-12))
    moved = memory.p_W[rows] + scale[:, None] * shift
    return Recalled(ObstaclePoints(moved, memory.radius[rows], velocity, memory.movable[rows]), rows,
                    np.maximum(allowance - scale * towards, 0.0))


def joined(seen: ObstaclePoints, recalled: Recalled) -> ObstaclePoints:
    """The frame's balls, then the recalled ones: what the law plans with."""
    points = recalled.points
    return ObstaclePoints(np.vstack([seen.p_W, points.p_W]), np.concatenate([seen.radius, points.radius]),
                          np.vstack([seen.v_W, points.v_W]), np.concatenate([seen.movable, points.movable]))


def remember(memory: ObstacleMemory, arm: SrsArm, config, X_WE, psi: float, seen: ObstaclePoints,
             recalled: Recalled, time_s: float, tracked=None) -> ObstacleMemory:
    """The memory after a frame seen at time_s: per capsule (the arm at pose X_WE and arm angle
    ψ), the nearest of the frame's balls `seen` (tracked (M,) bool: those of the tracked
    obstacle, whose velocity recall may renew; None: those with a velocity) and the
    `recalled` ones (which keep their row's seen time, and are kept where recall moved them).
    Unchanged with no ball at all, or where ψ has no elbow (the pose out of reach)."""
    X_WE = np.asarray(X_WE, dtype=float)
    points = recalled.points
    both = joined(seen, recalled)
    circle = redundancy_circle(arm, X_WE, psi, Config(*config)) if len(both.p_W) else None
    if circle is None:
        return memory
    z_flange = X_WE[:3, 2]
    p_a, p_b, radii = capsule_ends(arm, circle.p_elbow, X_WE[:3, 3] - arm.d_wf * z_flange, z_flange)
    clearance, _ = capsule_clearance(p_a, p_b, radii, both)
    nearest = np.argmin(clearance[0], axis=1)  # (K,): a ball of the frame, or a recalled one
    least, normal = _away_from_arm(p_a[0], p_b[0], clearance[0], both.p_W)
    from_frame = nearest < len(seen.p_W)
    frame_ball = np.where(from_frame, nearest, 0)
    kept = np.maximum(nearest - len(seen.p_W), 0)  # index into the recalled balls
    row = recalled.rows[kept] if len(points.p_W) else np.zeros_like(nearest)
    pick, any_seen, any_kept = from_frame[:, None], len(seen.p_W) > 0, len(points.p_W) > 0
    seen_tracked = np.any(seen.v_W != 0.0, axis=1) if tracked is None else np.asarray(tracked, dtype=bool)
    return ObstacleMemory(
        np.where(pick, seen.p_W[frame_ball] if any_seen else 0.0, points.p_W[kept] if any_kept else 0.0),
        np.where(from_frame, seen.radius[frame_ball] if any_seen else 0.0, memory.radius[row]),
        np.where(pick, seen.v_W[frame_ball] if any_seen else 0.0, points.v_W[kept] if any_kept else 0.0),
        np.where(from_frame, seen_tracked[frame_ball] if any_seen else False, memory.tracked[row]),
        np.where(from_frame, seen.movable[frame_ball] if any_seen else False, memory.movable[row]),
        np.where(from_frame, time_s, memory.seen_at[row]),
        np.where(from_frame, least[nearest], recalled.allowance_m[kept] if any_kept else 0.0),
        np.where(pick, normal[nearest], memory.normal[row]),
        np.full(len(nearest), float(time_s)),
    )


def _away_from_arm(p_a, p_b, clearance, p_W):
    """Each ball's least clearance to the capsules (ends (K, 3), clearance (K, M)) and the unit
    normal (M, 3) from the nearest capsule's axis point towards its centre."""
    k = np.argmin(clearance, axis=0)
    a, d = p_a[k], p_b[k] - p_a[k]
    t = np.clip(np.einsum("ij,ij->i", p_W - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0.0, 1.0)
    offset = p_W - a - t[:, None] * d
    normal = offset / np.maximum(np.linalg.norm(offset, axis=1, keepdims=True), 1e-12)
    return clearance[k, np.arange(len(k))], normal
