"""The harness every bench script shares: timing statistics, the machine's facts and its speed
yardstick, tables, targets, JSON output, child processes and interleaved rounds.

The yardstick is the time of a plain Python loop of 3 M iterations (`for i in range(3_000_000):
pass`), measured when a bench starts and when it ends, printed beside its figures and written
into its JSON: this machine's speed drifts within minutes, and the loop tells a slow phase from
a slower program.

Quick mode (`--quick` on a script or on `drake-srs bench`, or DRAKE_SRS_BENCH_QUICK=1) runs
every bench with fewer repeats, to check that it works; its figures are not the reported ones.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import platform
import pstats
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

BENCH_DIR = Path(__file__).resolve().parent
QUICK_ENV = "DRAKE_SRS_BENCH_QUICK"
YARDSTICK_ITERATIONS = 3_000_000
RESULT_MARK = "DRAKE_SRS_BENCH_RESULT "
"""The line of a child process's stdout that carries its result (JSON after the mark)."""


def quick() -> bool:
    return os.environ.get(QUICK_ENV, "") not in ("", "0")


def reps(full: int, quick_value: int | None = None) -> int:
    """A count of repeats: full, or in quick mode quick_value (a tenth of full by default, at
    least 1). Call it when the bench runs, not at import: --quick is parsed after the import."""
    if not quick():
        return full
    return max(1, full // 10) if quick_value is None else quick_value


# --- timing -------------------------------------------------------------------------------------

def time_calls(function, arguments, repeats: int = 1) -> np.ndarray:
    """Seconds per call of function(*a) for each a in arguments, each repeated `repeats` times."""
    samples = []
    for _ in range(repeats):
        for args in arguments:
            start = time.perf_counter()
            function(*args)
            samples.append(time.perf_counter() - start)
    return np.array(samples)


def stats_us(seconds) -> dict:
    """Median and 99th percentile in microseconds."""
    seconds = np.asarray(seconds)
    return {"median_us": float(np.median(seconds) * 1e6), "p99_us": float(np.percentile(seconds, 99) * 1e6)}


def ms(stats: dict) -> str:
    """The median of stats_us in ms, for a table."""
    return f"{stats['median_us'] / 1e3:.3f}"


def p99_ms(stats: dict) -> str:
    return f"{stats['p99_us'] / 1e3:.3f}"


def python_loop_s() -> float:
    """The yardstick: seconds of a plain 3 M-iteration Python loop (the median of three)."""
    samples = []
    for _ in range(3):
        start = time.perf_counter()
        for _i in range(YARDSTICK_ITERATIONS):
            pass
        samples.append(time.perf_counter() - start)
    return float(np.median(samples))


@contextlib.contextmanager
def one_core():
    """Pins this thread (and the threads it starts, such as VTK's) to one CPU, the lowest of
    those allowed, and yields it; restores the affinity afterwards."""
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(before)})
    try:
        yield min(before)
    finally:
        os.sched_setaffinity(0, before)


def advance_as_simulate(simulator, duration_s: float) -> float:
    """Advances an initialized simulator to duration_s in simulate()'s steps; the wall seconds."""
    from drake_srs.simulation import STEP_S

    steps = max(1, int(round(duration_s / STEP_S)))
    start = time.perf_counter()
    for k in range(1, steps + 1):
        simulator.AdvanceTo(duration_s * k / steps)
    return time.perf_counter() - start


# --- output -------------------------------------------------------------------------------------

def print_table(title: str, rows: list[tuple], headers: tuple) -> None:
    widths = [max(len(str(x)) for x in column) for column in zip(headers, *rows)]
    print(f"\n{title}")
    print("  ".join(str(h).ljust(w) for h, w in zip(headers, widths)))
    print("  ".join("-" * w for w in widths))
    for row in rows:
        print("  ".join(str(x).ljust(w) for x, w in zip(row, widths)))


def target(value, sense: str, bound: float, **beside) -> dict:
    """One of the issues' targets: the value, the bound ("<= 2" or ">= 100"), whether it is met."""
    met = value is not None and (value <= bound if sense == "<=" else value >= bound)
    return {"value": value, "bound": f"{sense} {bound:.4g}", "met": bool(met), **beside}


def print_targets(targets: dict, title: str = "Targets") -> None:
    print_table(title, [
        (name, "" if t["value"] is None else f"{t['value']:.3g}", t["bound"], "met" if t["met"] else "NOT met")
        for name, t in targets.items()
    ], ("figure", "measured", "target", ""))


def machine() -> dict:
    import drake_srs

    return {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "processor": platform.processor() or "unknown",
        "cpus": os.cpu_count(),
        "drake_srs": drake_srs.__version__,
        "date": time.strftime("%Y-%m-%d"),
    }


