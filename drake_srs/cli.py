"""The drake-srs command line: simulate a scenario, evaluate a campaign, draw the system graph,
list the scenarios and campaigns, run the benchmarks."""

from __future__ import annotations

import argparse
import importlib
import json
import os
import signal
import sys
from pathlib import Path

from drake_srs.campaign import DEFAULT_CAMPAIGNS
from drake_srs.frame_source import FrameSourceError
from drake_srs.models import MODELS_DIR
from drake_srs.scenario import DEFAULT_FILE, DEFAULT_SCENARIO, ScenarioError, load_scenario, scenario_names

BENCH_DIR = MODELS_DIR.parent / "bench"
BENCHMARKS = ("ik", "camera_stages", "camera_tables", "camera_render", "robot_module", "whole_arm_law", "simulation",
              "simulation_profile", "plant_floor", "oracle", "evaluate", "faults_soak")
"""Scripts in bench/, each with run(out_dir) -> dict (bench/harness.py is what they share)."""
SUMMARY_KEYS = ("collision", "min_clearance_m", "min_elbow_clearance_m", "ee_position_error_max_m",
                "ee_orientation_error_max_rad", "joint_limit_violation", "realtime_factor", "stopped_at_contact_s",
                "watchdog_trips")


def _simulate(args) -> int:
    from drake_srs.output_folder import OutputFolderError
    from drake_srs.simulation import simulate

    if args.compare:
        return _simulate_compare(args)
    overrides = list(args.set) + (["avoidance=false"] if args.no_avoidance else [])
    scenario = load_scenario(args.scenario, overrides)
    out = Path(args.out or f"out/{scenario.name}{'' if scenario.avoidance else '_no_avoidance'}")
    meshcat = _live_meshcat(args)
    try:
        figures = simulate(scenario, out, replay=not args.no_replay, progress=None if args.quiet else sys.stderr,
                           camera="in_process" if args.camera_in_process else "worker",
                           stop_at_contact=args.stop_at_contact, meshcat=meshcat)
    except OutputFolderError as error:  # simulate() checks the folder before it runs
        print(f"drake-srs simulate: --out {error}", file=sys.stderr)
        return 2
    return _stay_live(meshcat, _summary(args, figures))


def _live_meshcat(args):
    """simulate --live: a Meshcat the run is drawn in (its URL printed), kept up after the run
    by _stay_live; None without --live."""
    if not args.live:
        return None
    from pydrake.geometry import StartMeshcat

    meshcat = StartMeshcat()
    print(f"drake-srs simulate: Meshcat at {meshcat.web_url()} (--live: kept up after the run)", file=sys.stderr)
    return meshcat


def _stay_live(meshcat, code: int) -> int:
    """With a --live Meshcat, keeps its server up until Ctrl-C; then (or at once) code."""
    if meshcat is not None:
        from drake_srs.replay import serve_until_interrupt

        serve_until_interrupt(meshcat)
    return code


def _summary(args, figures: dict, also_written: tuple[str, ...] = ()) -> int:
    """Prints the run's summary (SUMMARY_KEYS as JSON) and the files written; with --check,
    exit code 1 when the run had contact."""
    print(json.dumps({key: figures[key] for key in SUMMARY_KEYS}, indent=2))
    print(f"wrote {', '.join([*figures['files'], *also_written])}")
    if args.check and figures["collision"]:
        print(f"drake-srs simulate: contact (min clearance {figures['min_clearance_m']:.4f} m)", file=sys.stderr)
        return 1
    return 0


COMPARE_FILE = "compare.png"
"""What `simulate --compare` adds to the avoidance run's folder."""


def _read_timeseries(path: Path):
    """(times, table) from a run's timeseries.csv (time_s, then ground_truth.columns)."""
    import numpy as np

    values = np.atleast_2d(np.loadtxt(path, delimiter=",", skiprows=1))
    return values[:, 0], values[:, 1:].T


