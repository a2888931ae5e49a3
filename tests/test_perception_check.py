"""The perception check (drake_srs.perception_check) on hand-made measurements: the arm held at
Q, one true spherical object whose clearance to every link is computed exactly from the
kinematics' capsules, and reports made by hand — a point that is the object gives no
overestimate, one 5 cm farther gives 5 cm, a point on the arm with nothing near is an arm point
(and not with the object at it, nor when it lies in the shadow of the object in front of the
arm, seen from the camera), a frame with no point while the object is near is missed, and
each frame is judged once, at the sample of its frame time."""

import numpy as np
import pytest

from drake_srs.ground_truth import FAULT_COLUMNS, Measurements
from drake_srs.kinematics import LINK_NAMES, PA10, capsules_in_world, elbow_position
from drake_srs.perception.self_filter import point_capsule_clearance
from drake_srs.oracle import SphereObject
from drake_srs.perception_check import (RELEVANCE_M, TrueScene, false_balls, frame_samples, link_clearances_given,
                                        observable_links, perception_check)
from drake_srs.signals import OBSTACLE_REPORT

Q = np.array([0.1, 0.6, -0.2, 1.4, 0.3, 1.0, -0.4])
RADIUS_M = 0.06
"""The true object: a sphere this big (a hand)."""
GAP_M = 0.1
"""Its surface this far from the elbow sphere E1's, out of the arm's plane."""
E1, E2 = LINK_NAMES.index("E1"), LINK_NAMES.index("E2")
P_A, P_B, CAPSULE_RADII = capsules_in_world(PA10, Q)


def out_of_plane() -> np.ndarray:
    """The unit normal of the arm's plane at Q (shoulder, elbow, wrist): away from every link."""
    n = np.cross(P_B[3] - P_A[3], P_B[5] - P_A[5])
    return n / np.linalg.norm(n)


def object_at(gap_m: float = GAP_M) -> np.ndarray:
    """The centre of the true object whose surface is gap_m from E1's."""
    return elbow_position(PA10, Q) + (CAPSULE_RADII[E1] + RADIUS_M + gap_m) * out_of_plane()


def true_clearances(centre) -> np.ndarray:
    """(len(LINK_NAMES),): every link's signed distance to the sphere at centre (each PA-10
    link has one capsule, in LINK_NAMES order)."""
    return point_capsule_clearance(np.asarray(centre)[None], P_A, P_B, CAPSULE_RADII) - RADIUS_M


def measured(reports, truth, times=None) -> Measurements:
    """Measurements of n samples 5 ms apart with the arm held at Q, these reports (n, size) and
    true link clearances (n, links); the rest zero."""
    reports, truth = np.atleast_2d(reports), np.atleast_2d(truth)
    n = len(reports)
    zeros = np.zeros(n)
    times = 0.005 * np.arange(n) if times is None else np.asarray(times)
    return Measurements(
        times=times, q=np.tile(Q, (n, 1)), psi_command=zeros, intrusion=zeros, ik_status=zeros,
        robot_cycle_s=zeros, camera_cycle_s=zeros, seen=zeros, seen_W=np.zeros((n, 3)), link_clearances=truth,
        obstacle_W=np.zeros((n, 3)), protective_stop=zeros, threatened_link=zeros - 1, watchdog_tripped=zeros,
        watchdog_trips=zeros, watchdog_tripped_s=zeros, task_time_s=times,
        camera_faults=np.zeros((n, len(FAULT_COLUMNS))), obstacle_reports=reports)


def scene(centres, occlusion_depth_m=0.0) -> TrueScene:
    """The true sphere at `centres` ((3,) for all samples, or (n, 3)), the camera 3 m out of
    the arm's plane from the forearm's middle."""
    centres = np.atleast_2d(centres)
    camera = (P_A[E2] + P_B[E2]) / 2 + 3.0 * out_of_plane()
    centres = np.repeat(centres, 200, axis=0) if len(centres) == 1 else centres
    return TrueScene([SphereObject(centres, RADIUS_M)], camera, occlusion_depth_m)


