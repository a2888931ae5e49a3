"""The obstacle memory alone (drake_srs.control.obstacle_memory): what was seen near each link
is recalled, moved on (the tracked obstacle's at its velocity now unless its own came faster,
never nearer the arm than touching it), until memory_s after it was last seen; a nearer ball replaces it at once, a
farther one does not; a frame's own balls are never recalled to it; the tracked velocity holds
while the tracker restarts.
Then in the planner (ArmAnglePlanner): a ball beside the elbow that the frames stop showing
keeps ψ away for memory_s, and with no memory ψ goes back at once; a frame whose velocity is
unknown is planned with the last known one."""

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from drake_srs.control import (
    HeldVelocity,
    ObstacleMemory,
    ObstaclePoints,
    WholeArmParams,
    held_velocity,
    recall,
    redundancy_circle,
    remember,
)
from drake_srs.kinematics import PA10, arm_angle, config_of, forward_kinematics
from drake_srs.signals import OBSTACLE_REPORT
from drake_srs.systems import ArmAnglePlanner

Q0 = np.array([0.0, 0.5, 0.0, 1.5, 0.0, 1.1, 0.0])
X0 = forward_kinematics(PA10, Q0)
PSI0 = arm_angle(PA10, Q0)
CONFIG = config_of(Q0)
CIRCLE = redundancy_circle(PA10, X0, PSI0, CONFIG)
OUTWARD = (CIRCLE.p_elbow - CIRCLE.centre) / np.linalg.norm(CIRCLE.p_elbow - CIRCLE.centre)
K = len(PA10.capsules)
MEMORY_S = 0.5


def at_elbow(gap):
    """A ball of 3 cm, `gap` m beyond the elbow's surface (E1, 7 cm), outward from its circle."""
    return CIRCLE.p_elbow + (0.07 + 0.03 + gap) * OUTWARD


def seen(*points, velocity=(0.0, 0.0, 0.0)):
    return ObstaclePoints.of(np.array(points), 0.03, np.asarray(velocity, dtype=float))


def step(memory, frame, time_s):
    """One frame: what the law plans with (the frame's balls, then the recalled ones) and the memory after."""
    recalled = recall(memory, time_s, MEMORY_S)
    return recalled, remember(memory, PA10, CONFIG, X0, PSI0, frame, recalled, time_s)


def test_a_ball_no_longer_seen_is_recalled_moved_on_until_memory_s():
    velocity = np.array([0.0, 0.0, 0.1])
    _, memory = step(ObstacleMemory.empty(K), seen(at_elbow(0.05), velocity=velocity), 0.0)
    recalled, memory = step(memory, ObstaclePoints.none(), 0.2)
    assert len(recalled.points.p_W) == 1  # one ball, however many capsules keep it
    assert recalled.points.p_W[0] == pytest.approx(at_elbow(0.05) + 0.2 * velocity)
    assert recalled.points.v_W[0] == pytest.approx(velocity)
    recalled, _ = step(memory, ObstaclePoints.none(), MEMORY_S + 0.01)
    assert len(recalled.points.p_W) == 0  # forgotten memory_s after it was last seen


def test_a_remembered_ball_keeps_whether_it_may_move():
    """A table's ball (static structure) is recalled static, a hand's movable."""
    for movable in (False, True):
        frame = ObstaclePoints.of(at_elbow(0.05), 0.03, movable=movable)
        _, memory = step(ObstacleMemory.empty(K), frame, 0.0)
        recalled, _ = step(memory, ObstaclePoints.none(), 0.1)
        assert recalled.points.movable.tolist() == [movable]


def test_a_remembered_ball_moves_on_no_farther_than_its_clearance_when_seen():
    """A hand coming at 1 m/s that the frames stop showing 5 cm from the elbow has stopped
    there or touched it; recalled later it is at the elbow's surface, never through the arm."""
    coming = -1.0 * OUTWARD
    _, memory = step(ObstacleMemory.empty(K), seen(at_elbow(0.05), velocity=coming), 0.0)
    for age in (0.03, 0.2, 0.4):
        recalled = recall(memory, age, MEMORY_S)
        assert recalled.points.p_W[0] == pytest.approx(at_elbow(0.05 - min(age, 0.05)))
        assert recalled.points.v_W[0] == pytest.approx(coming)  # still coming, for the stand-off
    slower = recall(memory, 0.2, MEMORY_S, tracked_velocity=-coming)  # the nearest tracked obstacle now leaves
    assert slower.points.p_W[0] == pytest.approx(at_elbow(0.0))  # it may be another: this one came on


