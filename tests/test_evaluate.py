"""drake-srs evaluate: records, resume, the summary, and the same records on local processes
and on a Dask cluster of 1 or 2 workers (a LocalCluster started here), on half-second trials."""

import json
import os
import time
from pathlib import Path

import numpy as np
import pytest

from drake_srs.campaign import load_campaign
from drake_srs.cli import main
import drake_srs.evaluate
from drake_srs.evaluate import (AVOIDABLE_M, CAMPAIGN, PLOTS, RECORDS, SUMMARY, WALL_CLOCK_KEYS, CampaignFolderError,
                                CampaignRunError, _link_speed, _local_results, evaluate, summary_table)
from drake_srs.ground_truth import COLUMN, COLUMNS
from drake_srs.kinematics import PA10, elbow_position

TINY = Path(__file__).parent / "data" / "tiny.campaigns.yaml"
TRIALS = 3


def tiny(*overrides):
    return load_campaign(f"{TINY}:tiny", list(overrides))


def records_of(out: Path) -> dict:
    """index -> record of a campaign folder, its wall-clock fields aside."""
    records = [json.loads(line) for line in (out / RECORDS).read_text().splitlines()]
    return {r["index"]: {k: v for k, v in r.items() if k not in WALL_CLOCK_KEYS} for r in records}


@pytest.fixture(scope="module")
def local(tmp_path_factory) -> dict:
    """The tiny campaign on 2 local processes (trials 0, 1), then resumed to TRIALS on 1."""
    out = tmp_path_factory.mktemp("local") / "campaign"
    first = evaluate(tiny(), out, trials=TRIALS - 1, workers=2, progress=False)
    after_first = records_of(out)
    resumed = evaluate(tiny(), out, trials=TRIALS, workers=1, resume=True, progress=False)
    return {"out": out, "first": first, "after_first": after_first, "resumed": resumed, "records": records_of(out)}


def test_a_campaign_folder_holds_its_records_summary_and_plots(local):
    out = local["out"]
    for name in (RECORDS, SUMMARY, PLOTS, CAMPAIGN):
        assert (out / name).is_file(), name
    assert sorted(local["records"]) == list(range(TRIALS))
    for record in local["records"].values():
        assert "error" not in record, record.get("error")
        assert {"parameters", "avoidance", "blind", "oracle"} <= set(record)
        assert record["blind"]["obstacle_seen_fraction"] == 0.0  # the blind run has no camera
        assert record["oracle"]["avoidable"] == (record["oracle"]["best_min_clearance_m"] >= AVOIDABLE_M)
        for run in ("avoidance", "blind"):
            outcome = record[run]
            assert {"protective_stops", "protective_stop_s", "perception"} <= set(outcome)
            assert outcome["collision"] == (outcome["contact"] is not None) == (outcome["min_clearance_m"] <= 0)
            if outcome["collision"]:  # the run stopped at its contact
                assert outcome["stopped_at_contact_s"] is not None
                assert outcome["contact"]["link"] in [name[len("clearance_"):-2] for name in COLUMNS[:8]]


def test_resume_runs_only_the_trials_not_yet_done(local):
    assert local["first"]["throughput"]["trials_run"] == TRIALS - 1
    assert local["resumed"]["throughput"]["trials_run"] == 1
    for index, record in local["after_first"].items():
        assert local["records"][index] == record