def _simulate_compare(args) -> int:
    """simulate --compare: the scenario without avoidance (not written; the camera off: the
    blind controller reads nothing), then with avoidance into --out as a plain run, then
    compare.png beside its files: the least clearance and ψ of both runs overlaid. Prints the
    avoidance run's summary and both least clearances; --check looks at the avoidance run."""
    from drake_srs.output_folder import OutputFolderError, check_output_folder
    from drake_srs.plots import compare_figure, write_figure
    from drake_srs.simulation import run, simulate

    if args.no_avoidance:
        print("drake-srs simulate: --compare runs the scenario both with and without avoidance; "
              "drop --no-avoidance", file=sys.stderr)
        return 2
    with_avoidance = load_scenario(args.scenario, list(args.set) + ["avoidance=true"])
    blind = load_scenario(args.scenario, list(args.set) + ["avoidance=false"])
    out = Path(args.out or f"out/{with_avoidance.name}")
    progress = None if args.quiet else sys.stderr
    meshcat = None
    try:
        check_output_folder(out)  # before either run
        meshcat = _live_meshcat(args)
        if progress is not None:
            print("drake-srs simulate --compare: 1/2, without avoidance", file=progress)
        blind_run = run(blind, progress=progress, camera="off", stop_at_contact=args.stop_at_contact)
        if progress is not None:
            print("drake-srs simulate --compare: 2/2, with avoidance", file=progress)
        figures = simulate(with_avoidance, out, replay=not args.no_replay, progress=progress,
                           camera="in_process" if args.camera_in_process else "worker",
                           stop_at_contact=args.stop_at_contact, meshcat=meshcat)
    except OutputFolderError as error:
        print(f"drake-srs simulate: --out {error}", file=sys.stderr)
        return 2
    figure = compare_figure(_read_timeseries(out / "timeseries.csv"), (blind_run.times, blind_run.data),
                            with_avoidance.name, d_st=with_avoidance.controller.d_st)
    write_figure(figure, out / COMPARE_FILE, staging_dir=out.resolve().parent)  # no stray file in the run folder
    code = _summary(args, figures, also_written=(str(out / COMPARE_FILE),))
    least = {"with": figures["min_clearance_m"], "without": blind_run.figures["min_clearance_m"]}
    print("min clearance: " + ", ".join(
        f"{value:.4f} m {name} avoidance{' (contact)' if value <= 0.0 else ''}" for name, value in least.items()))
    return _stay_live(meshcat, code)


