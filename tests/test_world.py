"""ObstacleMotion alone: the obstacle's path through its waypoints and its pose for SceneGraph."""

import numpy as np
import pytest
from pydrake.geometry import SceneGraph

from drake_srs.systems.world import ObstacleMotion

TIMES = [0.5, 1.5, 2.0]
POSITIONS = [[0.0, -1.0, 0.5], [0.0, 0.0, 0.5], [0.2, 0.0, 0.7]]


def motion_and_context(t):
    motion = ObstacleMotion(SceneGraph(), TIMES, POSITIONS, radius_m=0.05)
    context = motion.CreateDefaultContext()
    context.SetTime(t)
    return motion, context


@pytest.mark.parametrize("t, expected", [
    (0.0, POSITIONS[0]), (0.5, POSITIONS[0]), (1.0, [0.0, -0.5, 0.5]), (1.5, POSITIONS[1]),
    (1.75, [0.1, 0.0, 0.6]), (2.0, POSITIONS[2]), (9.0, POSITIONS[2]),
])
def test_obstacle_moves_linearly_between_waypoints_and_holds_beyond_them(t, expected):
    motion, context = motion_and_context(t)
    assert np.allclose(motion.GetOutputPort("p_WO").Eval(context), expected, atol=1e-15)
    poses = motion.GetOutputPort("geometry_pose").Eval(context)
    assert np.allclose(poses.value(motion.frame_id).translation(), expected, atol=1e-15)


@pytest.mark.parametrize("times, positions, match", [
    ([0.0, 0.0], POSITIONS[:2], "strictly increasing"),
    ([0.0], POSITIONS[:2], "one time per position"),
    ([0.0, 1.0], [[0.0, np.nan, 0.0], POSITIONS[1]], "finite"),
])
def test_bad_waypoints_are_refused(times, positions, match):
    with pytest.raises(ValueError, match=match):
        ObstacleMotion(SceneGraph(), times, positions, radius_m=0.05)
