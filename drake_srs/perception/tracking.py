"""The tracked obstacles' velocities in W, estimated across the camera's reports, in pure numpy.

The camera module reports, per frame, the centroids in W of the obstacles nearest the arm
(signals.ObstacleHeader cx_j, cy_j, cz_j); objects_update keeps one track per obstacle,
matching each frame's centroids to the tracks they continue (the ranking by distance to the
arm changes as the obstacles move). For each track the robot module keeps the last window_frames
(frame_time, centroid) samples and estimates the velocity as the least-squares slope of the
centroid over time in that window (the best linear unbiased estimate for white centroid
noise on a constant-velocity segment, which the scenes' piecewise-linear obstacles move
along). The window restarts when the estimate would mix two motions: no obstacle in a frame,
a jump no obstacle could make (a different object became the nearest), a gap between frames.
A change of velocity inside the window (a hand at rest that sets off, one that stops at its
hold) is found by the best continuous two-segment fit; where it explains the samples better
than one line by more than the centroid's noise could (a χ² test), the estimate is its newest
segment's slope: a hand's speed shows a frame or two after it sets off, not once the window
has filled with its motion.

The track is a flat float array, so it can live in a Drake discrete state vector as it is:

    [frame_time, vx, vy, vz, t_1 … t_n, x_1, y_1, z_1 … x_n, y_n, z_n]     (4 + 4·n floats)

frame_time: the newest frame taken in (NaN: none yet), whether or not it saw an obstacle;
vx, vy, vz: the estimate after that frame (m/s in W, NaN: unknown), kept so reading it costs
nothing; then the window's n = window_frames sample times and centroids, oldest first,
newest last, the empty slots (NaN) first.

Accuracy: on a steady motion (one line), with centroid noise σ per axis and frames dt apart,
the slope's noise is σ / (dt·sqrt(n(n²-1)/12)) per axis; for σ = 1 cm at 50 Hz that is
0.16 m/s at n = 5 and 0.027 m/s at n = 16 (the default), whose window spans 0.30 s. One line
would show a change of velocity in full only after that span, half of it after about half;
the two-segment fit shows it once it stands out of the noise (1 m/s from rest, at σ = 2 mm:
0.95 m/s in the second frame that shows it moving, where the line shows 0.06). A slower camera
needs fewer frames for the same accuracy (n = 5 at 10 Hz: 0.032 m/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TRACK_FRAME_TIME = 0
"""Where the track holds the newest frame's time."""
TRACK_VELOCITY = slice(1, 4)
"""Where the track holds the current velocity estimate."""
_WINDOW_START = 4


