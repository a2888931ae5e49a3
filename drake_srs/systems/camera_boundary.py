"""The camera module's held boundary (DESIGN.md, "How the two rates must work in Drake"): once
per camera tick T_c it takes a frame's obstacle report, holds it in a drake_srs.frame_buffer
and, after the delay, shows it on `obstacle_W` as discrete state — so the robot module reads it
at every tick at no cost, and the camera chain is computed once per frame.

- ObstacleHold: the boundary of a camera chain in the same diagram (add_camera_module): at
  t_k it pulls the chain's report of the frame taken at t_k and shows it from t_k + L on.
- CameraModule: the boundary of the paper's diagram, pipelined like a camera module on its own
  computer: the frame of t_k (with the joints q_k of that instant) is computed by a FrameSource
  (the camera chain on the module's own copy of the scene) during its cycle, collected at
  t_{k+1} and shown from t_k + T_c + L on.

Both show a frame by a discrete update at the instant it becomes visible: at the tick when
the delay is a whole number of periods, else by an event of its own at each t_k + delay.

A frame the camera chain rejected as bad (its report's frame_time NaN) is treated as missing:
the frame before it stays shown. CameraModule also injects the transport faults of a
drake_srs.faults.FaultPlan: a dropped or stale frame is not shown at all, a late one late_by_s
later (by an event of its own at t_k + delay + late_by_s when that falls between the regular
instants; a newer frame shown first supersedes it); it counts every fault it meets
(signals.CameraFaults; the corruptions are the camera's, counted here by the same plan).
"""

from __future__ import annotations

import math
import time

import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_srs.faults import NO_FAULTS, FaultPlan
from drake_srs.frame_buffer import FrameBuffer
from drake_srs.frame_source import CameraFrame, FrameSource
from drake_srs.signals import JOINTS, OBSTACLE_REPORT, CameraFaults, ObstacleReport, PendingFrame, fields_slice

_PENDING_Q = fields_slice(PendingFrame, f"q_{JOINTS[0]}", len(JOINTS))
_FAULT_INDEX = {kind: i for i, kind in enumerate(CameraFaults.get_fields())}


class _HeldObstacle(LeafSystem):
    """What both boundaries share: the frame buffer, the shown report and the tick / show events.
    Subclasses give the frame to push at each tick (_take)."""

    def __init__(self, name: str, period_s: float, offset_s: float, latency_s: float, delay_s: float,
                 report: ObstacleReport, faults: FaultPlan | None = None):
        super().__init__()
        self.set_name(name)
        if not period_s > 0:
            raise ValueError(f"{type(self).__name__}.period_s must be > 0, got {period_s}")
        if not latency_s >= 0:
            raise ValueError(f"{type(self).__name__}.latency_s must be >= 0, got {latency_s}")
        self._report, self._delay, self._faults = report, float(delay_s), faults
        self._late_by = 0.0 if faults is None else faults.late_by_s
        self._frame_time = report.fields.index("frame_time")
        self._buffer = FrameBuffer.for_latency(report.empty(), latency_s + self._late_by, period_s)
        late_instants = self._late_by > 0 and not _whole_periods(self._late_by, period_s)
        show_offsets = [self._delay] + ([self._delay + self._late_by] if late_instants else [])
        self._show_at_tick = any(_whole_periods(show_offset, period_s) for show_offset in show_offsets)
        self._frames = self.DeclareDiscreteState(self._buffer.empty())
        self._late = self.DeclareDiscreteState(np.zeros(self._buffer.slots))
        self._cycle = self.DeclareDiscreteState(np.array([np.nan]))
        self._shown = self.DeclareDiscreteState(report.empty())
        self._counts = self.DeclareDiscreteState(np.zeros(len(CameraFaults.get_fields())))
        self.DeclareStateOutputPort("obstacle_W", self._shown)
        self.DeclareStateOutputPort("camera_cycle_s", self._cycle)
        self.DeclarePeriodicDiscreteUpdateEvent(float(period_s), float(offset_s), self._tick)
        for show_offset in show_offsets:
            if not _whole_periods(show_offset, period_s):
                self.DeclarePeriodicDiscreteUpdateEvent(float(period_s), float(offset_s) + show_offset, self._show)

    def _take(self, context, discrete_state) -> tuple[float, CameraFrame] | None:
        """The frame to push at this tick, and the time it was taken (None: none)."""
        raise NotImplementedError

    def _tick(self, context, discrete_state):
        frames = context.get_discrete_state(self._frames).value()
        late = context.get_discrete_state(self._late).value()
        taken = self._take(context, discrete_state)
        if taken is not None:
            frame_time, newest = taken
            discrete_state.get_mutable_vector(self._cycle).SetAtIndex(0, newest.compute_s)
            late_by = self._arrival(frame_time, newest.obstacle_W, discrete_state.get_mutable_value(self._counts))
            if late_by is not None:
                frames = self._buffer.pushed(frames, newest.obstacle_W)
                late = self._buffer.pushed_lateness(late, late_by)
                discrete_state.set_value(self._frames, frames)
                discrete_state.set_value(self._late, late)
        if self._show_at_tick:
            discrete_state.set_value(self._shown, self._buffer.visible(frames, context.get_time(), self._delay, late))
        return EventStatus.Succeeded()

    def _arrival(self, frame_time: float, obstacle_W, counts) -> float | None:
        """How late (s) the frame taken at frame_time (its report obstacle_W) arrives, or None
        where it is lost or the chain rejected it (its report's frame_time NaN); counts
        (CameraFaults, updated in place) gets its faults."""
        faults = NO_FAULTS if self._faults is None else self._faults.at(frame_time)
        for kind in faults.kinds():
            counts[_FAULT_INDEX[kind]] += 1
        rejected = math.isnan(obstacle_W[self._frame_time])
        if rejected:
            counts[_FAULT_INDEX["rejected"]] += 1
        if rejected or faults.lost:
            return None
        return self._late_by if faults.late else 0.0

    def _show(self, context, discrete_state):
        frames = context.get_discrete_state(self._frames).value()
        late = context.get_discrete_state(self._late).value()
        discrete_state.set_value(self._shown, self._buffer.visible(frames, context.get_time(), self._delay, late))
        return EventStatus.Succeeded()


