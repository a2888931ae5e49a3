"""The whole diagram end to end on the paper's scenarios (issue 4, deliverable 6 and Targets).

Each full scenario is simulated at most once per avoidance setting (module-scoped fixtures,
replay off, no progress bar, the camera frames computed in the simulating process, the first
time a test reads it) and its results are shared by the tests below; a blind run whose flange
holds one pose stops at contact (simulate's stop_at_contact: after it nothing the arm reads
changes, so the rest would check nothing new), and the short runs that are the start of a
full run are read from that run. The tests come in two halves (HALF, xdist groups: `make
test`'s two processes take one each), each reading the runs of its own scenarios only:

- with avoidance the obstacle never touches the arm, the flange holds its pose, the joints
  stay inside their limits and the elbow moves away to the side opposite the obstacle;
- without avoidance the same scenario collides (so the controller is what does the work);
- ψ stays inside the feasible arm-angle set of the desired pose, the joints inside their limits;
- the output folder holds what DESIGN.md promises (metrics.json keys, timeseries.csv, plots,
  the system graph);
- the camera runs at its configured period, the SR4000 noise follows the seed, and a scenario
  whose first pose is unreachable fails at build time with a ScenarioError.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

from drake_srs.control import PoseTrajectory
from drake_srs.diagram import build_diagram
from drake_srs.kinematics import PA10, Config, elbow_position, feasible_arm_angles_batch, in_intervals
from drake_srs.report import distinct_runs
from drake_srs.scenario import ScenarioError, load_scenario
from drake_srs.output_folder import RUN_FILES
from drake_srs.simulation import STEP_S, simulate
from drake_srs.ground_truth import COLUMNS, columns

EE_POSITION_ERROR_BOUND_M = 1e-3
"""The issue's target, the paper's "without perturbing the end-effector pose"."""
EE_ORIENTATION_ERROR_BOUND_RAD = 0.01
PSI_TRACKING_TOLERANCE_RAD = 0.05
"""How far the plant's actual ψ may lag outside the feasible set of the desired pose."""
ELBOW_MIN_DISPLACEMENT_M = 0.01
"""The elbow must move at least this far away from the obstacle's side along y."""
WHOLE_ARM_MIN_CLEARANCE_M = 0.08
"""Issue 11: Figs 7 and 8 with the default (whole-arm) law keep at least this much clearance."""
FEASIBILITY_STRIDE = 5
"""Check the feasible set on every 5th monitor sample (every 25 ms)."""

PAPER = ("fig7_from_right", "fig8_from_left")
"""The flange holds its pose while a hand comes at the elbow."""
CROSSING = (*PAPER, "line_with_crossing_forearm", "fig7_slow_camera")
"""Those, the flange moving along a line while a forearm crosses the elbow's path, and Fig. 7
with the paper's slow camera module."""
FULL_RUNS = [(name, avoidance) for name in CROSSING for avoidance in (True, False)]
PLOTTED = FULL_RUNS[:2]
"""The runs that draw plots.png (Fig. 7 with and without avoidance); the others skip it
(simulate's plots=False, as every run here skips replay.html): nothing reads their plots."""
HALF = {"fig7_from_right": "diagram_fig7", "fig7_slow_camera": "diagram_fig7",
        "fig8_from_left": "diagram_fig8_line", "line_with_crossing_forearm": "diagram_fig8_line"}
"""The xdist group of a scenario's tests (`make test`: --dist loadgroup). Fig. 7's half holds the
runs the others are compared with (Fig. 7's runs, its law and short runs, the slow camera): each
half simulates about as long, and no test reads a run of the other half."""
AVOIDANCE_SIDE = {"fig7_from_right": +1.0, "fig8_from_left": -1.0}
"""Which way the elbow's y must go: Fig 7's obstacle comes from -y, Fig 8's from +y."""
METRICS_KEYS = (
    "scenario", "avoidance", "duration_s", "collision", "min_clearance_m", "min_elbow_clearance_m",
    "ee_position_error_max_m", "ee_orientation_error_max_rad", "joint_limit_violation",
    "camera_cycle_ms", "robot_cycle_us", "realtime_factor", "stopped_at_contact_s",
)
JOINT_Q = [f"q_{joint}_rad" for joint in PA10.joint_names]
LIMIT_MARGINS = [f"limit_margin_{joint}_rad" for joint in PA10.joint_names]
SEEN = ["seen_x_m", "seen_y_m", "seen_z_m"]


