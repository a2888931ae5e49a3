"""Benchmark of the robot module's reaction time: one cycle (the arm-angle controller and the IK)
timed as a function call, drake_srs.control.robot_module_step, on the PA-10 at the
fig7_from_right task pose (flange at [0.6, 0, 0.3], rpy [0, π, 0], ψ_nominal 0, config (1, 1, 1))
in three situations, each result's state fed into the next call as the LeafSystems do: (a)
nothing near (no obstacle seen), (b) a hand inside the safety zone beside the elbow (the
controller active), (c) the flange moving along a line (the feasible interval recomputed now and
then). The same input sequences are run again timing its two halves, controller_tick and
ik_step. Pinned to one core, beside the paper's 60 µs (C++ on a 2.4 GHz Athlon). Where the
target is not met (or with --profile): cProfile of robot_module_step in (b) and (c).

    python bench/robot_module.py [--out bench/results] [--quick] [--profile | --no-profile]
"""

from __future__ import annotations

import cProfile
import math
import time

import numpy as np

import harness
from drake_srs.control import (
    AvoidanceParams,
    IkStatus,
    PoseTrajectory,
    RobotModuleInputs,
    RobotModuleResult,
    RobotModuleState,
    Waypoint,
    controller_tick,
    ik_step,
    robot_module_step,
)
from drake_srs.kinematics import PA10, Config, elbow_position, feasible_arm_angles, solve_ik

NAME = "robot_module"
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
TARGET_REACTION_US = 60.0
FEASIBLE_CALLS = 2000

SITUATIONS = [
    ("nothing_near", "(a) nothing near (no obstacle seen)"),
    ("obstacle_in_zone", "(b) hand in the safety zone by the elbow"),
    ("flange_on_line", "(c) flange along a 40 cm line"),
]


def task_pose() -> np.ndarray:
    return Waypoint(0.0, TASK_POSITION, TASK_RPY).pose()


def situation_inputs(name: str, params: AvoidanceParams, cycles: int):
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
        poses = [trajectory.pose(max(0, k - WARMUP) * DT) for k in range(WARMUP + cycles)]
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


def drive(name: str, params: AvoidanceParams, cycles: int, split: bool = False, step=robot_module_step) -> dict:
    """WARMUP + cycles ticks of situation `name`; per timed tick the seconds of the call (or of
    each half), C_f, whether ψ was clamped, whether the interval was recomputed, the IK status."""
    inputs_of = situation_inputs(name, params, cycles)
    state = start_state(name)
    seconds, halves, log = [], [], []
    for k in range(WARMUP + cycles):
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


def reaction_time(params: AvoidanceParams, cycles: int) -> dict:
    results = {}
    for name, label in SITUATIONS:
        whole = drive(name, params, cycles)
        parts = drive(name, params, cycles, split=True)
        if not np.array_equal(whole["psi"], parts["psi"]):
            raise RuntimeError(f"{name}: the split run diverged from robot_module_step's")
        intrusion = whole["intrusion"]
        recomputed = whole["recomputed"]
        entry = {
            "label": label,
            "cycles": int(len(whole["seconds"])),
            "robot_module_step": harness.stats_us(whole["seconds"]),
            "controller_tick": harness.stats_us(parts["halves"][:, 0]),
            "ik_step": harness.stats_us(parts["halves"][:, 1]),
            "in_zone_fraction": float(np.mean(intrusion > 0.0)),
            "intrusion_max_m": float(np.nanmax(intrusion)) if np.isfinite(intrusion).any() else None,
            "clamped_fraction": float(np.mean(whole["clamped"])),
            "interval_recomputed_fraction": float(np.mean(recomputed)),
            "ik_held_fraction": float(np.mean(whole["ik_status"] != 0)),
            "psi_range_rad": [float(whole["psi"].min()), float(whole["psi"].max())],
        }
        if recomputed.any() and not recomputed.all():
            entry["robot_module_step_recomputing"] = harness.stats_us(whole["seconds"][recomputed])
            entry["robot_module_step_cached"] = harness.stats_us(whole["seconds"][~recomputed])
        results[name] = entry
    X = task_pose()
    results["feasible_arm_angles"] = harness.stats_us(
        harness.time_calls(lambda: feasible_arm_angles(PA10, X, CONFIG), [()] * harness.reps(FEASIBLE_CALLS)))
    results["paper_us"] = PAPER_US
    return results