def check(reports, centre, times=None, occlusion_depth_m=0.0) -> dict:
    """perception_check of these reports against the true sphere at centre ((3,), or (n, 3)
    one per sample)."""
    centres = np.atleast_2d(centre)
    truth = [true_clearances(c) for c in centres] if len(centres) > 1 else true_clearances(centres[0])
    return perception_check(measured(reports, truth, times), scene(centre, occlusion_depth_m))


def report(points, radii, frame_time=0.0):
    points = np.reshape(points, (-1, 3))
    return OBSTACLE_REPORT.of(frame_time, points, np.zeros(len(points)), radii=radii)


def test_a_point_that_is_the_object_is_given_its_true_clearance():
    figures = check(report(object_at(), [RADIUS_M]), object_at())
    assert figures["frames"] == figures["frames_counted"] == 1
    for key in ("overestimate_p50_m", "overestimate_p99_m", "overestimate_max_m"):
        assert figures[key] == pytest.approx(0.0, abs=1e-12), key
    assert figures["frames_over_2cm"] == figures["frames_with_arm_point"] == figures["frames_missed"] == 0


def test_a_point_5_cm_farther_overestimates_by_5_cm():
    farther = object_at() + 0.05 * out_of_plane()
    figures = check(report(farther, [RADIUS_M]), object_at())
    assert figures["overestimate_max_m"] == pytest.approx(0.05, abs=1e-12)  # E1's: every other link gains less
    assert figures["frames_over_2cm"] == 1 and figures["frames_missed"] == 0


def test_a_nearer_point_is_conservative_and_the_nearest_point_decides():
    nearer = object_at() - 0.03 * out_of_plane()
    reports = report([object_at() + 0.2 * out_of_plane(), nearer], [RADIUS_M, RADIUS_M])
    truth = true_clearances(object_at())
    figures = check(reports, object_at())
    expected = true_clearances(nearer) - truth  # E1's -3 cm, no link's below; the farther point never nearer
    assert expected[E1] == pytest.approx(-0.03) and expected.min() >= -0.03 - 1e-12
    assert figures["overestimate_max_m"] == pytest.approx(expected[truth < RELEVANCE_M].max(), abs=1e-12)
    assert figures["overestimate_max_m"] < 0
    assert figures["frames_over_2cm"] == 0


def test_links_far_from_every_object_do_not_count():
    far = object_at(RELEVANCE_M + 0.2)
    assert true_clearances(far).min() > RELEVANCE_M
    figures = check(report(far + 0.3 * out_of_plane(), [RADIUS_M]), far)
    assert figures["frames"] == 1 and figures["frames_counted"] == 0
    assert figures["overestimate_max_m"] is None and figures["frames_over_2cm"] == 0


def on_the_forearm() -> np.ndarray:
    """A point on the surface of the forearm E2's capsule, out of the arm's plane."""
    return (P_A[E2] + P_B[E2]) / 2 + CAPSULE_RADII[E2] * out_of_plane()


def test_a_point_on_the_arm_with_nothing_near_is_an_arm_point():
    point = report(on_the_forearm(), [0.02])  # its ball reaches 2 cm into E2
    assert link_clearances_given(*OBSTACLE_REPORT.points(point)[:2], Q)[0, E2] == pytest.approx(-0.02)
    far = object_at(1.0)
    figures = check(point, far)
    assert figures["frames_with_arm_point"] == 1 and figures["frames_counted"] == 0
    touching = (P_A[E2] + P_B[E2]) / 2 + (CAPSULE_RADII[E2] + RADIUS_M + 0.03) * out_of_plane()
    assert true_clearances(touching)[E2] == pytest.approx(0.03)
    figures = check(point, touching)  # the object is at it: no arm point
    assert figures["frames_with_arm_point"] == 0 and figures["frames_counted"] == 1


def test_a_frame_with_no_point_while_an_object_is_near_is_missed():
    nothing = OBSTACLE_REPORT.of(0.0, np.zeros((0, 3)), np.zeros(0))
    figures = check(nothing, object_at())
    assert figures["frames"] == figures["frames_counted"] == figures["frames_missed"] == 1
    assert figures["overestimate_p99_m"] is None and figures["frames_over_2cm"] == 0
    far = check(nothing, object_at(1.0))
    assert far["frames_missed"] == far["frames_counted"] == 0  # nothing near: nothing to miss