def test_the_summary_adds_up_the_records(local):
    summary = json.loads((local["out"] / SUMMARY).read_text())
    records = list(local["records"].values())
    assert summary["finished"] == TRIALS and summary["failed"] == 0
    for run, key in (("avoidance", "with_avoidance"), ("blind", "blind")):
        contacts = [r[run]["collision"] for r in records]
        assert summary[key]["contacts"] == sum(contacts)
        assert summary[key]["contact_rate"] == pytest.approx(np.mean(contacts))
        assert summary[key]["contacts_while_moving"] + summary[key]["contacts_at_rest"] == sum(contacts)
        assert summary[key]["min_clearance_median_m"] == pytest.approx(
            np.median([r[run]["min_clearance_m"] for r in records]))
    assert summary["avoidable"] == sum(r["oracle"]["avoidable"] for r in records)
    assert sum(row["trials"] for row in summary["by_speed"].values()) == TRIALS
    assert summary["protective_stop"]["trials"] == sum(bool(r["avoidance"]["protective_stops"]) for r in records)
    assert summary["perception"]["trials"] == sum(r["avoidance"]["perception"] is not None for r in records)
    text = summary_table(summary)
    assert "with avoidance" in text and "blind" in text and "approach link" in text
    assert "perception:" in text and "protective stops:" in text
    fastest = max(r["avoidance"]["joint_speed_ratio_max"] for r in records)
    assert summary["with_avoidance"]["joint_speed_ratio_max"] == fastest and 0.0 <= fastest <= 1.0
    assert f"fastest joint: {fastest:.2f} of its speed limit" in text


def test_dask_with_one_or_two_workers_gives_the_local_records(local, tmp_path):
    distributed = pytest.importorskip("distributed", reason="dask.distributed is the [cluster] extra")
    # One cluster, started with one worker and then given a second (one start of the cluster less).
    with (distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=50) as cluster,
          distributed.Client(cluster) as client):
        for workers in (1, 2):
            cluster.scale(workers)
            client.wait_for_workers(workers, timeout=120)
            assert len(client.scheduler_info()["workers"]) == workers
            out = tmp_path / f"dask_{workers}"
            summary = evaluate(tiny(), out, trials=TRIALS, scheduler=cluster.scheduler_address, progress=False)
            assert summary["throughput"]["scheduler"] == cluster.scheduler_address
            assert records_of(out) == local["records"], f"{workers} Dask workers"


def test_a_used_folder_needs_resume_and_the_same_campaign(local):
    with pytest.raises(CampaignFolderError, match="--resume"):
        evaluate(tiny(), local["out"], trials=1, progress=False)
    with pytest.raises(CampaignFolderError, match="another campaign"):
        evaluate(tiny("seed=6"), local["out"], trials=1, resume=True, progress=False)


def test_bad_arguments_exit_2_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "never"
    for argv, message in (
        (["--campaign", "no_such_campaign"], "no campaign 'no_such_campaign'"),
        (["--campaign", f"{TINY}:tiny", "--set", "approach.speed_m_s=[2, 1]"], "'approach.speed_m_s'"),
        (["--campaign", f"{TINY}:tiny", "--trials", "0"], "--trials"),
    ):
        assert main(["evaluate", *argv, "--out", str(out), "--quiet"]) == 2
        assert message in capsys.readouterr().err
        assert not out.exists()
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    assert main(["evaluate", "--campaign", f"{TINY}:tiny", "--out", str(a_file), "--quiet"]) == 2
    assert "is not a folder" in capsys.readouterr().err and a_file.read_text() == "x"
    assert main(["evaluate", "--campaign", f"{TINY}:tiny", "--out", str(a_file / "under"), "--quiet"]) == 2
    assert "cannot be made" in capsys.readouterr().err


def test_the_link_speed_at_contact_is_that_of_its_fastest_point():
    # S1 turns at 0.5 rad/s: the elbow centre moves at 0.5 rad/s times its distance from the z axis.
    times = np.array([0.0, 0.01])
    q = np.array([[0.0, 0.6, 0.0, 1.0, 0.0, 0.5, 0.0], [0.005, 0.6, 0.0, 1.0, 0.0, 0.5, 0.0]])
    data = np.zeros((len(COLUMNS), 2))
    data[[COLUMN[f"q_{j}_rad"] for j in PA10.joint_names]] = q.T
    elbow = elbow_position(PA10, q[0])
    expected = 0.5 * np.hypot(elbow[0], elbow[1])
    assert _link_speed(data, times, 1, 4) == pytest.approx(expected, rel=1e-4)
    assert _link_speed(data, times, 0, 4) == 0.0