def profile_robot_module(params: AvoidanceParams, situation: str, cycles: int) -> list[dict]:
    """cProfile of robot_module_step over situation `situation`: the top functions by own time."""
    profiler = cProfile.Profile()
    drive(situation, params, cycles, step=lambda *args: profiler.runcall(robot_module_step, *args))
    return harness.top_costs(profiler, root="robot_module_step")


def print_reaction(reaction: dict) -> None:
    rows = []
    for name, _ in SITUATIONS:
        r = reaction[name]
        rows.append((r["label"], *(f"{r[part][stat]:.1f}" for part in ("robot_module_step", "controller_tick", "ik_step")
                                   for stat in ("median_us", "p99_us"))))
    rows.append(("paper: C++ on a 2.4 GHz Athlon", f"{PAPER_US:.0f}", "", "", "", "", ""))
    cycles = reaction[SITUATIONS[0][0]]["cycles"]
    harness.print_table(f"Robot-module reaction, one cycle as a function call ({cycles} cycles each, one core)", rows,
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
    harness.print_table("What the cycles did", rows, ("situation", "in zone", "max C_f mm", "ψ clamped",
                                                      "interval recomputed", "IK held", "ψ range rad"))
    line = reaction["flange_on_line"]
    if "robot_module_step_recomputing" in line:
        harness.print_table("(c) split by whether the feasible interval was recomputed", [
            (label, f"{stats['median_us']:.1f}", f"{stats['p99_us']:.1f}") for label, stats in (
                ("recomputed", line["robot_module_step_recomputing"]), ("cached", line["robot_module_step_cached"]),
                ("feasible_arm_angles alone (task pose)", reaction["feasible_arm_angles"]))
        ], ("tick", "median µs", "p99 µs"))


def run(out_dir: str, profile: bool | None = None) -> dict:
    """profile: True always, False never, None (the default) where the target is not met."""
    bench = harness.BenchRun(NAME)
    params, cycles = AvoidanceParams(), harness.reps(CYCLES)
    with harness.one_core() as cpu:
        reaction = reaction_time(params, cycles)
    print_reaction(reaction)
    medians = {name: reaction[name]["robot_module_step"]["median_us"] for name, _ in SITUATIONS}
    targets = {"reaction_median_us": harness.target(max(medians.values()), "<=", TARGET_REACTION_US,
                                                    per_situation=medians)}
    harness.print_targets(targets, "Target: robot-module reaction median (worst situation), µs")
    results = {"cpu": cpu, "reaction": reaction, "targets": targets,
               "settings": {"cycles": cycles, "warmup": WARMUP, "dt_s": DT, "camera_every_ticks": CAMERA_EVERY,
                            "task_position_m": TASK_POSITION, "task_rpy_rad": TASK_RPY, "config": list(CONFIG),
                            "psi_nominal_rad": PSI_NOMINAL, "line_m": [LINE_FROM, LINE_TO],
                            "hand_noise_m": HAND_NOISE_M}}
    if profile or (profile is None and not targets["reaction_median_us"]["met"]):
        results["profile"] = {"robot_module_step": {}}
        for situation, label in SITUATIONS[1:]:
            with harness.one_core():
                rows = profile_robot_module(params, situation, cycles)
            results["profile"]["robot_module_step"][situation] = rows
            harness.print_profile(f"cProfile: robot_module_step, {label}, top own time", rows, "robot_module_step")
    return bench.finish(out_dir, results)


def main(argv=None):
    def add_arguments(parser):
        group = parser.add_mutually_exclusive_group()
        group.add_argument("--profile", dest="profile", action="store_true", default=None,
                           help="profile even where the target is met")
        group.add_argument("--no-profile", dest="profile", action="store_false", help="never profile")

    harness.main(run, __doc__, argv, add_arguments)


if __name__ == "__main__":
    main()