def test_each_frame_is_judged_once_at_the_sample_of_its_frame_time():
    # The object moves away at 1 m/s; frames every 20 ms, each received 12 ms after it was taken.
    times = 0.005 * np.arange(40)
    centres = object_at()[None] + times[:, None] * out_of_plane()
    frame_times = np.floor((times - 0.012) / 0.02) * 0.02  # the newest frame received by each sample
    reports = np.array([OBSTACLE_REPORT.empty() if t < 0 else report(object_at() + t * out_of_plane(), [RADIUS_M], t)
                        for t in frame_times])
    figures = check(reports, centres, times)
    assert figures["frames"] == len(np.unique(frame_times[frame_times >= 0])) == 10
    assert figures["overestimate_max_m"] == pytest.approx(0.0, abs=1e-12)  # judged at the receiving sample: -12 mm
    assert figures["overestimate_p50_m"] == pytest.approx(0.0, abs=1e-12)


def test_the_sample_of_a_frame_is_the_nearest_to_its_frame_time():
    seen = report(object_at(), [RADIUS_M], 0.0121)
    reports = np.array([OBSTACLE_REPORT.empty(), OBSTACLE_REPORT.empty(), seen, seen,
                        report(object_at(), [RADIUS_M], 0.0139)])
    first, nearest = frame_samples(measured(reports, np.zeros((5, len(LINK_NAMES)))))
    np.testing.assert_array_equal(first, [2, 4])
    np.testing.assert_array_equal(nearest, [2, 3])  # 0.0121 s: the 0.010 s sample; 0.0139 s: the 0.015 s one


def test_a_ball_in_the_shadow_of_an_object_in_front_of_the_arm_is_no_arm_point():
    """Seen from the camera, a hand 20 cm in front of the forearm; the perception counts the
    space 20 cm behind its pixels as occupied, so a ball reaches the forearm. That ball is the
    hand's shadow, not the arm: no arm point. Without the sweep nothing explains it."""
    in_front = (P_A[E2] + P_B[E2]) / 2 + (CAPSULE_RADII[E2] + RADIUS_M + 0.2) * out_of_plane()
    shadow = report(on_the_forearm(), [0.05])
    assert check(shadow, in_front, occlusion_depth_m=0.2)["frames_with_arm_point"] == 0
    assert check(shadow, in_front, occlusion_depth_m=0.0)["frames_with_arm_point"] == 1
    p_W, radii = OBSTACLE_REPORT.points(shadow)[:2]
    assert false_balls(p_W, radii, scene(in_front, 0.2), 0).tolist() == [False]
    assert false_balls(np.zeros((0, 3)), np.zeros(0), scene(in_front, 0.2), 0).shape == (0,)


def test_a_hand_behind_the_forearm_is_hidden_and_counted_apart():
    """Seen from the camera, a hand 5 cm behind the forearm: its side facing the forearm is
    hidden by the arm, so the perception's miss of it counts as hidden, not as misjudged; the
    same hand in front of the forearm is observable through the occlusion sweep."""
    middle = (P_A[E2] + P_B[E2]) / 2
    behind = middle - (CAPSULE_RADII[E2] + RADIUS_M + 0.05) * out_of_plane()
    figures = check(report(behind - 0.3 * out_of_plane(), [RADIUS_M]), behind)
    assert figures["frames_over_2cm"] == figures["frames_hidden"] == 1
    relevant = true_clearances(behind) < RELEVANCE_M
    assert not observable_links(Q, relevant, scene(behind), 0)[E2]
    assert figures["frames_over_2cm_observable"] <= figures["frames_over_2cm"]
    in_front = middle + (CAPSULE_RADII[E2] + RADIUS_M + 0.05) * out_of_plane()
    relevant = true_clearances(in_front) < RELEVANCE_M
    assert observable_links(Q, relevant, scene(in_front, 0.2), 0)[E2]
    assert not observable_links(Q, relevant, scene(in_front, 0.0), 0)[E2]  # its far side, no sweep
