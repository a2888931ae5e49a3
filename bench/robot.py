"""Benchmark of the robot module and of the whole closed loop, in one run.

1. Reaction time of the robot module (the arm-angle controller and the IK of one cycle, timed
   as a function call): robot_module_step on the PA-10 at the fig7_from_right task pose (flange
   at [0.6, 0, 0.3], rpy [0, π, 0], ψ_nominal 0, config (1, 1, 1)) in three situations, each
   result's state fed into the next call as the LeafSystems do: (a) nothing near (no obstacle
   seen), (b) a hand inside the safety zone beside the elbow (the controller active), (c) the
   flange moving along a line (the feasible interval recomputed now and then). The same input
   sequences are run again timing its two halves, controller_tick and ik_step. Run pinned to
   one core, beside the paper's 60 µs (C++ on a 2.4 GHz Athlon).
2. The whole simulation at default rates (T_r = 1 ms, T_c = 20 ms, rendering included):
   fig7_from_right with the Meshcat recording (replay) off and on, fig8_from_left and
   line_with_crossing_forearm with replay off, fig7_slow_camera (T_c = 100 ms) with replay
   off, all with the camera frames in the worker process (the default), and fig7_from_right
   with them in the simulation's process, side by side; each in its own subprocess so that
   its peak memory (ru_maxrss, its own plus its camera worker's) is its own; ROUNDS rounds,
   interleaved. The realtime target is judged on the worst run of Figs 7 and 8 at default
   rates; the line is reported beside it.
3. Where a target is not met (reaction median ≤ 60 µs, realtime_factor ≥ 2, peak memory
   ≤ 1.5 GB): the wall time of each system's callbacks in one simulation loop, cProfile of
   that loop and of robot_module_step (subprocesses for the loop), into the tables and the JSON.

    python bench/robot.py [--out bench/results] [--profile | --no-profile]
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import math
import os
import pstats
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from common import one_core, print_table, stats_us, write_json
from drake_srs.control import (
    AvoidanceParams,
    IkStatus,
    PoseTrajectory,
    RobotModuleInputs,
    RobotModuleState,
    Waypoint,
    controller_tick,
    ik_step,
    robot_module_step,
)
from drake_srs.control.robot_cycle import RobotModuleResult
from drake_srs.kinematics import PA10, Config, elbow_position, feasible_arm_angles, solve_ik

CYCLES = 10_000
"""Timed cycles per situation (10 s of robot ticks at T_r = 1 ms)."""
WARMUP = 200
DT = 1e-3
"""T_r (s)."""
CAMERA_EVERY = 20
"""Robot ticks per camera frame (T_c = 20 ms): the obstacle input is held between frames."""
SEED = 0
CONFIG = Config(1, 1, 1)
TASK_POSITION = [0.6, 0.0, 0.3]
TASK_RPY = [0.0, math.pi, 0.0]
PSI_NOMINAL = 0.0
LINE_FROM, LINE_TO = [0.6, -0.2, 0.3], [0.6, 0.2, 0.3]
"""The line of (c): 40 cm along y (line_with_crossing_forearm's), 4 s each way, minimum jerk."""
HAND_NOISE_M = 0.003
"""Standard deviation of the seen hand's position per frame (the camera module's estimate)."""
PAPER_US = 60.0
"""The paper's robot-module reaction time: C++ on a 2.4 GHz Athlon."""

SIMULATIONS = [
    ("fig7_from_right", False, True),
    ("fig7_from_right", True, True),
    ("fig8_from_left", False, True),
    ("line_with_crossing_forearm", False, True),
    ("fig7_slow_camera", False, True),
    ("fig7_from_right", False, False),
]
"""(scenario, replay, camera worker) per subprocess."""
ROUNDS = 3
"""Each simulation is run this many times, the list interleaved (this machine's speed drifts
by up to ~1.8x within minutes): the table gives the worst, the median and the best."""
SIMULATION_TIMEOUT_S = 300

PAPER_SCENARIOS = ("fig7_from_right", "fig8_from_left")
"""The scenarios the realtime target is judged on: the paper's experiments (Figs 7 and 8)."""
TARGET_REACTION_US = 60.0
TARGET_REALTIME = 2.0
TARGET_MEMORY_MB = 1536.0
PROFILE_TOP = 15
RESULT_MARK = "ROBOT_BENCH_RESULT "


# --- 1. reaction time -------------------------------------------------------------------------

def task_pose() -> np.ndarray:
    return Waypoint(0.0, TASK_POSITION, TASK_RPY).pose()


def situation_inputs(name: str, params: AvoidanceParams):
    """inputs(k, state) -> RobotModuleInputs of tick k, given the state the last tick left
    (the hand of (b) reacts to where the arm is), for situation `name`."""
    X_task = task_pose()
    nothing = np.full(3, np.nan)
    if name == "nothing_near":
        inputs = RobotModuleInputs(X_task, PSI_NOMINAL, nothing, False)
        return lambda k, state: inputs

    if name == "obstacle_in_zone":
        # A hand that keeps pressing into the elbow's safety zone: at each camera frame it is
        # seen (with the camera's noise) zone - c(t) from where the elbow is, from its right
        # (-y, as in Fig. 7) in even seconds and from its left (+y, Fig. 8) in odd ones, so
        # the elbow is pushed to and fro along the redundancy circle (and not pinned at an
        # end of its feasible interval). The intrusion c(t) swings between 5 and 25 mm once a
        # second (Fig. 7's run peaks at 26 mm).
        rng = np.random.default_rng(SEED)
        zone = params.d_st + params.d_r
        seen = {"p": None}

        def inputs(k, state):
            if k % CAMERA_EVERY == 0:
                t = k * DT
                c = 0.015 + 0.010 * math.sin(2.0 * math.pi * t)
                side = -1.0 if int(t) % 2 == 0 else 1.0
                p_elbow = elbow_position(PA10, state.q_command)
                seen["p"] = p_elbow + np.array([0.0, side * (zone - c), 0.0]) + rng.normal(0.0, HAND_NOISE_M, 3)
            return RobotModuleInputs(X_task, PSI_NOMINAL, seen["p"], True)

        return inputs

    if name == "flange_on_line":
        rpy = TASK_RPY
        waypoints = [Waypoint(0.0, LINE_FROM, rpy), Waypoint(0.5, LINE_FROM, rpy), Waypoint(4.5, LINE_TO, rpy),
                     Waypoint(5.5, LINE_TO, rpy), Waypoint(9.5, LINE_FROM, rpy)]
        trajectory = PoseTrajectory(waypoints)
        poses = [trajectory.pose(max(0, k - WARMUP) * DT) for k in range(WARMUP + CYCLES)]
        return lambda k, state: RobotModuleInputs(poses[k], PSI_NOMINAL, nothing, False)

    raise ValueError(name)


def start_state(name: str) -> RobotModuleState:
    X = Waypoint(0.0, LINE_FROM, TASK_RPY).pose() if name == "flange_on_line" else task_pose()
    q = solve_ik(PA10, X, PSI_NOMINAL, CONFIG)
    return RobotModuleState.at_rest(PA10, q)


def split_step(arm, config, state, inputs, params, dt, timings):
    """robot_module_step's two halves, each timed into timings (controller, ik)."""
    start = time.perf_counter()
    tick = controller_tick(arm, config, state.arm_angle, state.interval_cache, inputs, params, dt,
                           state.ik_status == IkStatus.OK)
    middle = time.perf_counter()
    ik = ik_step(arm, config, inputs.X_WE, tick.result.psi_command_rad, state.q_command)
    end = time.perf_counter()
    timings.append((middle - start, end - middle))
    law = tick.result
    next_state = RobotModuleState(law.state, tick.interval_cache, ik.q_command, ik.status)
    return RobotModuleResult(next_state, law.psi_command_rad, law.intrusion_m, law.clamped, ik.status)


def drive(name: str, params: AvoidanceParams, split: bool = False, step=robot_module_step) -> dict:
    """WARMUP + CYCLES ticks of situation `name`; per timed tick the seconds of the call (or of
    each half), C_f, whether ψ was clamped, whether the interval was recomputed, the IK status."""
    inputs_of = situation_inputs(name, params)
    state = start_state(name)
    seconds, halves, log = [], [], []
    for k in range(WARMUP + CYCLES):
        inputs = inputs_of(k, state)
        if split:
            result = split_step(PA10, CONFIG, state, inputs, params, DT, halves)
        else:
            start = time.perf_counter()
            result = step(PA10, CONFIG, state, inputs, params, DT)
            seconds.append(time.perf_counter() - start)
        recomputed = result.state.interval_cache is not state.interval_cache
        log.append((result.intrusion_m, result.clamped, recomputed, int(result.ik_status), result.psi_command_rad))
        state = result.state
    log = log[WARMUP:]
    return {
        "seconds": np.array(seconds[WARMUP:]),
        "halves": np.array(halves[WARMUP:]),
        "intrusion": np.array([x[0] for x in log]),
        "clamped": np.array([x[1] for x in log]),
        "recomputed": np.array([x[2] for x in log]),
        "ik_status": np.array([x[3] for x in log]),
        "psi": np.array([x[4] for x in log]),
    }


SITUATIONS = [
    ("nothing_near", "(a) nothing near (no obstacle seen)"),
    ("obstacle_in_zone", "(b) hand in the safety zone by the elbow"),
    ("flange_on_line", "(c) flange along a 40 cm line"),
]


def reaction_time(params: AvoidanceParams) -> dict:
    results = {}
    for name, label in SITUATIONS:
        whole = drive(name, params)
        parts = drive(name, params, split=True)
        if not np.array_equal(whole["psi"], parts["psi"]):
            raise RuntimeError(f"{name}: the split run diverged from robot_module_step's")
        intrusion = whole["intrusion"]
        recomputed = whole["recomputed"]
        entry = {
            "label": label,
            "cycles": int(len(whole["seconds"])),
            "robot_module_step": stats_us(whole["seconds"]),
            "controller_tick": stats_us(parts["halves"][:, 0]),
            "ik_step": stats_us(parts["halves"][:, 1]),
            "in_zone_fraction": float(np.mean(intrusion > 0.0)),
            "intrusion_max_m": float(np.nanmax(intrusion)) if np.isfinite(intrusion).any() else None,
            "clamped_fraction": float(np.mean(whole["clamped"])),
            "interval_recomputed_fraction": float(np.mean(recomputed)),
            "ik_held_fraction": float(np.mean(whole["ik_status"] != 0)),
            "psi_range_rad": [float(whole["psi"].min()), float(whole["psi"].max())],
        }
        if recomputed.any() and not recomputed.all():
            entry["robot_module_step_recomputing"] = stats_us(whole["seconds"][recomputed])
            entry["robot_module_step_cached"] = stats_us(whole["seconds"][~recomputed])
        results[name] = entry
    X = task_pose()
    feasible = []
    for _ in range(2000):
        start = time.perf_counter()
        feasible_arm_angles(PA10, X, CONFIG)
        feasible.append(time.perf_counter() - start)
    results["feasible_arm_angles"] = stats_us(feasible)
    results["paper_us"] = PAPER_US
    return results


def profile_robot_module(params: AvoidanceParams, situation: str = "obstacle_in_zone") -> list[dict]:
    """cProfile of robot_module_step over situation `situation`: the top functions by own time."""
    profiler = cProfile.Profile()
    drive(situation, params, step=lambda *args: profiler.runcall(robot_module_step, *args))
    return top_costs(profiler, root="robot_module_step")


def top_costs(profiler, root: str | None = None, n: int = PROFILE_TOP) -> list[dict]:
    """The n functions with the most own time (tottime), with their share of the total (of
    `root`'s cumulative time when given, else of the profile's total) and cumulative time."""
    stats = pstats.Stats(profiler, stream=io.StringIO())
    entries = stats.stats  # (file, line, name) -> (cc, nc, tottime, cumtime, callers)
    total = stats.total_tt
    if root is not None:
        total = max((v[3] for k, v in entries.items() if k[2] == root), default=total)
    rows = []
    for (file, line, function), (_, calls, own, cumulative, _) in entries.items():
        if file == __file__:
            continue  # the bench's own driver
        rows.append({
            "function": f"{Path(file).name}:{line}({function})" if file != "~" else function,
            "calls": int(calls),
            "own_s": float(own),
            "own_share": float(own / total),
            "cumulative_s": float(cumulative),
            "cumulative_share": float(cumulative / total),
        })
    rows.sort(key=lambda r: r["own_s"], reverse=True)
    return rows[:n]


# --- 2. the whole simulation --------------------------------------------------------------------

def child_simulate(scenario_name: str, replay: bool, camera_worker: bool, out_dir: str) -> None:
    """In the subprocess: one simulate run; prints its metrics as JSON (peak memory: this
    process's plus its camera worker's; not RUSAGE_CHILDREN, which also counts, at the fork,
    the parent's pages in the short-lived `dot` child)."""
    from drake_srs.scenario import load_scenario
    from drake_srs.simulation import simulate

    start = time.perf_counter()
    figures = simulate(load_scenario(scenario_name), out_dir, replay=replay, progress=None,
                       camera_worker=camera_worker)
    figures["process_peak_memory_mb"] = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
                                         + figures["camera_worker_peak_memory_mb"])
    figures["run_s"] = time.perf_counter() - start
    print(RESULT_MARK + json.dumps(figures))