def test_what_is_remembered_of_the_tracked_obstacle_moves_with_it_unless_it_came_faster():
    """A hand seen coming (its balls carry the tracked velocity): what is remembered of it is
    recalled at the velocity the tracker gives now where that brings it at the arm at least as
    fast (the hand sped up), at its own where the tracker's is slower: the nearest tracked
    obstacle now may be another one (a still box, once the hand vanished beside the arm). A
    static ball stays."""
    coming, faster, leaving = -0.3 * OUTWARD, -0.6 * OUTWARD, 0.4 * OUTWARD
    _, memory = step(ObstacleMemory.empty(K), seen(at_elbow(0.1), velocity=coming), 0.0)
    sped_up = recall(memory, 0.1, MEMORY_S, tracked_velocity=faster)
    assert sped_up.points.p_W[0] == pytest.approx(at_elbow(0.04))
    assert sped_up.points.v_W[0] == pytest.approx(faster)
    other = recall(memory, 0.1, MEMORY_S, tracked_velocity=leaving)
    assert other.points.p_W[0] == pytest.approx(at_elbow(0.07))
    assert other.points.v_W[0] == pytest.approx(coming)
    unknown = recall(memory, 0.1, MEMORY_S, tracked_velocity=np.full(3, np.nan))
    assert unknown.points.p_W[0] == pytest.approx(at_elbow(0.07))
    _, static = step(ObstacleMemory.empty(K), seen(at_elbow(0.05)), 0.0)
    assert recall(static, 0.2, MEMORY_S, tracked_velocity=leaving).points.p_W[0] == pytest.approx(at_elbow(0.05))


def test_a_remembered_ball_moves_by_its_velocity_integrated_frame_by_frame():
    """A hand seen at rest that sets off later is recalled as far as it went since, not as
    far as today's velocity would have taken it over its whole age (a phantom ahead of it)."""
    coming = -0.5 * OUTWARD
    tracked = np.array([True])
    memory = remember(ObstacleMemory.empty(K), PA10, CONFIG, X0, PSI0, seen(at_elbow(0.3)), recall(
        ObstacleMemory.empty(K), 0.0, MEMORY_S), 0.0, tracked=tracked)
    for time_s, velocity in ((0.1, np.zeros(3)), (0.2, np.zeros(3)), (0.3, coming), (0.4, coming)):
        recalled = recall(memory, time_s, MEMORY_S, tracked_velocity=velocity)
        memory = remember(memory, PA10, CONFIG, X0, PSI0, ObstaclePoints.none(), recalled, time_s)
    assert recalled.points.p_W[0] == pytest.approx(at_elbow(0.2))  # 0.2 s at 0.5 m/s, not 0.4 s
    assert recall(memory, 0.45, MEMORY_S).points.p_W[0] == pytest.approx(at_elbow(0.175))
    assert len(recall(memory, MEMORY_S + 0.01, MEMORY_S).points.p_W) == 0  # still forgotten after it was seen


def test_a_remembered_ball_comes_no_nearer_than_touching_over_several_recalls():
    coming = -1.0 * OUTWARD
    _, memory = step(ObstacleMemory.empty(K), seen(at_elbow(0.05), velocity=coming), 0.0)
    for time_s in (0.02, 0.04, 0.06, 0.08):
        recalled, memory = step(memory, ObstaclePoints.none(), time_s)
        assert recalled.points.p_W[0] == pytest.approx(at_elbow(0.05 - min(time_s, 0.05)))


def test_a_nearer_ball_replaces_the_memory_a_farther_one_does_not():
    _, memory = step(ObstacleMemory.empty(K), seen(at_elbow(0.10)), 0.0)
    recalled, nearer = step(memory, seen(at_elbow(0.02)), 0.1)
    assert len(recalled.points.p_W) == 1  # the frame at 0.1 s plans with the old ball too
    assert recall(nearer, 0.2, MEMORY_S).points.p_W[0] == pytest.approx(at_elbow(0.02))
    _, kept = step(memory, seen(at_elbow(0.30)), 0.1)
    elbow_memory = recall(kept, 0.2, MEMORY_S).points.p_W
    assert any(np.allclose(p, at_elbow(0.10)) for p in elbow_memory)  # the nearer, older ball stays
    recalled, _ = step(kept, seen(at_elbow(0.30)), 0.45)
    assert any(np.allclose(p, at_elbow(0.10)) for p in recalled.points.p_W)
    recalled, _ = step(kept, seen(at_elbow(0.30)), 0.55)
    assert not any(np.allclose(p, at_elbow(0.10)) for p in recalled.points.p_W)