class BenchRun:
    """One bench's run: started with its name (the yardstick and the load are measured then),
    finished with its results (measured again; printed, and written with the machine's facts
    into <out_dir>/<name>.json)."""

    def __init__(self, name: str):
        self.name = name
        self.load_before = os.getloadavg()
        self.loop_before = python_loop_s()
        self.start = time.perf_counter()
        print(f"\n=== {name}{' (quick mode: fewer repeats)' if quick() else ''}: yardstick, a plain "
              f"3 M-iteration Python loop: {self.loop_before:.3f} s", flush=True)
        if self.load_before[0] > 0.5:
            print(f"note: the machine is busy (load average {self.load_before[0]:.2f} on {os.cpu_count()} cores): "
                  "the timings below are upper bounds")

    def finish(self, out_dir: str | Path, results: dict, report=None) -> dict:
        """Prints report(results) if given, then the yardstick; writes the JSON; the results."""
        if report is not None:
            report(results)
        seconds = time.perf_counter() - self.start
        loop_after = python_loop_s()
        results = {
            **results,
            "python_loop_3m_s": {"before": self.loop_before, "after": loop_after},
            "bench_s": seconds,
            "quick": quick(),
            "load_average": {"before": list(self.load_before), "after": list(os.getloadavg()),
                             "cpus": os.cpu_count()},
        }
        print(f"\n{self.name} took {seconds:.0f} s; yardstick, a plain 3 M-iteration Python loop: "
              f"{self.loop_before:.3f} s before, {loop_after:.3f} s after")
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        path = out / f"{self.name}.json"
        path.write_text(json.dumps({"machine": machine(), **results}, indent=2))
        print(f"wrote {path}")
        return results


def main(run, doc: str, argv=None, add_arguments=None) -> None:
    """A bench script's command line: --out, --quick and the script's own arguments
    (add_arguments(parser)); calls run(out, **the script's own arguments)."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--out", default="bench/results", help="folder for the JSON results")
    parser.add_argument("--quick", action="store_true", help=f"fewer repeats, to check that it runs ({QUICK_ENV}=1)")
    if add_arguments is not None:
        add_arguments(parser)
    arguments = vars(parser.parse_args(argv))
    if arguments.pop("quick"):
        os.environ[QUICK_ENV] = "1"
    run(arguments.pop("out"), **arguments)


# --- child processes ----------------------------------------------------------------------------

def emit(result: dict) -> None:
    """In a child process: hands the result to run_child."""
    print(RESULT_MARK + json.dumps(result), flush=True)


_CHILD = ("import importlib, json, sys; import harness; "
          "harness.emit(getattr(importlib.import_module(sys.argv[1]), sys.argv[2])(**json.loads(sys.argv[3])))")


def run_child(module: str, function: str, timeout_s: float = 300.0, **kwargs) -> dict:
    """module.function(**kwargs) (a bench module, JSON-able arguments and result) in a fresh
    Python process, so that its peak memory and its caches are its own; its result, with the
    child's wall seconds as process_s."""
    path = os.pathsep.join(filter(None, [str(BENCH_DIR), os.environ.get("PYTHONPATH")]))
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", _CHILD, module, function, json.dumps(kwargs)],
                          capture_output=True, text=True, timeout=timeout_s, env={**os.environ, "PYTHONPATH": path})
    process_s = time.perf_counter() - start
    lines = [line for line in done.stdout.splitlines() if line.startswith(RESULT_MARK)]
    if done.returncode != 0 or not lines:
        raise RuntimeError(f"{module}.{function}({kwargs}) failed ({done.returncode}):\n{done.stderr[-3000:]}")
    return {**json.loads(lines[-1][len(RESULT_MARK):]), "process_s": process_s}


def interleaved(cases: list, rounds: int, run_one, describe) -> list[dict]:
    """run_one(case) -> dict for every case, `rounds` times, the list interleaved (round 1 of
    every case, then round 2, ...: the machine's drift spreads over every case alike); each
    result gets its round, and describe(case, result) is printed as it comes."""
    results = []
    for round_index in range(rounds):
        for case in cases:
            result = {**run_one(case), "round": round_index}
            results.append(result)
            print(f"  round {round_index + 1}: {describe(case, result)}", flush=True)
    return results


# --- profiles -----------------------------------------------------------------------------------

def top_costs(profiler, root: str | None = None, n: int = 15, key: str = "own_s") -> list[dict]:
    """The n functions of a cProfile with the most own time (key "own_s") or cumulative time
    ("cumulative_s"), with their shares of the total (of `root`'s cumulative time when given,
    else of the profile's total); the bench scripts' own functions are left out."""
    stats = pstats.Stats(profiler, stream=io.StringIO())
    entries = stats.stats  # (file, line, name) -> (cc, nc, tottime, cumtime, callers)
    total = stats.total_tt
    if root is not None:
        total = max((v[3] for k, v in entries.items() if k[2] == root), default=total)
    rows = []
    for (file, line, function), (_, calls, own, cumulative, _) in entries.items():
        if Path(file).parent == BENCH_DIR:
            continue
        rows.append({
            "function": f"{Path(file).name}:{line}({function})" if file != "~" else function,
            "calls": int(calls),
            "own_s": float(own),
            "own_share": float(own / total),
            "cumulative_s": float(cumulative),
            "cumulative_share": float(cumulative / total),
        })
    rows.sort(key=lambda r: r[key], reverse=True)
    return rows[:n]


def print_profile(title: str, rows: list[dict], share_of: str) -> None:
    print_table(title, [(r["function"], r["calls"], f"{100 * r['own_share']:.1f} %",
                         f"{100 * r['cumulative_share']:.1f} %") for r in rows],
                ("function", "calls", f"own / {share_of}", "cumulative"))
