"""What a run leaves behind when things go wrong (issue 9, deliverable 6): a Graphviz `dot` that
exists but fails costs the run only its picture (system.dot and a warning instead), and a run's
folder appears whole or not at all — a failed or interrupted run leaves the old folder as it
was, no half-written folder and no staging folder beside it; a re-run replaces the old folder
whole; a folder holding anything a run does not write is refused. And metrics.json's figures
of issue 11: the protective stops (counted on a hand-made table) and the perception check of
the measurements the table was made of.

The fake `dot` is a script that exits 1, first on PATH. Two short runs go through simulate()
(0.05 s, camera frames in this process); the folder mechanics are tested on their own.
"""

from __future__ import annotations

import os
import shutil
import warnings
from pathlib import Path

import json

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

import drake_srs.report
from drake_srs.ground_truth import FAULT_COLUMNS, Measurements, columns
from drake_srs.kinematics import LINK_NAMES
from drake_srs.perception_check import perception_check
from drake_srs.report import metrics, true_scene
from drake_srs.system_graph import write_system_graph
from drake_srs.signals import OBSTACLE_REPORT
from drake_srs.scenario import load_scenario
from drake_srs.output_folder import OutputFolderError, check_output_folder, replacing_folder
from drake_srs.simulation import simulate

FAILING_DOT = "#!/bin/sh\necho 'dot: this dot is broken' >&2\nexit 1\n"
TINY_RUN = ["duration_s=0.05"]


def install_failing_dot(monkeypatch, folder: Path) -> Path:
    folder.mkdir(exist_ok=True)
    dot = folder / "dot"
    dot.write_text(FAILING_DOT)
    dot.chmod(0o755)
    monkeypatch.setenv("PATH", f"{folder}{os.pathsep}{os.environ['PATH']}")
    assert shutil.which("dot") == str(dot)
    return dot


def leftovers(out: Path) -> list[Path]:
    """Staging or set-aside folders of out's runs beside it."""
    return [path for path in out.parent.iterdir() if path.name.startswith(f".{out.name}.")]


def contents(folder: Path) -> dict:
    return {path.name: path.read_bytes() for path in folder.iterdir()}


def tiny_diagram():
    builder = DiagramBuilder()
    builder.AddSystem(ConstantVectorSource([1.0])).set_name("a_source")
    return builder.Build()


def simulate_tiny(out: Path) -> dict:
    return simulate(load_scenario("fig7_from_right", TINY_RUN), out, replay=False, progress=None,
                    camera="in_process")


# --- a failing dot ---------------------------------------------------------------------------


def test_a_failing_dot_falls_back_to_the_dot_file_and_says_why(monkeypatch, tmp_path):
    install_failing_dot(monkeypatch, tmp_path / "bin")
    with pytest.warns(RuntimeWarning) as caught:
        written = write_system_graph(tiny_diagram(), tmp_path / "system.svg")
    assert written == tmp_path / "system.dot"
    assert written.read_text().lstrip().startswith("digraph") and "a_source" in written.read_text()
    assert not (tmp_path / "system.svg").exists()
    message = str(caught[0].message)
    # Why (dot's exit status and its own message), and how to make the picture later.
    assert "exit status 1" in message and "this dot is broken" in message, message
    assert "dot -Tsvg system.dot -o system.svg" in message, message


@pytest.fixture(scope="module")
def run_with_failing_dot(tmp_path_factory):
    """A whole simulate() run with the failing dot first on PATH: (its folder, its metrics, the
    warnings it gave)."""
    root = tmp_path_factory.mktemp("failing_dot")
    with pytest.MonkeyPatch.context() as monkeypatch, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        install_failing_dot(monkeypatch, root / "bin")
        figures = simulate_tiny(root / "run")
    return root / "run", figures, [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]