COMPONENTS = {
    "CameraModule": "camera module (here: collecting the worker's frames)",
    "Sr4000Emulator": "camera module", "JumpEdgeFilter": "camera module", "CubeWorldBuilder": "camera module",
    "SelfFilter": "camera module", "ObstacleExtractor": "camera module", "render": "camera module",
    "TrajectoryGenerator": "robot module", "ArmAngleController": "robot module", "AnalyticIk": "robot module",
    "ObstacleMotion": "obstacle motion",
}
RENDER = "render (RgbdSensor depth, VTK)"


def instrument_systems() -> dict:
    """Wraps the callbacks (_calc_*, _update, _take_frame, _tick) of drake_srs.systems' LeafSystems
    with wall-clock timers, before any is built: {label: [calls, exclusive seconds]}. Time in
    a callback nested in another (a port pulled inside an event) counts for the inner one only;
    the ideal depth image is pulled (rendered) ahead of Sr4000Emulator's error model, so the
    render is timed apart. The timers cost about a microsecond a call."""
    from pydrake.systems.framework import LeafSystem

    from drake_srs.systems import camera, robot, world

    table: dict = {}
    stack = [0.0]  # per open callback: the seconds spent in nested timed callbacks

    def timed(label, call):
        entry = table.setdefault(label, [0, 0.0])
        stack.append(0.0)
        start = time.perf_counter()
        try:
            return call()
        finally:
            elapsed = time.perf_counter() - start
            nested = stack.pop()
            entry[0] += 1
            entry[1] += elapsed - nested
            stack[-1] += elapsed

    def wrap(cls, name, function):
        label = f"{cls.__name__}.{name}"
        if cls.__name__ == "Sr4000Emulator" and name == "_calc_measurement":
            def wrapper(self, context, *args):
                timed(RENDER, lambda: self._ideal_port.Eval(context))
                return timed(label, lambda: function(self, context, *args))
        else:
            def wrapper(self, *args):
                return timed(label, lambda: function(self, *args))
        wrapper.__name__ = name
        return wrapper

    for module in (camera, robot, world):
        for cls in vars(module).values():
            if isinstance(cls, type) and issubclass(cls, LeafSystem) and cls.__module__ == module.__name__:
                for name, function in list(vars(cls).items()):
                    if callable(function) and name.startswith(("_calc_", "_update", "_take_frame", "_tick")):
                        setattr(cls, name, wrap(cls, name, function))
    return table


