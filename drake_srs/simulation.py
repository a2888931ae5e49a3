"""Runs a scenario's diagram in a Simulator and measures it (run), and writes what it measured
into a run folder (simulate; drake_srs.output_folder: it appears whole or not at all)."""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
from pydrake.systems.analysis import Simulator

from drake_srs.diagram import build_diagram
from drake_srs.ground_truth import ground_truth
from drake_srs.output_folder import check_output_folder, replacing_folder
from drake_srs.process_memory import peak_memory_mb
from drake_srs.report import metrics, write_outputs
from drake_srs.scenario import Scenario
from drake_srs.scene_checks import start_warnings

_log = logging.getLogger(__name__)

STEP_S = 0.05
"""The simulator advances in steps of this many simulated seconds (the progress bar's, and
where a run that stops at contact looks for it)."""
PROGRESS_FORMAT = ("{percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} s simulated "
                   "[{elapsed} elapsed, {remaining} left{postfix}]")


def _progress_bar(duration_s: float, stream):
    """A tqdm bar on `stream` (None: no bar) counting simulated seconds: done of total, the
    wall time so far and left (tqdm's estimate from its smoothed rate), and the realtime
    factor (simulated over wall seconds, set by the loop as the bar's postfix)."""
    from tqdm import tqdm

    return tqdm(total=duration_s, file=stream, disable=stream is None, bar_format=PROGRESS_FORMAT,
                dynamic_ncols=True, smoothing=0.3, mininterval=0.2)


class Run(NamedTuple):
    """A finished run: its metrics (report.metrics, plus camera_worker_peak_memory_mb), the
    monitor's sample times and the ground-truth table (ground_truth.columns of its objects ×
    samples), the diagram that ran, and its Meshcat (None without a replay)."""

    figures: dict
    times: np.ndarray
    data: np.ndarray
    diagram: object
    meshcat: object = None


def run(scenario: Scenario, *, replay: bool = False, progress=None, camera: str = "worker",
        stop_at_contact: bool = False, meshcat=None) -> Run:
    """Simulates the scenario and measures it, writing nothing (simulate() writes the folder).

    progress: a stream for the progress bar (tqdm: simulated seconds of the total, realtime
    factor, time left), or None. camera: where the camera frames are
    computed (diagram.CAMERAS: in a worker process, in this one, or "off" for a blind run).
    replay: record the run in a Meshcat (for replay.html), with drake_srs.replay's default
    camera, safety zones and reported obstacle. meshcat: draw the run in this Meshcat (the
    caller's, e.g. one kept up for a live look; default: a new one when replay, else none).
    stop_at_contact: end the run at the first STEP_S step after which an object touches or
    penetrates an arm link (for runs that only need to show the collision). The metrics then
    say when ("stopped_at_contact_s"; None when the run went the whole way), the time series
    and every figure cover the run up to there, duration_s stays the scenario's and the
    realtime factor is that of the simulated time."""
    if meshcat is None and replay:
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()
    built = build_diagram(scenario, meshcat=meshcat, camera=camera)
    if meshcat is not None:
        from drake_srs import replay as decoration

        decoration.set_default_camera(meshcat, scenario, built.q_initial)
    for warning in start_warnings(scenario, built.q_initial):
        _log.warning("%s: %s", scenario.name or "scenario", warning)
    stopped_at = None
    try:
        simulator = Simulator(built.diagram)
        simulator.Initialize()
        context = simulator.get_context()
        if replay:
            built.visualizer.StartRecording()
        start = time.perf_counter()
        steps = max(1, int(round(scenario.duration_s / STEP_S)))
        with _progress_bar(scenario.duration_s, progress) as bar:
            for k in range(1, steps + 1):
                simulator.AdvanceTo(scenario.duration_s * k / steps)
                if not bar.disable:
                    now = context.get_time()
                    bar.set_postfix_str(f"realtime x{now / max(time.perf_counter() - start, 1e-9):.2f}",
                                        refresh=False)
                    bar.update(now - bar.n)
                if stop_at_contact and min(built.monitor.link_clearances(context)) <= 0.0:
                    stopped_at = context.get_time()
                    break
        wall_s = time.perf_counter() - start
    finally:
        if built.camera_frames is not None:
            built.camera_frames.close()
    if progress is not None and stopped_at is not None:
        progress.write(f"stopped at contact, t = {stopped_at:.2f} s\n")
    worker_mb = 0.0 if built.camera_frames is None else built.camera_frames.peak_memory_mb()
    peak_mb = peak_memory_mb() + worker_mb
    measured = built.monitor.measurements(built.diagram, context)
    if meshcat is not None:
        decoration.decorate(meshcat, scenario, measured.times, measured.q, measured.obstacle_reports,
                            recording=replay)
    if replay:
        built.visualizer.StopRecording()
        built.visualizer.PublishRecording()
    times, data = measured.times, ground_truth(measured, built.trajectory)
    figures = metrics(scenario, times, data, wall_s, peak_mb, stopped_at, measured=measured)
    figures["camera_worker_peak_memory_mb"] = worker_mb
    return Run(figures, times, data, built.diagram, meshcat if replay else None)


def simulate(
    scenario: Scenario, out_dir: str | Path, *, replay: bool = True, progress=sys.stderr, camera: str = "worker",
    stop_at_contact: bool = False, plots: bool = True, meshcat=None,
) -> dict:
    """Simulates the scenario (run()), then writes metrics.json, timeseries.csv, system.svg (or
    .dot), with plots plots.png and with replay replay.html (a Meshcat recording) into out_dir
    (see drake_srs.output_folder: it replaces an earlier run's folder, whole; checked before
    the run); returns the metrics, with the files written. meshcat: as for run() (the caller
    keeps it, e.g. to leave its server up: simulate --live)."""
    check_output_folder(out_dir)  # before the work, not after
    done = run(scenario, replay=replay, progress=progress, camera=camera, stop_at_contact=stop_at_contact,
               meshcat=meshcat)
    figures = done.figures
    with replacing_folder(out_dir) as staging:
        written = write_outputs(staging, scenario, done.times, done.data, figures, done.diagram, done.meshcat,
                                plots=plots)
    figures["files"] = [str(Path(out_dir) / path.name) for path in written]
    return figures