def test_a_failing_dot_costs_the_run_only_its_picture(run_with_failing_dot):
    out, figures, messages = run_with_failing_dot
    assert sorted(path.name for path in out.iterdir()) == ["metrics.json", "plots.png", "system.dot",
                                                          "timeseries.csv"]
    assert figures["files"][-1] == str(out / "system.dot")
    assert any("dot -Tsvg system.dot -o system.svg" in message for message in messages), messages
    assert not leftovers(out)


# --- a failure while writing -----------------------------------------------------------------


def test_a_failure_while_writing_leaves_the_old_folder_as_it_was(run_with_failing_dot, monkeypatch, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(run_with_failing_dot[0], out)  # a previous run's folder
    before = contents(out)

    def broken_plots(*args, **kwargs):  # metrics.json and timeseries.csv are written by now
        raise RuntimeError("the disk is full")

    monkeypatch.setattr(drake_srs.report, "write_plots", broken_plots)
    with pytest.raises(RuntimeError, match="the disk is full"):
        simulate_tiny(out)
    assert contents(out) == before
    assert not leftovers(out)


@pytest.mark.parametrize("failure", [RuntimeError, KeyboardInterrupt])
def test_a_failed_or_interrupted_run_leaves_no_folder_behind(tmp_path, failure):
    out = tmp_path / "new"
    with pytest.raises(failure):
        with replacing_folder(out) as staging:
            (staging / "metrics.json").write_text("{}")
            raise failure()
    assert not out.exists()
    assert not leftovers(out)


@pytest.mark.parametrize("failure", [RuntimeError, KeyboardInterrupt])
def test_a_failed_or_interrupted_rerun_keeps_the_old_folder(tmp_path, failure):
    out = tmp_path / "old"
    out.mkdir()
    (out / "metrics.json").write_text("old")
    with pytest.raises(failure):
        with replacing_folder(out) as staging:
            (staging / "metrics.json").write_text("new")
            raise failure()
    assert contents(out) == {"metrics.json": b"old"}
    assert not leftovers(out)


# --- an existing folder ----------------------------------------------------------------------


def test_a_rerun_replaces_the_old_folder_whole(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "metrics.json").write_text("old")
    (out / "replay.html").write_text("the old run's replay")  # the new run writes none
    with replacing_folder(out) as staging:
        assert staging.parent == out.parent and not out.samefile(staging)
        (staging / "metrics.json").write_text("new")
        assert (out / "metrics.json").read_text() == "old"  # nothing moves before the end
    assert contents(out) == {"metrics.json": b"new"}
    assert not leftovers(out)


def test_a_new_folder_appears_with_its_parents(tmp_path):
    out = tmp_path / "a" / "b" / "run"
    with replacing_folder(out) as staging:
        (staging / "metrics.json").write_text("new")
        assert not out.exists()
    assert contents(out) == {"metrics.json": b"new"}


@pytest.mark.parametrize("stray", ["notes.txt", "plots"])
def test_a_folder_holding_anything_else_is_refused_untouched(tmp_path, stray):
    out = tmp_path / "run"
    out.mkdir()
    (out / "metrics.json").write_text("old")
    if stray == "plots":
        (out / stray).mkdir()  # a folder, even one named like a run's file, is not a run's
    else:
        (out / stray).write_text("mine")
    with pytest.raises(OutputFolderError, match=stray):
        check_output_folder(out)
    with pytest.raises(OutputFolderError, match=stray):
        with replacing_folder(out) as staging:
            (staging / "metrics.json").write_text("new")
    assert (out / "metrics.json").read_text() == "old" and (out / stray).exists()
    assert not leftovers(out)


def test_a_file_is_not_an_output_folder(tmp_path):
    out = tmp_path / "run"
    out.write_text("a file")
    with pytest.raises(OutputFolderError, match="not a folder"):
        check_output_folder(out)


def test_an_empty_folder_or_none_is_fine(tmp_path):
    check_output_folder(tmp_path / "none")
    (tmp_path / "empty").mkdir()
    check_output_folder(tmp_path / "empty")


def test_a_long_folder_name_still_has_room_for_its_staging_folder(tmp_path):
    out = tmp_path / ("a_scenario_with_many_overrides_" * 8)[:250]
    with replacing_folder(out) as staging:
        (staging / "metrics.json").write_text("new")
    assert contents(out) == {"metrics.json": b"new"}
    assert not [path for path in tmp_path.iterdir() if path.name.startswith(".")]


def test_an_output_folder_under_a_file_is_refused_before_the_run(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    with pytest.raises(OutputFolderError, match="cannot be made"):
        check_output_folder(a_file / "run")
    check_output_folder(tmp_path / "new" / "deeper")  # absent, under a writable folder: fine


# --- metrics.json's protective stops and perception ------------------------------------------


def test_metrics_json_has_the_protective_stops_and_the_perception(run_with_failing_dot):
    written = json.loads((run_with_failing_dot[0] / "metrics.json").read_text())
    assert written["protective_stops"] == 0 and written["protective_stop_s"] == 0.0  # nothing near in 0.05 s
    assert "perception" in written


STOPPED = np.array([1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0])
"""A protective stop from the first sample on, then another: two stops, five samples stopped."""


def hand_made(n: int) -> Measurements:
    """n samples 5 ms apart: the arm at zero, one frame (taken at 0) seeing a point 30 cm above
    the base's while a hand is 20 cm from every link; the rest zero."""
    zeros, times = np.zeros(n), 0.005 * np.arange(n)
    reports = np.tile(OBSTACLE_REPORT.of(0.0, [[0.0, 0.0, 0.5]], [0.3], radii=[0.05]), (n, 1))
    return Measurements(
        times=times, q=np.zeros((n, 7)), psi_command=zeros, intrusion=zeros, ik_status=zeros,
        robot_cycle_s=zeros, camera_cycle_s=zeros, seen=zeros + 1, seen_W=np.zeros((n, 3)),
        link_clearances=np.full((n, len(LINK_NAMES)), 0.2), obstacle_W=np.zeros((n, 3)), protective_stop=STOPPED,
        threatened_link=zeros - 1, watchdog_tripped=zeros, watchdog_trips=zeros, watchdog_tripped_s=zeros,
        task_time_s=times, camera_faults=np.zeros((n, len(FAULT_COLUMNS))), obstacle_reports=reports)


def test_metrics_count_the_protective_stops_and_check_the_perception():
    scenario = load_scenario("fig7_from_right")
    names = columns(scenario.object_names())
    measured = hand_made(len(STOPPED))
    data = np.zeros((len(names), len(STOPPED)))
    data[names.index("protective_stop")] = STOPPED
    data[names.index("task_time_s")] = measured.times
    figures = metrics(scenario, measured.times, data, 1.0, 1.0, measured=measured)
    assert figures["protective_stops"] == 2
    assert figures["protective_stop_s"] == pytest.approx(5 * scenario.rates.monitor_period_s)
    assert figures["perception"] == perception_check(measured, true_scene(scenario, measured.times))
    assert figures["perception"]["frames"] == 1
    assert metrics(scenario, measured.times, data, 1.0, 1.0)["perception"] is None  # no measurements given


def test_the_true_scene_is_the_scenarios_objects_camera_and_sweep():
    """perception_check's true scene: every object of the scenario at the monitor's times, its
    camera, and the occlusion depth the whole-arm law's perception sweeps (none for the paper's)."""
    scenario = load_scenario("fig7_from_right")
    times = np.array([0.0, 0.005])
    scene = true_scene(scenario, times)
    assert len(scene.objects) == len(scenario.object_names())
    assert scene.camera_W.tolist() == scenario.camera.position_m
    assert scene.occlusion_depth_m == scenario.perception.occlusion_depth_m > 0.0
    assert true_scene(load_scenario("fig7_from_right", ["controller.law=paper"]), times).occlusion_depth_m == 0.0
