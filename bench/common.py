"""Shared pieces of the benchmark scripts: timing statistics, a table printer and JSON output."""

from __future__ import annotations

import contextlib
import json
import os
import platform
import time
from pathlib import Path

import numpy as np


def time_calls(function, arguments, repeats: int = 1) -> np.ndarray:
    """Seconds per call of function(*a) for each a in arguments, each repeated `repeats` times."""
    samples = []
    for _ in range(repeats):
        for args in arguments:
            start = time.perf_counter()
            function(*args)
            samples.append(time.perf_counter() - start)
    return np.array(samples)


def stats_us(seconds) -> dict:
    """Median and 99th percentile in microseconds."""
    seconds = np.asarray(seconds)
    return {"median_us": float(np.median(seconds) * 1e6), "p99_us": float(np.percentile(seconds, 99) * 1e6)}


def print_table(title: str, rows: list[tuple], headers: tuple) -> None:
    widths = [max(len(str(x)) for x in column) for column in zip(headers, *rows)]
    print(f"\n{title}")
    print("  ".join(str(h).ljust(w) for h, w in zip(headers, widths)))
    print("  ".join("-" * w for w in widths))
    for row in rows:
        print("  ".join(str(x).ljust(w) for x, w in zip(row, widths)))


def machine() -> dict:
    import drake_srs

    return {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "processor": platform.processor() or "unknown",
        "drake_srs": drake_srs.__version__,
        "date": time.strftime("%Y-%m-%d"),
    }


def write_json(out_dir: str | Path, name: str, results: dict) -> Path:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{name}.json"
    path.write_text(json.dumps({"machine": machine(), **results}, indent=2))
    print(f"\nwrote {path}")
    return path


@contextlib.contextmanager
def one_core():
    """Pins this thread (and the threads it starts, such as VTK's) to one CPU, the lowest of
    those allowed, and yields it; restores the affinity afterwards."""
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(before)})
    try:
        yield min(before)
    finally:
        os.sched_setaffinity(0, before)
