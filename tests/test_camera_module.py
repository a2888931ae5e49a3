"""The camera module of the paper's diagram: CameraModule (the held boundary, pipelined: a frame
taken at t_k is shown from t_k + T_c + L on) on a fake frame source, the camera's own copy of the
scene (build_camera_scene, whose frames are CameraFrames), and the worker process computing the
very same frames."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_srs.camera_scene import InProcessFrames, build_camera_scene
from drake_srs.camera_worker import WorkerFrames
from drake_srs.diagram import initial_configuration
from drake_srs.frame_source import CameraFrame, FrameSourceError
from drake_srs.scenario import load_scenario
from drake_srs.faults import NO_FAULTS, FrameFaults
from drake_srs.signals import OBSTACLE_REPORT, CameraFaults
from drake_srs.systems import CameraModule

T_C = 0.020
Q = np.array([0.3, 0.6, 0.0, 1.2, 0.0, 0.5, 0.0])


FAKE_DISTANCE_M = 0.5
FAKE_COMPUTE_S = 0.001


def fake_report(t, q):
    """The fake frame of (t, q): one point (t, q[0], 0) at FAKE_DISTANCE_M."""
    return OBSTACLE_REPORT.of(t, [[t, float(q[0]), 0.0]], [FAKE_DISTANCE_M])


class FakeFrames:
    """A frame source whose frame at (t, q) is fake_report(t, q); it records the calls."""

    def __init__(self):
        self.submitted, self.collected = [], []

    def submit(self, t, q):
        self.submitted.append(t)

    def result(self, t, q):
        self.collected.append(t)
        return CameraFrame(fake_report(t, q), FAKE_COMPUTE_S)


def module_simulator(latency_s=0.0, offset_s=0.0, faults=None, frames=None):
    frames = frames or FakeFrames()
    module = CameraModule(frames, period_s=T_C, offset_s=offset_s, latency_s=latency_s, faults=faults)
    context = module.CreateDefaultContext()
    module.GetInputPort("q").FixValue(context, Q)
    return module, frames, Simulator(module, context)


def shown_frame_time(module, simulator, t):
    simulator.AdvanceTo(t)
    return OBSTACLE_REPORT.header(module.GetOutputPort("obstacle_W").Eval(simulator.get_context())).frame_time


@pytest.mark.parametrize("latency_s", [0.0, 0.005, 0.040, 0.050])
def test_a_frame_is_shown_one_cycle_plus_the_latency_after_it_was_taken(latency_s):
    """Shown from the update at exactly t_k + T_c + L on: at that instant, before the update,
    the frame before; right after it, the frame of t_k."""
    module, _, simulator = module_simulator(latency_s)
    delay = T_C + latency_s
    periods = round(delay / T_C)
    whole = math.isclose(periods * T_C, delay)
    for k in range(6):
        t_k, previous = k * T_C, ((k - 1) * T_C if k else math.nan)
        assert shown_frame_time(module, simulator, t_k + delay - 1e-6) == pytest.approx(previous, nan_ok=True)
        instant = (k + periods) * T_C if whole else delay + k * T_C  # the show event's own time
        assert shown_frame_time(module, simulator, instant) == pytest.approx(previous, nan_ok=True)
        simulator.AdvancePendingEvents()
        assert shown_frame_time(module, simulator, instant) == pytest.approx(t_k)
        assert shown_frame_time(module, simulator, t_k + delay + 1e-6) == pytest.approx(t_k)


def test_each_frame_is_started_at_its_tick_and_collected_once_at_the_next():
    module, frames, simulator = module_simulator(offset_s=0.005)
    simulator.AdvanceTo(0.005 + 4 * T_C + 1e-4)
    ticks = [0.005 + k * T_C for k in range(5)]
    assert frames.submitted == pytest.approx(ticks)
    assert frames.collected == pytest.approx(ticks[:-1])
    context = simulator.get_context()
    obstacle = module.GetOutputPort("obstacle_W").Eval(context)
    np.testing.assert_array_equal(obstacle, fake_report(ticks[-2], Q))  # shown from ticks[-1]
    assert OBSTACLE_REPORT.header(obstacle).count == 1 and OBSTACLE_REPORT.point(obstacle, 0).y == Q[0]
    assert OBSTACLE_REPORT.point(obstacle, 0).distance == FAKE_DISTANCE_M
    assert module.GetOutputPort("camera_cycle_s").Eval(context)[0] == FAKE_COMPUTE_S


def test_camera_module_holds_state_only_and_checks_its_arguments():
    module, _, _ = module_simulator()
    for j in range(module.num_output_ports()):
        assert not module.HasDirectFeedthrough(0, j)
    with pytest.raises(ValueError, match="period_s"):
        CameraModule(FakeFrames(), period_s=0.0)
    with pytest.raises(ValueError, match="latency_s"):
        CameraModule(FakeFrames(), latency_s=-0.01)


class PlannedFaults:
    """A fault plan (faults.FaultPlan's at) that gives each listed frame index its faults."""

    late_by_s = 0.013

    def __init__(self, faults_by_index):
        self.faults_by_index = faults_by_index

    def at(self, t):
        return self.faults_by_index.get(round(t / T_C), NO_FAULTS)


class RejectingFrames(FakeFrames):
    """FakeFrames whose frames of the listed indices the chain rejected (the report of no frame)."""

    def __init__(self, rejected):
        super().__init__()
        self.rejected = rejected

    def result(self, t, q):
        frame = super().result(t, q)
        return frame._replace(obstacle_W=OBSTACLE_REPORT.empty()) if round(t / T_C) in self.rejected else frame


def test_lost_late_and_rejected_frames_at_the_boundary():
    """Frame 1 dropped, 2 stale, 3 rejected by the chain: frame 0 stays shown until frame 4
    shows; frame 5 late: frame 4 shows until 5's own time plus late_by_s; all counted."""
    plan = PlannedFaults({1: FrameFaults(dropped=True), 2: FrameFaults(stale=True),
                          3: FrameFaults(corruption="shape"), 5: FrameFaults(late=True)})
    module, _, simulator = module_simulator(faults=plan, frames=RejectingFrames({3}))
    for k in (1, 2, 3):
        assert shown_frame_time(module, simulator, k * T_C + T_C + 1e-6) == 0.0
    assert shown_frame_time(module, simulator, 5 * T_C + 1e-6) == pytest.approx(4 * T_C)
    assert shown_frame_time(module, simulator, 6 * T_C + 0.013 - 1e-6) == pytest.approx(4 * T_C)
    assert shown_frame_time(module, simulator, 6 * T_C + 0.013 + 1e-6) == pytest.approx(5 * T_C)
    assert shown_frame_time(module, simulator, 7 * T_C + 1e-6) == pytest.approx(6 * T_C)
    counts = CameraFaults(module.GetOutputPort("fault_counts").Eval(simulator.get_context()))
    assert (counts.dropped, counts.stale, counts.corrupt_shape, counts.rejected, counts.late) == (1, 1, 1, 1, 1)


def test_a_late_frame_overtaken_by_the_next_is_never_shown():
    plan = PlannedFaults({2: FrameFaults(late=True)})
    plan.late_by_s = 0.030  # more than T_c: frame 3 shows first
    module, _, simulator = module_simulator(faults=plan)
    shown = {round(shown_frame_time(module, simulator, t) / T_C) for t in np.arange(0.0205, 0.2, 0.001)}
    assert shown == {0, 1, 3, 4, 5, 6, 7, 8}


# --- the camera's own scene, here and in a worker process ------------------------------------


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("fig7_from_right")


@pytest.fixture(scope="module")
def in_process(scenario):
    return InProcessFrames(build_camera_scene(scenario))


def hand_at(scenario, t):
    return np.interp(t, [w.time_s for w in scenario.obstacles[0].waypoints],
                     [w.position_m[1] for w in scenario.obstacles[0].waypoints])


def test_camera_scene_finds_the_hand_where_it_is_at_the_frame_time(scenario, in_process):
    q = initial_configuration(scenario)
    times = [w.time_s for w in scenario.obstacles[0].waypoints]
    t = 0.5 * (times[0] + times[-1])
    frame = in_process.scene.frame(t, q)
    assert isinstance(frame, CameraFrame) and frame.obstacle_W.shape == (OBSTACLE_REPORT.size,)
    header, nearest = OBSTACLE_REPORT.header(frame.obstacle_W), OBSTACLE_REPORT.point(frame.obstacle_W, 0)
    assert header.frame_time == t and header.count >= 1 and frame.compute_s > 0
    # The tracked obstacle's centroid is on the hand's visible side, within a cube of its centre,
    # and the ball nearest the arm is the hand's.
    assert abs(header.cy_0 - hand_at(scenario, t)) < scenario.obstacles[0].radius_m + scenario.perception.cube_size_m
    _, _, distances, objects = OBSTACLE_REPORT.points(frame.obstacle_W)
    assert objects[0] == 0 and nearest.distance == distances.min()
    again = in_process.result(t, q)  # the same frame again, through the FrameSource
    assert isinstance(again, CameraFrame)
    np.testing.assert_array_equal(again.obstacle_W, frame.obstacle_W)
    later = in_process.scene.frame(times[-1], q)  # another frame does not overwrite the first
    assert OBSTACLE_REPORT.header(later.obstacle_W).frame_time == times[-1]
    np.testing.assert_array_equal(again.obstacle_W, frame.obstacle_W)
    assert OBSTACLE_REPORT.header(frame.obstacle_W).frame_time == t


def test_worker_process_computes_the_same_frames(scenario, in_process):
    q = initial_configuration(scenario)
    requests = [(k * T_C, q + 0.01 * k) for k in range(0, 60, 7)]
    worker = WorkerFrames(scenario)
    try:
        worker.wait_ready()
        for t, q_k in requests:
            worker.submit(t, q_k)
        for t, q_k in reversed(requests):  # collected in any order
            np.testing.assert_array_equal(worker.result(t, q_k).obstacle_W, in_process.result(t, q_k).obstacle_W)
        t, q_k = requests[3]
        frame = worker.result(t, q_k)  # not submitted first
        assert isinstance(frame, CameraFrame) and frame.compute_s > 0
        np.testing.assert_array_equal(frame.obstacle_W, in_process.result(t, q_k).obstacle_W)
        assert worker.peak_memory_mb() > 50
    finally:
        worker.close()
    with pytest.raises(FrameSourceError, match="closed"):
        worker.submit(0.0, q)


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
