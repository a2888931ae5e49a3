"""The robot module's obstacle tracker as a Drake LeafSystem: a thin adapter of
drake_srs.perception.tracking (the math there, the port and the event here)."""

from __future__ import annotations

from pydrake.systems.framework import EventStatus, LeafSystem

from drake_srs.perception.tracking import (
    TRACK_FRAME_TIME,
    TRACK_VELOCITY,
    TrackerParams,
    initial_track,
    track_update,
)
from drake_srs.signals import OBSTACLE_REPORT, ObstacleReport


class ObstacleTracker(LeafSystem):
    """Fills the obstacle report's velocity (header vx, vy, vz) with the tracked obstacle's
    velocity in W, estimated across frames (perception.tracking), one tick every period_s.

    params: the TrackerParams. period_s, offset_s: the robot tick T_r (s) and its phase.
    report: the layout of obstacle_W.
    Input: obstacle_W (report.size), the camera module's report.
    Output: obstacle_W (report.size): the input with its velocity set to the estimate after
    the frame it shows (NaN: unknown). When that frame is newer than the track's (its first
    tick), the output applies it to the track itself, so the report and its velocity always
    belong to the same frame, between ticks too; the tick then stores the same track.
    Discrete state: the track (perception.tracking's layout).

    Per tick only a new frame costs numpy work (track_update, once for the output and once
    for the update); otherwise the update does nothing and the output copies the input and the
    stored velocity.
    """

    def __init__(self, params: TrackerParams = TrackerParams(), period_s: float = 1e-3, *,
                 offset_s: float = 0.0, report: ObstacleReport = OBSTACLE_REPORT):
        super().__init__()
        self.set_name("obstacle_tracker")
        self._params = params
        self._frame_time = report.fields.index("frame_time")
        self._centroid, self._velocity = report.centroid_slice, report.velocity_slice
        self._obstacle_port = self.DeclareVectorInputPort("obstacle_W", report.size)
        self._state = int(self.DeclareDiscreteState(initial_track(params)))  # (an int indexes faster)
        self.DeclareVectorOutputPort("obstacle_W", report.size, self._calc_report,
                                     {self.all_input_ports_ticket(), self.xd_ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(float(period_s), offset_s, self._tick)

    def _new_track(self, report, track):
        """The track after the report's frame, or None when the frame is not new (a NaN
        frame_time is no frame): the frame_time is compared as a Python float first, so a tick
        with no new frame costs no numpy call."""
        frame_time = float(report[self._frame_time])
        if frame_time != frame_time or frame_time == float(track[TRACK_FRAME_TIME]):  # NaN, or the same frame
            return None
        return track_update(track, frame_time, report[self._centroid], self._params)

    def _tick(self, context, discrete_state):
        track = discrete_state.get_mutable_value(self._state)  # starts as the current state
        new = self._new_track(self._obstacle_port.Eval(context), track)
        if new is not None:
            track[:] = new
        return EventStatus.Succeeded()

    def _calc_report(self, context, output):
        report = self._obstacle_port.Eval(context)  # a copy
        track = context.get_discrete_state(self._state).value()
        new = self._new_track(report, track)
        report[self._velocity] = (track if new is None else new)[TRACK_VELOCITY]
        output.SetFromVector(report)
