"""Benchmark of the whole closed loop: drake_srs.simulation.simulate at the default rates (T_r =
1 ms, T_c = 20 ms, rendering included): fig7_from_right with the Meshcat recording (replay) off
and on, fig8_from_left and line_with_crossing_forearm with replay off, fig7_slow_camera (T_c =
100 ms) with replay off, all with the camera frames in the worker process (the default), and
fig7_from_right with them in the simulation's process, side by side; each in its own child
process so that its peak memory (VmHWM, its own plus its camera worker's) is its own; ROUNDS
rounds, interleaved. The realtime target is judged on the worst run of Figs 7 and 8 at default
rates; the line is reported beside it. Quick mode: one round of fig7_from_right, 1 s simulated.

    python bench/simulation.py [--out bench/results] [--quick]
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

import harness

NAME = "simulation"
SIMULATIONS = [
    ("fig7_from_right", False, True),
    ("fig7_from_right", True, True),
    ("fig8_from_left", False, True),
    ("line_with_crossing_forearm", False, True),
    ("fig7_slow_camera", False, True),
    ("fig7_from_right", False, False),
]
"""(scenario, replay, camera worker) per child process."""
ROUNDS = 3
"""Each simulation is run this many times, the list interleaved (this machine's speed drifts
within minutes; the yardstick shows by how much): the table gives the worst, the median and the
best."""
QUICK_OVERRIDES = ["duration_s=1.0"]
SIMULATION_TIMEOUT_S = 300
PAPER_SCENARIOS = ("fig7_from_right", "fig8_from_left")
"""The scenarios the realtime target is judged on: the paper's experiments (Figs 7 and 8)."""
TARGET_REALTIME = 2.0
TARGET_MEMORY_MB = 1536.0
KEYS = ("scenario", "duration_s", "realtime_factor", "wall_time_s", "peak_memory_mb", "camera_cycle_ms",
        "robot_cycle_us", "rates", "collision", "min_clearance_m", "ee_position_error_max_m",
        "ee_orientation_error_max_rad")


def simulate_once(scenario: str, replay: bool, camera_worker: bool, overrides: list[str]) -> dict:
    """In the child process: one simulate() run into a temporary folder; its metrics (KEYS), its
    peak memory (this process's plus its camera worker's, each its own: drake_srs.process_memory),
    its seconds and the size of its replay.html."""
    from drake_srs.process_memory import peak_memory_mb
    from drake_srs.scenario import load_scenario
    from drake_srs.simulation import simulate

    with tempfile.TemporaryDirectory(prefix="drake_srs_bench_") as out_dir:
        start = time.perf_counter()
        figures = simulate(load_scenario(scenario, overrides), out_dir, replay=replay, progress=None,
                           camera="worker" if camera_worker else "in_process")
        run_s = time.perf_counter() - start
        replay_bytes = sum(f.stat().st_size for f in Path(out_dir).glob("replay.html"))
    return {**{key: figures[key] for key in KEYS}, "run_s": run_s,
            "process_peak_memory_mb": peak_memory_mb() + figures["camera_worker_peak_memory_mb"],
            "replay_html_mb": replay_bytes / 1e6 if replay else None}


def camera_label(run: dict) -> str:
    return "worker" if run["camera_worker"] else "in process"


def whole_simulation(cases, rounds: int, overrides: list[str]) -> list[dict]:
    def run_one(case):
        scenario, replay, camera_worker = case
        figures = harness.run_child(NAME, "simulate_once", SIMULATION_TIMEOUT_S, scenario=scenario, replay=replay,
                                    camera_worker=camera_worker, overrides=overrides)
        return {**figures, "replay": replay, "camera_worker": camera_worker}

    def describe(case, run):
        return (f"{run['scenario']}, replay {'on' if run['replay'] else 'off'}, camera {camera_label(run)}: "
                f"realtime factor {run['realtime_factor']:.2f}, {run['process_s']:.1f} s")

    return harness.interleaved(cases, rounds, run_one, describe)


def targets_of(runs: list[dict]) -> dict:
    """The realtime factor is judged on the worst run of the paper's scenarios (PAPER_SCENARIOS)
    at the default rates in the default configuration (the camera frames in the worker); the
    line, a heavier task, and the in-process run are reported beside."""
    default = [r for r in runs if r["rates"]["camera_period_s"] == 0.02 and r["rates"]["robot_period_s"] == 0.001
               and r["camera_worker"]]
    paper = [r["realtime_factor"] for r in default if r["scenario"] in PAPER_SCENARIOS]
    others = [r["realtime_factor"] for r in default if r["scenario"] not in PAPER_SCENARIOS]
    per_run = [{key: r[key] for key in ("scenario", "replay", "camera_worker", "round", "realtime_factor")}
               for r in runs]
    return {
        "realtime_factor_default_rates": harness.target(min(paper, default=None), ">=", TARGET_REALTIME,
                                                        other_scenarios_worst=min(others, default=None),
                                                        per_run=per_run),
        "peak_memory_mb": harness.target(max(r["process_peak_memory_mb"] for r in runs), "<=", TARGET_MEMORY_MB),
    }


def print_report(cases, runs: list[dict], targets: dict) -> None:
    rows = []
    for case in cases:
        same = [r for r in runs if (r["scenario"], r["replay"], r["camera_worker"]) == case]
        r, realtime = same[0], sorted(run["realtime_factor"] for run in same)
        rows.append((r["scenario"], f"{1e3 * r['rates']['camera_period_s']:.0f} ms", "on" if r["replay"] else "off",
                     camera_label(r), f"{r['duration_s']:.0f}",
                     f"{realtime[0]:.2f} / {np.median(realtime):.2f} / {realtime[-1]:.2f}",
                     f"{max(run['process_peak_memory_mb'] for run in same):.0f}",
                     f"{np.median([run['camera_cycle_ms']['median'] for run in same]):.1f}",
                     f"{np.median([run['robot_cycle_us']['median'] for run in same]):.0f}"))
    harness.print_table(f"The whole simulation (T_r = 1 ms, rendering included), one child process per run, "
                        f"{len(runs) // len(cases)} rounds",
                        rows, ("scenario", "T_c", "replay", "camera", "sim s", "realtime worst / median / best",
                               "peak MB", "camera ms (median)", "robot µs (median)"))
    realtime = targets["realtime_factor_default_rates"]
    harness.print_targets(targets, "Targets: realtime factor at default rates (worst run, Figs 7 and 8); peak "
                                   "memory (worst run, MB)")
    if realtime["other_scenarios_worst"] is not None:
        print(f"beside it, the other default-rate scenarios' worst run (not the target's): "
              f"{realtime['other_scenarios_worst']:.2f}")


def run(out_dir: str) -> dict:
    bench = harness.BenchRun(NAME)
    cases, rounds, overrides = SIMULATIONS, ROUNDS, []
    if harness.quick():
        cases, rounds, overrides = SIMULATIONS[:1], 1, QUICK_OVERRIDES
    print("\nsimulating (one child process per run) ...", flush=True)
    runs = whole_simulation(cases, rounds, overrides)
    targets = targets_of(runs)
    print_report(cases, runs, targets)
    return bench.finish(out_dir, {"simulation": runs, "targets": targets, "rounds": rounds, "overrides": overrides})


def main(argv=None):
    harness.main(run, __doc__, argv)


if __name__ == "__main__":
    main()
