"""The obstacle tracker: the velocity of the tracked obstacle estimated across frames
(perception.tracking), accurate under the camera's centroid noise once its window fills, reset
when the track breaks (no obstacle, a jump, a gap); and its LeafSystem (systems.tracker), whose
output is the report it reads with the velocity of that same frame."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_srs.perception.tracking import (
    TrackerParams,
    initial_objects,
    initial_track,
    objects_size,
    objects_update,
    objects_velocities,
    track_samples,
    track_size,
    track_update,
    track_velocity,
)
from drake_srs.signals import OBSTACLE_REPORT
from drake_srs.systems.tracker import ObstacleTracker

PARAMS = TrackerParams()
DT = 0.02
"""The camera's default frame period (50 Hz)."""
P0 = np.array([0.6, -0.3, 0.9])
V = np.array([0.8, -0.5, 0.3])


def run(frames, params=PARAMS):
    """The tracks after each (frame_time, centroid) in turn, from the initial one."""
    track, tracks = initial_track(params), []
    for frame_time, centroid in frames:
        track = track_update(track, frame_time, centroid, params)
        tracks.append(track)
    return tracks


def moving(n, velocity=V, start=0.0, p0=P0, noise_m=0.0, seed=0):
    """n frames DT apart from `start` of a centroid moving at velocity from p0, with Gaussian
    noise of noise_m per axis."""
    rng = np.random.default_rng(seed)
    return [(start + k * DT, p0 + velocity * k * DT + rng.normal(0.0, noise_m, 3)) for k in range(n)]


def test_the_track_is_a_flat_vector_all_unknown_at_first():
    track = initial_track(PARAMS)
    assert track.shape == (track_size(PARAMS),) == (4 + 4 * PARAMS.window_frames,)
    assert np.isnan(track).all() and np.isnan(track_velocity(track, PARAMS)).all()
    assert len(track_samples(track, PARAMS)[0]) == 0


def test_a_noiseless_constant_velocity_is_exact_from_the_second_sample_on():
    tracks = run(moving(PARAMS.window_frames + 5))
    assert np.isnan(track_velocity(tracks[0], PARAMS)).all()
    for track in tracks[1:]:
        np.testing.assert_allclose(track_velocity(track, PARAMS), V, atol=1e-9)


def test_the_velocity_is_within_a_tenth_of_a_m_s_under_1_cm_noise_at_50_hz_once_the_window_fills():
    """With the noise declared (centroid_noise_m), no change of motion is seen in a steady one."""
    params = TrackerParams(centroid_noise_m=0.01)
    for seed in range(5):
        tracks = run(moving(100, noise_m=0.01, seed=seed), params)
        errors = [np.linalg.norm(track_velocity(track, params) - V) for track in tracks[params.window_frames - 1:]]
        assert max(errors) < 0.1, (seed, max(errors))
        full = tracks[params.window_frames:]
        assert all(len(track_samples(track, params)[0]) == params.window_frames for track in full)


def at_rest_then_moving(params, noise_m=0.002, seed=1):
    """The speed estimates (m/s) in the frames after a centroid at rest for 20 frames sets off
    at 1 m/s (frame 0: the first that shows it moved), with Gaussian noise of noise_m."""
    velocity, rng = np.array([0.0, -1.0, 0.0]), np.random.default_rng(seed)
    frames = [(k * DT, P0 + velocity * max(0, k - 20) * DT + rng.normal(0.0, noise_m, 3)) for k in range(32)]
    return [float(np.linalg.norm(track_velocity(track, params))) for track in run(frames, params)[21:]]


def test_a_centroid_that_sets_off_shows_its_speed_two_frames_after_where_one_line_shows_a_fraction():
    hinged = at_rest_then_moving(PARAMS)
    assert hinged[1] > 0.8 and all(abs(speed - 1.0) < 0.1 for speed in hinged[3:])
    line = at_rest_then_moving(TrackerParams(centroid_noise_m=0.0))
    assert line[1] < 0.1 and line[9] < 0.8  # the window filling with the motion


