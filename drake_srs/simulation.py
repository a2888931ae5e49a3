"""Runs a scenario's diagram in a Simulator and writes what it measured."""

from __future__ import annotations

import resource
import sys
import time
from pathlib import Path

from pydrake.systems.analysis import Simulator

from drake_srs.diagram import build_diagram
from drake_srs.report import metrics, write_outputs
from drake_srs.scenario import Scenario

PROGRESS_STEPS = 40


def _progress(fraction: float, wall_s: float, stream) -> None:
    filled = int(round(fraction * PROGRESS_STEPS))
    stream.write(f"\r[{'#' * filled}{'.' * (PROGRESS_STEPS - filled)}] {100 * fraction:5.1f} %  {wall_s:6.1f} s")
    stream.flush()


def simulate(
    scenario: Scenario, out_dir: str | Path, *, replay: bool = True, progress=sys.stderr, camera_worker: bool = True,
) -> dict:
    """Simulates the scenario, writes metrics.json, timeseries.csv, plots.png, system.svg (or
    .dot) and, with replay, replay.html (a Meshcat recording) into out_dir; returns the
    metrics. progress: a stream for the progress bar, or None. camera_worker: the camera frames
    in a worker process (see build_diagram; the results are the same either way)."""
    meshcat = None
    if replay:
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()
    built = build_diagram(scenario, meshcat=meshcat, camera_worker=camera_worker)
    try:
        simulator = Simulator(built.diagram)
        simulator.Initialize()
        if meshcat is not None:
            built.visualizer.StartRecording()
        start = time.perf_counter()
        steps = max(1, int(round(scenario.duration_s / 0.05)))
        for k in range(1, steps + 1):
            simulator.AdvanceTo(scenario.duration_s * k / steps)
            if progress is not None:
                _progress(k / steps, time.perf_counter() - start, progress)
        wall_s = time.perf_counter() - start
    finally:
        built.camera_frames.close()
    if progress is not None:
        progress.write("\n")
    if meshcat is not None:
        built.visualizer.StopRecording()
        built.visualizer.PublishRecording()
    worker_mb = built.camera_frames.peak_memory_mb()
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0 + worker_mb
    times, data = built.monitor.table(built.diagram, simulator.get_context())
    figures = metrics(scenario, times, data, wall_s, peak_mb)
    figures["camera_worker_peak_memory_mb"] = worker_mb
    files = write_outputs(Path(out_dir), scenario, times, data, figures, built.diagram, meshcat)
    figures["files"] = [str(f) for f in files]
    return figures
