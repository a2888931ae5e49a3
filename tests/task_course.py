"""The task's course ahead as TrajectoryGenerator's X_WE_ahead gives it, for tests of the
protective stop's pause-or-go-on (control.whole_arm, step 5)."""

import numpy as np

from drake_srs.control import WholeArmParams, go_on_offsets


def straight_course(X_start, direction, length_m: float, params: WholeArmParams) -> tuple:
    """(offset_s, X_WE) at control.go_on_offsets(params): the flange moving length_m along
    `direction` from X_start (4, 4) over go_on_horizon_s, its orientation held."""
    poses = []
    for offset_s in go_on_offsets(params):
        X = np.array(X_start, dtype=float)
        X[:3, 3] += np.asarray(direction, dtype=float) * length_m * offset_s / params.go_on_horizon_s
        poses.append((offset_s, X))
    return tuple(poses)