def half(name: str) -> pytest.MarkDecorator:
    return pytest.mark.xdist_group(HALF[name])


def on_its_half(*cases) -> list:
    """pytest.param of each case (a scenario name, or (name, avoidance)), in its scenario's half."""
    return [pytest.param(*case, marks=half(case[0])) if isinstance(case, tuple) else
            pytest.param(case, marks=half(case)) for case in cases]


class Runs(dict):
    """key -> Run, simulated the first time a test reads it (so a process simulates only the
    runs of the tests it was given)."""

    def __init__(self, simulate_one):
        super().__init__()
        self._simulate_one = simulate_one

    def __missing__(self, key):
        self[key] = self._simulate_one(key)
        return self[key]


class Run(NamedTuple):
    """One simulation: its scenario, the metrics simulate() returned, its output folder and
    the time series read back from timeseries.csv (column name -> values)."""

    scenario: object
    metrics: dict
    out: Path
    series: dict

    def column(self, name: str) -> np.ndarray:
        return self.series[name]

    def until(self, t: float) -> "Run":
        """The same run read up to time t (its first samples; the metrics stay the whole run's)."""
        keep = self.column("time_s") <= t + 1e-9
        return self._replace(series={key: values[keep] for key, values in self.series.items()})

    @property
    def end_s(self) -> float:
        """Where the run ended: its scenario's duration, or where it stopped at contact."""
        stopped = self.metrics["stopped_at_contact_s"]
        return self.scenario.duration_s if stopped is None else stopped

    def __repr__(self) -> str:  # short, for pytest's failure reports
        return f"Run({self.scenario.name}, avoidance={self.scenario.avoidance}, out={self.out})"


def run(tmp_path_factory, name: str, overrides=(), camera: str = "in_process", stop_at_contact: bool = False,
        plots: bool = False) -> Run:
    """simulate() with the camera frames computed in this process by default: the same numbers as
    in a worker process (test_same_seed_gives_the_same_numbers_wherever_the_camera_frames_are_computed),
    in less time while the tests' other process has the other core."""
    scenario = load_scenario(name, list(overrides))
    label = "_".join([name, *(o.replace("=", "-").replace(".", "_") for o in overrides)])
    out = tmp_path_factory.mktemp(label[:100])  # a file name has at most 255 bytes
    figures = simulate(scenario, out, replay=False, progress=None, camera=camera,
                       stop_at_contact=stop_at_contact, plots=plots)
    table = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1, ndmin=2)
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    return Run(scenario, figures, out, {key: table[:, i] for i, key in enumerate(header)})


def stops_at_contact(name: str, avoidance: bool) -> bool:
    """A blind run of a held flange pose stops at contact: its arm is at rest the whole run
    (test_a_blind_run_of_a_held_pose_stops_at_contact) and nothing it reads changes at contact
    (the controller sees a constant 'nothing seen', the obstacle is kept out of the plant's
    contact), so the rest of the run would check nothing new. The line's blind run goes on:
    its flange still moves after contact."""
    return not avoidance and len(load_scenario(name).task.waypoints) == 1


@pytest.fixture(scope="module")
def full_runs(tmp_path_factory) -> Runs:
    """(scenario name, avoidance) -> Run of FULL_RUNS, each full scenario simulated once."""
    def simulate_one(key):
        assert key in FULL_RUNS, key
        name, avoidance = key
        return run(tmp_path_factory, name, [f"avoidance={'true' if avoidance else 'false'}"],
                   stop_at_contact=stops_at_contact(name, avoidance), plots=key in PLOTTED)

    return Runs(simulate_one)


LAW_RUNS = {"paper": ["controller.law=paper"], "camera_100ms": ["rates.camera_period_s=0.1"]}


@pytest.fixture(scope="module")
def law_runs(tmp_path_factory) -> Runs:
    """Fig. 7 with the paper's law (it still avoids), and with the default law at the paper's
    camera cycle of 100 ms (the paper's law collides there)."""
    return Runs(lambda key: run(tmp_path_factory, "fig7_from_right", LAW_RUNS[key]))


