"""The drake-srs command line: `scenarios`, `graph`, `simulate` and its errors (issue 4,
deliverables 4 and 5). Called through drake_srs.cli.main(argv) (output captured with capsys);
one check runs the installed entry point in a subprocess."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import drake_srs.evaluate
import drake_srs.simulation
from drake_srs.cli import SUMMARY_KEYS, main
from drake_srs.scenario import DEFAULT_FILE

SCENARIOS = ("fig7_from_right", "fig8_from_left", "line_with_crossing_forearm", "fig7_slow_camera")
SYSTEMS = ("plant", "scene_graph", "camera_module", "trajectory_generator", "arm_angle_controller",
           "analytic_ik", "monitor")
"""Systems the default diagram's graph must name."""
CAMERA_SYSTEMS = ("plant", "scene_graph", "tof_camera", "jump_edge_filter", "self_filter", "cube_world_builder",
                  "obstacle_extractor")
"""Systems the camera scene's graph must name."""
SHORT = ["--set", "duration_s=0.2", "--no-replay", "--quiet"]


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


# --- scenarios -------------------------------------------------------------------------------


def test_scenarios_lists_the_four_paper_scenarios(capsys):
    code, out, err = run_cli(capsys, "scenarios")
    assert code == 0, err
    names = [line for line in out.splitlines() if line and not line.startswith(" ")]
    assert names == list(SCENARIOS)
    assert "Fig. 7" in out and "Fig. 8" in out  # with their descriptions


def test_scenarios_of_a_missing_file_is_an_error(capsys, tmp_path):
    missing = tmp_path / "none.scenarios.yaml"
    code, out, err = run_cli(capsys, "scenarios", "--file", missing)
    assert code != 0
    assert str(missing) in err


