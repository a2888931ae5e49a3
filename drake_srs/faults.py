"""Camera faults injected into the running loop, in pure numpy: which faults hit the frame of
each camera tick (FaultPlan, a function of the scenario's seed and the frame's index alone, so
a run is reproducible and the same wherever its frames are computed) and what a corrupted depth
image looks like (corrupt_depth).

Where they act: a dropped, late or stale frame at the camera module's boundary
(systems.camera_boundary.CameraModule); a corrupted depth image inside the camera, before the
camera chain's filters (systems.tof_camera.Sr4000Emulator), so the real pipeline has to cope.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

CORRUPTIONS = ("nan", "zeros", "saturated", "shape")
"""What a corrupted frame's depth image becomes: every pixel NaN (no return), every pixel 0
(too close: no return), every pixel at the sensor's full scale (its unambiguous range), or an
image of the wrong shape (a row short). The camera rejects each as a bad frame (the first
three have no valid return: no_valid_return)."""
FAULT_KINDS = ("dropped", "late", "stale", *(f"corrupt_{kind}" for kind in CORRUPTIONS))
"""The injected faults a run counts (metrics.json's `faults`)."""
_STREAM = 0xFA17
"""Separates the fault draws from the sensor noise of the same seed and frame index."""


class FrameFaults(NamedTuple):
    """The faults of one frame: stale (inside the stale window: no new frame), dropped (lost in
    transport), late (shown late_by_s later than it should be), corruption (one of CORRUPTIONS,
    "" for none). A lost frame (stale or dropped) has no other fault."""

    stale: bool = False
    dropped: bool = False
    late: bool = False
    corruption: str = ""

    @property
    def lost(self) -> bool:
        return self.stale or self.dropped

    def kinds(self) -> tuple[str, ...]:
        """The FAULT_KINDS this frame counts under."""
        flags = {"stale": self.stale, "dropped": self.dropped, "late": self.late}
        return tuple(kind for kind, on in flags.items() if on) + (
            (f"corrupt_{self.corruption}",) if self.corruption else ())


NO_FAULTS = FrameFaults()


class FaultPlan:
    """The faults of every frame of a run. faults: the scenario's Faults section (its fields are
    read: drop_probability, late_probability, late_by_s, stale_start_s, stale_duration_s,
    corrupt_probability, corruption); seed: the scenario's; period_s, offset_s: the camera
    tick T_c and its first frame's time (the frame of time t has index round((t - offset_s) /
    period_s)). Each frame draws its faults from np.random.default_rng([seed, _STREAM, index])."""

    def __init__(self, faults, seed: int, period_s: float, offset_s: float = 0.0):
        self.drop_probability = float(faults.drop_probability)
        self.late_probability = float(faults.late_probability)
        self.late_by_s = float(faults.late_by_s) if self.late_probability > 0 else 0.0
        self.stale_start_s, self.stale_duration_s = float(faults.stale_start_s), float(faults.stale_duration_s)
        self.corrupt_probability, self.corruption = float(faults.corrupt_probability), str(faults.corruption)
        if self.corruption not in CORRUPTIONS:
            raise ValueError(f"corruption must be one of {CORRUPTIONS}, got {self.corruption!r}")
        for name in ("drop_probability", "late_probability", "corrupt_probability"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        self.seed, self.period_s, self.offset_s = int(seed), float(period_s), float(offset_s)
        self._random = self.drop_probability > 0 or self.late_probability > 0 or self.corrupt_probability > 0

    @property
    def active(self) -> bool:
        """Whether any frame can have a fault (else the plan can be left out)."""
        return self._random or (self.stale_start_s >= 0 and self.stale_duration_s > 0)

    def index(self, t: float) -> int:
        """The index of the camera tick at time t (0 before the first)."""
        return max(0, round((t - self.offset_s) / self.period_s))

    def at(self, t: float) -> FrameFaults:
        """The faults of the frame taken at time t."""
        stale = self.stale_start_s >= 0 and self.stale_start_s - 1e-9 <= t < (
            self.stale_start_s + self.stale_duration_s - 1e-9)
        if not self._random:
            return FrameFaults(stale=stale)
        drop, late, corrupt = np.random.default_rng([self.seed, _STREAM, self.index(t)]).random(3)
        if stale or drop < self.drop_probability:
            return FrameFaults(stale=stale, dropped=not stale)
        return FrameFaults(late=bool(late < self.late_probability),
                           corruption=self.corruption if corrupt < self.corrupt_probability else "")

    def counts(self, frame_times) -> dict[str, int]:
        """How many frames of frame_times count under each of FAULT_KINDS."""
        counts = dict.fromkeys(FAULT_KINDS, 0)
        for t in frame_times:
            for kind in self.at(float(t)).kinds():
                counts[kind] += 1
        return counts


def no_valid_return(depth: np.ndarray, full_scale_m: float) -> bool:
    """Whether no pixel of the depth image is a valid return: finite, > 0 and below the sensor's
    full scale (the SR4000 wraps every longer distance below its unambiguous range, so a pixel at
    or over it is saturated). Such a frame is blank — a blinded, covered or corrupted camera —
    not evidence of free space: a real view always holds the room."""
    depth = np.asarray(depth)
    full_scale = depth.dtype.type(full_scale_m)  # in depth's precision: a saturated pixel equals it
    return not np.any((depth > 0) & (depth < full_scale))


def corrupt_depth(depth: np.ndarray, corruption: str, full_scale_m: float) -> np.ndarray:
    """The depth image (H, W) corrupted by `corruption` (one of CORRUPTIONS; full_scale_m is
    the "saturated" value), a new array of depth's dtype."""
    depth = np.asarray(depth)
    if corruption == "nan":
        return np.full_like(depth, np.nan)
    if corruption == "zeros":
        return np.zeros_like(depth)
    if corruption == "saturated":
        return np.full_like(depth, full_scale_m)
    if corruption == "shape":
        return depth[:-1].copy()
    raise ValueError(f"corruption must be one of {CORRUPTIONS}, got {corruption!r}")