@pytest.mark.parametrize("name", on_its_half(*PAPER))
def test_the_default_law_keeps_most_of_the_stand_off(full_runs, name):
    """Issue 11's target: minimum clearance >= 8 cm (the stand-off is 15 cm), no protective
    stop that the flange would feel (it holds its pose anyway)."""
    m = full_runs[name, True].metrics
    assert m["min_clearance_m"] >= WHOLE_ARM_MIN_CLEARANCE_M, m["min_clearance_m"]


@half("fig7_from_right")
def test_the_papers_law_still_avoids_fig7_and_the_default_law_keeps_more_room(full_runs, law_runs):
    paper = law_runs["paper"].metrics
    assert paper["collision"] is False and paper["min_clearance_m"] > 0.0
    assert full_runs["fig7_from_right", True].metrics["min_clearance_m"] > paper["min_clearance_m"] + 0.05
    assert paper["protective_stops"] == 0  # the paper's law has no protective stop


@half("fig7_from_right")
def test_fig7_at_the_papers_camera_cycle_is_avoided(law_runs):
    m = law_runs["camera_100ms"].metrics
    assert m["collision"] is False and m["min_clearance_m"] >= WHOLE_ARM_MIN_CLEARANCE_M, m["min_clearance_m"]


SHORT_RUNS = {  # key: (overrides, camera)
    "seed0_worker": (["duration_s=0.3", "seed=0"], "worker"),
    "seed1_paper": (["duration_s=0.3", "seed=1", "controller.law=paper"], "in_process"),
    "blind_camera_off": (["duration_s=0.3", "avoidance=false"], "off"),
}


@pytest.fixture(scope="module")
def short_runs(tmp_path_factory) -> Runs:
    """Short runs for determinism, beside the first 0.3 s of the full Fig. 7 runs (seed 0, the
    camera frames computed in process): seed 0 with the frames computed in a camera worker
    process, seed 1 with the paper's law (in process), and a blind run without the camera."""
    return Runs(lambda key: run(tmp_path_factory, "fig7_from_right", SHORT_RUNS[key][0], camera=SHORT_RUNS[key][1]))


def elbow_y(result: Run) -> np.ndarray:
    q = np.column_stack([result.column(c) for c in JOINT_Q])
    return elbow_position(PA10, q)[:, 1]


# --- with avoidance: no contact, the flange holds, the elbow moves away ----------------------


@pytest.mark.parametrize("name", on_its_half(*CROSSING))
def test_avoidance_keeps_the_arm_clear(full_runs, name):
    m = full_runs[name, True].metrics
    assert m["collision"] is False, m
    assert m["min_clearance_m"] > 0.0, m["min_clearance_m"]
    assert m["min_elbow_clearance_m"] > 0.0, m["min_elbow_clearance_m"]


@pytest.mark.parametrize("name", on_its_half(*CROSSING))
def test_avoidance_holds_the_flange_pose_within_the_joint_limits(full_runs, name):
    m = full_runs[name, True].metrics
    assert m["ee_position_error_max_m"] <= EE_POSITION_ERROR_BOUND_M, (
        f"{name}: flange position error {m['ee_position_error_max_m'] * 1e3:.3f} mm "
        f"> {EE_POSITION_ERROR_BOUND_M * 1e3} mm")
    assert m["ee_orientation_error_max_rad"] <= EE_ORIENTATION_ERROR_BOUND_RAD, m["ee_orientation_error_max_rad"]
    assert m["joint_limit_violation"] is False
    assert m["joint_speed_ratio_max"] <= 1.0, m["joint_speed_ratio_max"]  # the line moves the joints itself


@pytest.mark.parametrize("name", on_its_half(*PAPER))
def test_avoidance_moves_the_elbow_away_from_the_obstacle(full_runs, name):
    result = full_runs[name, True]
    y = elbow_y(result)
    side = AVOIDANCE_SIDE[name]
    displacement = side * (y - y[0])
    assert displacement.max() >= ELBOW_MIN_DISPLACEMENT_M, (
        f"{name}: the elbow moved at most {displacement.max() * 1e3:.1f} mm to the side away from the obstacle")
    # It never goes towards the obstacle by more than noise.
    assert displacement.min() >= -2e-3, f"{name}: the elbow moved {-displacement.min() * 1e3:.1f} mm towards the obstacle"
    # The obstacle comes from the other side: its y at the closest approach has the opposite sign.
    closest = np.argmin(result.column("min_clearance_m"))
    assert np.sign(result.column("obstacle_y_m")[closest] - y[closest]) == -side


