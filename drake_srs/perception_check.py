"""How conservative the perception was, per camera frame (issue 11's targets): the clearance the
robot module was given for each link against the true clearance, and the reported points that
lie on the arm itself. A pure function of the monitor's Measurements and the true scene
(TrueScene: numpy, the kinematics' capsules and the oracle's distances; no Drake).

For each distinct frame the robot module received (a distinct, finite frame_time in
Measurements.obstacle_reports, read from the first sample that carried it), the arm is taken
at the monitor sample nearest the frame's time (the monitor samples every 5 ms, the camera
every 20 ms or more: the arm moves at most a few mm in between), where the true clearance of
every link is Measurements.link_clearances (SceneGraph's signed distances to the nearest
object, moving or static).

- Given clearance of link k: min over the frame's points m and link k's capsules of
  |p_m - x| - r_capsule - ρ_m (x the capsule segment's point nearest p_m, ρ_m the point's
  radius), as the whole-arm law computes it; inf without a point.
- Overestimate of a frame: max over the relevant links (true clearance < RELEVANCE_M) of
  given - true. A frame counts when some link is relevant; a counted frame with no point is
  missed (its overestimate would be infinite: it is counted apart, not in the statistics).
  The target: overestimate ≤ CONSERVATIVE_M in ≥ 99 % of the counted frames, i.e.
  (frames_counted - frames_over_2cm - frames_missed) / frames_counted ≥ 0.99.
- What the camera could see (drake_srs.line_of_sight): a relevant link is observable when the
  point of its nearest object nearest it lies in the camera's view and is neither behind the
  arm nor behind another surface farther than the occlusion depth in front of it. A counted
  frame with a relevant link that is not is hidden (frames_hidden); the same figures over the
  observable links alone (frames_observable, frames_over_2cm_observable,
  frames_missed_observable) tell what the perception misjudged from what no one camera sees.
- Arm point: a reported point whose ball reaches link k (given clearance ≤ ARM_TOLERANCE_M)
  and that is no true object's: its ball, swept back towards the camera along its ray by the
  perception's occlusion depth (the balls are the seen surface and the space hidden behind it,
  Flacco's shadow), comes no nearer than ARM_MARGIN_M to any true object (the scenario's, at
  the frame's sample: drake_srs.oracle's objects and distances). What such a ball holds is
  the arm itself, or a phantom, which is as false an obstacle; a hand's shadow reaching the
  wrist behind it is not. ARM_MARGIN_M leaves room for the range noise and for what moves
  between the frame and its sample. The target: no arm point in ≥ 99.9 % of all frames.
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np

from drake_srs.ground_truth import Measurements
from drake_srs.kinematics import LINK_NAMES, PA10, SrsArm, capsules_in_world
from drake_srs.line_of_sight import CameraView, covered, witnesses
from drake_srs.oracle import Object, link_object_clearance
from drake_srs.perception.self_filter import point_capsule_clearance
from drake_srs.signals import OBSTACLE_REPORT

RELEVANCE_M = 0.5
"""Only links nearer than this to some object count for the overestimate: farther, what the
perception gives them does not change what the law does at human speeds (whole_arm's
d_req = d_st + v_app·(latency + t_i + T_stop): its 15 cm stand-off plus what an obstacle at
1 m/s covers in the ~0.35 s of latency, ψ's travel and the stopping time)."""
CONSERVATIVE_M = 0.02
"""The overestimate the target tolerates (frames_over_2cm counts the frames beyond it)."""
ARM_TOLERANCE_M = 0.01
"""A point's ball reaches a link when its given clearance to the link is at most this."""
ARM_MARGIN_M = 0.05
"""A ball (swept back along its ray) holds no object when every true object is farther than this."""
_FRAME_TIME = OBSTACLE_REPORT.fields.index("frame_time")


def link_clearances_given(p_W: np.ndarray, radii: np.ndarray, q: np.ndarray, arm: SrsArm = PA10) -> np.ndarray:
    """(P, len(LINK_NAMES)): the clearance of each link to each point's ball (P points (P, 3)
    in W with radii (P,), the arm at q): the least over the link's capsules (inf for a link
    without one)."""
    p_a, p_b, capsule_radii = capsules_in_world(arm, q)
    per_capsule = point_capsule_clearance(p_W[:, None, :], p_a[None], p_b[None], capsule_radii) - radii[:, None]
    links = np.array([capsule.link for capsule in arm.capsules])
    return np.stack([per_capsule[:, links == k].min(axis=1, initial=np.inf) for k in range(len(LINK_NAMES))], axis=1)


def frame_samples(measured: Measurements) -> tuple[np.ndarray, np.ndarray]:
    """The distinct frames received: for each, the first sample that carried it and the sample
    nearest its frame time (indices into measured.times), in frame order."""
    times = np.asarray(measured.times, dtype=float)
    frame_times = np.asarray(measured.obstacle_reports, dtype=float).reshape(len(times), -1)[:, _FRAME_TIME]
    finite = np.flatnonzero(np.isfinite(frame_times))
    taken, first = np.unique(frame_times[finite], return_index=True)
    after = np.searchsorted(times, taken).clip(0, len(times) - 1)
    before = (after - 1).clip(0)
    return finite[first], np.where(np.abs(times[before] - taken) <= np.abs(times[after] - taken), before, after)


class TrueScene(NamedTuple):
    """What the perception is compared with: the true objects at the monitor's times
    (drake_srs.oracle objects, e.g. trial_oracle.objects_of), the camera's position in W, how
    far behind a seen surface the perception counts space as occupied (m), the camera's view
    (None: everything from camera_W is in view), how near the arm's surface a ray may pass and
    its pixel still be kept (m; line_of_sight.covered) and what else the camera's rays meet (the
    room: trial_oracle.room_boxes)."""

    objects: Sequence[Object]
    camera_W: np.ndarray
    occlusion_depth_m: float = 0.0
    view: CameraView | None = None
    arm_margin_m: float = 0.0
    occluders: Sequence[Object] = ()

    def camera_view(self) -> CameraView:
        return CameraView.unbounded(self.camera_W) if self.view is None else self.view


def false_balls(p_W: np.ndarray, radii: np.ndarray, scene: TrueScene, k: int) -> np.ndarray:
    """(P,) bool: which balls hold no true object at sample k, swept back towards the camera
    by the occlusion depth (see the module docstring)."""
    if not len(p_W):
        return np.zeros(0, dtype=bool)
    ray = p_W - np.asarray(scene.camera_W, dtype=float)
    ray /= np.maximum(np.linalg.norm(ray, axis=1, keepdims=True), 1e-12)
    back = p_W - (scene.occlusion_depth_m + radii)[:, None] * ray
    nearest = np.full(len(p_W), np.inf)
    for obj in scene.objects:
        clearance = link_object_clearance(back[None, None], p_W[None, None], radii, obj, np.array([k]))[0, 0]
        nearest = np.minimum(nearest, clearance)
    return nearest > ARM_MARGIN_M


def observable_links(q: np.ndarray, relevant: np.ndarray, scene: TrueScene, k: int, arm: SrsArm = PA10) -> np.ndarray:
    """(len(LINK_NAMES),) bool: which of the `relevant` links the camera could report at sample
    k, the arm at q: the witness of each (the point of its nearest object nearest it,
    line_of_sight.witnesses) is covered (line_of_sight.covered); False for the others."""
    observable = np.zeros(len(LINK_NAMES), dtype=bool)
    if not relevant.any() or not scene.objects:
        return observable
    p_a, p_b, radii = capsules_in_world(arm, q)
    points, clearance = witnesses(p_a, p_b, radii, scene.objects, k)
    links = np.array([capsule.link for capsule in arm.capsules])
    rows = [j for j in np.flatnonzero(relevant) if np.any(links == j)]
    nearest = [np.flatnonzero(links == j)[np.argmin(clearance[links == j])] for j in rows]
    if rows:
        observable[rows] = covered(scene.camera_view(), points[nearest], p_a, p_b, radii,
                                   [*scene.objects, *scene.occluders], k, scene.occlusion_depth_m, scene.arm_margin_m)
    return observable


class FrameCheck(NamedTuple):
    """One frame's figures: whether it counts (some link within RELEVANCE_M of an object), its
    overestimate (m; NaN when not counted or missed), whether it was missed (counted, no point),
    whether it holds an arm point, whether some relevant link was hidden from the camera,
    whether some relevant link was observable, and the overestimate over the observable links
    alone (NaN when none is, or missed)."""

    counted: bool
    overestimate_m: float
    missed: bool
    arm_point: bool
    hidden: bool
    observable: bool
    observable_overestimate_m: float


def check_frame(report: np.ndarray, q: np.ndarray, true_clearances: np.ndarray, scene: TrueScene, k: int,
                arm: SrsArm = PA10) -> FrameCheck:
    """One frame: its report, the arm's q, the links' true clearances and the true scene at
    sample k."""
    p_W, radii, _, _ = OBSTACLE_REPORT.points(report)
    given = link_clearances_given(p_W, radii, q, arm)
    relevant = true_clearances < RELEVANCE_M
    counted, missed = bool(relevant.any()), bool(relevant.any() and len(p_W) == 0)
    excess = given.min(axis=0, initial=np.inf) - true_clearances
    observable = observable_links(q, relevant, scene, k, arm)
    reaching = np.any(given <= ARM_TOLERANCE_M, axis=1)
    return FrameCheck(
        counted, float(np.max(excess[relevant])) if counted and not missed else np.nan, missed,
        bool(reaching.any() and np.any(false_balls(p_W[reaching], radii[reaching], scene, k))),
        bool(np.any(relevant & ~observable)), bool(observable.any()),
        float(np.max(excess[observable])) if observable.any() and not missed else np.nan)


def perception_check(measured: Measurements, scene: TrueScene, arm: SrsArm = PA10) -> dict:
    """The run's figures: frames received, frames counted (some link within RELEVANCE_M of an
    object), the overestimate's median, 99th percentile and maximum (m, over the counted
    frames with a point; None without one), the counted frames with a point over
    CONSERVATIVE_M, the frames with an arm point (against the true scene), the counted frames
    missed (no point), and what the camera could see: the counted frames with a hidden relevant
    link, and the frames with an observable one, of which over CONSERVATIVE_M (on the
    observable links) and missed."""
    reports = np.asarray(measured.obstacle_reports, dtype=float).reshape(len(measured.times), -1)
    q = np.asarray(measured.q, dtype=float).reshape(-1, 7)
    truth = np.asarray(measured.link_clearances, dtype=float).reshape(-1, len(LINK_NAMES))
    first, nearest = frame_samples(measured)
    checks = np.array([check_frame(reports[f], q[k], truth[k], scene, k, arm) for f, k in zip(first, nearest)],
                      dtype=float).reshape(-1, len(FrameCheck._fields))
    counted, overestimate, missed, arm_point, hidden, observable, observable_overestimate = checks.T
    seen = overestimate[np.isfinite(overestimate)]
    return {
        "frames": len(checks),
        "frames_counted": int(counted.sum()),
        "overestimate_p50_m": _percentile(seen, 50),
        "overestimate_p99_m": _percentile(seen, 99),
        "overestimate_max_m": _percentile(seen, 100),
        "frames_over_2cm": int(np.count_nonzero(seen > CONSERVATIVE_M)),
        "frames_with_arm_point": int(arm_point.sum()),
        "frames_missed": int(missed.sum()),
        "frames_hidden": int(hidden.sum()),
        "frames_observable": int(observable.sum()),
        "frames_over_2cm_observable": int(np.count_nonzero(observable_overestimate[np.isfinite(observable_overestimate)]
                                                           > CONSERVATIVE_M)),
        "frames_missed_observable": int(np.count_nonzero((observable > 0) & (missed > 0))),
    }


def _percentile(values: np.ndarray, q: float) -> float | None:
    return float(np.percentile(values, q)) if values.size else None