def test_the_window_keeps_the_newest_samples_oldest_first():
    params = TrackerParams(window_frames=3)
    frames = moving(5)
    times, centroids = track_samples(run(frames, params)[-1], params)
    np.testing.assert_array_equal(times, [t for t, _ in frames[-3:]])
    np.testing.assert_array_equal(centroids, [c for _, c in frames[-3:]])


def test_a_jump_no_obstacle_could_make_restarts_the_window_from_the_new_object():
    frames = moving(10)
    other = P0 + np.array([0.0, 0.5, 0.0])  # 0.5 m in one frame: 25 m/s
    tracks = run(frames + [(10 * DT, other), (11 * DT, other + np.array([0.0, 0.0, -0.01]))])
    assert np.isnan(track_velocity(tracks[-2], PARAMS)).all() and len(track_samples(tracks[-2], PARAMS)[0]) == 1
    np.testing.assert_allclose(track_velocity(tracks[-1], PARAMS), [0.0, 0.0, -0.5], atol=1e-9)


def test_a_move_within_the_noise_margin_is_no_jump():
    step = PARAMS.max_speed_m_s * DT + 0.9 * PARAMS.jump_margin_m
    tracks = run([(0.0, P0), (DT, P0 + [step, 0.0, 0.0])])
    assert len(track_samples(tracks[-1], PARAMS)[0]) == 2
    step = PARAMS.max_speed_m_s * DT + 1.1 * PARAMS.jump_margin_m
    assert len(track_samples(run([(0.0, P0), (DT, P0 + [step, 0.0, 0.0])])[-1], PARAMS)[0]) == 1


def test_a_frame_with_no_obstacle_empties_the_window():
    tracks = run(moving(10) + [(10 * DT, np.full(3, np.nan))] + moving(2, start=11 * DT))
    empty = tracks[10]
    assert empty[0] == 10 * DT and np.isnan(empty[1:]).all()
    assert np.isnan(track_velocity(tracks[11], PARAMS)).all()
    np.testing.assert_allclose(track_velocity(tracks[12], PARAMS), V, atol=1e-9)


def test_a_gap_between_frames_restarts_the_window():
    gap = PARAMS.max_gap_s + DT
    tracks = run(moving(10) + moving(2, start=9 * DT + gap, p0=P0 + V * (9 * DT + gap)))
    assert np.isnan(track_velocity(tracks[10], PARAMS)).all() and len(track_samples(tracks[10], PARAMS)[0]) == 1
    np.testing.assert_allclose(track_velocity(tracks[11], PARAMS), V, atol=1e-9)
    # a frame not after the newest (time went back) restarts it too
    back = track_update(tracks[9], 5 * DT, P0, PARAMS)
    assert len(track_samples(back, PARAMS)[0]) == 1 and back[0] == 5 * DT


def test_a_repeated_frame_time_or_no_frame_changes_nothing():
    track = run(moving(5))[-1]
    assert track_update(track, 4 * DT, P0 + 1.0, PARAMS) is track
    assert track_update(track, math.nan, P0, PARAMS) is track


def test_the_speed_is_clipped_to_the_maximum():
    fast = np.array([4.0, 0.0, 0.0])  # 8 cm per frame: within max_speed × DT + the margin, so no jump
    velocity = track_velocity(run(moving(5, velocity=fast))[-1], PARAMS)
    np.testing.assert_allclose(velocity, [PARAMS.max_speed_m_s, 0.0, 0.0], atol=1e-9)


def test_a_track_of_another_layout_is_refused():
    with pytest.raises(ValueError, match="window_frames = 3"):
        track_update(initial_track(TrackerParams(window_frames=4)), 0.0, P0, TrackerParams(window_frames=3))