@pytest.mark.parametrize("name", on_its_half(*PAPER))
def test_avoidance_comes_back_towards_nominal_as_the_obstacle_withdraws(full_runs, name):
    # The hand withdraws after 3 s; the arm angle comes back towards the nominal ψ = 0, as far
    # as the anticipation lets it (the hand is still within its reach, 0.7 m off, at the end),
    # and it never turns away again (beyond the tick's overshoot of a target, which it comes
    # back from: a fraction of a milliradian).
    result = full_runs[name, True]
    psi, t = result.column("psi_rad"), result.column("time_s")
    peak = np.max(np.abs(psi))
    assert peak > 0.05, f"{name}: ψ never moved (peak {peak:.3f} rad)"
    assert abs(psi[-1]) < peak - 0.05, f"{name}: ψ at the end {psi[-1]:.3f} rad, peak {peak:.3f} rad"
    away = np.abs(psi[t >= t[-1] - 0.5])
    assert np.all(away <= np.minimum.accumulate(away) + 1e-3), f"{name}: ψ turned away from the nominal"
    assert np.all(t[1:] > t[:-1])


# --- without avoidance: the same scenarios collide ------------------------------------------


@pytest.mark.parametrize("name", on_its_half(*CROSSING))
def test_without_avoidance_the_obstacle_hits_the_arm(full_runs, name):
    m = full_runs[name, False].metrics
    assert m["avoidance"] is False
    assert m["collision"] is True, m
    assert m["min_clearance_m"] <= 0.0, m["min_clearance_m"]
    # Nothing reached the controller: ψ stayed nominal.
    psi = full_runs[name, False].column("psi_command_rad")
    assert np.allclose(psi, load_scenario(name).task.psi_nominal_rad)


@pytest.mark.parametrize("name", on_its_half(*CROSSING))
def test_a_blind_run_of_a_held_pose_stops_at_contact(full_runs, name):
    result = full_runs[name, False]
    stopped = result.metrics["stopped_at_contact_s"]
    if not stops_at_contact(name, False):
        assert stopped is None  # asked to go the whole way, it does
        assert result.column("time_s")[-1] == pytest.approx(result.scenario.duration_s)
        return
    t, clearance = result.column("time_s"), result.column("min_clearance_m")
    # It stopped at the end of the first step after which the obstacle touched the arm ...
    assert isinstance(stopped, float) and 0.0 < stopped < result.scenario.duration_s, stopped
    assert t[-1] == pytest.approx(stopped) and clearance[-1] <= 0.0
    assert stopped - STEP_S < t[np.argmax(clearance <= 0.0)] <= stopped + 1e-9
    # ... with the arm at rest until then (so the rest of the run had nothing new to show).
    q = np.column_stack([result.column(c) for c in JOINT_Q])
    assert np.array_equal(q, np.broadcast_to(q[0], q.shape)), f"{result}: the arm moved"
    # The metrics cover the run it made, against the scenario's duration.
    assert result.metrics["duration_s"] == result.scenario.duration_s
    assert result.metrics["realtime_factor"] == pytest.approx(stopped / result.metrics["wall_time_s"])


@pytest.mark.parametrize("name", on_its_half(*CROSSING))
def test_an_avoidance_run_goes_the_whole_way(full_runs, name):
    result = full_runs[name, True]
    assert result.metrics["stopped_at_contact_s"] is None
    assert result.column("time_s")[-1] == pytest.approx(result.scenario.duration_s)


# --- ψ feasible and joints within limits throughout -----------------------------------------


def feasible_intervals(result: Run) -> tuple[np.ndarray, list]:
    """Every FEASIBILITY_STRIDE-th sample index and the feasible arm-angle intervals of the
    task's desired pose at its time."""
    scenario = result.scenario
    trajectory = PoseTrajectory(scenario.task.waypoints)
    index = np.arange(0, len(result.column("time_s")), FEASIBILITY_STRIDE)
    poses = np.stack([trajectory.pose(time) for time in result.column("time_s")[index]])
    return index, feasible_arm_angles_batch(PA10, poses, Config(*scenario.task.config))