def test_reuse_takes_the_blind_runs_and_verdicts_of_the_same_trials(local, tmp_path):
    """--reuse runs only the avoidance runs; the blind runs and verdicts come from the earlier
    records of the same draws (a trial drawn differently runs its own), and the records are
    those of a full run."""
    records = local["records"]
    altered = {i: dict(r) for i, r in records.items()}
    altered[1]["parameters"] = {**altered[1]["parameters"], "seed": -1}  # no longer the same draw
    earlier = tmp_path / "earlier"
    earlier.mkdir()
    (earlier / RECORDS).write_text("".join(json.dumps(r) + "\n" for r in altered.values()))
    out = tmp_path / "reusing"
    evaluate(tiny(), out, trials=2, workers=1, progress=False, reuse=earlier)
    again = records_of(out)
    assert again[0].pop("reused") is True and "reused" not in again[1]
    assert again[0] == records[0] and again[1] == records[1]
    with pytest.raises(CampaignFolderError, match="no trials.jsonl"):
        evaluate(tiny(), tmp_path / "other", trials=1, progress=False, reuse=tmp_path / "nothing")


def dies_on_trial_1(campaign, index, reused=None):
    """A trial function whose worker process dies on trial 1 (run in a spawned worker)."""
    if index == 1:
        os._exit(3)
    return {"index": index}


def hangs(campaign, index, reused=None):
    time.sleep(60)


def test_a_dying_worker_ends_the_campaign_with_a_clear_error():
    start = time.perf_counter()
    with pytest.raises(CampaignRunError, match="a worker process died"):
        list(_local_results(tiny(), [0, 1, 2], 1, trial=dies_on_trial_1))
    assert time.perf_counter() - start < 60


def test_workers_that_finish_nothing_end_the_campaign(monkeypatch):
    monkeypatch.setattr(drake_srs.evaluate, "SILENCE_S", 2.0)
    with pytest.raises(CampaignRunError, match="no trial finished in 2 s"):
        list(_local_results(tiny(), [0], 1, trial=hangs))


HANGING_CAMPAIGN = """
import os, sys, time
from pathlib import Path
from drake_srs.evaluate import _local_results
from tests.test_evaluate import tiny

def hangs(campaign, index, reused=None):
    (Path(__file__).parent / f"running_{os.getpid()}").touch()
    time.sleep(60)

if __name__ == "__main__":
    list(_local_results(tiny(), [0, 1], 2, trial=hangs))
"""


def children_of(pid: int) -> list[int]:
    """The processes whose parent is pid (from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if entry.name.isdigit() and int(fields[1]) == pid:
            out.append(int(entry.name))
    return out


def alive(pid: int) -> bool:
    try:
        return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads the processes from /proc (Linux)")
def test_the_workers_die_with_a_killed_campaign(tmp_path):
    """SIGKILL runs no cleanup in the campaign's process: its pool workers still go."""
    import signal
    import subprocess
    import sys

    script = tmp_path / "hanging_campaign.py"
    script.write_text(HANGING_CAMPAIGN)
    root = Path(__file__).resolve().parent.parent
    parent = subprocess.Popen([sys.executable, str(script)], cwd=root, env={**os.environ, "PYTHONPATH": str(root)})
    workers = []
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(workers) < 2:  # both in a trial
            time.sleep(0.2)
            workers = [int(marker.name.split("_")[1]) for marker in tmp_path.glob("running_*")]
        assert len(workers) == 2, "the pool's two workers never started a trial"
        assert set(workers) <= set(children_of(parent.pid))
        parent.send_signal(signal.SIGKILL)
        parent.wait(10)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(alive(p) for p in workers):
            time.sleep(0.1)
        assert not any(alive(p) for p in workers), "a worker outlived its campaign"
    finally:
        parent.kill()
        for p in [*children_of(parent.pid), *workers]:
            if alive(p):
                os.kill(p, signal.SIGKILL)


