"""What computes the camera module's frames, as the pipelined CameraModule sees it: a frame is a
function of (t, q) alone, started by submit and collected by result, wherever it runs
(drake_srs.camera_scene.InProcessFrames here, drake_srs.camera_worker.WorkerFrames in a worker
process)."""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np


class CameraFrame(NamedTuple):
    """One processed frame: obstacle_W (the signals.ObstacleReport of the frame) and the wall
    seconds the camera chain took on it (a measurement: not reproducible)."""

    obstacle_W: np.ndarray
    compute_s: float


class FrameSourceError(RuntimeError):
    """What computes the frames failed, died or stopped answering; the message says which."""


class FrameSource(Protocol):
    """Computes the frame of the camera at time t with the arm at q (7,)."""

    def submit(self, t: float, q: np.ndarray) -> None:
        """Starts the frame of (t, q) (a source may compute it only when its result is asked)."""

    def result(self, t: float, q: np.ndarray) -> CameraFrame:
        """The frame of (t, q), waiting for it if it is still in process."""

    def peak_memory_mb(self) -> float:
        """The peak resident memory (MB) of the process computing the frames, 0 for this one."""

    def close(self) -> None:
        """Stops what computes the frames (a worker process); harmless to repeat."""