def test_installed_entry_point_runs():
    exe = shutil.which("drake-srs", path=str(Path(sys.executable).parent))
    command = [exe] if exe else [sys.executable, "-m", "drake_srs.cli"]
    done = subprocess.run([*command, "scenarios"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert all(name in done.stdout for name in SCENARIOS)


# --- simulate: bad arguments -----------------------------------------------------------------

BAD_ARGUMENTS = {
    # name: (argv after `simulate`, what the message must name)
    "unknown scenario": (["--scenario", "no_such_scenario"], ["no_such_scenario", DEFAULT_FILE.name]),
    "unknown key": (["--set", "bogus_key=1"], ["bogus_key", DEFAULT_FILE.name]),
    "unknown nested key": (["--set", "rates.bogus_period_s=0.1"], ["rates.bogus_period_s", DEFAULT_FILE.name]),
    "malformed --set": (["--set", "duration_s"], ["duration_s", "key=value"]),
    "bad type": (["--set", "duration_s=soon"], ["duration_s", "float", DEFAULT_FILE.name]),
    "bad list type": (["--set", "rates.camera_period_s=[0.1]"], ["rates.camera_period_s", DEFAULT_FILE.name]),
    "bad value": (["--set", "duration_s=-1"], ["duration_s", DEFAULT_FILE.name]),
    "unreachable first pose": (
        ["--set", "task.waypoints=[{time_s: 0, position_m: [3, 0, 0.5], rpy_rad: [0, 3.14159, 0]}]"],
        ["first task pose", "fig7_from_right"]),
    # Issue 12, item 5: values the types let through.
    "NaN": (["--set", "task.psi_nominal_rad=.nan"], ["task.psi_nominal_rad", "finite", DEFAULT_FILE.name]),
    "infinity": (["--set", "duration_s=.inf"], ["duration_s", "finite", DEFAULT_FILE.name]),
    "camera looking at itself": (  # fig7_from_right's camera is at [1.6, -1.6, 1.3]
        ["--set", "camera.look_at_m=[1.6, -1.6, 1.3]"], ["camera.look_at_m", DEFAULT_FILE.name]),
    "camera looking straight down": (
        ["--set", "camera.look_at_m=[1.6, -1.6, 0.0]"], ["camera.look_at_m", "straight", DEFAULT_FILE.name]),
    "camera moved above its look_at": (
        ["--set", "camera.position_m=[0.3, -0.1, 2.0]"], ["camera.look_at_m", "straight", DEFAULT_FILE.name]),
}


@pytest.mark.parametrize("case", BAD_ARGUMENTS)
def test_simulate_bad_arguments_exit_non_zero_with_a_message(capsys, tmp_path, case):
    argv, named = BAD_ARGUMENTS[case]
    out_dir = tmp_path / "out"
    code, out, err = run_cli(capsys, "simulate", *SHORT, *argv, "--out", out_dir)  # argv last: its --set wins
    assert code != 0, f"{case}: exit code 0"
    assert err.startswith("drake-srs simulate: "), err
    assert "Traceback" not in err
    missing = [word for word in named if word not in err]
    assert not missing, f"{case}: the message does not name {missing}: {err!r}"
    assert not out_dir.exists(), f"{case}: simulate wrote outputs"


def test_simulate_takes_1e6_as_a_float(capsys, fake_simulate, tmp_path):
    # YAML 1.1 (and so a plain yaml_load) reads 1e6 as a string: the loader's resolver makes it a float.
    code, out, err = run_cli(capsys, "simulate", *SHORT, "--set", "duration_s=1e6", "--set",
                             "task.psi_nominal_rad=6e-2", "--out", tmp_path / "out")
    assert code == 0, err
    (scenario, out_dir, options), = fake_simulate
    assert scenario.duration_s == 1e6 and isinstance(scenario.duration_s, float)
    assert scenario.task.psi_nominal_rad == pytest.approx(0.06)


def _out_cases(tmp_path: Path) -> dict[str, Path]:
    """--out values no run can write into, by name (the folder /proc is Linux's)."""
    a_file = tmp_path / "a_file"
    a_file.write_text("mine")
    cases = {"an existing file": a_file, "under a file": a_file / "run", "deeper under a file": a_file / "a" / "b"}
    if Path("/proc").is_dir():
        cases["under /proc"] = Path("/proc/drake_srs_no_such_folder/run")
    return cases


OUT_CASES = ("an existing file", "under a file", "deeper under a file", "under /proc")


@pytest.mark.parametrize("command", ["simulate", "evaluate"])
@pytest.mark.parametrize("case", OUT_CASES)
def test_an_out_that_cannot_be_a_folder_exits_2_before_running(capsys, monkeypatch, tmp_path, command, case):
    cases = _out_cases(tmp_path)
    if case not in cases:
        pytest.skip("no /proc here")
    out = cases[case]

    def must_not_run(*args, **kwargs):
        raise AssertionError(f"{command} ran with --out {out}")

    monkeypatch.setattr(drake_srs.simulation, "run", must_not_run)  # simulate() checks --out, then run()s
    monkeypatch.setattr(drake_srs.evaluate, "evaluate", must_not_run)
    before = sorted(path.name for path in tmp_path.iterdir())
    extra = SHORT if command == "simulate" else ["--trials", "1", "--quiet"]
    code, stdout, err = run_cli(capsys, command, *extra, "--out", out)
    assert code == 2, err
    assert err.startswith(f"drake-srs {command}: --out {out}"), err
    assert "Traceback" not in err
    assert sorted(path.name for path in tmp_path.iterdir()) == before  # nothing written, no probe left
    assert (tmp_path / "a_file").read_text() == "mine"
    assert not out.exists() or out.is_file()


def test_simulate_scenarios_file_that_does_not_exist(capsys, tmp_path):
    missing = tmp_path / "missing.scenarios.yaml"
    code, out, err = run_cli(capsys, "simulate", "--scenario", missing, *SHORT, "--out", tmp_path / "out")
    assert code != 0
    assert str(missing) in err


def test_simulate_unknown_option_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["simulate", "--no-such-option"])
    assert exit_.value.code != 0
    assert "--no-such-option" in capsys.readouterr().err


# --- graph -----------------------------------------------------------------------------------


def test_graph_writes_a_dot_file_naming_the_systems(capsys, tmp_path):
    path = tmp_path / "x.dot"
    code, out, err = run_cli(capsys, "graph", "--out", path)
    assert code == 0, err
    text = path.read_text()
    assert text.lstrip().startswith("digraph")
    missing = [name for name in SYSTEMS if name not in text]
    assert not missing, f"the graph does not name {missing}"
    camera = (tmp_path / "camera_scene.dot").read_text()
    missing = [name for name in CAMERA_SYSTEMS if name not in camera]
    assert not missing, f"the camera scene's graph does not name {missing}"
    assert str(path) in out and str(tmp_path / "camera_scene.dot") in out


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz's dot is not installed")
def test_graph_writes_an_svg(capsys, tmp_path):
    path = tmp_path / "x.svg"
    code, out, err = run_cli(capsys, "graph", "--out", path)
    assert code == 0, err
    text = path.read_text()
    assert "<svg" in text and "</svg>" in text
    assert "analytic_ik" in text and "arm_angle_controller" in text


# --- simulate: a short run -------------------------------------------------------------------


def test_short_simulate_writes_metrics(capsys, tmp_path):
    out_dir = tmp_path / "run"
    code, out, err = run_cli(capsys, "simulate", "--scenario", "fig7_from_right", *SHORT, "--camera-in-process",
                             "--out", out_dir)
    assert code == 0, err
    written = json.loads((out_dir / "metrics.json").read_text())
    assert written["avoidance"] is True
    assert written["scenario"] == "fig7_from_right"
    assert written["duration_s"] == pytest.approx(0.2)
    assert written["stopped_at_contact_s"] is None  # not asked to
    assert (out_dir / "timeseries.csv").is_file() and (out_dir / "plots.png").is_file()
    assert (out_dir / "system.svg").is_file() or (out_dir / "system.dot").is_file()
    assert not (out_dir / "replay.html").exists()  # --no-replay
    # stdout: the summary as JSON, then the files written; --quiet: no progress bar.
    summary = json.loads(out[: out.rindex("}") + 1])
    assert summary["collision"] == written["collision"]
    assert summary["min_clearance_m"] == pytest.approx(written["min_clearance_m"])
    assert summary["stopped_at_contact_s"] is None
    assert str(out_dir / "metrics.json") in out
    assert "%" not in err and "#" not in err


def test_short_simulate_shows_progress_on_stderr(capsys, tmp_path):
    # Issue 12 item 7: tqdm's bar, in simulated seconds of the total, with the time left and the realtime factor.
    code, out, err = run_cli(capsys, "simulate", "--scenario", "fig7_from_right", "--set", "duration_s=0.2",
                             "--no-replay", "--camera-in-process", "--out", tmp_path / "run")
    assert code == 0, err
    last = err.replace("\r", "\n").strip().splitlines()[-1]  # the bar's final state
    assert "100%" in last and "0.20/0.20 s simulated" in last, err
    assert " left" in last and re.search(r"realtime x\d+\.\d\d", last), err
    assert "s simulated" not in out  # stdout keeps the summary alone
    json.loads(out[: out.rindex("}") + 1])


def test_evaluate_bar_counts_trials_on_stderr_unless_quiet(capsys):
    from drake_srs.evaluate import _bar

    with _bar(2, True) as bar:
        bar.update(2)
    err = capsys.readouterr().err
    assert "2/2 trials" in err and " left" in err and ("trial/s" in err or "s/trial" in err), err
    with _bar(2, False) as bar:  # --quiet
        bar.update(2)
    assert capsys.readouterr().err == ""


@pytest.fixture
def fake_simulate(monkeypatch):
    """simulate() replaced by a recorder of what the command line asked of it (the run itself
    is test_diagram.py's: blind runs, stop_at_contact, the camera in a worker or in process)."""
    calls = []

    def simulate(scenario, out_dir, **options):
        calls.append((scenario, Path(out_dir), options))
        return {**{key: None for key in SUMMARY_KEYS}, "files": [str(Path(out_dir) / "metrics.json")]}

    monkeypatch.setattr(drake_srs.simulation, "simulate", simulate)
    return calls


def test_simulate_options_reach_simulate(capsys, fake_simulate, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli(capsys, "simulate", "--no-avoidance", "--stop-at-contact", "--no-replay", "--quiet")
    assert code == 0, err
    (scenario, out_dir, options), = fake_simulate
    assert scenario.name == "fig7_from_right" and scenario.avoidance is False
    assert out_dir == Path("out/fig7_from_right_no_avoidance")
    assert options == {"replay": False, "progress": None, "camera": "worker", "stop_at_contact": True,
                       "meshcat": None}  # no --live: simulate starts its own Meshcat for the replay
    assert json.loads(out[: out.rindex("}") + 1]) == {key: None for key in SUMMARY_KEYS}
    # And by default: avoidance on, the whole run, a replay, a progress bar, the camera worker.
    fake_simulate.clear()
    code, out, err = run_cli(capsys, "simulate", "--camera-in-process")
    (scenario, out_dir, options), = fake_simulate
    assert scenario.avoidance is True and out_dir == Path("out/fig7_from_right")
    assert options["stop_at_contact"] is False and options["replay"] is True and options["progress"] is not None
    assert options["camera"] == "in_process"


@pytest.mark.parametrize("collision, code", [(True, 1), (False, 0)])
def test_simulate_check_exits_1_on_contact(capsys, monkeypatch, tmp_path, collision, code):
    def simulate(scenario, out_dir, **options):
        return {**{key: None for key in SUMMARY_KEYS}, "collision": collision,
                "min_clearance_m": -0.01 if collision else 0.01, "files": [str(Path(out_dir) / "metrics.json")]}

    monkeypatch.setattr(drake_srs.simulation, "simulate", simulate)
    monkeypatch.chdir(tmp_path)
    got, out, err = run_cli(capsys, "simulate", "--check", "--quiet", "--no-replay")
    assert got == code and ("contact" in err) == collision
    assert run_cli(capsys, "simulate", "--quiet", "--no-replay")[0] == 0  # without --check: 0 either way


def test_simulate_refuses_a_folder_holding_other_files(capsys, tmp_path):
    out_dir = tmp_path / "mine"
    out_dir.mkdir()
    (out_dir / "notes.txt").write_text("not a run's")
    code, out, err = run_cli(capsys, "simulate", *SHORT, "--out", out_dir)
    assert code == 2
    assert err.startswith("drake-srs simulate: ") and "notes.txt" in err and "Traceback" not in err, err
    assert [path.name for path in out_dir.iterdir()] == ["notes.txt"]


def test_every_benchmark_named_has_a_script_with_run():
    from drake_srs.cli import BENCH_DIR, BENCHMARKS

    for name in BENCHMARKS:
        script = BENCH_DIR / f"{name}.py"
        assert script.is_file(), script
        assert "\ndef run(out_dir" in script.read_text(), script


@pytest.mark.parametrize("argv, named", [
    (["--time", "-1"], "--time"),
    (["--time", "1e9"], "--time"),
    (["--time", "1.0", "--out", "snapshot.nosuchformat"], "--out"),
])
def test_snapshot_bad_time_or_out_exits_2_before_it_runs(capsys, monkeypatch, tmp_path, argv, named):
    import drake_srs.snapshot

    monkeypatch.setattr(drake_srs.snapshot, "snapshot", lambda *a, **k: pytest.fail("the snapshot ran"))
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(capsys, "snapshot", "--scenario", "fig7_from_right", *argv)
    assert code == 2 and named in err
    assert not any(tmp_path.iterdir())