def plant_alone(scenario_name: str = "fig7_from_right") -> dict:
    """The floor under the C++ part of the loop: the scenario's MultibodyPlant alone (PA-10 and
    room, discrete at T_r, gravity off for the arm, the joint servo of drake_srs.diagram) with its
    SceneGraph and a constant desired state (the arm held at its start), advanced over the
    scenario's duration in simulate()'s 50 ms steps."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from drake_srs.diagram import add_servoed_world, initial_configuration
    from drake_srs.scenario import load_scenario

    scenario = load_scenario(scenario_name)
    q_initial = initial_configuration(scenario)
    builder = DiagramBuilder()
    _, servo = add_servoed_world(builder, scenario, q_initial)
    source = builder.AddSystem(ConstantVectorSource(np.concatenate([q_initial, np.zeros(7)])))
    builder.Connect(source.get_output_port(), servo.GetInputPort("desired_state"))
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    steps = max(1, int(round(scenario.duration_s / 0.05)))
    start = time.perf_counter()
    for k in range(1, steps + 1):
        simulator.AdvanceTo(scenario.duration_s * k / steps)
    loop_s = time.perf_counter() - start
    return {"scenario": scenario_name, "duration_s": scenario.duration_s, "loop_s": loop_s,
            "realtime_factor": scenario.duration_s / loop_s,
            "us_per_step": 1e6 * loop_s / round(scenario.duration_s / scenario.rates.robot_period_s)}


def child_loop(scenario_name: str, mode: str) -> None:
    """In the subprocess: the simulation loop of simulate() alone (replay off: build, then
    AdvanceTo in the same 50 ms steps), with mode "breakdown" (wall time per system callback)
    or "profile" (cProfile); prints the result as JSON."""
    from pydrake.systems.analysis import Simulator

    from drake_srs.diagram import build_diagram
    from drake_srs.scenario import load_scenario

    table = instrument_systems() if mode == "breakdown" else None
    scenario = load_scenario(scenario_name)
    built = build_diagram(scenario)
    simulator = Simulator(built.diagram)
    simulator.Initialize()
    profiler = cProfile.Profile() if mode == "profile" else None
    steps = max(1, int(round(scenario.duration_s / 0.05)))
    start = time.perf_counter()
    if profiler is not None:
        profiler.enable()
    for k in range(1, steps + 1):
        simulator.AdvanceTo(scenario.duration_s * k / steps)
    if profiler is not None:
        profiler.disable()
    loop_s = time.perf_counter() - start
    built.camera_frames.close()
    result = {"scenario": scenario_name, "duration_s": scenario.duration_s, "loop_s": loop_s}
    if table is not None:
        result["callbacks"] = {label: {"calls": calls, "seconds": seconds} for label, (calls, seconds) in table.items()}
    if profiler is not None:
        result["top_own"] = top_costs(profiler)
        result["top_cumulative"] = sorted(
            top_costs(profiler, n=10_000), key=lambda r: r["cumulative_s"], reverse=True)[:40]
    print(RESULT_MARK + json.dumps(result))


def run_child(scenario_name: str, replay: bool, loop_mode: str | None = None, camera_worker: bool = True) -> dict:
    """One child process: simulate() (loop_mode None) or child_loop(loop_mode); its JSON."""
    with tempfile.TemporaryDirectory(prefix="drake_srs_bench_robot_") as out_dir:
        command = [sys.executable, str(Path(__file__).resolve()), "--child", scenario_name,
                   "--replay" if replay else "--no-replay", "--child-out", out_dir]
        if not camera_worker:
            command.append("--camera-in-process")
        if loop_mode is not None:
            command += ["--child-loop", loop_mode]
        start = time.perf_counter()
        done = subprocess.run(command, capture_output=True, text=True, timeout=SIMULATION_TIMEOUT_S,
                              env={**os.environ, "PYTHONPATH": os.pathsep.join(
                                  filter(None, [str(Path(__file__).resolve().parent), os.environ.get("PYTHONPATH")]))})
        process_s = time.perf_counter() - start
        replay_bytes = sum(f.stat().st_size for f in Path(out_dir).glob("replay.html"))
    lines = [line for line in done.stdout.splitlines() if line.startswith(RESULT_MARK)]
    if done.returncode != 0 or not lines:
        raise RuntimeError(f"simulate {scenario_name} (replay {replay}) failed ({done.returncode}):\n"
                           f"{done.stderr[-3000:]}")
    figures = json.loads(lines[-1][len(RESULT_MARK):])
    figures["process_s"] = process_s
    if loop_mode is None:
        figures["replay_html_mb"] = replay_bytes / 1e6 if replay else None
    return figures


SIMULATION_KEYS = ("scenario", "duration_s", "realtime_factor", "wall_time_s", "peak_memory_mb",
                   "process_peak_memory_mb", "camera_cycle_ms", "robot_cycle_us", "rates", "collision",
                   "min_clearance_m", "ee_position_error_max_m", "ee_orientation_error_max_rad")


def whole_simulation(rounds: int = ROUNDS) -> list[dict]:
    runs = []
    for round_index in range(rounds):
        for scenario_name, replay, camera_worker in SIMULATIONS:
            figures = run_child(scenario_name, replay, camera_worker=camera_worker)
            entry = {key: figures[key] for key in SIMULATION_KEYS}
            entry.update(replay=replay, camera_worker=camera_worker, process_s=figures["process_s"],
                         run_s=figures["run_s"], replay_html_mb=figures["replay_html_mb"], round=round_index)
            runs.append(entry)
            print(f"  round {round_index + 1}: {scenario_name}, replay {'on' if replay else 'off'}, camera "
                  f"{camera_label(entry)}: realtime factor {entry['realtime_factor']:.2f}, {entry['process_s']:.1f} s",
                  flush=True)
    return runs


# --- 3. tables, targets, profiles --------------------------------------------------------------

def camera_label(run: dict) -> str:
    return "worker" if run["camera_worker"] else "in process"


def targets(reaction: dict, runs: list[dict]) -> dict:
    """The issue's targets. The realtime factor is judged on the worst run of the paper's
    scenarios (PAPER_SCENARIOS) at the default rates in the default configuration (the camera
    frames in the worker); the line, a heavier task, and the in-process run are reported beside."""
    default = [r for r in runs if r["rates"]["camera_period_s"] == 0.02 and r["rates"]["robot_period_s"] == 0.001
               and r["camera_worker"]]
    medians = {name: reaction[name]["robot_module_step"]["median_us"] for name, _ in SITUATIONS}
    worst_median = max(medians.values())
    realtime = min(r["realtime_factor"] for r in default if r["scenario"] in PAPER_SCENARIOS)
    others = [r["realtime_factor"] for r in default if r["scenario"] not in PAPER_SCENARIOS]
    memory = max(r["process_peak_memory_mb"] for r in runs)
    return {
        "reaction_median_us": {"target": f"<= {TARGET_REACTION_US}", "value": worst_median,
                               "per_situation": medians, "met": worst_median <= TARGET_REACTION_US},
        "realtime_factor_default_rates": {"target": f">= {TARGET_REALTIME}", "value": realtime,
                                          "other_scenarios_worst": min(others) if others else None,
                                          "per_run": [{key: r[key] for key in ("scenario", "replay", "camera_worker",
                                                                              "round", "realtime_factor")}
                                                      for r in runs],
                                          "met": realtime >= TARGET_REALTIME},
        "peak_memory_mb": {"target": f"<= {TARGET_MEMORY_MB}", "value": memory, "met": memory <= TARGET_MEMORY_MB},
    }


def print_reaction(reaction: dict) -> None:
    rows = []
    for name, _ in SITUATIONS:
        r = reaction[name]
        rows.append((r["label"], f"{r['robot_module_step']['median_us']:.1f}", f"{r['robot_module_step']['p99_us']:.1f}",
                     f"{r['controller_tick']['median_us']:.1f}", f"{r['controller_tick']['p99_us']:.1f}",
                     f"{r['ik_step']['median_us']:.1f}", f"{r['ik_step']['p99_us']:.1f}"))
    rows.append(("paper: C++ on a 2.4 GHz Athlon", f"{PAPER_US:.0f}", "", "", "", "", ""))
    print_table(f"Robot-module reaction, one cycle as a function call ({CYCLES} cycles each, one core)", rows,
                ("situation", "step median µs", "step p99 µs", "controller median", "controller p99",
                 "IK median", "IK p99"))
    rows = []
    for name, _ in SITUATIONS:
        r = reaction[name]
        rows.append((r["label"], f"{100 * r['in_zone_fraction']:.1f} %",
                     "" if r["intrusion_max_m"] is None else f"{1e3 * r['intrusion_max_m']:.1f}",
                     f"{100 * r['clamped_fraction']:.1f} %", f"{100 * r['interval_recomputed_fraction']:.2f} %",
                     f"{100 * r['ik_held_fraction']:.1f} %",
                     f"[{r['psi_range_rad'][0]:.2f}, {r['psi_range_rad'][1]:.2f}]"))
    print_table("What the cycles did", rows,
                ("situation", "in zone", "max C_f mm", "ψ clamped", "interval recomputed", "IK held", "ψ range rad"))
    line = reaction["flange_on_line"]
    if "robot_module_step_recomputing" in line:
        print_table("(c) split by whether the feasible interval was recomputed", [
            ("recomputed", f"{line['robot_module_step_recomputing']['median_us']:.1f}",
             f"{line['robot_module_step_recomputing']['p99_us']:.1f}"),
            ("cached", f"{line['robot_module_step_cached']['median_us']:.1f}",
             f"{line['robot_module_step_cached']['p99_us']:.1f}"),
            ("feasible_arm_angles alone (task pose)", f"{reaction['feasible_arm_angles']['median_us']:.1f}",
             f"{reaction['feasible_arm_angles']['p99_us']:.1f}"),
        ], ("tick", "median µs", "p99 µs"))


def print_simulation(runs: list[dict]) -> None:
    rows = []
    for scenario_name, replay, camera_worker in SIMULATIONS:
        same = [r for r in runs if (r["scenario"], r["replay"], r["camera_worker"]) == (scenario_name, replay, camera_worker)]
        r, realtime = same[0], sorted(run["realtime_factor"] for run in same)
        rows.append((r["scenario"], f"{1e3 * r['rates']['camera_period_s']:.0f} ms", "on" if r["replay"] else "off",
                     camera_label(r), f"{r['duration_s']:.0f}",
                     f"{realtime[0]:.2f} / {np.median(realtime):.2f} / {realtime[-1]:.2f}",
                     f"{max(run['process_peak_memory_mb'] for run in same):.0f}",
                     f"{np.median([run['camera_cycle_ms']['median'] for run in same]):.1f}",
                     f"{np.median([run['robot_cycle_us']['median'] for run in same]):.0f}"))
    print_table(f"The whole simulation (T_r = 1 ms, rendering included), one subprocess per run, {len(runs) // len(SIMULATIONS)} rounds",
                rows, ("scenario", "T_c", "replay", "camera", "sim s", "realtime worst / median / best", "peak MB",
                       "camera ms (median)", "robot µs (median)"))


def print_targets(met: dict) -> None:
    rows = [
        ("robot-module reaction median (worst situation)", met["reaction_median_us"]["target"] + " µs",
         f"{met['reaction_median_us']['value']:.1f} µs", "met" if met["reaction_median_us"]["met"] else "NOT met"),
        ("realtime_factor at default rates (worst run, Figs 7 and 8)", met["realtime_factor_default_rates"]["target"],
         f"{met['realtime_factor_default_rates']['value']:.2f}",
         "met" if met["realtime_factor_default_rates"]["met"] else "NOT met"),
        ("  beside it: the line (worst run; not the target's)", "",
         f"{met['realtime_factor_default_rates']['other_scenarios_worst']:.2f}", ""),
        ("peak memory (worst run)", met["peak_memory_mb"]["target"] + " MB", f"{met['peak_memory_mb']['value']:.0f} MB",
         "met" if met["peak_memory_mb"]["met"] else "NOT met"),
    ]
    print_table("Targets (issue 4)", rows, ("target", "wanted", "measured", ""))


def breakdown_rows(breakdown: dict) -> tuple[list[dict], list[dict]]:
    """Per callback and per component: calls, seconds, share of the loop, µs per call; the
    rest of the loop (the plant's step, SceneGraph, Drake's framework: C++) last."""
    loop_s = breakdown["loop_s"]
    rows, components = [], {}
    for label, entry in breakdown["callbacks"].items():
        component = COMPONENTS.get(label.split(".")[0] if label != RENDER else "render", "other")
        components[component] = components.get(component, 0.0) + entry["seconds"]
        rows.append({"component": component, "callback": label, "calls": entry["calls"], "seconds": entry["seconds"],
                     "share": entry["seconds"] / loop_s, "us_per_call": 1e6 * entry["seconds"] / max(1, entry["calls"])})
    rows.sort(key=lambda r: r["seconds"], reverse=True)
    totals = [{"component": name, "seconds": seconds, "share": seconds / loop_s}
              for name, seconds in sorted(components.items(), key=lambda kv: kv[1], reverse=True)]
    rest = loop_s - sum(components.values())
    totals.append({"component": "the rest: plant step, SceneGraph, framework (C++) and port glue",
                   "seconds": rest, "share": rest / loop_s})
    return rows, totals


def print_breakdown(breakdown: dict) -> None:
    rows, totals = breakdown_rows(breakdown)
    print_table(f"Where the loop's {breakdown['loop_s']:.1f} s go ({breakdown['scenario']}, replay off, "
                f"{breakdown['duration_s']:.0f} s simulated), wall time per system", [
                    (t["component"], f"{t['seconds']:.2f}", f"{100 * t['share']:.1f} %") for t in totals],
                ("component", "s", "share of loop"))
    print_table("... per callback (exclusive of nested callbacks)", [
        (r["callback"], r["calls"], f"{r['seconds']:.2f}", f"{100 * r['share']:.1f} %", f"{r['us_per_call']:.0f}")
        for r in rows if r["share"] >= 0.002], ("callback", "calls", "s", "share of loop", "µs per call"))


def print_profile(title: str, rows: list[dict], share_of: str) -> None:
    print_table(title, [(r["function"], r["calls"], f"{100 * r['own_share']:.1f} %", f"{100 * r['cumulative_share']:.1f} %")
                        for r in rows], ("function", "calls", f"own / {share_of}", "cumulative"))


def run(out_dir: str, profile: bool | None = None) -> dict:
    """profile: True always, False never, None (the default) where a target is not met."""
    params = AvoidanceParams()
    start = time.perf_counter()
    load_before = os.getloadavg()
    if load_before[0] > 0.5:
        print(f"note: the machine is busy (load average {load_before[0]:.2f} on {os.cpu_count()} cores): "
              "the timings below are upper bounds")
    with one_core():
        reaction = reaction_time(params)
    print_reaction(reaction)
    print("\nsimulating (one subprocess per run) ...", flush=True)
    runs = whole_simulation()
    print_simulation(runs)
    met = targets(reaction, runs)
    print_targets(met)
    results = {"reaction": reaction, "simulation": runs, "targets": met,
               "settings": {"cycles": CYCLES, "warmup": WARMUP, "dt_s": DT, "camera_every_ticks": CAMERA_EVERY,
                            "task_position_m": TASK_POSITION, "task_rpy_rad": TASK_RPY, "config": list(CONFIG),
                            "psi_nominal_rad": PSI_NOMINAL, "line_m": [LINE_FROM, LINE_TO],
                            "hand_noise_m": HAND_NOISE_M}}
    forced = profile is True
    if profile is None:
        profile = not all(t["met"] for t in met.values())
    if profile:
        profiles = {}
        if forced or not met["reaction_median_us"]["met"]:
            profiles["robot_module_step"] = {}
            for situation, label in SITUATIONS[1:]:
                with one_core():
                    profiles["robot_module_step"][situation] = profile_robot_module(params, situation)
                print_profile(f"cProfile: robot_module_step, {label}, top own time",
                              profiles["robot_module_step"][situation], "robot_module_step")
        print("\nprofiling the simulation loop (fig7_from_right, replay off), two subprocesses ...", flush=True)
        breakdown = run_child("fig7_from_right", False, loop_mode="breakdown")
        rows, totals = breakdown_rows(breakdown)
        profiles["simulation_breakdown"] = {"loop_s": breakdown["loop_s"], "realtime_factor":
                                            breakdown["duration_s"] / breakdown["loop_s"],
                                            "components": totals, "callbacks": rows}
        print_breakdown(breakdown)
        floor = plant_alone("fig7_from_right")
        profiles["plant_alone"] = floor
        print(f"\nthe plant alone (PA-10 + room, SceneGraph, PD, T_r = 1 ms, nothing else): "
              f"{floor['loop_s']:.2f} s for {floor['duration_s']:.0f} s simulated ({floor['us_per_step']:.0f} µs a "
              f"step, realtime factor {floor['realtime_factor']:.1f})")
        profiled = run_child("fig7_from_right", False, loop_mode="profile")
        profiles["simulation_cprofile"] = {"loop_s_under_profiler": profiled["loop_s"],
                                           "top_own": profiled["top_own"], "top_cumulative": profiled["top_cumulative"]}
        print_profile("cProfile: the simulation loop (fig7_from_right, replay off), top own time",
                      profiled["top_own"], "loop")
        print_profile("cProfile: the simulation loop, top cumulative time", profiled["top_cumulative"][:20], "loop")
        results["profile"] = profiles
    results["bench_s"] = time.perf_counter() - start
    results["load_average"] = {"before": list(load_before), "after": list(os.getloadavg()), "cpus": os.cpu_count()}
    print(f"\nbench/robot.py took {results['bench_s']:.0f} s")
    write_json(out_dir, "robot", results)
    return results


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="bench/results", help="folder for robot.json")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--profile", dest="profile", action="store_true", default=None,
                       help="profile even where every target is met")
    group.add_argument("--no-profile", dest="profile", action="store_false", help="never profile")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--replay", dest="replay", action="store_true", default=False, help=argparse.SUPPRESS)
    parser.add_argument("--no-replay", dest="replay", action="store_false", help=argparse.SUPPRESS)
    parser.add_argument("--child-out", help=argparse.SUPPRESS)
    parser.add_argument("--camera-in-process", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--child-loop", choices=("breakdown", "profile"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child and args.child_loop:
        child_loop(args.child, args.child_loop)
        return
    if args.child:
        child_simulate(args.child, args.replay, not args.camera_in_process, args.child_out)
        return
    run(args.out, args.profile)


if __name__ == "__main__":
    main()
