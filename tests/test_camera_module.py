"""The camera module of the paper's diagram: CameraModule (the held boundary, pipelined: a frame
taken at t_k is shown after t_k + T_c + L) on a fake frame source, the camera's own copy of the
scene (build_camera_scene), and the worker process computing the very same frames."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_srs.camera_worker import InProcessFrames, WorkerFrames
from drake_srs.diagram import build_camera_scene, initial_configuration
from drake_srs.scenario import load_scenario
from drake_srs.systems.camera import OBSTACLE_FRAME_TIME, OBSTACLE_VALID, CameraModule

T_C = 0.020
Q = np.array([0.3, 0.6, 0.0, 1.2, 0.0, 0.5, 0.0])


class FakeFrames:
    """A frame source whose frame at (t, q) is [t, t, q[0], 0, 1, 0.5]; it records the calls."""

    def __init__(self):
        self.submitted, self.collected = [], []

    def submit(self, t, q):
        self.submitted.append(t)

    def result(self, t, q):
        self.collected.append(t)
        return [t, t, float(q[0]), 0.0, 1.0, 0.5], 0.001


def module_simulator(latency_s=0.0, offset_s=0.0):
    frames = FakeFrames()
    module = CameraModule(frames, period_s=T_C, offset_s=offset_s, latency_s=latency_s)
    context = module.CreateDefaultContext()
    module.GetInputPort("q").FixValue(context, Q)
    return module, frames, Simulator(module, context)


def shown_frame_time(module, simulator, t):
    simulator.AdvanceTo(t)
    return module.GetOutputPort("obstacle_W").Eval(simulator.get_context())[OBSTACLE_FRAME_TIME]


@pytest.mark.parametrize("latency_s", [0.0, 0.005, 0.040, 0.050])
def test_a_frame_is_shown_one_cycle_plus_the_latency_after_it_was_taken(latency_s):
    module, _, simulator = module_simulator(latency_s)
    delay = T_C + latency_s
    assert math.isnan(shown_frame_time(module, simulator, delay - 1e-6))  # just before t_0 + T_c + L
    assert shown_frame_time(module, simulator, delay + 1e-6) == 0.0
    for k in range(1, 6):
        t_k = k * T_C
        assert shown_frame_time(module, simulator, t_k + delay - 1e-6) == pytest.approx((k - 1) * T_C)
        assert shown_frame_time(module, simulator, t_k + delay + 1e-6) == pytest.approx(t_k)


def test_each_frame_is_started_at_its_tick_and_collected_once_at_the_next():
    module, frames, simulator = module_simulator(offset_s=0.005)
    simulator.AdvanceTo(0.005 + 4 * T_C + 1e-4)
    ticks = [0.005 + k * T_C for k in range(5)]
    assert frames.submitted == pytest.approx(ticks)
    assert frames.collected == pytest.approx(ticks[:-1])
    context = simulator.get_context()
    obstacle = module.GetOutputPort("obstacle_W").Eval(context)
    assert obstacle[OBSTACLE_VALID] == 1.0 and obstacle[1] == Q[0]
    assert module.GetOutputPort("obstacle_distance").Eval(context)[0] == 0.5
    assert module.GetOutputPort("camera_cycle_s").Eval(context)[0] == 0.001


def test_camera_module_holds_state_only_and_checks_its_arguments():
    module, _, _ = module_simulator()
    for j in range(module.num_output_ports()):
        assert not module.HasDirectFeedthrough(0, j)
    with pytest.raises(ValueError, match="period_s"):
        CameraModule(FakeFrames(), period_s=0.0)
    with pytest.raises(ValueError, match="latency_s"):
        CameraModule(FakeFrames(), latency_s=-0.01)


# --- the camera's own scene, here and in a worker process ------------------------------------


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("fig7_from_right")


@pytest.fixture(scope="module")
def in_process(scenario):
    return InProcessFrames(build_camera_scene(scenario))


def hand_at(scenario, t):
    return np.interp(t, [w.time_s for w in scenario.obstacle.waypoints],
                     [w.position_m[1] for w in scenario.obstacle.waypoints])


def test_camera_scene_finds_the_hand_where_it_is_at_the_frame_time(scenario, in_process):
    q = initial_configuration(scenario)
    times = [w.time_s for w in scenario.obstacle.waypoints]
    t = 0.5 * (times[0] + times[-1])
    row, elapsed = in_process.result(t, q)
    assert row[0] == t and row[4] == 1.0 and elapsed > 0
    # The cube centroid is on the hand's visible side, within a cube of its centre.
    assert abs(row[2] - hand_at(scenario, t)) < scenario.obstacle.radius_m + scenario.perception.cube_size_m
    assert in_process.result(t, q)[0] == row  # the same frame again


def test_worker_process_computes_the_same_frames(scenario, in_process):
    q = initial_configuration(scenario)
    requests = [(k * T_C, q + 0.01 * k) for k in range(0, 60, 7)]
    worker = WorkerFrames(scenario)
    try:
        worker.wait_ready()
        for t, q_k in requests:
            worker.submit(t, q_k)
        for t, q_k in reversed(requests):  # collected in any order
            assert worker.result(t, q_k)[0] == in_process.result(t, q_k)[0]
        t, q_k = requests[3]
        assert worker.result(t, q_k)[0] == in_process.result(t, q_k)[0]  # not submitted first
        assert worker.peak_memory_mb() > 50
    finally:
        worker.close()
    with pytest.raises(OSError):
        worker.submit(0.0, q)  # closed


def test_a_failing_worker_raises_its_traceback(scenario):
    camera = dataclasses.replace(scenario.camera, look_at_m=list(np.add(scenario.camera.position_m, [0, 0, -1])))
    worker = WorkerFrames(dataclasses.replace(scenario, camera=camera))  # looks straight down: look_at fails
    try:
        with pytest.raises(RuntimeError, match=r"camera worker process failed:(.|\n)*parallel to up_W"):
            worker.wait_ready()
    finally:
        worker.close()


def test_closing_while_a_frame_is_in_flight_ends_the_worker_quietly(scenario, capfd):
    worker = WorkerFrames(scenario)
    worker.wait_ready()
    worker.submit(T_C, initial_configuration(scenario))  # the simulation ends before collecting it
    worker.close()
    assert "Traceback" not in capfd.readouterr().err
