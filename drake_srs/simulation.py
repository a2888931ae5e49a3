"""Runs a scenario's diagram in a Simulator and writes what it measured into a run folder
(drake_srs.output_folder: it appears whole or not at all)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from pydrake.systems.analysis import Simulator

from drake_srs.diagram import build_diagram
from drake_srs.ground_truth import ground_truth
from drake_srs.output_folder import check_output_folder, replacing_folder
from drake_srs.process_memory import peak_memory_mb
from drake_srs.report import metrics, write_outputs
from drake_srs.scenario import Scenario

PROGRESS_STEPS = 40
STEP_S = 0.05
"""The simulator advances in steps of this many simulated seconds (the progress bar's, and
where a run that stops at contact looks for it)."""


def _progress(fraction: float, wall_s: float, stream) -> None:
    filled = int(round(fraction * PROGRESS_STEPS))
    stream.write(f"\r[{'#' * filled}{'.' * (PROGRESS_STEPS - filled)}] {100 * fraction:5.1f} %  {wall_s:6.1f} s")
    stream.flush()


def simulate(
    scenario: Scenario, out_dir: str | Path, *, replay: bool = True, progress=sys.stderr, camera: str = "worker",
    stop_at_contact: bool = False, plots: bool = True,
) -> dict:
    """Simulates the scenario, writes metrics.json, timeseries.csv, system.svg (or .dot), with
    plots plots.png and with replay replay.html (a Meshcat recording) into out_dir (see
    drake_srs.output_folder: it replaces an earlier run's folder, whole); returns the metrics.
    progress: a stream for the progress bar, or None. camera: where the camera frames are
    computed (diagram.CAMERAS: in a worker process, in this one, or "off" for a blind run).

    stop_at_contact: end the run at the first STEP_S step after which the obstacle touches or
    penetrates an arm link (for blind runs that only need to show the collision). The metrics
    then say when ("stopped_at_contact_s"; None when the run went the whole way), the time
    series and every figure cover the run up to there, duration_s stays the scenario's and the
    realtime factor is that of the simulated time."""
    check_output_folder(out_dir)  # before the work, not after
    meshcat = None
    if replay:
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()
    built = build_diagram(scenario, meshcat=meshcat, camera=camera)
    stopped_at = None
    try:
        simulator = Simulator(built.diagram)
        simulator.Initialize()
        context = simulator.get_context()
        if meshcat is not None:
            built.visualizer.StartRecording()
        start = time.perf_counter()
        steps = max(1, int(round(scenario.duration_s / STEP_S)))
        for k in range(1, steps + 1):
            simulator.AdvanceTo(scenario.duration_s * k / steps)
            if progress is not None:
                _progress(k / steps, time.perf_counter() - start, progress)
            if stop_at_contact and min(built.monitor.link_clearances(context)) <= 0.0:
                stopped_at = context.get_time()
                break
        wall_s = time.perf_counter() - start
    finally:
        if built.camera_frames is not None:
            built.camera_frames.close()
    if progress is not None:
        progress.write("\n" if stopped_at is None else f"  stopped at contact, t = {stopped_at:.2f} s\n")
    if meshcat is not None:
        built.visualizer.StopRecording()
        built.visualizer.PublishRecording()
    worker_mb = 0.0 if built.camera_frames is None else built.camera_frames.peak_memory_mb()
    peak_mb = peak_memory_mb() + worker_mb
    measured = built.monitor.measurements(built.diagram, simulator.get_context())
    times, data = measured.times, ground_truth(measured, built.trajectory)
    figures = metrics(scenario, times, data, wall_s, peak_mb, stopped_at)
    figures["camera_worker_peak_memory_mb"] = worker_mb
    with replacing_folder(out_dir) as staging:
        written = write_outputs(staging, scenario, times, data, figures, built.diagram, meshcat, plots=plots)
    files = [Path(out_dir) / path.name for path in written]
    figures["files"] = [str(f) for f in files]
    return figures