@pytest.mark.parametrize("field, value", [
    ("window_frames", 1), ("window_frames", 2.5), ("window_frames", True),
    ("max_speed_m_s", 0.0), ("max_speed_m_s", -1.0), ("max_speed_m_s", math.nan), ("max_speed_m_s", math.inf),
    ("max_gap_s", 0.0), ("max_gap_s", math.nan),
    ("jump_margin_m", -0.01),
    ("centroid_noise_m", -0.001),
    ("centroid_noise_m", math.nan), ("jump_margin_m", math.nan),
])
def test_bad_params_are_refused_naming_the_field(field, value):
    with pytest.raises(ValueError, match=f"TrackerParams.{field}"):
        TrackerParams(**{field: value})


def test_params_accept_their_limits():
    assert TrackerParams(window_frames=2, jump_margin_m=0.0).window_frames == 2
    assert TrackerParams(window_frames=np.int64(8)).window_frames == 8


# --- several obstacles ---------------------------------------------------------------------------------

def two_hands(frames, swap_at):
    """Two obstacles 0.5 m apart moving at V and -V, the report ranking A first until frame
    swap_at and B first after (B came nearer the arm)."""
    out = []
    for k in range(frames):
        t = k * DT
        a, b = P0 + V * t, P0 + [0.5, 0.0, 0.0] - V * t
        out.append((t, np.array([a, b, np.full(3, np.nan)]) if k < swap_at else np.array([b, a, np.full(3, np.nan)])))
    return out


def test_each_obstacle_keeps_its_own_track_when_the_ranking_swaps():
    """Ranked A, B for 10 frames, then B, A: each centroid continues its own track, so both
    velocities are known at once and stay right through the swap (one track would restart on
    the jump and know neither for two frames)."""
    state = initial_objects(PARAMS, 3)
    for frame_time, centroids in two_hands(16, swap_at=10):
        state = objects_update(state, frame_time, centroids, PARAMS)
        velocities = objects_velocities(state, PARAMS, 3)
        if frame_time > 0:
            first, second = (V, -V) if frame_time < 10 * DT else (-V, V)
            np.testing.assert_allclose(velocities[0], first, atol=1e-9)
            np.testing.assert_allclose(velocities[1], second, atol=1e-9)
        assert np.isnan(velocities[2]).all()
    tracks = state[: 3 * track_size(PARAMS)].reshape(3, -1)
    assert len(track_samples(tracks[0], PARAMS)[0]) == 16 == len(track_samples(tracks[1], PARAMS)[0])


def test_a_new_obstacle_takes_a_free_track_and_a_vanished_one_restarts_its_own():
    """A alone for 5 frames; then A and a new C far from it: C starts a track of its own (no
    velocity yet) and A's goes on; then C alone: A's track restarts empty, C's goes on."""
    c0 = P0 + [0.0, 0.8, 0.0]
    state = initial_objects(PARAMS, 2)
    for k in range(5):
        state = objects_update(state, k * DT, [P0 + V * k * DT, [np.nan] * 3], PARAMS)
    state = objects_update(state, 5 * DT, [P0 + V * 5 * DT, c0], PARAMS)
    velocities = objects_velocities(state, PARAMS, 2)
    np.testing.assert_allclose(velocities[0], V, atol=1e-9)
    assert np.isnan(velocities[1]).all()
    state = objects_update(state, 6 * DT, [c0 - V * DT, [np.nan] * 3], PARAMS)
    np.testing.assert_allclose(objects_velocities(state, PARAMS, 2)[0], -V, atol=1e-9)
    tracks = state[: 2 * track_size(PARAMS)].reshape(2, -1)
    assert len(track_samples(tracks[0], PARAMS)[0]) == 0 and len(track_samples(tracks[1], PARAMS)[0]) == 2
    assert objects_update(state, 6 * DT, [c0, [np.nan] * 3], PARAMS) is state  # the same frame: nothing new
    with pytest.raises(ValueError, match="2 obstacles"):
        objects_update(state[:-1], 7 * DT, [c0, [np.nan] * 3], PARAMS)


