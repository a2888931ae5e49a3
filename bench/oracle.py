"""Benchmark of the ground-truth oracle (drake_srs.oracle): seconds per call, this oracle against
the one before it (commit acb81c2, loaded from git into a temporary module), on the same trials
at the monitor's 5 ms and ψ ≤ 0.5° apart:

- fig7: Fig. 7's held flange and one sphere coming at the elbow (4 s, 801 samples);
- line: the flange 40 cm along a line (line_with_crossing_forearm) with that forearm (a
  capsule), a hand (a sphere) from the other side and a static table under the flange (5 s);
- oracle_of on the shipped fig7_from_right scenario (the campaign's call: sampling included).

Each row carries both verdicts (avoidable, best minimum clearance, latest start), which must
agree, and the time of a plain 3 M-iteration Python loop (`x = 0; for i in range(3_000_000):
x += i`) measured beside it: the machine's speed drifts. The oracle before takes minutes on the
line; quick mode times it on Fig. 7 only.

    python bench/oracle.py [--out bench/results] [--quick]
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import harness
from harness import print_table, stats_us, time_calls
from drake_srs import oracle as oracle_now
from drake_srs.control import PoseTrajectory
from drake_srs.control.trajectory import Waypoint
from drake_srs.oracle import BoxObject, CapsuleObject, SphereObject
from drake_srs.scenario import load_scenario
from drake_srs.trial_oracle import oracle_of

NAME = "oracle"
BEFORE_COMMIT = "acb81c2"
"""The last commit of the oracle that measured every cell."""
REPO = Path(__file__).resolve().parent.parent
TARGET_SPEEDUP = 5.0


def accumulate_loop_s() -> float:
    """Seconds of `x = 0; for i in range(3_000_000): x += i`."""
    start = time.perf_counter()
    x = 0
    for i in range(3_000_000):
        x += i
    return time.perf_counter() - start


def oracle_before():
    """The oracle module of BEFORE_COMMIT, or None where git or the commit is missing."""
    try:
        source = subprocess.run(["git", "show", f"{BEFORE_COMMIT}:drake_srs/oracle.py"], cwd=REPO,
                                capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    path = Path(tempfile.mkdtemp(prefix="oracle_before_")) / "oracle_before.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("oracle_before", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def as_objects_of(module, objects):
    """The objects as `module`'s classes (the module before has no moving box)."""
    return [getattr(module, type(obj).__name__)(**{f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)
                                                   if f.name != "centres" or not isinstance(obj, BoxObject)})
            for obj in objects]


def through(times, waypoint_times, points):
    """Piecewise linear through the points, held outside (as the scenarios move obstacles)."""
    points = np.asarray(points, dtype=float)
    return np.stack([np.interp(times, waypoint_times, points[:, axis]) for axis in range(3)], axis=1)


def fig7_trial():
    times = np.arange(801) * 0.005
    X = np.eye(4)
    X[:3, :3] = np.diag([-1.0, 1.0, -1.0])  # rpy (0, π, 0)
    X[:3, 3] = [0.6, 0.0, 0.3]
    hand = SphereObject(through(times, [0.0, 0.5, 2.0, 3.0, 4.0], [[0.25, -0.75, 0.69], [0.25, -0.75, 0.69],
                                                                  [0.25, -0.10, 0.69], [0.25, -0.10, 0.69],
                                                                  [0.25, -0.75, 0.69]]), 0.06, "hand")
    return times, X, [hand]


def line_trial():
    times = np.arange(1001) * 0.005
    rpy = [0.0, math.pi, 0.0]
    trajectory = PoseTrajectory([Waypoint(0.0, [0.6, -0.2, 0.3], rpy), Waypoint(0.5, [0.6, -0.2, 0.3], rpy),
                                 Waypoint(4.5, [0.6, 0.2, 0.3], rpy)])
    forearm = CapsuleObject(through(times, [0, 1, 3, 5], [[0.25, -0.8, 0.75], [0.25, -0.8, 0.75], [0.25, 0.0, 0.75],
                                                          [0.25, -0.8, 0.75]]), 0.05, 0.15, name="forearm")
    hand = SphereObject(through(times, [0, 1.5, 3.5, 5], [[0.3, 0.8, 0.6], [0.3, 0.8, 0.6], [0.3, 0.15, 0.7],
                                                         [0.3, 0.8, 0.6]]), 0.06, "hand")
    X_table = np.eye(4)
    X_table[:3, 3] = [0.6, 0.0, 0.1]
    table = BoxObject(X_table, (0.4, 0.6, 0.04), "table")
    return times, np.stack([trajectory.pose(t) for t in times]), [forearm, hand, table]


