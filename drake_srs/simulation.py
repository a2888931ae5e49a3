"""Runs a scenario's diagram in a Simulator and writes what it measured.

A run's folder holds only what the run wrote (RUN_FILES) and appears whole or not at all: every
output is written into a staging folder beside it (same filesystem), which then takes its
place. An existing folder is replaced whole, so re-running a scenario into the same folder
leaves only the new results (no stale replay.html from an earlier run); a folder holding
anything else is refused before simulating, never deleted. A run that fails or is interrupted
(an exception, Ctrl-C) removes its staging folder and leaves the old folder as it was; only a
killed process can leave a hidden `.<name>.partial-*` folder beside the target.
"""

from __future__ import annotations

import os
import resource
import secrets
import shutil
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from pydrake.systems.analysis import Simulator

from drake_srs.diagram import build_diagram
from drake_srs.ground_truth import ground_truth
from drake_srs.report import metrics, write_outputs
from drake_srs.scenario import Scenario

PROGRESS_STEPS = 40
STEP_S = 0.05
"""The simulator advances in steps of this many simulated seconds (the progress bar's, and
where a run that stops at contact looks for it)."""
RUN_FILES = ("metrics.json", "timeseries.csv", "plots.png", "system.svg", "system.dot", "replay.html")
"""What a run may write into its folder (system.dot where Graphviz's dot is missing or fails)."""


class OutputFolderError(ValueError):
    """The output folder cannot be a run's: it is a file, or holds what a run does not write."""


def _progress(fraction: float, wall_s: float, stream) -> None:
    filled = int(round(fraction * PROGRESS_STEPS))
    stream.write(f"\r[{'#' * filled}{'.' * (PROGRESS_STEPS - filled)}] {100 * fraction:5.1f} %  {wall_s:6.1f} s")
    stream.flush()


def check_output_folder(out_dir: str | Path) -> None:
    """Raises OutputFolderError unless out_dir is absent, empty or holds only a run's files
    (RUN_FILES): the folders a run may replace."""
    out_dir = Path(out_dir)
    if not out_dir.exists():
        return
    if not out_dir.is_dir():
        raise OutputFolderError(f"{out_dir} is not a folder")
    foreign = sorted(entry.name for entry in out_dir.iterdir() if entry.name not in RUN_FILES or not entry.is_file())
    if foreign:
        raise OutputFolderError(
            f"{out_dir} holds {', '.join(foreign[:5])}{' ...' if len(foreign) > 5 else ''}, which a run does not "
            f"write: a run replaces its whole folder, so choose another output folder or move those away")


@contextmanager
def replacing_folder(out_dir: str | Path) -> Iterator[Path]:
    """Yields a new empty staging folder beside out_dir; when the block ends normally the
    staging folder takes out_dir's place (an existing out_dir, checked by check_output_folder,
    is moved aside first and deleted after: two renames, out_dir is never half-written); when
    it raises, the staging folder is deleted and out_dir left as it was."""
    out_dir = Path(out_dir)
    target = out_dir.resolve()  # through a symbolic link, and never "." itself
    target.parent.mkdir(parents=True, exist_ok=True)
    token = secrets.token_hex(4)
    name = target.name.encode()[:200].decode(errors="ignore")  # room for the suffix in NAME_MAX (255)
    staging = target.with_name(f".{name}.partial-{token}")
    staging.mkdir()
    try:
        yield staging
        check_output_folder(target)
        if target.exists():
            old = target.with_name(f".{name}.old-{token}")
            os.replace(target, old)
            try:
                os.replace(staging, target)
            except BaseException:
                os.replace(old, target)
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(staging, target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def simulate(
    scenario: Scenario, out_dir: str | Path, *, replay: bool = True, progress=sys.stderr, camera_worker: bool = True,
    stop_at_contact: bool = False, plots: bool = True,
) -> dict:
    """Simulates the scenario, writes metrics.json, timeseries.csv, system.svg (or .dot), with
    plots plots.png and with replay replay.html (a Meshcat recording) into out_dir (see the
    module's docstring: it replaces an earlier run's folder, whole); returns the metrics.
    progress: a stream for the progress bar, or None. camera_worker: the camera frames in a
    worker process (see build_diagram; the results are the same either way).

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
    built = build_diagram(scenario, meshcat=meshcat, camera_worker=camera_worker)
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
        built.camera_frames.close()
    if progress is not None:
        progress.write("\n" if stopped_at is None else f"  stopped at contact, t = {stopped_at:.2f} s\n")
    if meshcat is not None:
        built.visualizer.StopRecording()
        built.visualizer.PublishRecording()
    worker_mb = built.camera_frames.peak_memory_mb()
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0 + worker_mb
    measured = built.monitor.measurements(built.diagram, simulator.get_context())
    times, data = measured.times, ground_truth(measured, built.trajectory)
    figures = metrics(scenario, times, data, wall_s, peak_mb)
    figures["camera_worker_peak_memory_mb"] = worker_mb
    figures["stopped_at_contact_s"] = stopped_at
    if stopped_at is not None:
        figures["realtime_factor"] = float(stopped_at / wall_s)
    with replacing_folder(out_dir) as staging:
        written = write_outputs(staging, scenario, times, data, figures, built.diagram, meshcat, plots=plots)
    files = [Path(out_dir) / path.name for path in written]
    figures["files"] = [str(f) for f in files]
    return figures
