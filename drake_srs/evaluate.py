"""`drake-srs evaluate`: a campaign's trials, each run with avoidance, blind and through the
oracle, on local worker processes or a Dask cluster; their records in trials.jsonl and what
they add up to in summary.json, plots.png and a printed table.

A trial's record is a function of the campaign and its index alone (drake_srs.campaign), apart
from its wall-clock fields (WALL_CLOCK_KEYS), so the same trials give the same records on any
number of workers. Each run ends at its first contact (its outcome is decided there): the
minimum clearance of a run with contact is its clearance at that sample (<= 0).
"""

import concurrent.futures
from concurrent.futures.process import BrokenProcessPool
import ctypes
import dataclasses
import gzip
import json
import math
import multiprocessing
import os
import signal
import sys
import time
from pathlib import Path

import numpy as np

from drake_srs.campaign import Campaign, draw_trial
from drake_srs.ground_truth import COLUMN
from drake_srs.kinematics import LINK_NAMES, PA10, capsules_in_world

RECORDS, SUMMARY, PLOTS, CAMPAIGN = "trials.jsonl", "summary.json", "plots.png", "campaign.json"
AVOIDABLE_M = 0.02
"""A trial is avoidable when the oracle's best achievable minimum clearance is at least this
(issue 11's yardstick: a margin no controller on this grid can be blamed for missing)."""
MOVING_M_S = 0.05
"""A contact is 'while the arm moves' when the touching link moves faster than this."""
SPEED_BANDS = ((0.0, 0.25), (0.25, 0.5), (0.5, 1.0), (1.0, math.inf))
"""The approach-speed bands of the breakdown (m/s; a trial's fastest object)."""
SILENCE_S = 900.0
"""No trial finishing for this long on local workers means they hang (a trial takes seconds)."""
WALL_CLOCK_KEYS = ("wall_s",)
"""Record keys that are measurements of the machine, not of the trial."""


class CampaignFolderError(ValueError):
    """An output folder that cannot take this campaign's records (the message says why)."""


class CampaignRunError(RuntimeError):
    """The workers failed (a process died, or none finished a trial for SILENCE_S)."""


def run_trial(campaign: Campaign, index: int, reused: dict | None = None) -> dict:
    """The record of trial `index`: what was drawn, the outcome with avoidance and blind (the
    same trial without it, no camera), and the oracle's verdict; an exception in the trial is
    recorded as its error, so one bad trial does not end the campaign. reused: an earlier
    campaign's record of this trial (--reuse): when it drew the same trial, its blind run and
    its oracle's verdict are taken as they are (neither depends on the avoidance law)."""
    from drake_srs.simulation import run
    from drake_srs.trial_oracle import oracle_of

    start, wall = time.perf_counter(), {}
    try:
        trial = draw_trial(campaign, index)
        record = {"index": index, "parameters": trial.parameters}
        same = reused is not None and reused.get("parameters") == json.loads(json.dumps(trial.parameters))
        runs = [("avoidance", trial.scenario, "in_process")]
        if same:
            record["blind"], record["oracle"], record["reused"] = reused["blind"], reused["oracle"], True
        else:
            runs.append(("blind", dataclasses.replace(trial.scenario, avoidance=False), "off"))
        for label, scenario, camera in runs:
            started = time.perf_counter()
            record[label] = outcome(run(scenario, camera=camera, stop_at_contact=True))
            wall[label] = time.perf_counter() - started
        if not same:
            started = time.perf_counter()
            record["oracle"] = _verdict(oracle_of(trial.scenario))
            wall["oracle"] = time.perf_counter() - started
    except Exception as error:  # noqa: BLE001 (recorded, the campaign goes on)
        record = {"index": index, "error": f"{type(error).__name__}: {error}"}
    wall["trial"] = time.perf_counter() - start
    record["wall_s"] = wall
    return record


