"""Benchmark of the whole closed loop: drake_srs.simulation.simulate at the default rates (T_r =
1 ms, T_c = 20 ms, rendering included): fig7_from_right with the Meshcat recording (replay) off
and on, fig8_from_left and line_with_crossing_forearm with replay off, fig7_slow_camera (T_c =
100 ms) with replay off, all with the camera frames in the worker process (the default), and
fig7_from_right with them in the simulation's process, side by side; each in its own child
process so that its peak memory (VmHWM, its own plus its camera worker's) is its own; ROUNDS
rounds, interleaved. All with the default arm-angle law (whole_arm, issue 11); Figs 7 and 8
(replay off, camera worker) also with the paper's law (`controller.law=paper`), in the same
rounds, so that the two laws meet the same drift of this machine.

Per law, Figs 7 and 8: the realtime factor, the robot module's reaction per tick (the run's
robot_cycle_us: the controller's tick plus the IK, the time series' robot_cycle_s, median and
p99 in µs) and the minimum clearance; and the ratio whole_arm / paper of the realtime factor
(per round, the median of the rounds). Targets: the realtime factor (worst run of Figs 7 and 8
with the default law at default rates; the line is reported beside it), the ratio (issue 11:
no lower than with the paper's law, >= 1, on each figure), the reaction with the default law
(issue 11: median <= 60 µs, p99 <= 250 µs, the worst run of Figs 7 and 8), the peak memory.
Quick mode: one round of fig7_from_right with each law, 1 s simulated.

    python bench/simulation.py [--out bench/results] [--quick]
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

import harness

NAME = "simulation"
DEFAULT_LAW, PAPER_LAW = "whole_arm", "paper"
SIMULATIONS = [
    ("fig7_from_right", False, True, DEFAULT_LAW),
    ("fig7_from_right", False, True, PAPER_LAW),
    ("fig7_from_right", True, True, DEFAULT_LAW),
    ("fig8_from_left", False, True, DEFAULT_LAW),
    ("fig8_from_left", False, True, PAPER_LAW),
    ("line_with_crossing_forearm", False, True, DEFAULT_LAW),
    ("fig7_slow_camera", False, True, DEFAULT_LAW),
    ("fig7_from_right", False, False, DEFAULT_LAW),
]
"""(scenario, replay, camera worker, arm-angle law) per child process."""
QUICK_SIMULATIONS = SIMULATIONS[:2]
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
TARGET_REALTIME_RATIO = 1.0
"""Issue 11: the realtime factor of Figs 7 and 8 with the whole-arm law no lower than with the paper's."""
TARGET_REACTION_MEDIAN_US = 60.0
TARGET_REACTION_P99_US = 250.0
"""Issue 11: the robot module's reaction per tick (controller tick + IK) with the default law."""
KEYS = ("scenario", "duration_s", "realtime_factor", "wall_time_s", "peak_memory_mb", "camera_cycle_ms",
        "robot_cycle_us", "rates", "collision", "min_clearance_m", "ee_position_error_max_m",
        "ee_orientation_error_max_rad")


def simulate_once(scenario: str, replay: bool, camera_worker: bool, overrides: list[str],
                  law: str = DEFAULT_LAW) -> dict:
    """In the child process: one simulate() run into a temporary folder with arm-angle law `law`
    (the scenario's controller.law); its metrics (KEYS), its peak memory (this process's plus
    its camera worker's, each its own: drake_srs.process_memory), its seconds and the size of its
    replay.html."""
    from drake_srs.process_memory import peak_memory_mb
    from drake_srs.scenario import load_scenario
    from drake_srs.simulation import simulate

    with tempfile.TemporaryDirectory(prefix="drake_srs_bench_") as out_dir:
        start = time.perf_counter()
        figures = simulate(load_scenario(scenario, [*overrides, f"controller.law={law}"]), out_dir, replay=replay,
                           progress=None, camera="worker" if camera_worker else "in_process")
        run_s = time.perf_counter() - start
        replay_bytes = sum(f.stat().st_size for f in Path(out_dir).glob("replay.html"))
    return {**{key: figures[key] for key in KEYS}, "law": law, "run_s": run_s,
            "process_peak_memory_mb": peak_memory_mb() + figures["camera_worker_peak_memory_mb"],
            "replay_html_mb": replay_bytes / 1e6 if replay else None}


def camera_label(run: dict) -> str:
    return "worker" if run["camera_worker"] else "in process"