def test_one_obstacle_is_tracked_as_by_one_track():
    """A lone obstacle, seen, lost for a frame and seen elsewhere: the first track is exactly
    the one track_update makes, the others stay empty."""
    path = moving(6) + [(6 * DT, np.full(3, np.nan))] + moving(4, start=7 * DT, velocity=-V, p0=P0 + 0.4)
    state, expected = initial_objects(PARAMS, 3), run(path)
    for (frame_time, centroid), track in zip(path, expected):
        state = objects_update(state, frame_time, [centroid, [np.nan] * 3, [np.nan] * 3], PARAMS)
        np.testing.assert_array_equal(state[:track_size(PARAMS)], track)
        assert np.isnan(objects_velocities(state, PARAMS, 3)[1:]).all()


# --- the LeafSystem -------------------------------------------------------------------------------------

def report(frame_time, centroid):
    """The camera's report of one obstacle point at the tracked obstacle's centroid."""
    if centroid is None or np.isnan(centroid).any():
        return OBSTACLE_REPORT.of(frame_time, np.zeros((0, 3)), np.zeros(0))
    return OBSTACLE_REPORT.of(frame_time, [centroid], [0.3], objects=[0], centroids_W=[centroid])


def velocity_of(vector):
    """The nearest tracked obstacle's velocity in a report."""
    return OBSTACLE_REPORT.velocities(vector)[0]


def first_track(context):
    """The tracker's first track (the one a lone obstacle takes)."""
    return context.get_discrete_state(0).value()[:track_size(PARAMS)]


def assert_same_but_velocity(output, given):
    mask = np.ones(OBSTACLE_REPORT.size, dtype=bool)
    mask[OBSTACLE_REPORT.velocity_index.ravel()] = False
    np.testing.assert_array_equal(output[mask], given[mask])


def test_the_system_has_its_ports_and_its_track():
    tracker = ObstacleTracker()
    assert tracker.get_name() == "obstacle_tracker"
    assert tracker.get_input_port().get_name() == tracker.get_output_port().get_name() == "obstacle_W"
    assert tracker.get_input_port().size() == tracker.get_output_port().size() == OBSTACLE_REPORT.size
    context = tracker.CreateDefaultContext()
    assert context.get_discrete_state(0).size() == objects_size(PARAMS, OBSTACLE_REPORT.objects)
    assert tracker.HasDirectFeedthrough(0, 0)


def test_the_output_shows_the_velocity_of_the_frame_it_shows_between_ticks_too():
    tracker = ObstacleTracker(period_s=1e-3)
    context = tracker.CreateDefaultContext()
    simulator = Simulator(tracker, context)
    port, output = tracker.get_input_port(), tracker.get_output_port()
    port.FixValue(context, OBSTACLE_REPORT.empty())
    simulator.AdvanceTo(0.0105)
    assert np.isnan(velocity_of(output.Eval(context))).all()
    frames = moving(8)
    expected = run(frames)
    for k, (frame_time, centroid) in enumerate(frames):
        given = report(frame_time, centroid)
        port.FixValue(context, given)  # on the input, not yet in the track
        before_tick = output.Eval(context)
        assert_same_but_velocity(before_tick, given)
        np.testing.assert_array_equal(velocity_of(before_tick), track_velocity(expected[k], PARAMS))
        simulator.AdvanceTo(frame_time + 0.0205)  # ticks, the frame taken in at the first
        np.testing.assert_array_equal(first_track(context), expected[k])
        np.testing.assert_array_equal(output.Eval(context), before_tick)
    np.testing.assert_allclose(velocity_of(output.Eval(context)), V, atol=1e-9)