def assert_psi_feasible(result: Run) -> None:
    index, intervals = feasible_intervals(result)
    t = result.column("time_s")[index]
    assert all(intervals), f"{result}: the desired pose has no feasible arm angle at some time"
    for column, tolerance in (("psi_rad", PSI_TRACKING_TOLERANCE_RAD), ("psi_command_rad", 1e-6)):
        psi = result.column(column)[index]
        outside = [(round(float(time), 3), float(a)) for time, a, ivs in zip(t, psi, intervals, strict=True)
                   if not in_intervals(ivs, a, tolerance)]
        assert not outside, f"{result}: {column} outside the feasible set at (t, ψ) = {outside[:5]}"


def assert_joints_within_limits(result: Run) -> None:
    margins = np.column_stack([result.column(c) for c in LIMIT_MARGINS])
    assert np.all(np.isfinite(margins))
    assert margins.min() >= 0.0, f"{result}: a joint left its limits by {-margins.min():.4f} rad"
    q = np.column_stack([result.column(c) for c in JOINT_Q])
    assert np.all(q >= PA10.lower) and np.all(q <= PA10.upper)
    assert result.metrics["joint_limit_violation"] is False
    assert np.all(result.column("ik_status") == 0), f"{result}: the IK held its command"


@pytest.mark.parametrize("name,avoidance", on_its_half(*FULL_RUNS))
def test_psi_stays_inside_the_feasible_set(full_runs, name, avoidance):
    assert_psi_feasible(full_runs[name, avoidance])


@pytest.mark.parametrize("name,avoidance", on_its_half(*FULL_RUNS))
def test_joints_stay_inside_their_limits(full_runs, name, avoidance):
    assert_joints_within_limits(full_runs[name, avoidance])


PSI_NEAR_LIMIT = [
    # Fig 7's flange pose with the elbow turned down to ψ = 1.5 rad (the feasible set is about
    # ±1.73 rad, bounded by θ2's limit), and a hand coming down onto the elbow from above:
    # avoidance pushes ψ up, into the edge of the feasible interval, and keeps pushing.
    "duration_s=3.0",
    "task.psi_nominal_rad=1.5",
    "obstacles.0.waypoints=[{time_s: 0.0, position_m: [0.28, -0.35, 1.0]},"
    " {time_s: 0.5, position_m: [0.28, -0.35, 1.0]}, {time_s: 2.0, position_m: [0.28, -0.35, 0.45]}]",
    "camera.look_at_m=[0.28, -0.35, 0.5]",
]


@pytest.fixture(scope="module")
def near_limit_run(tmp_path_factory) -> Run:
    return run(tmp_path_factory, "fig7_from_right", PSI_NEAR_LIMIT)


@half("fig8_from_left")  # Fig. 7's flange, but none of its runs: it evens the halves
def test_psi_command_stops_at_the_edge_of_the_feasible_interval(near_limit_run):
    result = near_limit_run
    _, intervals = feasible_intervals(result)
    (lo, hi), = intervals[0]  # one interval around the nominal ψ (the pose is held)
    psi_command = result.column("psi_command_rad")
    # The run does reach the edge (so the checks below test the clamp) ...
    assert psi_command.max() > hi - 0.1, f"ψ command peaked at {psi_command.max():.3f}, the edge is {hi:.3f}"
    # ... while the obstacle is still inside the safety zone at the end: the clamp stopped ψ.
    assert result.column("intrusion_m")[-1] > 0.0
    assert psi_command.max() <= hi
    assert_psi_feasible(result)
    assert_joints_within_limits(result)


# --- what a run leaves behind ---------------------------------------------------------------