def _whole_periods(delay_s: float, period_s: float) -> bool:
    """Whether a delay is a whole number of periods (its instants are the ticks')."""
    periods = delay_s / period_s
    return abs(periods - round(periods)) < 1e-9


class ObstacleHold(_HeldObstacle):
    """The held boundary of a camera chain in the same diagram.

    period_s, offset_s: the camera tick T_c (s) and the time of the first frame. latency_s:
    L >= 0, the delay from a frame to obstacle_W. report: the layout of obstacle_W.
    Input: frame_obstacle_W (report.size), the chain's report of the frame taken now
    (ObstacleExtractor's obstacle_W), pulled once per tick — which renders and processes the
    frame.
    Outputs (state): obstacle_W, the newest frame taken at t_k with t_k + L <= t (frame_time
    NaN and count 0 before the first); camera_cycle_s (1,), the wall seconds the last tick's
    pull of the chain took (a measurement: not reproducible; NaN before the first).
    """

    def __init__(self, *, period_s: float = 0.020, offset_s: float = 0.0, latency_s: float = 0.0,
                 report: ObstacleReport = OBSTACLE_REPORT):
        super().__init__("obstacle_hold", period_s, offset_s, latency_s, latency_s, report)
        self._frame_port = self.DeclareVectorInputPort("frame_obstacle_W", report.size)

    def _take(self, context, discrete_state) -> tuple[float, CameraFrame]:
        start = time.perf_counter()
        obstacle_W = self._frame_port.Eval(context)
        return context.get_time(), CameraFrame(obstacle_W, time.perf_counter() - start)


class CameraModule(_HeldObstacle):
    """The camera module of the paper's diagram as one held boundary, pipelined by one cycle.

    frames: the FrameSource that computes a frame (drake_srs.camera_scene.InProcessFrames or
    drake_srs.camera_worker.WorkerFrames); a frame is a function of (t, q) alone, so where it
    is computed does not change the outputs. period_s, offset_s: the camera tick T_c (s) and
    the time of the first frame. latency_s: L >= 0, transport delay on top of the cycle (the
    paper's slow camera PC). report: the layout of obstacle_W. faults: the FaultPlan of the
    frames (the same as the FrameSource's camera corrupts by), or None: no faults.
    Input: q (7,) rad, read at each tick. Outputs (state): obstacle_W, shown for
    t >= t_k + T_c + L (+ late_by_s for a late frame), camera_cycle_s (the wall seconds of
    the newest collected frame, wherever it ran), as ObstacleHold's, and fault_counts
    (signals.CameraFaults, since the start).
    Discrete state: the frame buffer and its rows' extra delays, camera_cycle_s, the shown
    obstacle_W, the fault counts, and the frame in process (signals.PendingFrame; frame_time
    NaN: none).
    """

    def __init__(self, frames: FrameSource, *, period_s: float = 0.020, offset_s: float = 0.0,
                 latency_s: float = 0.0, report: ObstacleReport = OBSTACLE_REPORT, faults: FaultPlan | None = None):
        super().__init__("camera_module", period_s, offset_s, latency_s, period_s + latency_s, report, faults)
        self.frame_source = frames
        self.DeclareStateOutputPort("fault_counts", self._counts)
        self._q_port = self.DeclareVectorInputPort("q", 7)
        self._pending = self.DeclareDiscreteState(np.full(len(PendingFrame.get_fields()), np.nan))

    def _take(self, context, discrete_state) -> tuple[float, CameraFrame] | None:
        pending = context.get_discrete_state(self._pending).value()
        frame_time = float(PendingFrame(pending).frame_time)
        newest = None if math.isnan(frame_time) else (
            frame_time, self.frame_source.result(frame_time, pending[_PENDING_Q]))
        now, q = context.get_time(), self._q_port.Eval(context)
        self.frame_source.submit(now, q)
        started = discrete_state.get_mutable_value(self._pending)
        PendingFrame(started).frame_time = now
        started[_PENDING_Q] = q
        return newest
