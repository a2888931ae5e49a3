"""The camera module's frames computed in a worker process on the other core, while the
simulation goes on: WorkerFrames (a FrameSource) starts `python -m drake_srs.camera_worker`,
which builds the camera scene (drake_srs.camera_scene) of the scenario it is sent and answers
(t, q) requests with frames."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import traceback
import weakref
from collections import deque
from multiprocessing.connection import Connection
from pathlib import Path

from drake_srs.camera_scene import build_camera_scene
from drake_srs.frame_source import CameraFrame, FrameSourceError
from drake_srs.process_memory import peak_memory_mb

RENDER_THREADS = "0"
"""LP_NUM_THREADS for the worker unless the user set it: Mesa's software rasteriser (llvmpipe,
behind VTK's EGL here) renders in the calling thread instead of spreading each frame over
threads on every core, the simulation's included."""
START_TIMEOUT_S = 300.0
"""Longest wait for the worker to build its scene (the first render sets VTK up)."""
FRAME_TIMEOUT_S = 5.0
"""Longest wait for one frame (a frame takes milliseconds): a worker that stops answering, a
stopped process say, ends the run with an error instead of freezing it."""
POLL_S = 0.1
"""How often a wait checks that the worker is still alive."""


def _serve(connection) -> None:
    """The worker process: receives the scenario, builds the camera scene, then answers (t, q)
    requests with frames until it receives None or the connection closes. A failure is sent
    back as its traceback."""
    try:
        scene = build_camera_scene(connection.recv())
        connection.send(("ready", peak_memory_mb()))
        while (request := connection.recv()) is not None:
            t, q = request
            frame = scene.frame(t, q)
            connection.send(("frame", (t, q), frame.obstacle_W, frame.compute_s, peak_memory_mb()))
    except (EOFError, BrokenPipeError, ConnectionResetError):
        pass  # the simulation has closed its end (possibly while a last frame was being taken)
    except BaseException:  # everything else, so that the simulation sees why
        try:
            connection.send(("error", traceback.format_exc()))
        except OSError:
            pass


def _frame_key(t: float, q) -> tuple:
    """(t, q) as plain floats: the request sent, and how its answer is matched."""
    return float(t), tuple(float(v) for v in q)


def _stop(process, connection) -> None:
    try:
        connection.send(None)
    except OSError:
        pass
    connection.close()
    try:
        process.wait(timeout=10)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


class WorkerFrames:
    """A FrameSource whose frames are computed in a worker process (`python -m drake_srs.camera_worker`, started here,
    stopped by close() or when this object is collected): submit(t, q) sends the frame's
    request and returns at once, so the frame is computed while the simulation goes on;
    result(t, q) waits for it. Raises FrameSourceError with the worker's traceback if it fails,
    within POLL_S if it dies, and after frame_timeout_s if it stops answering; the worker is
    killed then, so no process is left behind."""

    def __init__(self, scenario, *, frame_timeout_s: float = FRAME_TIMEOUT_S):
        ours, theirs = socket.socketpair()
        package_root = str(Path(__file__).resolve().parents[1])
        environment = {"LP_NUM_THREADS": RENDER_THREADS, **os.environ, "PYTHONPATH": os.pathsep.join(
            filter(None, [package_root, os.environ.get("PYTHONPATH")]))}
        self._process = subprocess.Popen(
            [sys.executable, "-m", "drake_srs.camera_worker", str(theirs.fileno())],
            pass_fds=[theirs.fileno()], stdin=subprocess.DEVNULL, env=environment)
        theirs.close()
        self._connection = Connection(ours.detach())
        self._close = weakref.finalize(self, _stop, self._process, self._connection)
        self._connection.send(scenario)
        self._outstanding: deque = deque()
        self._done: dict = {}
        self._peak_mb = 0.0
        self._ready = False
        self._frame_timeout_s = float(frame_timeout_s)

    def wait_ready(self) -> None:
        """Waits until the worker has built its scene."""
        while not self._ready:
            self._receive(START_TIMEOUT_S)

    def submit(self, t: float, q) -> None:
        key = _frame_key(t, q)
        if not self._close.alive:
            raise FrameSourceError("the camera worker process was closed: no more frames")
        if key not in self._done and key not in self._outstanding:
            try:
                self._connection.send(key)
            except OSError:
                self._fail(self._died())
            self._outstanding.append(key)

    def result(self, t: float, q) -> CameraFrame:
        key = _frame_key(t, q)
        self.submit(*key)
        while key not in self._done:
            self._receive(self._frame_timeout_s if self._ready else START_TIMEOUT_S)
        return self._done.pop(key)

    def peak_memory_mb(self) -> float:
        """The worker's peak resident memory (MB) as of its last answer."""
        return self._peak_mb

    def close(self) -> None:
        self._close()

    def _died(self) -> str:
        return f"the camera worker process has died (exit code {self._process.poll()})"

    def _fail(self, message: str):
        """Kills the worker (it may be stopped or stuck) and raises FrameSourceError."""
        self._process.kill()
        self._close()
        raise FrameSourceError(message) from None

    def _receive(self, timeout_s: float) -> None:
        waited = 0.0
        while not self._connection.poll(POLL_S):
            waited += POLL_S
            if self._process.poll() is not None:
                self._fail(self._died())
            if waited >= timeout_s:
                self._fail(f"the camera worker process did not answer within {timeout_s:g} s")
        try:
            message = self._connection.recv()
        except (EOFError, OSError):
            self._fail(self._died())
        if message[0] == "error":
            self._fail(f"the camera worker process failed:\n{message[1]}")
        if message[0] == "ready":
            self._ready, self._peak_mb = True, message[1]
            return
        _, key, obstacle_W, compute_s, self._peak_mb = message
        self._outstanding.remove(key)
        self._done[key] = CameraFrame(obstacle_W, compute_s)


if __name__ == "__main__":
    _serve(Connection(int(sys.argv[1])))