def test_the_tracked_velocity_holds_while_the_tracker_restarts_for_memory_s():
    coming, unknown = np.array([0.0, -1.0, 0.0]), np.full(3, np.nan)
    velocity, held = held_velocity(HeldVelocity.none(), unknown, 0.0, MEMORY_S)
    assert np.isnan(velocity).all()  # nothing known yet
    velocity, held = held_velocity(held, coming, 0.1, MEMORY_S)
    assert velocity == pytest.approx(coming)
    velocity, held = held_velocity(held, unknown, 0.1 + MEMORY_S, MEMORY_S)
    assert velocity == pytest.approx(coming)  # a restart: the last known velocity
    velocity, _ = held_velocity(held, unknown, 0.11 + MEMORY_S, MEMORY_S)
    assert np.isnan(velocity).all()  # too old
    velocity, _ = held_velocity(held, np.zeros(3), 0.2, MEMORY_S)
    assert not velocity.any()  # a known velocity, even 0, replaces it


def test_a_frames_own_balls_are_not_recalled_to_it():
    _, memory = step(ObstacleMemory.empty(K), seen(at_elbow(0.05)), 0.3)
    assert len(recall(memory, 0.3, MEMORY_S).points.p_W) == 0


def test_nothing_seen_and_nothing_remembered_leaves_the_memory_empty():
    recalled, memory = step(ObstacleMemory.empty(K), ObstaclePoints.none(), 0.0)
    assert len(recalled.points.p_W) == 0 and np.isnan(memory.seen_at).all()


def held_pose_planner(memory_s):
    """An ArmAnglePlanner at the held pose X0 and ψ0 (20 ms frames), run in a
    Simulator: frame(t, vector) gives it the report `vector` of the frame at t and returns the
    plan. On the velocity estimate alone: a ball of no velocity known stands still."""
    planner = ArmAnglePlanner(PA10, CONFIG, WholeArmParams(memory_s=memory_s, min_approach_speed_m_s=0.0), 1e-3,
                              camera_period_s=0.02, psi_initial_rad=PSI0)
    context = planner.CreateDefaultContext()
    planner.GetInputPort("X_WE_desired").FixValue(context, RigidTransform(X0))
    planner.GetInputPort("psi_nominal").FixValue(context, [PSI0])
    planner.GetInputPort("psi_current").FixValue(context, [PSI0])
    simulator = Simulator(planner, context)

    def frame(t, vector):
        planner.GetInputPort("obstacle_W").FixValue(context, vector)
        simulator.AdvanceTo(t + 0.0015)
        return planner.GetOutputPort("plan").Eval(context)

    return frame


def planner_targets(memory_s, frames_s=(0.0, 0.02), empty_until_s=0.6):
    """The planner's target ψ after each frame: a ball beside the elbow in the frames at
    frames_s, then empty frames every 20 ms."""
    frame = held_pose_planner(memory_s)
    ball = CIRCLE.p_elbow + 0.2 * CIRCLE.tangent / np.linalg.norm(CIRCLE.tangent)
    targets = []
    for t in np.arange(0.0, empty_until_s, 0.02):
        points = [ball] if any(abs(t - f) < 1e-9 for f in frames_s) else np.zeros((0, 3))
        vector = OBSTACLE_REPORT.of(t, points, [0.0] * len(points), radii=[0.03] * len(points),
                                    objects=[0] * len(points))
        targets.append((round(t, 3), frame(t, vector).follow_nominal))
    return targets


def test_the_planner_keeps_away_from_a_ball_the_frames_stop_showing_for_memory_s():
    with_memory = dict(planner_targets(MEMORY_S))
    assert not with_memory[0.0]  # the ball seen: ψ goes away
    assert not any(with_memory[t] for t in with_memory if t <= 0.02 + MEMORY_S - 1e-9)  # remembered
    assert with_memory[0.56]  # forgotten: back to the nominal
    without = dict(planner_targets(0.0))
    assert not without[0.02] and without[0.04]  # no memory: back at the first empty frame


def test_the_planner_plans_a_frame_of_unknown_velocity_with_the_last_known_one():
    """A ball coming at the elbow at 1 m/s; the next frame's velocity is unknown (the tracker
    restarted). With memory the plan still counts the speed (less margin than the bare
    clearance allows), without it the ball counts as still."""
    coming = -1.0 * OUTWARD

    def margin_after_restart(memory_s):
        frame = held_pose_planner(memory_s)
        for t, gap, velocity in ((0.0, 0.30, coming), (0.02, 0.28, np.full(3, np.nan))):
            vector = OBSTACLE_REPORT.of(t, [at_elbow(gap)], [0.0], radii=[0.03], objects=[0])
            vector[OBSTACLE_REPORT.velocity_index[0]] = velocity
            plan = frame(t, vector)
        return plan.margin_current_m

    still = 0.28 - WholeArmParams().d_st
    assert margin_after_restart(0.0) == pytest.approx(still, abs=1e-6)
    assert margin_after_restart(MEMORY_S) < still - 1.0 * 0.1  # at least the stopping time's travel
