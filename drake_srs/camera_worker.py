"""Where the camera module's frames are computed: on the module's own copy of the scene, in
this process or in a worker process on the other core.

The camera renders its own copy of the scene (the PA-10 at the frame's q, the room, the obstacle
at the frame's time) rather than the simulation's SceneGraph: a render engine in that SceneGraph
would have its poses updated at every 1 ms plant step, though it renders only once per T_c. A
frame is a function of (t, q) alone (the noise is seeded by the frame index), so the same frame
comes out wherever it is computed; CameraModule (drake_srs.systems) holds and shows the results.
"""

from __future__ import annotations

import os
import resource
import socket
import subprocess
import sys
import traceback
import weakref
from collections import deque
from multiprocessing.connection import Connection
from pathlib import Path

import numpy as np

RENDER_THREADS = "0"
"""LP_NUM_THREADS for the worker unless the user set it: Mesa's software rasteriser (llvmpipe,
behind VTK's EGL here) renders in the calling thread instead of spreading each frame over
threads on every core, the simulation's included (about 5 % faster per frame, measured here)."""
WORKER_TIMEOUT_S = 300.0
"""Longest wait for the worker to start or to answer one frame before giving up."""


def _peak_memory_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class CameraScene:
    """The camera module's own diagram (drake_srs.diagram.build_camera_scene): a plant and
    SceneGraph with the scenario's arm, room and obstacle, the renderer and the camera chain.
    frame(t, q) poses the arm at q and the obstacle at t, and takes the frame. One frame is
    taken here already: the renderer's first costs ~0.2 s (VTK sets up its pipeline)."""

    def __init__(self, diagram, plant, arm, extractor):
        self.diagram, self._plant, self._arm, self._extractor = diagram, plant, arm, extractor
        self._context = diagram.CreateDefaultContext()
        self._plant_context = plant.GetMyMutableContextFromRoot(self._context)
        self._extractor_context = extractor.GetMyContextFromRoot(self._context)
        self.frame(0.0, plant.GetPositions(self._plant_context, arm))

    def frame(self, t: float, q) -> tuple[list[float], float]:
        """([frame_time, x, y, z, valid, distance] of the frame at time t with the joints at q,
        the wall seconds it took)."""
        self._context.SetTime(t)
        self._plant.SetPositions(self._plant_context, self._arm, np.asarray(q, dtype=float))
        return self._extractor.measure(self._extractor_context)


class InProcessFrames:
    """Frames computed here, when they are collected."""

    def __init__(self, scene: CameraScene):
        self.scene = scene

    def submit(self, t: float, q) -> None:
        """Nothing to start: the frame is computed by result()."""

    def result(self, t: float, q) -> tuple[list[float], float]:
        return self.scene.frame(t, q)

    def peak_memory_mb(self) -> float:
        """0: the frames' memory is this process's."""
        return 0.0

    def close(self) -> None:
        """Nothing to stop."""


def _serve(connection) -> None:
    """The worker process: receives the scenario, builds the camera scene, then answers (t, q)
    requests with frames until it receives None or the connection closes. A failure is sent
    back as its traceback."""
    try:
        from drake_srs.diagram import build_camera_scene

        scene = build_camera_scene(connection.recv())
        connection.send(("ready", _peak_memory_mb()))
        while (request := connection.recv()) is not None:
            t, q = request
            row, elapsed = scene.frame(t, q)
            connection.send(("frame", (t, q), row, elapsed, _peak_memory_mb()))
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
    """Frames computed in a worker process (`python -m drake_srs.camera_worker`, started here,
    stopped by close() or when this object is collected): submit(t, q) sends the frame's
    request and returns at once, so the frame is computed while the simulation goes on;
    result(t, q) waits for it. Raises RuntimeError with the worker's traceback if it fails, or
    if it dies."""

    def __init__(self, scenario):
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

    def wait_ready(self) -> None:
        """Waits until the worker has built its scene."""
        while not self._ready:
            self._receive()

    def submit(self, t: float, q) -> None:
        key = _frame_key(t, q)
        if key not in self._done and key not in self._outstanding:
            self._connection.send(key)
            self._outstanding.append(key)

    def result(self, t: float, q) -> tuple[list[float], float]:
        key = _frame_key(t, q)
        self.submit(*key)
        while key not in self._done:
            self._receive()
        return self._done.pop(key)

    def peak_memory_mb(self) -> float:
        """The worker's peak resident memory (MB) as of its last answer."""
        return self._peak_mb

    def close(self) -> None:
        self._close()

    def _receive(self) -> None:
        died = f"the camera worker process has died (exit code {self._process.poll()})"
        if not self._connection.poll(WORKER_TIMEOUT_S):
            raise RuntimeError(f"the camera worker process did not answer within {WORKER_TIMEOUT_S:.0f} s")
        try:
            message = self._connection.recv()
        except EOFError:
            raise RuntimeError(died) from None
        if message[0] == "error":
            raise RuntimeError(f"the camera worker process failed:\n{message[1]}")
        if message[0] == "ready":
            self._ready, self._peak_mb = True, message[1]
            return
        _, key, row, elapsed, self._peak_mb = message
        self._outstanding.remove(key)
        self._done[key] = (row, elapsed)


if __name__ == "__main__":
    _serve(Connection(int(sys.argv[1])))