@pytest.mark.parametrize("name,avoidance", on_its_half(*FULL_RUNS))
def test_metrics_json_has_every_design_key(full_runs, name, avoidance):
    result = full_runs[name, avoidance]
    written = json.loads((result.out / "metrics.json").read_text())
    missing = [key for key in METRICS_KEYS if key not in written]
    assert not missing, f"metrics.json lacks {missing}"
    assert written["scenario"] == name
    assert written["avoidance"] is avoidance
    assert written["duration_s"] == pytest.approx(result.scenario.duration_s)
    for key in ("collision", "joint_limit_violation"):
        assert isinstance(written[key], bool), key
    for key in ("min_clearance_m", "min_elbow_clearance_m", "ee_position_error_max_m",
                "ee_orientation_error_max_rad", "realtime_factor"):
        assert isinstance(written[key], float) and np.isfinite(written[key]), key
    for key in ("camera_cycle_ms", "robot_cycle_us"):
        stats = written[key]
        assert isinstance(stats["median"], float) and isinstance(stats["p99"], float), (key, stats)
        assert 0.0 < stats["median"] <= stats["p99"], (key, stats)
    assert written["realtime_factor"] > 0.0
    # The file holds what simulate() returned, and agrees with the time series.
    for key in METRICS_KEYS:
        assert written[key] == result.metrics[key], key
    assert written["min_clearance_m"] == pytest.approx(result.column("min_clearance_m").min(), abs=1e-8)
    assert written["ee_position_error_max_m"] == pytest.approx(result.column("ee_position_error_m").max(), abs=1e-8)


