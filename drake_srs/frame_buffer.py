"""The held, delayed frame buffer of a camera-module boundary, in pure numpy.

A boundary keeps the last few frames, each a row whose first entry is the time the frame was
taken, newest first, in one flat vector (a Drake discrete state). At time `now` it shows the
newest frame taken at t_k with t_k + delay <= now; frames not yet old enough wait in the
buffer. The boundary writes what it shows in a discrete update at t_k + delay, so it holds from
that instant on; what else reads it at that very instant (another discrete update, or a
publish such as a logger, which Drake runs before the instant's updates) still sees the frame
before, and every later reader the new one: the delay is exactly `delay`.
"""

from __future__ import annotations

import math

import numpy as np

SAME_INSTANT_S = 1e-9
"""Times closer than this are the same instant (event times are sums of float periods)."""


class FrameBuffer:
    """Rows of `width` floats (row[0]: the frame time, NaN in an empty slot), `slots` of them,
    newest first, as one flat vector; `empty_row` is what shows before any frame is old enough
    (its frame time NaN)."""

    def __init__(self, empty_row, slots: int):
        self.empty_row = np.asarray(empty_row, dtype=float).copy()
        if self.empty_row.ndim != 1 or not math.isnan(self.empty_row[0]):
            raise ValueError("a frame buffer's empty row is a vector whose first entry (the frame time) is NaN")
        if slots < 1:
            raise ValueError(f"a frame buffer needs at least one slot, got {slots}")
        self.width, self.slots = len(self.empty_row), int(slots)

    @classmethod
    def for_latency(cls, empty_row, latency_s: float, period_s: float) -> "FrameBuffer":
        """A buffer for a frame pushed every period_s, at most one period after it was taken,
        and shown latency_s after that: floor(latency_s / period_s) + 2 slots."""
        if not period_s > 0:
            raise ValueError(f"the camera period must be > 0, got {period_s}")
        if not latency_s >= 0:
            raise ValueError(f"the latency must be >= 0, got {latency_s}")
        return cls(empty_row, math.floor(latency_s / period_s + 1e-6) + 2)

    def empty(self) -> np.ndarray:
        """The flat buffer with every slot empty."""
        return np.tile(self.empty_row, self.slots)

    def pushed(self, frames: np.ndarray, newest) -> np.ndarray:
        """The flat buffer with `newest` (a row) first and the oldest row dropped."""
        newest = np.asarray(newest, dtype=float)
        if newest.shape != (self.width,):
            raise ValueError(f"a frame row has {self.width} entries, got {newest.shape}")
        return np.concatenate([newest, frames[: -self.width]])

    def visible(self, frames: np.ndarray, now: float, delay_s: float, late_s=None) -> np.ndarray:
        """The newest row with frame_time + delay_s (+ late_s[slot], a late frame's extra delay,
        when given: one per slot, newest first) <= now (within SAME_INSTANT_S), else empty_row.
        Empty slots (NaN time) never show; a late row not yet shown leaves the one before it
        showing, and once a newer row shows, an older late one never does."""
        for slot, start in enumerate(range(0, self.slots * self.width, self.width)):
            extra = 0.0 if late_s is None else late_s[slot]
            if frames[start] + delay_s + extra - now < SAME_INSTANT_S:  # NaN compares False
                return frames[start : start + self.width]
        return self.empty_row

    def pushed_lateness(self, late_s: np.ndarray, newest: float) -> np.ndarray:
        """The per-slot extra delays (see visible) after a push of a row late by newest (s)."""
        return np.concatenate([[float(newest)], late_s[:-1]])