def whole_simulation(cases, rounds: int, overrides: list[str]) -> list[dict]:
    def run_one(case):
        scenario, replay, camera_worker, law = case
        figures = harness.run_child(NAME, "simulate_once", SIMULATION_TIMEOUT_S, scenario=scenario, replay=replay,
                                    camera_worker=camera_worker, overrides=overrides, law=law)
        return {**figures, "replay": replay, "camera_worker": camera_worker}

    def describe(case, run):
        return (f"{run['scenario']}, {run['law']} law, replay {'on' if run['replay'] else 'off'}, camera "
                f"{camera_label(run)}: realtime factor {run['realtime_factor']:.2f}, robot cycle "
                f"{run['robot_cycle_us']['median']:.0f} / {run['robot_cycle_us']['p99']:.0f} µs, min clearance "
                f"{100 * run['min_clearance_m']:.1f} cm, {run['process_s']:.1f} s")

    return harness.interleaved(cases, rounds, run_one, describe)


def case_of(run: dict) -> tuple:
    return run["scenario"], run["replay"], run["camera_worker"], run["law"]


def law_comparison(runs: list[dict]) -> dict:
    """Per paper scenario run with both laws (replay off, camera worker): each law's realtime
    factor, reaction per tick (robot_cycle_us, µs) and minimum clearance (the median over the
    rounds, and the worst), and the ratio whole_arm / paper of the realtime factor, per round
    (the rounds are interleaved: a round's two runs met the same phase of the machine) and its
    median."""
    comparison = {}
    for scenario in PAPER_SCENARIOS:
        per_law = {}
        for law in (DEFAULT_LAW, PAPER_LAW):
            same = [r for r in runs if case_of(r) == (scenario, False, True, law)]
            if not same:
                continue
            realtime = [r["realtime_factor"] for r in same]
            medians = [r["robot_cycle_us"]["median"] for r in same]
            p99s = [r["robot_cycle_us"]["p99"] for r in same]
            clearance = [r["min_clearance_m"] for r in same]
            per_law[law] = {
                "realtime_factor": {"median": float(np.median(realtime)), "worst": float(min(realtime)),
                                    "per_round": realtime},
                "robot_cycle_median_us": {"median": float(np.median(medians)), "worst": float(max(medians))},
                "robot_cycle_p99_us": {"median": float(np.median(p99s)), "worst": float(max(p99s))},
                "min_clearance_m": {"median": float(np.median(clearance)), "worst": float(min(clearance))},
                "collision": any(r["collision"] for r in same),
                "by_round": {r["round"]: r["realtime_factor"] for r in same},
            }
        if len(per_law) == 2:
            whole, paper = per_law[DEFAULT_LAW]["by_round"], per_law[PAPER_LAW]["by_round"]
            ratios = [whole[k] / paper[k] for k in sorted(whole) if k in paper]
            per_law["realtime_ratio_whole_arm_over_paper"] = {
                "median": float(np.median(ratios)), "per_round": ratios,
                "of_medians": per_law[DEFAULT_LAW]["realtime_factor"]["median"]
                / per_law[PAPER_LAW]["realtime_factor"]["median"]}
        for law in (DEFAULT_LAW, PAPER_LAW):
            if law in per_law:
                per_law[law]["by_round"] = {str(k): v for k, v in per_law[law]["by_round"].items()}
        comparison[scenario] = per_law
    return comparison


def targets_of(runs: list[dict], comparison: dict) -> dict:
    """The realtime factor is judged on the worst run of the paper's scenarios (PAPER_SCENARIOS)
    at the default rates in the default configuration (the default law, the camera frames in
    the worker); the line, a heavier task, the in-process run and the paper's law are reported
    beside. The ratio of the laws' realtime factors: the worst figure's median over the rounds.
    The reaction per tick: the worst run of Figs 7 and 8 with the default law."""
    default = [r for r in runs if r["rates"]["camera_period_s"] == 0.02 and r["rates"]["robot_period_s"] == 0.001
               and r["camera_worker"] and r["law"] == DEFAULT_LAW]
    paper = [r["realtime_factor"] for r in default if r["scenario"] in PAPER_SCENARIOS]
    others = [r["realtime_factor"] for r in default if r["scenario"] not in PAPER_SCENARIOS]
    paper_law = [r["realtime_factor"] for r in runs if r["law"] == PAPER_LAW]
    per_run = [{key: r[key] for key in ("scenario", "law", "replay", "camera_worker", "round", "realtime_factor")}
               for r in runs]
    figs = [r for r in default if r["scenario"] in PAPER_SCENARIOS]
    ratios = {scenario: c["realtime_ratio_whole_arm_over_paper"]["median"] for scenario, c in comparison.items()
              if "realtime_ratio_whole_arm_over_paper" in c}
    return {
        "realtime_factor_default_rates": harness.target(min(paper, default=None), ">=", TARGET_REALTIME,
                                                        other_scenarios_worst=min(others, default=None),
                                                        paper_law_worst=min(paper_law, default=None),
                                                        per_run=per_run),
        "realtime_ratio_whole_arm_over_paper": harness.target(min(ratios.values(), default=None), ">=",
                                                              TARGET_REALTIME_RATIO, per_scenario=ratios),
        "robot_cycle_median_us": harness.target(
            max((r["robot_cycle_us"]["median"] for r in figs), default=None), "<=", TARGET_REACTION_MEDIAN_US),
        "robot_cycle_p99_us": harness.target(
            max((r["robot_cycle_us"]["p99"] for r in figs), default=None), "<=", TARGET_REACTION_P99_US),
        "peak_memory_mb": harness.target(max(r["process_peak_memory_mb"] for r in runs), "<=", TARGET_MEMORY_MB),
    }


