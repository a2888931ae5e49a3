"""The camera worker process when it goes wrong: killed, terminated or stopped, it ends the run
with a FrameSourceError within moments (never a hang) and leaves no process behind; through
the CLI that is a message and a non-zero exit, not a traceback — also when it dies in the
middle of a simulation."""

import os
import signal
import time

import pytest
from pydrake.systems.analysis import Simulator

import drake_srs.cli
from drake_srs.camera_worker import WorkerFrames
from drake_srs.diagram import build_diagram, initial_configuration
from drake_srs.frame_source import FrameSourceError
from drake_srs.scenario import load_scenario

T_C = 0.020


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("fig7_from_right")


def ready_worker(scenario, **options) -> WorkerFrames:
    worker = WorkerFrames(scenario, **options)
    worker.wait_ready()
    return worker


def gone(process, within_s: float = 5.0) -> bool:
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            return True
        time.sleep(0.02)
    return False


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_a_worker_that_dies_ends_the_wait_at_once(scenario, sig):
    worker = ready_worker(scenario)
    q = initial_configuration(scenario)
    worker.result(0.0, q)
    os.kill(worker._process.pid, sig)
    start = time.monotonic()
    with pytest.raises(FrameSourceError, match="died"):
        worker.submit(T_C, q)
        worker.result(T_C, q)
    assert time.monotonic() - start < 2.0
    assert gone(worker._process)


def test_a_worker_that_stops_answering_is_killed_after_the_frame_timeout(scenario):
    worker = ready_worker(scenario, frame_timeout_s=0.5)
    q = initial_configuration(scenario)
    os.kill(worker._process.pid, signal.SIGSTOP)
    start = time.monotonic()
    with pytest.raises(FrameSourceError, match=r"did not answer within 0\.5 s"):
        worker.result(0.0, q)
    assert 0.4 < time.monotonic() - start < 3.0
    assert gone(worker._process)


def test_a_worker_killed_mid_run_ends_the_simulation_at_once_and_leaves_no_process():
    scenario = load_scenario("fig7_from_right", ["camera.width=44", "camera.height=36", "duration_s=1.0"])
    built = build_diagram(scenario, camera="worker")
    try:
        simulator = Simulator(built.diagram)
        simulator.AdvanceTo(0.1)
        os.kill(built.camera_frames._process.pid, signal.SIGKILL)
        start = time.monotonic()
        with pytest.raises(FrameSourceError, match="died"):
            simulator.AdvanceTo(1.0)
        assert time.monotonic() - start < 2.0
        assert simulator.get_context().get_time() < 0.1 + 2 * T_C
    finally:
        built.camera_frames.close()
    assert gone(built.camera_frames._process, within_s=0.5)


def test_the_cli_reports_a_worker_failure_without_a_traceback(monkeypatch, capsys, tmp_path):
    def failing_simulate(*args, **kwargs):
        raise FrameSourceError("the camera worker process has died (exit code -9)")

    monkeypatch.setattr("drake_srs.simulation.simulate", failing_simulate)
    code = drake_srs.cli.main(["simulate", "--out", str(tmp_path / "out"), "--quiet", "--no-replay"])
    captured = capsys.readouterr()
    assert code == 1
    assert "camera worker process has died" in captured.err and "Traceback" not in captured.err
    assert not (tmp_path / "out").exists()