def _verdict(verdict) -> dict:
    """The record's oracle part: avoidable (best minimum clearance >= AVOIDABLE_M), the best
    minimum clearance, the latest start and why a trial is not avoidable."""
    avoidable = bool(verdict.best_min_clearance_m >= AVOIDABLE_M)
    reason = verdict.reason or ("" if avoidable else f"the best achievable minimum clearance, "
                                f"{verdict.best_min_clearance_m:.4f} m, is below {AVOIDABLE_M} m")
    return {"avoidable": avoidable, "best_min_clearance_m": _number(verdict.best_min_clearance_m),
            "latest_start_s": verdict.latest_start_s, "reason": reason}


def _number(value) -> float | None:
    """A float for JSON (None for NaN and infinities, which JSON does not have)."""
    return float(value) if value is not None and math.isfinite(value) else None


def outcome(done) -> dict:
    """What a run (simulation.Run) contributes to a record: its contact (when, which link, how
    fast that link moved), its clearances, its flange error, what the camera path did, its
    protective stops and how conservative its perception was (report.metrics' "perception")."""
    figures, data, times = done.figures, done.data, done.times
    clearance = data[COLUMN["min_clearance_m"]]
    touching = np.flatnonzero(clearance <= 0.0)
    contact = None
    if touching.size:
        k = int(touching[0])
        link = int(np.argmin(data[[COLUMN[f"clearance_{name}_m"] for name in LINK_NAMES], k]))
        contact = {"time_s": float(times[k]), "link": LINK_NAMES[link],
                   "link_speed_m_s": _link_speed(data, times, k, link)}
    return {
        "collision": bool(figures["collision"]), "contact": contact,
        "moving_at_contact": None if contact is None else bool(contact["link_speed_m_s"] > MOVING_M_S),
        "min_clearance_m": _number(figures["min_clearance_m"]),
        "min_clearance_per_object_m": {name: _number(v) for name, v in figures["min_clearance_per_object_m"].items()},
        "ee_position_error_max_m": _number(figures["ee_position_error_max_m"]),
        "ee_orientation_error_max_rad": _number(figures["ee_orientation_error_max_rad"]),
        "joint_limit_violation": bool(figures["joint_limit_violation"]),
        "joint_speed_ratio_max": _number(figures["joint_speed_ratio_max"]),
        "obstacle_seen_fraction": _number(figures["obstacle_seen_fraction"]),
        "stopped_at_contact_s": figures["stopped_at_contact_s"],
        **{key: figures[key] for key in ("watchdog_trips", "watchdog_tripped_s", "task_delay_s", "faults",
                                         "protective_stops", "protective_stop_s", "perception")},
    }


def _link_speed(data: np.ndarray, times: np.ndarray, k: int, link: int) -> float:
    """The fastest point of the link's collision capsule's axis at sample k (m/s), from the
    joints at samples k - 1 and k (0 at the first sample)."""
    if k == 0:
        return 0.0
    q = data[[COLUMN[f"q_{joint}_rad"] for joint in PA10.joint_names]][:, [k - 1, k]].T  # (2, 7)
    p_a, p_b, _ = capsules_in_world(PA10, q)
    ends = np.stack([p_a[:, link], p_b[:, link]], axis=1)  # (2 samples, 2 ends, 3)
    return float(np.linalg.norm(ends[1] - ends[0], axis=-1).max() / (times[k] - times[k - 1]))


# ---------------------------------------------------------------------------------------------
# Running a campaign
# ---------------------------------------------------------------------------------------------

def campaign_data(campaign: Campaign) -> dict:
    """The campaign as plain data (campaign.json), its trial count aside: what --resume compares."""
    data = dataclasses.asdict(campaign)
    data.pop("trials")
    return data


