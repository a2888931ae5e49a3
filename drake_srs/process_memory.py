"""This process's peak resident memory, as Linux counts it for the process's own memory map
(VmHWM). ru_maxrss is not used: after a fork and exec it keeps the parent's peak (Linux carries
the old memory map's high-water mark over exec), so a worker or a bench child started from a
large process would report its parent's size."""

from __future__ import annotations

import resource
from pathlib import Path

_STATUS = Path("/proc/self/status")


def peak_memory_mb() -> float:
    """Peak resident memory (MB) of this process; ru_maxrss where /proc is missing."""
    try:
        for line in _STATUS.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