@pytest.mark.parametrize("name,avoidance", on_its_half(*FULL_RUNS))
def test_output_folder_holds_every_file(full_runs, name, avoidance):
    result = full_runs[name, avoidance]
    out = result.out
    assert (out / "metrics.json").is_file()
    lines = (out / "timeseries.csv").read_text().splitlines()
    assert lines[0].split(",") == ["time_s", *columns(result.scenario.object_names())]
    rows = lines[1:]
    period = result.scenario.rates.monitor_period_s
    assert len(rows) == int(round(result.end_s / period)) + 1  # the blind run stopped at contact
    assert len(rows) == result.metrics["samples"]
    assert all(len(row.split(",")) == len(lines[0].split(",")) for row in rows)
    assert np.allclose(np.diff(result.column("time_s")), period)
    if (name, avoidance) in PLOTTED:
        assert (out / "plots.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    else:
        assert not (out / "plots.png").exists()  # plots=False
    assert not (out / "replay.html").exists()  # replay=False
    svg, dot = out / "system.svg", out / "system.dot"
    assert svg.is_file() or dot.is_file()
    if svg.is_file():
        assert "<svg" in svg.read_text()[:2000]
    else:
        assert dot.read_text().lstrip().startswith("digraph")
    # Only a run's files, and no staging folder left beside it.
    assert {path.name for path in out.iterdir()} <= set(RUN_FILES)
    assert not [path for path in out.parent.iterdir() if path.name.startswith(f".{out.name}.")]


# --- the camera's rate, the seed ------------------------------------------------------------


def frames_seen(result: Run, until_s: float) -> tuple[int, int]:
    """(distinct camera cycles, distinct seen positions) logged before until_s."""
    before = result.column("time_s") < until_s - 1e-9
    cycles = len(distinct_runs(result.column("camera_cycle_s")[before]))
    seen = np.column_stack([result.column(c)[before] for c in SEEN])
    seen = seen[np.all(np.isfinite(seen), axis=1)]
    positions = 0 if len(seen) == 0 else 1 + int(np.count_nonzero(np.any(np.diff(seen, axis=0) != 0, axis=1)))
    return cycles, positions


@half("fig7_from_right")
def test_slow_camera_updates_every_100_ms(full_runs, law_runs):
    slow = full_runs["fig7_slow_camera", True]
    assert slow.scenario.rates.camera_period_s == pytest.approx(0.1)
    cycles, _ = frames_seen(slow, 0.5)
    assert 4 <= cycles <= 6, f"fig7_slow_camera: {cycles} camera cycles in 0.5 s (expected about 5)"
    # The default 20 ms camera in the same 0.5 s (the first half second of the full Fig 7 run).
    default = full_runs["fig7_from_right", True]
    assert default.scenario.rates.camera_period_s == pytest.approx(0.02)
    cycles, _ = frames_seen(default, 0.5)
    assert 23 <= cycles <= 27, f"fig7_from_right: {cycles} camera cycles in 0.5 s (expected about 25)"
    # Every frame brings a new report: the paper's centroid moves with the sensor noise (the
    # default law's nearest ball sits on a lattice, so it moves only with the hand).
    _, positions = frames_seen(law_runs["paper"], 0.5)
    assert 23 <= positions <= 27, f"fig7_from_right: {positions} seen positions in 0.5 s (expected about 25)"


@half("fig7_from_right")
def test_first_frame_reaches_the_robot_one_camera_cycle_plus_the_latency_after_it_was_taken(full_runs):
    # The frame of t = 0 is processed during its cycle: it is seen after T_c + L (the monitor
    # samples every 5 ms): 20 ms by default, 100 + 50 ms on the slow camera.
    def first_seen(result):
        return result.column("time_s")[np.argmax(result.column("seen") > 0.5)]

    for result in (full_runs["fig7_slow_camera", True], full_runs["fig7_from_right", True]):
        rates = result.scenario.rates
        assert (result.column("seen") > 0.5).any()
        delay = rates.camera_period_s + rates.camera_latency_s
        assert delay < first_seen(result) <= delay + rates.monitor_period_s + 1e-9, result.scenario.name


@half("fig7_from_right")
def test_same_seed_gives_the_same_numbers_wherever_the_camera_frames_are_computed(short_runs, full_runs):
    # The first 0.3 s of the full Fig. 7 run (this process) and a 0.3 s run (worker process): the
    # same numbers, so a run's start does not depend on its duration either.
    a, b = full_runs["fig7_from_right", True].until(0.3), short_runs["seed0_worker"]
    assert a.scenario.seed == b.scenario.seed == 0
    assert np.array_equal(a.column("time_s"), b.column("time_s"))
    for column in SEEN:
        assert np.isfinite(a.column(column)).any(), column
    for column in COLUMNS:
        if column not in ("robot_cycle_s", "camera_cycle_s"):  # wall-clock measurements
            assert np.array_equal(a.column(column), b.column(column), equal_nan=True), column


@half("fig7_from_right")
def test_a_blind_run_without_the_camera_is_the_blind_run_with_it(short_runs, full_runs):
    a, b = full_runs["fig7_from_right", False].until(0.3), short_runs["blind_camera_off"]
    assert np.isnan(b.column("camera_cycle_s")).all() and np.isfinite(a.column("camera_cycle_s")).any()
    for column in COLUMNS:
        if column not in ("robot_cycle_s", "camera_cycle_s"):
            assert np.array_equal(a.column(column), b.column(column), equal_nan=True), column


def test_the_camera_cannot_be_off_when_the_controller_reads_it():
    with pytest.raises(ValueError, match="blind scenario"):
        build_diagram(load_scenario("fig7_from_right"), camera="off")


@half("fig7_from_right")
def test_another_seed_changes_the_sensor_noise(short_runs, law_runs):
    # (the paper's law: its centroid shows the noise; the default law's balls sit on a lattice)
    a, c = law_runs["paper"].until(0.3), short_runs["seed1_paper"]
    assert a.scenario.seed == 0 and c.scenario.seed == 1
    seen_a = np.column_stack([a.column(k) for k in SEEN])
    seen_c = np.column_stack([c.column(k) for k in SEEN])
    both = np.all(np.isfinite(seen_a) & np.isfinite(seen_c), axis=1)
    assert both.sum() > 10
    assert not np.array_equal(seen_a[both], seen_c[both]), "seed 1 saw exactly what seed 0 saw"
    # ... and only the noise: the true obstacle moved the same way.
    assert np.array_equal(a.column("obstacle_y_m"), c.column("obstacle_y_m"))


# --- an unreachable task ---------------------------------------------------------------------

UNREACHABLE = "task.waypoints=[{time_s: 0, position_m: [3, 0, 0.5], rpy_rad: [0, 3.14159, 0]}]"


def test_unreachable_first_pose_is_a_scenario_error_at_build_time(tmp_path):
    scenario = load_scenario("fig7_from_right", [UNREACHABLE])  # loads: the types are right
    with pytest.raises(ScenarioError, match=r"first task pose") as error:
        build_diagram(scenario)
    message = str(error.value)
    assert "fig7_from_right" in message and "no solution" in message, message
    out = tmp_path / "out"
    with pytest.raises(ScenarioError, match=r"first task pose"):
        simulate(scenario, out, replay=False, progress=None)
    assert not out.exists(), "simulate wrote outputs for a scenario it could not build"