def prepare_folder(out_dir: Path, campaign: Campaign, resume: bool) -> dict[int, dict]:
    """Checks the output folder before any trial runs and returns the finished records in it
    (index -> record; those of --resume), writing campaign.json in a new folder. Refuses a
    folder with another campaign's records, or with records and no --resume."""
    records_path, campaign_path = out_dir / RECORDS, out_dir / CAMPAIGN
    if out_dir.exists() and not out_dir.is_dir():
        raise CampaignFolderError(f"{out_dir}: exists and is not a folder")
    if records_path.exists() and not resume:
        raise CampaignFolderError(f"{out_dir}: holds a campaign's trials already: --resume to go on with them, "
                                  "or another --out")
    finished = {}
    if records_path.exists():
        try:
            earlier = json.loads(campaign_path.read_text())
        except (OSError, ValueError) as error:
            raise CampaignFolderError(f"{campaign_path}: cannot read the campaign of the trials there: {error}") from None
        if earlier != campaign_data(campaign):
            raise CampaignFolderError(f"{out_dir}: its trials are of another campaign (or other settings) than this "
                                      "one: --resume needs the same campaign, file and --set")
        for line in records_path.read_text().splitlines():
            try:
                record = json.loads(line)
            except ValueError:
                continue  # a line cut short when a run was killed: that trial runs again
            if "error" not in record:
                finished[record["index"]] = record
    else:
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
            campaign_path.write_text(json.dumps(campaign_data(campaign), indent=1) + "\n")
        except OSError as error:
            raise CampaignFolderError(f"{out_dir}: cannot be made: {error}") from None
    return finished


PR_SET_PDEATHSIG = 1
"""Linux's prctl option: the signal a process gets when the one that made it dies."""