def print_report(cases, runs: list[dict], targets: dict, comparison: dict) -> None:
    rows = []
    for case in cases:
        same = [r for r in runs if case_of(r) == case]
        r, realtime = same[0], sorted(run["realtime_factor"] for run in same)
        rows.append((r["scenario"], r["law"], f"{1e3 * r['rates']['camera_period_s']:.0f} ms",
                     "on" if r["replay"] else "off",
                     camera_label(r), f"{r['duration_s']:.0f}",
                     f"{realtime[0]:.2f} / {np.median(realtime):.2f} / {realtime[-1]:.2f}",
                     f"{max(run['process_peak_memory_mb'] for run in same):.0f}",
                     f"{np.median([run['camera_cycle_ms']['median'] for run in same]):.1f}",
                     f"{np.median([run['robot_cycle_us']['median'] for run in same]):.0f}"))
    harness.print_table(f"The whole simulation (T_r = 1 ms, rendering included), one child process per run, "
                        f"{len(runs) // len(cases)} rounds",
                        rows, ("scenario", "law", "T_c", "replay", "camera", "sim s",
                               "realtime worst / median / best",
                               "peak MB", "camera ms (median)", "robot µs (median)"))
    rows = []
    for scenario, c in comparison.items():
        for law in (DEFAULT_LAW, PAPER_LAW):
            if law not in c:
                continue
            f = c[law]
            rows.append((scenario, law, f"{f['realtime_factor']['median']:.2f} ({f['realtime_factor']['worst']:.2f})",
                         f"{f['robot_cycle_median_us']['median']:.1f} ({f['robot_cycle_median_us']['worst']:.1f})",
                         f"{f['robot_cycle_p99_us']['median']:.1f} ({f['robot_cycle_p99_us']['worst']:.1f})",
                         f"{100 * f['min_clearance_m']['median']:.2f} ({100 * f['min_clearance_m']['worst']:.2f})",
                         "yes" if f["collision"] else "no"))
        if "realtime_ratio_whole_arm_over_paper" in c:
            ratio = c["realtime_ratio_whole_arm_over_paper"]
            rows.append((scenario, "whole_arm / paper", f"{ratio['median']:.3f} (per round: "
                         + ", ".join(f"{x:.3f}" for x in ratio["per_round"]) + ")", "", "", "", ""))
    harness.print_table("The two arm-angle laws side by side (replay off, camera worker; the median over the rounds, "
                        "in brackets the worst)", rows,
                        ("scenario", "law", "realtime factor", "robot cycle median µs", "robot cycle p99 µs",
                         "min clearance cm", "contact"))
    realtime = targets["realtime_factor_default_rates"]
    harness.print_targets(targets, "Targets: realtime factor at default rates (worst run, Figs 7 and 8, default law); "
                                   "its ratio whole_arm / paper (worst figure, median of the rounds); the robot "
                                   "cycle with the default law (worst run, Figs 7 and 8, µs); peak memory (worst "
                                   "run, MB)")
    if realtime["other_scenarios_worst"] is not None:
        print(f"beside it, the other default-rate scenarios' worst run (not the target's): "
              f"{realtime['other_scenarios_worst']:.2f}")


def run(out_dir: str) -> dict:
    bench = harness.BenchRun(NAME)
    cases, rounds, overrides = SIMULATIONS, ROUNDS, []
    if harness.quick():
        cases, rounds, overrides = QUICK_SIMULATIONS, 1, QUICK_OVERRIDES
    print("\nsimulating (one child process per run) ...", flush=True)
    runs = whole_simulation(cases, rounds, overrides)
    comparison = law_comparison(runs)
    targets = targets_of(runs, comparison)
    print_report(cases, runs, targets, comparison)
    return bench.finish(out_dir, {"simulation": runs, "laws": comparison, "targets": targets, "rounds": rounds,
                                  "overrides": overrides})


def main(argv=None):
    harness.main(run, __doc__, argv)


if __name__ == "__main__":
    main()