def _snapshot(args) -> int:
    from drake_srs.snapshot import check_out_path, default_out_path, frame_time, snapshot

    overrides = list(args.set) + (["avoidance=false"] if args.no_avoidance else [])
    scenario = load_scenario(args.scenario, overrides)
    try:
        tick = frame_time(scenario, args.time)
    except ValueError as error:
        print(f"drake-srs snapshot: --time {args.time:g}: {error}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else default_out_path(scenario, args.time)
    try:
        check_out_path(out)
    except ValueError as error:
        print(f"drake-srs snapshot: --out {error}", file=sys.stderr)
        return 2
    written = snapshot(scenario, args.time, out)
    print(f"wrote {written} (the camera frame at t = {tick:.3f} s)")
    return 0


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def _evaluate(args) -> int:
    from drake_srs.campaign import load_campaign
    from drake_srs.evaluate import CampaignFolderError, CampaignRunError, evaluate, summary_table
    from drake_srs.output_folder import OutputFolderError, check_folder_can_be_made

    campaign = load_campaign(args.campaign, list(args.set))
    out = Path(args.out or f"out/campaign_{campaign.name}")
    try:  # before any trial: --out a file, or where no folder can be made
        check_folder_can_be_made(out)
    except OutputFolderError as error:
        print(f"drake-srs evaluate: --out {error}", file=sys.stderr)
        return 2
    previous_handler = signal.signal(signal.SIGTERM, _interrupt)  # as Ctrl-C: the workers stop, the records stay
    try:
        summary = evaluate(campaign, out, trials=args.trials, workers=args.workers, scheduler=args.scheduler,
                           resume=args.resume, progress=not args.quiet, reuse=args.reuse)
    except KeyboardInterrupt:
        print(f"drake-srs evaluate: stopped; the finished trials are in {out}: --resume goes on", file=sys.stderr)
        return 130
    except CampaignFolderError as error:
        print(f"drake-srs evaluate: {error}", file=sys.stderr)
        return 2
    except CampaignRunError as error:  # not the user's input: the workers failed
        print(f"drake-srs evaluate: {error}; the finished trials are in {out}: --resume goes on", file=sys.stderr)
        return 1
    finally:  # main() may be called in-process (tests, scripts): its caller's handler comes back
        signal.signal(signal.SIGTERM, previous_handler)
    print(summary_table(summary))
    rate = summary["throughput"]["trials_per_minute"]
    print(f"\nwrote {out}/trials.jsonl, summary.json, plots.png" + ("" if rate is None else f" ({rate:.1f} trials/min)"))
    return 0


def _graph(args) -> int:
    from drake_srs.diagram import build_diagram
    from drake_srs.system_graph import write_system_graph

    out = Path(args.out)
    built = build_diagram(load_scenario(args.scenario), camera="in_process")
    for diagram, path in ((built.diagram, out), (built.camera_frames.scene.diagram, out.with_stem("camera_scene"))):
        written = write_system_graph(diagram, path)
        print(f"wrote {written}" + ("" if written.suffix == path.suffix else
                                    f" (Graphviz's dot is missing or failed: `apt-get install graphviz`, then "
                                    f"`dot -T{path.suffix[1:]} {written} -o {path}`)"))
    return 0


def _scenarios(args) -> int:
    for name, description in scenario_names(args.file).items():
        print(f"{name}\n    {description}")
    return 0


def _campaigns(args) -> int:
    from drake_srs.campaign import campaign_names

    for name, description in campaign_names(args.file).items():
        print(f"{name}\n    {description}")
    return 0


def _bench(args) -> int:
    if not BENCH_DIR.is_dir():
        print(f"drake-srs bench: no bench/ folder at {BENCH_DIR} (it runs from a source checkout)", file=sys.stderr)
        return 2
    sys.path.insert(0, str(BENCH_DIR))
    if args.quick:
        os.environ[importlib.import_module("harness").QUICK_ENV] = "1"
    for name in args.only or BENCHMARKS:
        importlib.import_module(name).run(args.out)
    return 0


def parser() -> argparse.ArgumentParser:
    main_parser = argparse.ArgumentParser(prog="drake-srs", description=__doc__.splitlines()[0])
    commands = main_parser.add_subparsers(dest="command", required=True)

    simulate = commands.add_parser("simulate", help="simulate a scenario; write metrics, time series, plots, replay")
    simulate.add_argument("--scenario", default=DEFAULT_SCENARIO,
                          help=f"a name in {DEFAULT_FILE.name}, or FILE[:NAME] (default: {DEFAULT_SCENARIO})")
    simulate.add_argument("--out", help="output folder (default: out/<scenario>); a run replaces an earlier run's "
                          "folder whole and refuses a folder holding anything else")
    simulate.add_argument("--no-avoidance", action="store_true", help="the controller never sees the obstacle")
    simulate.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                          help="override a scenario key, e.g. --set rates.camera_period_s=0.1 (repeatable)")
    simulate.add_argument("--no-replay", action="store_true", help="skip the Meshcat recording (replay.html)")
    simulate.add_argument("--quiet", action="store_true", help="no progress bar")
    simulate.add_argument("--stop-at-contact", action="store_true",
                          help="end the run once the obstacle touches the arm (metrics.json: stopped_at_contact_s)")
    simulate.add_argument("--check", action="store_true",
                          help="exit 1 when the run had contact (for scripts and CI; the outputs are written either way)")
    simulate.add_argument("--camera-in-process", action="store_true",
                          help="compute the camera frames in this process, not in a worker (slower, same results)")
    simulate.add_argument("--compare", action="store_true",
                          help="also run the scenario without avoidance; the outputs are the avoidance run's, plus "
                          "compare.png: both runs' least clearance and arm angle overlaid")
    simulate.add_argument("--live", action="store_true",
                          help="draw the run in a Meshcat server (its URL printed) and keep it up after the run, "
                          "with the recording to play, until Ctrl-C")
    simulate.set_defaults(run=_simulate)

    evaluate = commands.add_parser(
        "evaluate", help="run a campaign's randomized trials (with avoidance, blind, oracle); write trials.jsonl, "
        "summary.json, plots.png")
    evaluate.add_argument("--campaign", default="elbow_sides",
                          help="a name in diagrams/campaigns.yaml, or FILE[:NAME] (default: elbow_sides)")
    evaluate.add_argument("--trials", type=int, help="run trials 0..N-1 (default: the campaign's count)")
    evaluate.add_argument("--workers", type=int, default=max(1, os.cpu_count() or 1),
                          help="local worker processes (default: one per core)")
    evaluate.add_argument("--scheduler", metavar="ADDRESS",
                          help="run the trials on this Dask scheduler instead, e.g. tcp://10.0.0.5:8786 "
                          "(pip install -e '.[cluster]')")
    evaluate.add_argument("--out", help="output folder (default: out/campaign_<name>)")
    evaluate.add_argument("--resume", action="store_true", help="go on with the trials already in --out")
    evaluate.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                          help="override a campaign key, e.g. --set approach.speed_m_s=[0.5,1.5]; "
                          "base.KEY=VALUE overrides the base scenario's (repeatable)")
    evaluate.add_argument("--reuse", metavar="DIR",
                          help="take the blind runs and the oracle's verdicts of the same trials from an earlier "
                          "campaign's folder (e.g. bench/baseline/<campaign>): only the avoidance runs are run")
    evaluate.add_argument("--quiet", action="store_true", help="no progress bar")
    evaluate.set_defaults(run=_evaluate)

    graph = commands.add_parser(
        "graph", help="the system graphs of a scenario's diagram and of the camera module's scene (SVG, PNG or DOT)")
    graph.add_argument("--out", default="diagrams/system.svg",
                       help="file: .svg, .png or .dot; the camera scene's goes beside it as camera_scene.<suffix>")
    graph.add_argument("--scenario", default=DEFAULT_SCENARIO)
    graph.set_defaults(run=_graph)

    scenarios = commands.add_parser("scenarios", help="list the named scenarios")
    scenarios.add_argument("--file", default=DEFAULT_FILE)
    scenarios.set_defaults(run=_scenarios)

    campaigns = commands.add_parser("campaigns", help="list the named campaigns")
    campaigns.add_argument("--file", default=DEFAULT_CAMPAIGNS)
    campaigns.set_defaults(run=_campaigns)

    bench = commands.add_parser("bench", help="run every benchmark, print tables, write JSON")
    bench.add_argument("--out", default="bench/results", help="folder for the JSON results")
    bench.add_argument("--only", nargs="*", choices=BENCHMARKS, help="run only these benchmarks")
    bench.add_argument("--quick", action="store_true",
                       help="fewer repeats, to check that the benchmarks run (their figures are not the reported ones)")
    bench.set_defaults(run=_bench)
    snapshot = commands.add_parser(
        "snapshot", help="one camera frame of a run, stage by stage (the paper's Fig. 5): the depth image, the "
                         "cube-world with and without the arm, the self filter's mask, the obstacle reported and the truth")
    snapshot.add_argument("--scenario", default=DEFAULT_SCENARIO, help="NAME, FILE or FILE:NAME, as for simulate")
    snapshot.add_argument("--time", type=float, required=True, metavar="T",
                          help="seconds into the run (0 <= T <= duration_s): the camera frame nearest T is drawn")
    snapshot.add_argument("--out", metavar="FILE.png",
                          help="the picture, its format by its ending (default: out/snapshot_<scenario>_<T>s.png)")
    snapshot.add_argument("--no-avoidance", action="store_true",
                          help="the run without avoidance (the camera still takes the frame)")
    snapshot.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                          help="override a scenario key, e.g. --set rates.camera_period_s=0.1 (repeatable)")
    snapshot.set_defaults(run=_snapshot)
    return main_parser


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.run(args)
    except ScenarioError as error:
        print(f"drake-srs {args.command}: {error}", file=sys.stderr)
        return 2
    except FrameSourceError as error:  # not the user's input: the camera worker failed
        print(f"drake-srs {args.command}: {error}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