def _die_with_parent(parent_pid: int) -> None:
    """A pool worker's initializer: on Linux the worker is sent SIGTERM when the campaign's
    process dies, however it dies (a SIGKILL runs no cleanup), so no worker is left behind."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != parent_pid:  # it died before the line above took effect
        os._exit(1)


def _local_results(campaign: Campaign, indices: list[int], workers: int, trial=run_trial, reused=None):
    """Records as trials finish, trial(campaign, index, reused[index]) on `workers` local
    processes (reused: earlier records by index, see run_trial). A worker that dies, or no
    trial finishing for SILENCE_S, ends the campaign with CampaignRunError (the records so far
    are kept: --resume goes on), the workers killed, never left behind; and they die with
    this process (_die_with_parent)."""
    context = multiprocessing.get_context("spawn")  # a clean process: no copy of this one's Drake state
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                                  initializer=_die_with_parent, initargs=(os.getpid(),))
    try:
        pending = {pool.submit(trial, campaign, index, (reused or {}).get(index)) for index in indices}
        while pending:
            done, pending = concurrent.futures.wait(pending, timeout=SILENCE_S,
                                                    return_when=concurrent.futures.FIRST_COMPLETED)
            if not done:
                raise CampaignRunError(f"no trial finished in {SILENCE_S:.0f} s: the workers hang")
            for future in done:
                try:
                    yield future.result()
                except BrokenProcessPool as error:
                    raise CampaignRunError(f"a worker process died ({error})") from None
    finally:
        workers_left = list(getattr(pool, "_processes", {}).values())  # the executor keeps no public handle
        pool.shutdown(wait=False, cancel_futures=True)
        for process in workers_left:
            process.terminate()


def _dask_results(campaign: Campaign, indices: list[int], scheduler: str, reused=None):
    """Records as trials finish, on the Dask cluster whose scheduler is at `scheduler`."""
    from distributed import Client, as_completed

    with Client(scheduler) as client:
        futures = [client.submit(run_trial, campaign, index, (reused or {}).get(index), pure=False,
                                 key=f"trial-{campaign.name}-{index}")
                   for index in indices]
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            client.cancel(futures)


def evaluate(campaign: Campaign, out_dir: str | Path, *, trials: int | None = None, workers: int = 1,
             scheduler: str | None = None, resume: bool = False, progress: bool = True,
             reuse: str | Path | None = None) -> dict:
    """Runs trials 0..trials-1 (default: the campaign's count) not yet in out_dir (--resume),
    appending each record to trials.jsonl as it finishes, then writes summary.json and
    plots.png; returns the summary. workers: local processes; scheduler: a Dask scheduler's
    address instead (workers then unused). reuse: a folder of an earlier campaign's records
    (trials.jsonl or trials.jsonl.gz) whose blind runs and oracle verdicts of the same trials
    are taken as they are: comparing another law on the same trials runs only its own."""
    out_dir = Path(out_dir)
    count = campaign.trials if trials is None else trials
    if count < 1 or workers < 1:
        raise CampaignFolderError(f"--trials and --workers must be >= 1, got {count} and {workers}")
    if scheduler:
        try:
            import distributed  # noqa: F401 (only checked here: the trials import it where they run)
        except ImportError:
            raise CampaignFolderError("--scheduler needs dask.distributed: pip install -e '.[cluster]'") from None
    reused = None if reuse is None else earlier_records(Path(reuse))
    finished = prepare_folder(out_dir, campaign, resume)
    todo = [index for index in range(count) if index not in finished]
    results = (_dask_results(campaign, todo, scheduler, reused) if scheduler
               else _local_results(campaign, todo, workers, reused=reused))
    start = time.perf_counter()
    if todo:
        with open(out_dir / RECORDS, "a") as stream, _bar(len(todo), progress) as bar:
            for record in results:
                stream.write(json.dumps(record) + "\n")
                stream.flush()
                finished[record["index"]] = record
                bar.update(1)
    wall_s = time.perf_counter() - start
    records = [finished[i] for i in sorted(finished) if i < count]
    summary = summarize(records, campaign)
    summary["throughput"] = {"trials_run": len(todo), "wall_s": wall_s, "workers": None if scheduler else workers,
                             "scheduler": scheduler,
                             "trials_per_minute": 60.0 * len(todo) / wall_s if todo and wall_s > 0 else None}
    _write_atomically(out_dir / SUMMARY, json.dumps(summary, indent=1) + "\n")
    write_plots(out_dir / PLOTS, records, summary)
    return summary


def earlier_records(folder: Path) -> dict[int, dict]:
    """The finished records (no error) of the campaign in `folder` by trial index, from its
    trials.jsonl or trials.jsonl.gz. Raises CampaignFolderError when it has neither."""
    for path in (folder / RECORDS, folder / f"{RECORDS}.gz"):
        if path.is_file():
            opener = gzip.open if path.suffix == ".gz" else open
            with opener(path, "rt") as stream:
                records = [json.loads(line) for line in stream if line.strip()]
            return {r["index"]: r for r in records if "error" not in r and "blind" in r and "oracle" in r}
    raise CampaignFolderError(f"--reuse {folder}: no {RECORDS} or {RECORDS}.gz there")


def _bar(total: int, show: bool, stream=None):
    """tqdm's bar on stderr (or `stream`): trials done of total, the rate (trials/s, or
    s/trial when slower than one a second), the wall time so far and left."""
    import sys

    from tqdm import tqdm

    return tqdm(total=total, unit="trial", disable=not show, smoothing=0.1, dynamic_ncols=True,
                file=sys.stderr if stream is None else stream,
                bar_format="{percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} trials "
                           "[{rate_fmt}, {elapsed} elapsed, {remaining} left]")


def _write_atomically(path: Path, text: str) -> None:
    staging = path.with_name(f".{path.name}.partial")
    staging.write_text(text)
    staging.replace(path)


# ---------------------------------------------------------------------------------------------
# What the records add up to
# ---------------------------------------------------------------------------------------------

def _rate(hits, among) -> float | None:
    return float(np.count_nonzero(hits & among) / np.count_nonzero(among)) if np.any(among) else None


def _percentile(values, q) -> float | None:
    values = np.asarray([v for v in values if v is not None], dtype=float)
    return float(np.percentile(values, q)) if values.size else None


def _band(speed: float) -> str:
    low, high = next(b for b in SPEED_BANDS if b[0] <= speed < b[1])
    return f"{low:g}-{high:g} m/s" if math.isfinite(high) else f">= {low:g} m/s"


def run_figures(runs: list[dict], avoidable: np.ndarray) -> dict:
    """What runs (records' "avoidance" or "blind") add up to: contact rates (all, and among the
    `avoidable` (bool per run)), contacts while moving and at rest, the minimum clearance's
    median and 5th percentile, and the worst flange error and fastest joint."""
    contact = np.array([r["collision"] for r in runs])
    moving = np.array([bool(r["moving_at_contact"]) for r in runs])
    everyone = np.ones(len(runs), dtype=bool)
    return {
        "contact_rate": _rate(contact, everyone),
        "contact_rate_avoidable": _rate(contact, avoidable),
        "contacts": int(contact.sum()),
        "contacts_while_moving": int((contact & moving).sum()),
        "contacts_at_rest": int((contact & ~moving).sum()),
        "min_clearance_median_m": _percentile([r["min_clearance_m"] for r in runs], 50),
        "min_clearance_p5_m": _percentile([r["min_clearance_m"] for r in runs], 5),
        "ee_position_error_max_m": max((r["ee_position_error_max_m"] or 0.0) for r in runs),
        "ee_orientation_error_max_rad": max((r["ee_orientation_error_max_rad"] or 0.0) for r in runs),
        "joint_speed_ratio_max": max((r.get("joint_speed_ratio_max") for r in runs
                                      if r.get("joint_speed_ratio_max") is not None), default=None),
    }


def _breakdown(records: list[dict], groups: list[list[str]]) -> dict:
    """Per group (a trial may be in several: one per object), the trials, the avoidable ones
    and the contact rates with and without avoidance."""
    table = {}
    for name in sorted({g for trial_groups in groups for g in trial_groups}):
        mine = [r for r, trial_groups in zip(records, groups) if name in trial_groups]
        avoidable = np.array([r["oracle"]["avoidable"] for r in mine])
        with_, blind = (np.array([r[label]["collision"] for r in mine]) for label in ("avoidance", "blind"))
        table[name] = {"trials": len(mine), "avoidable": int(avoidable.sum()),
                       "contact_rate": _rate(with_, np.ones(len(mine), bool)),
                       "contact_rate_avoidable": _rate(with_, avoidable),
                       "blind_contact_rate": _rate(blind, np.ones(len(mine), bool))}
    return table


def _share(part: int, whole: int) -> float | None:
    return part / whole if whole else None


def perception_figures(runs: list[dict]) -> dict:
    """The perception's figures pooled over the runs that have them (records made before they
    were measured have none): the share of counted frames given at most 2 cm too much
    clearance (a missed frame is not), of counted frames missed, and of frames without an
    arm point; a percentile cannot be pooled from per-run ones, so the overestimate's 99th
    percentile of the worst run and of the median run. Where the runs tell what the camera
    could see (perception_check's frames_hidden, ...; older records do not): the share of
    counted frames with a link hidden from it, and the within-2-cm share over the observable
    links alone."""
    checks = [r["perception"] for r in runs if r.get("perception")]
    total = {key: sum(c[key] for c in checks) for key in ("frames", "frames_counted", "frames_over_2cm",
                                                          "frames_missed", "frames_with_arm_point")}
    sighted = [c for c in checks if "frames_observable" in c]
    seen = {key: sum(c[key] for c in sighted) for key in ("frames_counted", "frames_hidden", "frames_observable",
                                                          "frames_over_2cm_observable", "frames_missed_observable")}
    p99 = [c["overestimate_p99_m"] for c in checks if c["overestimate_p99_m"] is not None]
    return {
        "trials": len(checks), "frames": total["frames"], "frames_counted": total["frames_counted"],
        "frames_within_2cm_share": _share(total["frames_counted"] - total["frames_over_2cm"] - total["frames_missed"],
                                          total["frames_counted"]),
        "frames_missed_share": _share(total["frames_missed"], total["frames_counted"]),
        "frames_without_arm_point_share": _share(total["frames"] - total["frames_with_arm_point"], total["frames"]),
        "overestimate_p99_worst_m": max(p99, default=None),
        "overestimate_p99_median_m": _percentile(p99, 50),
        "frames_hidden_share": _share(seen["frames_hidden"], seen["frames_counted"]),
        "frames_observable": seen["frames_observable"],
        "observable_within_2cm_share": _share(seen["frames_observable"] - seen["frames_over_2cm_observable"]
                                              - seen["frames_missed_observable"], seen["frames_observable"]),
    }


def _protective_stops(runs: list[dict]) -> dict:
    """The runs with a protective stop, the time stopped over all runs and its median over the
    runs that stopped (s)."""
    stopped = [r.get("protective_stop_s", 0.0) for r in runs if r.get("protective_stops", 0)]
    return {"trials": len(stopped), "total_s": float(sum(stopped)), "median_s": _percentile(stopped, 50)}


def summarize(records: list[dict], campaign: Campaign) -> dict:
    """summary.json: the contact rates with and without avoidance, among all trials and among
    the avoidable ones, contacts while the arm moves and at rest, the minimum clearance's
    median and 5th percentile, the worst flange error; by approach link and speed band; the
    trials with each injected fault; the failed trials (their errors); with avoidance, how
    conservative the perception was (perception_figures) and the protective stops (_protective_stops)."""
    done = [r for r in records if "error" not in r]
    failed = [r for r in records if "error" in r]
    summary = {"campaign": campaign.name, "trials": len(records), "finished": len(done), "failed": len(failed),
               "failures": [{"index": r["index"], "error": r["error"]} for r in failed][:20]}
    if not done:
        return summary
    avoidable = np.array([r["oracle"]["avoidable"] for r in done])
    faults = {}
    for r in done:
        kind = r["parameters"]["fault"]
        if kind is not None:
            faults[kind] = faults.get(kind, 0) + 1
    summary.update({
        "avoidable": int(avoidable.sum()),
        "avoidable_threshold_m": AVOIDABLE_M,
        "with_avoidance": run_figures([r["avoidance"] for r in done], avoidable),
        "blind": run_figures([r["blind"] for r in done], avoidable),
        "by_link": _breakdown(done, [[o["link"] for o in r["parameters"]["objects"]] for r in done]),
        "by_speed": _breakdown(done, [[_band(max(o["speed_m_s"] for o in r["parameters"]["objects"]))] for r in done]),
        "trials_with_fault": faults,
        "trials_with_watchdog_trip": sum(1 for r in done if r["avoidance"].get("watchdog_trips", 0)),
        "perception": perception_figures([r["avoidance"] for r in done]),
        "protective_stop": _protective_stops([r["avoidance"] for r in done]),
    })
    return summary


def _percent(value) -> str:
    return "-" if value is None else f"{100 * value:.1f} %"


def _mm(value) -> str:
    return "-" if value is None else f"{1e3 * value:.1f} mm"


def _percent2(value) -> str:
    return "-" if value is None else f"{100 * value:.2f} %"


def _ratio(value) -> str:
    return "-" if value is None else f"{value:.2f}"


def _seconds(value) -> str:
    return "-" if value is None else f"{value:.2f} s"


def _safety_lines(summary: dict) -> list[str]:
    """The perception's and the protective stops' lines of the printed table (with avoidance)."""
    p, stop = summary["perception"], summary["protective_stop"]
    return [f"perception: {_percent2(p['frames_within_2cm_share'])} of {p['frames_counted']} counted frames within "
            f"2 cm ({_percent2(p['frames_missed_share'])} missed), {_percent2(p['frames_without_arm_point_share'])} "
            f"of {p['frames']} frames without an arm point",
            f"{'':12}what the camera could see: {_percent2(p['observable_within_2cm_share'])} of "
            f"{p['frames_observable']} frames within 2 cm on the links it could see "
            f"({_percent2(p['frames_hidden_share'])} of the counted frames had a link hidden from it)",
            f"{'':12}overestimate p99: {_mm(p['overestimate_p99_worst_m'])} (worst trial), "
            f"{_mm(p['overestimate_p99_median_m'])} (median trial)",
            f"protective stops: {stop['trials']} trials, {_seconds(stop['total_s'])} in all, "
            f"median {_seconds(stop['median_s'])}",
            f"fastest joint: {_ratio(summary['with_avoidance']['joint_speed_ratio_max'])} of its speed limit "
            f"(blind {_ratio(summary['blind']['joint_speed_ratio_max'])})"]


def summary_table(summary: dict) -> str:
    """The printed table of a summary."""
    if not summary.get("finished"):
        return f"campaign {summary['campaign']}: no finished trial ({summary['failed']} failed)"
    lines = [f"campaign {summary['campaign']}: {summary['finished']} trials ({summary['failed']} failed), "
             f"{summary['avoidable']} avoidable (oracle: best minimum clearance >= {_mm(AVOIDABLE_M)})", ""]
    header = f"{'':16}{'contact':>10}{'avoidable':>11}{'moving':>8}{'at rest':>9}{'median':>10}{'p5':>10}{'flange':>10}"
    lines += [header, f"{'':16}{'(all)':>10}{'(contact)':>11}{'':>8}{'':>9}{'min clr':>10}{'min clr':>10}{'error':>10}"]
    for label, key in (("with avoidance", "with_avoidance"), ("blind", "blind")):
        f = summary[key]
        lines.append(f"{label:16}{_percent(f['contact_rate']):>10}{_percent(f['contact_rate_avoidable']):>11}"
                     f"{f['contacts_while_moving']:>8}{f['contacts_at_rest']:>9}{_mm(f['min_clearance_median_m']):>10}"
                     f"{_mm(f['min_clearance_p5_m']):>10}{_mm(f['ee_position_error_max_m']):>10}")
    for title, key in (("approach link", "by_link"), ("approach speed", "by_speed")):
        lines += ["", f"{title:16}{'trials':>8}{'avoidable':>11}{'contact':>10}{'avoidable':>11}{'blind':>10}",
                  f"{'':16}{'':>8}{'':>11}{'(all)':>10}{'(contact)':>11}{'(contact)':>10}"]
        for name, row in summary[key].items():
            lines.append(f"{name:16}{row['trials']:>8}{row['avoidable']:>11}{_percent(row['contact_rate']):>10}"
                         f"{_percent(row['contact_rate_avoidable']):>11}{_percent(row['blind_contact_rate']):>10}")
    lines += ["", *_safety_lines(summary)]
    if summary["trials_with_fault"]:
        lines += ["", "trials with a fault: " + ", ".join(f"{k} {v}" for k, v in summary["trials_with_fault"].items())
                  + f"; with a watchdog trip: {summary['trials_with_watchdog_trip']}"]
    return "\n".join(lines)


def write_plots(path: Path, records: list[dict], summary: dict) -> None:
    """plots.png: minimum clearance with vs without avoidance (avoidable trials apart), and the
    contact rate with and without avoidance against approach speed and against approach link
    (the records' summary's breakdowns)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    done = [r for r in records if "error" not in r]
    figure, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    if done:
        avoidable = np.array([r["oracle"]["avoidable"] for r in done])
        blind, with_ = (np.array([np.nan if r[k]["min_clearance_m"] is None else r[k]["min_clearance_m"] for r in done])
                        for k in ("blind", "avoidance"))
        for mask, label, colour in ((avoidable, "avoidable", "tab:blue"), (~avoidable, "not avoidable", "tab:red")):
            axes[0].scatter(1e2 * blind[mask], 1e2 * with_[mask], s=10, alpha=0.7, label=label, color=colour)
        limits = [min(np.nanmin(blind), np.nanmin(with_), 0) * 1e2, max(np.nanmax(blind), np.nanmax(with_)) * 1e2]
        axes[0].plot(limits, limits, "k:", lw=0.8)
        axes[0].axhline(0, color="k", lw=0.8)
        axes[0].axvline(0, color="k", lw=0.8)
        axes[0].set_xlabel("minimum clearance, blind (cm)")
        axes[0].set_ylabel("minimum clearance, with avoidance (cm)")
        axes[0].legend(loc="lower right")
        for axis, key, xlabel in ((axes[1], "by_speed", "approach speed"), (axes[2], "by_link", "approach link")):
            table = summary[key]
            names = list(table)
            x = np.arange(len(names))
            for offset, rate, label in ((-0.2, "blind_contact_rate", "blind"), (0.2, "contact_rate", "with avoidance")):
                axis.bar(x + offset, [100 * (table[n][rate] or 0) for n in names], width=0.4, label=label)
            axis.set_xticks(x, [f"{n}\n({table[n]['trials']})" for n in names])
            axis.set_xlabel(f"{xlabel} (trials)")
            axis.set_ylabel("trials with contact (%)")
            axis.set_ylim(0, 100)
            axis.legend(loc="upper left")
    figure.suptitle(f"campaign {summary['campaign']}: {len(done)} trials")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
