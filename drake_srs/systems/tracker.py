"""The robot module's obstacle tracker as a Drake LeafSystem: a thin adapter of
drake_srs.perception.tracking (the math there, the port and the event here)."""

from __future__ import annotations

from pydrake.systems.framework import EventStatus, LeafSystem

from drake_srs.perception.tracking import (
    TRACK_FRAME_TIME,
    TrackerParams,
    initial_objects,
    objects_update,
    objects_velocities,
)
from drake_srs.signals import OBSTACLE_REPORT, ObstacleReport


class ObstacleTracker(LeafSystem):
    """Fills the obstacle report's velocities (header vx_j, vy_j, vz_j) with each tracked
    obstacle's velocity in W, estimated across frames (perception.tracking: one track per
    obstacle, matched frame to frame), one tick every period_s.

    params: the TrackerParams. period_s, offset_s: the robot tick T_r (s) and its phase.
    report: the layout of obstacle_W.
    Input: obstacle_W (report.size), the camera module's report.
    Output: obstacle_W (report.size): the input with its velocities set to the estimates after
    the frame it shows (NaN: unknown). When that frame is newer than the tracks' (its first
    tick), the output applies it to the tracks itself, so the report and its velocities always
    belong to the same frame, between ticks too; the tick then stores the same tracks.
    Discrete state: the tracks (perception.tracking.objects_update's layout).

    Per tick only a new frame costs numpy work (objects_update, once: the output and the
    update share it); otherwise the update does nothing, and the output, which Drake asks for
    again after every tick's update, is the last one computed for the same input and tracks
    (a pure function of their values, remembered by them).
    """

    def __init__(self, params: TrackerParams = TrackerParams(), period_s: float = 1e-3, *,
                 offset_s: float = 0.0, report: ObstacleReport = OBSTACLE_REPORT):
        super().__init__()
        self.set_name("obstacle_tracker")
        self._params, self._report = params, report
        self._frame_time = report.fields.index("frame_time")
        self._obstacle_port = self.DeclareVectorInputPort("obstacle_W", report.size)
        self._state = int(self.DeclareDiscreteState(initial_objects(params, report.objects)))  # (an int indexes faster)
        self.DeclareVectorOutputPort("obstacle_W", report.size, self._calc_report,
                                     {self.all_input_ports_ticket(), self.xd_ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(float(period_s), offset_s, self._tick)
        self._last = (b"", b"", None)  # (input bytes, tracks bytes, output): the last output computed
        self._last_update = (b"", b"", None)  # (input bytes, tracks bytes, tracks after): the last update computed

    def _new_tracks(self, report, tracks):
        """The tracks after the report's frame, or None when the frame is not new (a NaN
        frame_time is no frame): the frame_time is compared as a Python float first, so a tick
        with no new frame costs no numpy call; a new frame's tracks are computed once for the
        output and the tick's update (the same input and tracks give the same tracks)."""
        frame_time = float(report[self._frame_time])
        if frame_time != frame_time or frame_time == float(tracks[TRACK_FRAME_TIME]):  # NaN, or the same frame
            return None
        key = (report.tobytes(), tracks.tobytes())
        if key != self._last_update[:2]:
            self._last_update = (*key, objects_update(tracks, frame_time, self._report.centroids(report), self._params))
        return self._last_update[2]

    def _tick(self, context, discrete_state):
        tracks = discrete_state.get_mutable_value(self._state)  # starts as the current state
        new = self._new_tracks(self._obstacle_port.Eval(context), tracks)
        if new is not None:
            tracks[:] = new
        return EventStatus.Succeeded()

    def _calc_report(self, context, output):
        report = self._obstacle_port.Eval(context)  # a copy
        tracks = context.get_discrete_state(self._state).value()
        key = (report.tobytes(), tracks.tobytes())
        if key != self._last[:2]:
            new = self._new_tracks(report, tracks)
            report[self._report.velocity_index] = objects_velocities(tracks if new is None else new, self._params,
                                                                     self._report.objects)
            self._last = (*key, report)
        output.SetFromVector(self._last[2])
