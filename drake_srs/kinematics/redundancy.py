"""The redundancy circle: the circle the elbow moves on while the flange holds its pose, with
the elbow at an arm angle ψ and its tangent ∂p_E/∂ψ (what the arm-angle controller moves the
elbow along), from the pose's geometry (pose.py) on Python floats.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from drake_srs.kinematics.arm import SrsArm
from drake_srs.kinematics.pose import Config, _as_config, _Geometry, _one_pose, _pose_bytes


class RedundancyCircle(NamedTuple):
    """The circle the elbow moves on while the flange holds its pose: its centre (3,) on the
    shoulder→wrist axis u (3,) and radius r (m), with the elbow p_elbow (3,) at an arm angle ψ
    and its tangent ∂p_E/∂ψ = u × (p_elbow - centre) (3,), of length r."""

    centre: np.ndarray
    u: np.ndarray
    radius: float
    p_elbow: np.ndarray
    tangent: np.ndarray


def redundancy_circle(arm: SrsArm, X_WE, psi: float, config=Config()) -> RedundancyCircle | None:
    """The redundancy circle of flange pose X_WE (4, 4) on `config`, with the elbow at arm angle
    psi: the reference elbow (the θ3 = 0 plane, as in the IK) turned by ψ about u. None when the
    wrist centre is out of reach."""
    geometry = _one_pose(arm, _pose_bytes(X_WE, "redundancy_circle"), _as_config(config).elbow)
    if not geometry.in_reach:
        return None
    centre, p_elbow, tangent, radius = _circle_at(arm, geometry, psi)
    return RedundancyCircle(np.array(centre), np.array(geometry.u), radius, np.array(p_elbow), np.array(tangent))


def elbow_on_circle(arm: SrsArm, X_WE, psi: float, config=Config()):
    """redundancy_circle's p_elbow and tangent as 3-tuples of floats, and its radius (m): the
    part the arm-angle controller needs each tick, without arrays. None out of reach."""
    geometry = _one_pose(arm, _pose_bytes(X_WE, "elbow_on_circle"), _as_config(config).elbow)
    if not geometry.in_reach:
        return None
    _, p_elbow, tangent, radius = _circle_at(arm, geometry, psi)
    return p_elbow, tangent, radius


def _circle_at(arm: SrsArm, g: _Geometry, psi: float):
    """The redundancy circle's centre, the elbow on it at arm angle psi and its tangent
    (3-tuples of floats), and its radius. The upper arm, d_se long, points along
    cos α·u - sin α·q(ψ) from the shoulder (see _coefficients): the elbow is centre + cos ψ·v +
    sin ψ·w with v = -d_se sin α·n and w = u × v = -d_se sin α·k."""
    along, across = arm.d_se * g.cos_a, -arm.d_se * g.sin_a
    u, n, k = g.u, g.n, g.k
    centre = (along * u[0], along * u[1], arm.d_bs + along * u[2])
    v, w = (across * n[0], across * n[1], across * n[2]), (across * k[0], across * k[1], across * k[2])
    c, s = math.cos(psi), math.sin(psi)
    p_elbow = (centre[0] + c * v[0] + s * w[0], centre[1] + c * v[1] + s * w[1], centre[2] + c * v[2] + s * w[2])
    return centre, p_elbow, (c * w[0] - s * v[0], c * w[1] - s * v[1], c * w[2] - s * v[2]), abs(across)