def test_the_system_shows_each_reported_obstacle_its_own_velocity():
    tracker = ObstacleTracker(period_s=1e-3)
    context = tracker.CreateDefaultContext()
    simulator = Simulator(tracker, context)
    for frame_time, centroids in two_hands(14, swap_at=8):
        given = OBSTACLE_REPORT.of(frame_time, centroids[:2], [0.2, 0.3], objects=[0, 1], centroids_W=centroids[:2])
        tracker.get_input_port().FixValue(context, given)
        simulator.AdvanceTo(frame_time + 0.0105)
    velocities = OBSTACLE_REPORT.velocities(tracker.get_output_port().Eval(context))
    np.testing.assert_allclose(velocities[:2], [-V, V], atol=1e-9)


def test_a_report_of_no_frame_leaves_the_track_and_shows_its_velocity():
    tracker = ObstacleTracker()
    context = tracker.CreateDefaultContext()
    simulator = Simulator(tracker, context)
    for frame_time, centroid in moving(3):
        tracker.get_input_port().FixValue(context, report(frame_time, centroid))
        simulator.AdvanceTo(frame_time + 0.0105)
    track = context.get_discrete_state(0).value().copy()
    tracker.get_input_port().FixValue(context, OBSTACLE_REPORT.empty())
    simulator.AdvanceTo(0.1)
    np.testing.assert_array_equal(context.get_discrete_state(0).value(), track)
    np.testing.assert_allclose(velocity_of(tracker.get_output_port().Eval(context)), V, atol=1e-9)


def test_one_tracker_in_two_contexts_shows_each_its_own_velocity():
    """The output remembers the last one it computed, by the input's and the tracks' values:
    two contexts of one system, ticked in turn, never see each other's."""
    tracker = ObstacleTracker(period_s=1e-3)
    simulators = [Simulator(tracker) for _ in range(2)]
    for frame_time, centroid in moving(6):
        for sign, simulator in zip((1.0, -1.0), simulators):
            context = simulator.get_mutable_context()
            tracker.get_input_port().FixValue(context, report(frame_time, P0 + sign * (centroid - P0)))
            simulator.AdvanceTo(frame_time + 0.0105)
            tracker.get_output_port().Eval(context)
    for sign, simulator in zip((1.0, -1.0), simulators):
        np.testing.assert_allclose(velocity_of(tracker.get_output_port().Eval(simulator.get_context())), sign * V,
                                   atol=1e-9)


def test_in_a_diagram_the_tracker_follows_frames_held_between_ticks():
    """Frames of 20 ms held by a zero-order hold, the tracker ticking every 1 ms: the velocity
    through an obstacle that appears, moves, vanishes and comes back elsewhere."""
    path = moving(10) + [(10 * DT, np.full(3, np.nan))] + moving(6, start=11 * DT, velocity=-V, p0=P0 + 0.4)
    times = [t for t, _ in path]
    reports = np.column_stack([report(t, c) for t, c in path])
    builder = DiagramBuilder()
    held = PiecewisePolynomial.ZeroOrderHold(times + [times[-1] + DT], np.column_stack([reports, reports[:, -1]]))
    source = builder.AddSystem(TrajectorySource(held))
    params = TrackerParams(window_frames=5)
    tracker = builder.AddSystem(ObstacleTracker(params, period_s=1e-3))
    builder.Connect(source.get_output_port(), tracker.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = tracker.GetMyContextFromRoot(simulator.get_context())
    seen = {}  # the velocity first shown with each frame
    for t in np.arange(0.0, times[-1] + 1e-9, 1e-3):
        simulator.AdvanceTo(t)
        shown = tracker.get_output_port().Eval(context)
        seen.setdefault(OBSTACLE_REPORT.header(shown).frame_time, velocity_of(shown))
    assert sorted(seen) == times
    expected = [track_velocity(track, params) for track in run(path, params)]
    for frame_time, velocity in zip(times, expected):
        np.testing.assert_allclose(seen[frame_time], velocity, atol=1e-9)
    np.testing.assert_allclose(seen[times[9]], V, atol=1e-9)
    assert np.isnan(seen[times[10]]).all() and np.isnan(seen[times[11]]).all()
    np.testing.assert_allclose(seen[times[-1]], -V, atol=1e-9)
