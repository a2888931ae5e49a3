"""Benchmark of a campaign's throughput: the same trials of elbow_sides and whole_arm (4 s each)
run by `evaluate` on 1 and on 2 local worker processes, side by side: trials per minute, the
speed-up from 1 to 2 workers, and where a trial's time goes (the avoidance run with its camera,
the blind run without one, the oracle), beside the issue's target of 30 trials a minute with 2
workers on a 2-core machine.

    python bench/evaluate.py [--out bench/results] [--quick] [--trials N]
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np

import harness
from drake_srs.campaign import load_campaign
from drake_srs.evaluate import RECORDS, evaluate

NAME = "evaluate"
CAMPAIGNS = ("elbow_sides", "whole_arm")
TRIALS = 8
"""Trials per campaign and worker count (each worker count runs the same trials)."""
TARGET_PER_MINUTE = 30.0


def one(campaign_name: str, trials: int, workers: int) -> dict:
    campaign = load_campaign(campaign_name)
    with tempfile.TemporaryDirectory(prefix="drake_srs_bench_") as out:
        summary = evaluate(campaign, Path(out) / "campaign", trials=trials, workers=workers, progress=False)
        records = [json.loads(line) for line in (Path(out) / "campaign" / RECORDS).read_text().splitlines()]
    stages = {stage: float(np.median([r["wall_s"][stage] for r in records if stage in r["wall_s"]]))
              for stage in ("avoidance", "blind", "oracle", "trial")}
    return {"campaign": campaign_name, "workers": workers, "trials": trials,
            "trials_per_minute": summary["throughput"]["trials_per_minute"], "wall_s": summary["throughput"]["wall_s"],
            "median_stage_s": stages, "failed": summary["failed"]}


def run(out_dir: str, trials: int | None = None) -> dict:
    bench = harness.BenchRun(NAME)
    trials = trials or harness.reps(TRIALS, 2)
    runs = []
    for name in CAMPAIGNS:
        for workers in (1, 2):
            result = one(name, trials, workers)
            runs.append(result)
            print(f"{name}, {workers} worker(s): {result['trials_per_minute']:.1f} trials/min "
                  f"({trials} trials in {result['wall_s']:.0f} s)", flush=True)
    rows = []
    for name in CAMPAIGNS:
        single, double = (next(r for r in runs if r["campaign"] == name and r["workers"] == w) for w in (1, 2))
        stages = single["median_stage_s"]
        rows.append((name, f"{single['trials_per_minute']:.1f}", f"{double['trials_per_minute']:.1f}",
                     f"{double['trials_per_minute'] / single['trials_per_minute']:.2f}",
                     f"{stages['avoidance']:.1f}", f"{stages['blind']:.1f}", f"{stages['oracle']:.2f}"))
    harness.print_table(f"Throughput ({trials} trials of 4 s per run; median seconds of one trial's stages, 1 worker)",
                        rows, ("campaign", "1 worker /min", "2 workers /min", "2 vs 1", "avoidance s", "blind s",
                               "oracle s"))
    targets = {f"{name}: trials per minute, 2 workers": harness.target(
        next(r for r in runs if r["campaign"] == name and r["workers"] == 2)["trials_per_minute"], ">=",
        TARGET_PER_MINUTE) for name in CAMPAIGNS}
    harness.print_targets(targets)
    return bench.finish(out_dir, {"runs": runs, "targets": targets})


def main(argv=None):
    harness.main(run, __doc__, argv, lambda parser: parser.add_argument("--trials", type=int))


if __name__ == "__main__":
    main()
