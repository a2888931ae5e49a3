"""Loaders for the real SR4000 frames of /work/shared/data/tof (see its SOURCES.md), for tests.

The data folder is DRAKE_SRS_TOF_DATA if set, else ../shared/data/tof next to the repository,
else /work/shared/data/tof. Tests that need it call `require_tof_data()`, which skips them with
the reason when the folder is missing.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
SR4000_DAT_DIR = "sr4000_slam_matlab_translation"
SR4000_SHAPE = (144, 176)


def tof_data_dir() -> Path | None:
    """The ToF data folder, or None when none of the candidate places has it."""
    candidates = []
    if os.environ.get("DRAKE_SRS_TOF_DATA"):
        candidates.append(Path(os.environ["DRAKE_SRS_TOF_DATA"]))
    candidates += [REPO_ROOT.parent / "shared" / "data" / "tof", Path("/work/shared/data/tof")]
    for path in candidates:
        if (path / SR4000_DAT_DIR).is_dir():
            return path
    return None


def require_tof_data() -> Path:
    path = tof_data_dir()
    if path is None:
        pytest.skip(
            "real ToF frames not found: set DRAKE_SRS_TOF_DATA to the folder holding "
            f"{SR4000_DAT_DIR}/ (tried ../shared/data/tof and /work/shared/data/tof)"
        )
    return path


@dataclass(frozen=True, eq=False)
class Sr4000Frame:
    """One real SR4000 frame: `points_C` (H, W, 3) in Drake's camera convention (x right, y
    down, z forward; converted from MESA's x left, y up by negating x and y), `amplitude` and
    `confidence` (H, W) as exported, the frame time `t_ms`."""

    points_C: np.ndarray
    amplitude: np.ndarray
    confidence: np.ndarray
    t_ms: float

    @property
    def distance(self) -> np.ndarray:
        """(H, W) radial distance in metres."""
        return np.linalg.norm(self.points_C, axis=-1)


@lru_cache(maxsize=None)
def load_sr4000_dat(name: str) -> Sr4000Frame:
    """A frame of the ASCII .dat export by local name, e.g. "Y1_frm_0001": five 144 x 176 blocks
    (z, x, y in metres, amplitude, confidence), then the time stamp line."""
    path = require_tof_data() / SR4000_DAT_DIR / f"{name}.dat"
    rows = [line for line in path.read_text().splitlines() if not line.startswith("%")]
    blocks = np.loadtxt(rows[: 5 * SR4000_SHAPE[0]], dtype=np.float64).reshape(5, *SR4000_SHAPE)
    z, x, y, amplitude, confidence = blocks
    points = np.stack([-x, -y, z], axis=-1)
    for array in (points, amplitude, confidence):
        array.flags.writeable = False
    return Sr4000Frame(points, amplitude, confidence, float(rows[5 * SR4000_SHAPE[0]].split()[0]))


def y1_sequence() -> list[Sr4000Frame]:
    """The four consecutive frames Y1_frm_0001..0004 (about 31 ms apart, camera still)."""
    return [load_sr4000_dat(f"Y1_frm_000{k}") for k in range(1, 5)]
