"""The drake-srs command line: bench (more subcommands join as they are built)."""

from __future__ import annotations

import argparse
import importlib
import sys

from drake_srs.models import MODELS_DIR

BENCH_DIR = MODELS_DIR.parent / "bench"
BENCHMARKS = ("ik", "camera")
"""Scripts in bench/, each with run(out_dir) -> dict."""


def _bench(args) -> int:
    if not BENCH_DIR.is_dir():
        print(f"drake-srs bench: no bench/ folder at {BENCH_DIR} (it runs from a source checkout)", file=sys.stderr)
        return 2
    sys.path.insert(0, str(BENCH_DIR))
    for name in args.only or BENCHMARKS:
        importlib.import_module(name).run(args.out)
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="drake-srs", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    bench = commands.add_parser("bench", help="run every benchmark, print tables, write JSON")
    bench.add_argument("--out", default="bench/results", help="folder for the JSON results")
    bench.add_argument("--only", nargs="*", choices=BENCHMARKS, help="run only these benchmarks")
    bench.set_defaults(run=_bench)
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