def test_evaluate_restores_its_callers_sigterm_handler(monkeypatch, tmp_path):
    """The CLI turns SIGTERM into Ctrl-C for the campaign only: main() called in-process leaves
    the caller's handler as it was, whichever way the campaign ends."""
    import signal

    def stopped(*args, **kwargs):
        assert signal.getsignal(signal.SIGTERM) is not mine
        raise KeyboardInterrupt

    def mine(signum, frame):
        pass

    previous = signal.signal(signal.SIGTERM, mine)
    try:
        monkeypatch.setattr(drake_srs.evaluate, "evaluate", stopped)
        assert main(["evaluate", "--campaign", "elbow_sides", "--trials", "1", "--out", str(tmp_path / "c")]) == 130
        assert signal.getsignal(signal.SIGTERM) is mine
    finally:
        signal.signal(signal.SIGTERM, previous)


def test_the_summary_counts_the_trials_with_each_fault(local):
    from drake_srs.evaluate import summarize

    records = [dict(r, parameters=dict(r["parameters"], fault=kind))
               for r, kind in zip(local["records"].values(), ["stale", None, "stale"])]
    records[0]["avoidance"] = dict(records[0]["avoidance"], watchdog_trips=2)
    summary = summarize(records, tiny())
    assert summary["trials_with_fault"] == {"stale": 2}
    assert summary["trials_with_watchdog_trip"] == 1
    assert "trials with a fault: stale 2" in summary_table(summary)


def perception(frames, counted, over, missed, arm, p99, hidden=None):
    figures = {"frames": frames, "frames_counted": counted, "overestimate_p50_m": 0.0, "overestimate_p99_m": p99,
               "overestimate_max_m": p99, "frames_over_2cm": over, "frames_with_arm_point": arm,
               "frames_missed": missed}
    if hidden is not None:  # frames hidden, observable, over 2 cm of those, missed of those
        figures.update(zip(("frames_hidden", "frames_observable", "frames_over_2cm_observable",
                            "frames_missed_observable"), hidden))
    return figures


def test_the_summary_pools_the_perception_and_the_protective_stops(local):
    from drake_srs.evaluate import summarize

    records = list(local["records"].values())
    figures = [(perception(200, 100, 1, 1, 0, 0.01, hidden=(10, 90, 0, 1)), 1, 0.5),
               (perception(300, 100, 0, 0, 1, 0.03), 0, 0.0),  # without the line of sight (an older record)
               (None, 2, 1.5)]  # the last run's record has no perception figures (an older record)
    records = [dict(r, avoidance=dict(r["avoidance"], perception=p, protective_stops=stops, protective_stop_s=s))
               for r, (p, stops, s) in zip(records, figures)]
    summary = summarize(records, tiny())
    assert summary["perception"] == {
        "trials": 2, "frames": 500, "frames_counted": 200, "frames_within_2cm_share": pytest.approx(198 / 200),
        "frames_missed_share": pytest.approx(1 / 200), "frames_without_arm_point_share": pytest.approx(499 / 500),
        "overestimate_p99_worst_m": 0.03, "overestimate_p99_median_m": pytest.approx(0.02),
        "frames_hidden_share": pytest.approx(10 / 100), "frames_observable": 90,
        "observable_within_2cm_share": pytest.approx(89 / 90)}
    assert summary["protective_stop"] == {"trials": 2, "total_s": 2.0, "median_s": 1.0}
    text = summary_table(summary)
    assert "perception: 99.00 % of 200 counted frames within 2 cm (0.50 % missed), 99.80 % of 500 frames" in text
    assert "overestimate p99: 30.0 mm (worst trial), 20.0 mm (median trial)" in text
    assert ("what the camera could see: 98.89 % of 90 frames within 2 cm on the links it could see "
            "(10.00 % of the counted frames had a link hidden from it)") in text
    assert "protective stops: 2 trials, 2.00 s in all, median 1.00 s" in text