@dataclass(frozen=True)
class TrackerParams:
    """Parameters of the obstacle tracker."""

    window_frames: int = 16
    """How many (frame_time, centroid) samples the slope is fitted to (≥ 2); see the module
    docstring for its noise and its lag."""
    max_speed_m_s: float = 3.0
    """The fastest an obstacle moves (m/s): a faster estimate is clipped to it, and a centroid
    that moved farther than this allows (plus jump_margin_m) is another object."""
    max_gap_s: float = 0.25
    """Frames farther apart than this (s) are not fitted together: the window restarts."""
    centroid_noise_m: float = 0.005
    """The centroid's noise per axis (m) that a change of motion within the window must stand
    out of (see _slope; 1-2 mm for an obstacle at rest in the simulated SR4000's frames; 0:
    one line through the window, no change of motion looked for)."""
    jump_margin_m: float = 0.05
    """The centroid noise allowed (m) on top of max_speed_m_s × dt before a move counts as a
    jump: two centroids with 1 cm noise per axis differ by more than 4 cm in 5 % of frames (2
    m/s at 50 Hz), by more than 6 cm in 0.04 %, so without it a fast obstacle's noise would
    restart the window."""

    def __post_init__(self):
        if isinstance(self.window_frames, bool) or not isinstance(self.window_frames, (int, np.integer)) \
                or not self.window_frames >= 2:
            raise ValueError(f"TrackerParams.window_frames must be an integer >= 2, got {self.window_frames!r}")
        for name in ("max_speed_m_s", "max_gap_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"TrackerParams.{name} must be finite and > 0, got {value!r}")
        for name in ("jump_margin_m", "centroid_noise_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"TrackerParams.{name} must be finite and >= 0, got {value!r}")


def track_size(params: TrackerParams) -> int:
    """The number of floats in a track (4 + 4 × window_frames)."""
    return _WINDOW_START + 4 * params.window_frames


def initial_track(params: TrackerParams) -> np.ndarray:
    """The track before any frame: all NaN."""
    return np.full(track_size(params), np.nan)


def _check(track: np.ndarray, params: TrackerParams) -> np.ndarray:
    track = np.asarray(track, dtype=float)
    if track.shape != (track_size(params),):
        raise ValueError(f"a track of window_frames = {params.window_frames} has {track_size(params)} floats, "
                         f"got shape {track.shape}")
    return track


def track_samples(track: np.ndarray, params: TrackerParams) -> tuple[np.ndarray, np.ndarray]:
    """The window's samples, oldest first: times (k,) and centroids (k, 3) (copies)."""
    track = _check(track, params)
    n = params.window_frames
    times = track[_WINDOW_START:_WINDOW_START + n]
    k = n - int(np.count_nonzero(np.isnan(times)))
    return times[n - k:].copy(), track[_WINDOW_START + n:].reshape(n, 3)[n - k:].copy()


def track_velocity(track: np.ndarray, params: TrackerParams) -> np.ndarray:
    """The velocity estimate (3,) in W (m/s; NaN: unknown, fewer than 2 samples)."""
    return _check(track, params)[TRACK_VELOCITY].copy()


CHANGE_CHI2 = 21.0
"""How much of the residual (in units of centroid_noise_m²) a change of motion must explain:
the χ² of 3 degrees of freedom (the three axes' change of slope) at p = 1e-4."""


def _newest_segment(times: np.ndarray, centroids: np.ndarray) -> tuple[float, np.ndarray]:
    """The best continuous two-segment fit of centroids (k, 3) over times (k,), k ≥ 4, the
    segments meeting at a sample with at least two samples after it: its residual sum of
    squares and the newest segment's slope (3,)."""
    hinge = times[1:-2]
    s = times[None, :] - hinge[:, None]  # (H, k)
    A = np.stack([np.ones_like(s), np.minimum(s, 0.0), np.maximum(s, 0.0)], axis=2)  # (H, k, 3)
    At = A.transpose(0, 2, 1)
    coefficients = np.linalg.solve(At @ A, At @ centroids)  # (H, 3 terms, 3 axes)
    rss = ((centroids - A @ coefficients) ** 2).sum(axis=(1, 2))
    best = int(np.argmin(rss))
    return float(rss[best]), coefficients[best, 2]


def _slope(times: np.ndarray, centroids: np.ndarray, max_speed: float, noise_m: float = 0.0) -> np.ndarray:
    """The velocity (3,) the window's centroids (k, 3) over times (k,) show, its norm clipped
    to max_speed (NaN with fewer than 2 samples): the least-squares slope, or, where a change
    of motion inside the window (the best continuous two-segment fit, _newest_segment)
    explains more than CHANGE_CHI2 · noise_m² of the line's residual, the newest segment's
    slope. Why: a hand that sets off after a window at rest shows only a fraction of its
    speed in one line through the window until the window has filled with its motion (at
    16 frames, half its speed 0.15 s after it shows); the newest segment's slope is its speed
    from the second frame that shows it moving."""
    if len(times) < 2:
        return np.full(3, np.nan)
    dt = times - times.sum() / len(times)
    velocity = dt @ centroids / (dt @ dt)  # Σ dt = 0: the centroids need no centring
    if noise_m > 0.0 and len(times) >= 4:
        residual = centroids - centroids.sum(axis=0) / len(times) - dt[:, None] * velocity
        rss, newest = _newest_segment(times, centroids)
        if float((residual ** 2).sum()) - rss > CHANGE_CHI2 * noise_m * noise_m:
            velocity = newest
    speed = math.sqrt(float(velocity @ velocity))
    return velocity * (max_speed / speed) if speed > max_speed else velocity


def track_update(track: np.ndarray, frame_time: float, centroid_W, params: TrackerParams) -> np.ndarray:
    """The track after the frame taken at frame_time whose tracked obstacle's centroid in W is
    centroid_W (3,) (NaN: none seen). A new array; the same one when there is nothing new (a
    NaN frame_time is no frame, a repeated one is the frame already taken in).

    The window restarts (velocity NaN) with no obstacle; it restarts from this sample alone
    when the frame is more than max_gap_s after the newest sample or not after it, or when
    the centroid moved farther than max_speed_m_s × dt + jump_margin_m from it."""
    track = _check(track, params)
    frame_time = float(frame_time)
    if math.isnan(frame_time) or frame_time == track[TRACK_FRAME_TIME]:
        return track
    n = params.window_frames
    new = np.full_like(track, np.nan)
    new[TRACK_FRAME_TIME] = frame_time
    centroid = np.asarray(centroid_W, dtype=float).reshape(3)
    if not np.isfinite(centroid).all():
        return new
    times, centroids = track[_WINDOW_START:_WINDOW_START + n], track[_WINDOW_START + n:].reshape(n, 3)
    new_times, new_centroids = new[_WINDOW_START:_WINDOW_START + n], new[_WINDOW_START + n:].reshape(n, 3)
    dt = frame_time - float(times[-1])  # NaN with an empty window
    step = centroid - centroids[-1]
    jump = math.sqrt(float(step @ step)) > params.max_speed_m_s * dt + params.jump_margin_m
    if 0.0 < dt <= params.max_gap_s and not jump:
        new_times[:-1], new_centroids[:-1] = times[1:], centroids[1:]  # the oldest sample leaves
    new_times[-1], new_centroids[-1] = frame_time, centroid
    k = n - int(np.count_nonzero(np.isnan(new_times)))
    new[TRACK_VELOCITY] = _slope(new_times[n - k:], new_centroids[n - k:], params.max_speed_m_s,
                                 params.centroid_noise_m)
    return new


def objects_size(params: TrackerParams, objects: int) -> int:
    """The number of floats in the tracks of `objects` obstacles (objects_update's layout)."""
    return objects * (track_size(params) + 1)


def initial_objects(params: TrackerParams, objects: int) -> np.ndarray:
    """The tracks of `objects` obstacles before any frame: all NaN."""
    return np.full(objects_size(params, objects), np.nan)


def objects_update(state: np.ndarray, frame_time: float, centroids_W, params: TrackerParams) -> np.ndarray:
    """The tracks of n obstacles after the frame taken at frame_time that reports centroids_W
    (n, 3), nearest the arm first (NaN rows: none), as a new array (the same one when the frame
    is not new).

    Layout: n tracks (track_size each), then for each reported obstacle the index of the track
    it continues (NaN: none). The report ranks obstacles by their distance to the arm, which
    changes from frame to frame; a track follows one obstacle: a centroid continues the track
    whose newest sample it could have come from (within max_speed_m_s × dt + jump_margin_m,
    at most max_gap_s later), the nearest pairs first; one that continues none starts afresh
    in a track no centroid continues (the one whose newest sample is oldest); a track that no
    centroid continues restarts empty, as one track does when its obstacle is not seen."""
    state = np.asarray(state, dtype=float)
    centroids = np.asarray(centroids_W, dtype=float).reshape(-1, 3)
    n, size = len(centroids), track_size(params)
    if state.shape != (objects_size(params, n),):
        raise ValueError(f"the tracks of {n} obstacles have {objects_size(params, n)} floats, got {state.shape}")
    tracks = state[: n * size].reshape(n, size)
    frame_time = float(frame_time)
    if math.isnan(frame_time) or frame_time == tracks[0, TRACK_FRAME_TIME]:
        return state
    w = params.window_frames
    last_time = tracks[:, _WINDOW_START + w - 1]
    last_centroid = tracks[:, _WINDOW_START + w + 3 * (w - 1):_WINDOW_START + 4 * w]  # the newest sample's
    seen = np.isfinite(centroids).all(axis=1)
    pairs = []
    for j in np.flatnonzero(seen):
        for i in np.flatnonzero(np.isfinite(last_time)):
            dt = frame_time - float(last_time[i])
            distance = float(np.linalg.norm(centroids[j] - last_centroid[i]))
            if 0.0 < dt <= params.max_gap_s and distance <= params.max_speed_m_s * dt + params.jump_margin_m:
                pairs.append((distance, int(j), int(i)))
    track_of = np.full(n, -1)
    for _, j, i in sorted(pairs):
        if track_of[j] < 0 and i not in track_of:
            track_of[j] = i
    for j in np.flatnonzero(seen & (track_of < 0)):
        free = [i for i in range(n) if i not in track_of]
        track_of[j] = min(free, key=lambda i: last_time[i] if np.isfinite(last_time[i]) else -math.inf)
    new = np.empty_like(state)
    for i in range(n):
        continued = np.flatnonzero(track_of == i)
        centroid = centroids[continued[0]] if len(continued) else np.full(3, np.nan)
        new[i * size:(i + 1) * size] = track_update(tracks[i], frame_time, centroid, params)
    new[n * size:] = np.where(track_of >= 0, track_of, np.nan)
    return new


def objects_velocities(state: np.ndarray, params: TrackerParams, objects: int) -> np.ndarray:
    """Each reported obstacle's velocity estimate (objects, 3) in W (m/s; NaN: unknown), from
    the tracks objects_update left."""
    state = np.asarray(state, dtype=float)
    size = track_size(params)
    velocities = np.full((objects, 3), np.nan)
    for j, i in enumerate(state[objects * size:]):
        if np.isfinite(i):
            start = int(i) * size
            velocities[j] = state[start:start + size][TRACK_VELOCITY]
    return velocities