def verdict_of(verdict) -> dict:
    return {"avoidable": bool(verdict.avoidable), "best_min_clearance_m": float(verdict.best_min_clearance_m),
            "latest_start_s": verdict.latest_start_s}


def same_verdict(a: dict, b: dict, tolerance_m: float = 1e-6) -> bool:
    """Equal verdicts: avoidable and latest start, the best within the box tolerance."""
    return (a["avoidable"] == b["avoidable"] and a["latest_start_s"] == b["latest_start_s"]
            and abs(a["best_min_clearance_m"] - b["best_min_clearance_m"]) <= tolerance_m)


def run(out_dir: str) -> dict:
    bench = harness.BenchRun(NAME)
    before = oracle_before()
    trials = {"fig7": fig7_trial(), "line": line_trial()}
    rows = {}
    for name, (times, X, objects) in trials.items():
        oracle_now.oracle(times, X, objects, 0.0)  # numpy's first calls, out of the timing
        loop_s = accumulate_loop_s()
        now_s = time_calls(lambda: oracle_now.oracle(times, X, objects, 0.0), [()], repeats=harness.reps(5, 2))
        row = {"samples": len(times), "objects": [type(o).__name__ for o in objects], "loop_s": loop_s,
               "now": {**stats_us(now_s), **verdict_of(oracle_now.oracle(times, X, objects, 0.0))}}
        if before is not None and (name == "fig7" or not harness.quick()):
            old_objects = as_objects_of(before, objects)
            start = time.perf_counter()
            old_verdict = before.oracle(times, X, old_objects, 0.0)
            row["before"] = {**stats_us([time.perf_counter() - start]), **verdict_of(old_verdict)}
            row["speedup"] = row["before"]["median_us"] / row["now"]["median_us"]
            row["same_verdict"] = same_verdict(row["now"], row["before"])
        rows[name] = row
        print(f"  {name}: {row['now']['median_us'] / 1e6:.3f} s now"
              + (f", {row['before']['median_us'] / 1e6:.2f} s before" if "before" in row else "")
              + f" (loop {loop_s:.3f} s)", flush=True)
    scenario = load_scenario("fig7_from_right")
    oracle_of(scenario)
    rows["oracle_of fig7_from_right"] = {
        "loop_s": accumulate_loop_s(),
        "now": {**stats_us(time_calls(lambda: oracle_of(scenario), [()], repeats=harness.reps(5, 2))),
                **verdict_of(oracle_of(scenario))}}
    targets = {f"speed-up {name}": harness.target(row["speedup"], ">=", TARGET_SPEEDUP)
               for name, row in rows.items() if "speedup" in row}
    results = {"before_commit": BEFORE_COMMIT, "trials": rows, "targets": targets}

    def report(results):
        print_table("Oracle, seconds per call (5 ms samples, ψ ≤ 0.5° apart)", [
            (name, f"{row['now']['median_us'] / 1e6:.3f}",
             f"{row['before']['median_us'] / 1e6:.2f}" if "before" in row else "-",
             f"{row['speedup']:.1f}x" if "speedup" in row else "-",
             f"{row['now']['avoidable']} / {row['now']['best_min_clearance_m']:.4f} m / "
             f"{'-' if row['now']['latest_start_s'] is None else format(row['now']['latest_start_s'], '.3g')} s",
             ("same" if row["same_verdict"] else "DIFFERENT") if "same_verdict" in row else "-",
             f"{row['loop_s']:.3f}")
            for name, row in results["trials"].items()
        ], ("trial", "now s", f"before ({BEFORE_COMMIT}) s", "speed-up", "avoidable / best / latest start",
            "verdicts", "3 M loop s"))
        harness.print_targets(results["targets"])

    return bench.finish(out_dir, results, report)


def main(argv=None):
    harness.main(run, __doc__, argv)


if __name__ == "__main__":
    main()
