"""Kinematics of S-R-S arms in pure numpy: forward kinematics, the arm angle, and Shimizu's
analytic inverse kinematics with joint limits. Nothing here imports pydrake."""

from drake_srs.kinematics.arm import LINK_NAMES, PA10, Capsule, SrsArm
from drake_srs.kinematics.fk import (
    capsules_in_world,
    elbow_position,
    forward_kinematics,
    link_poses,
    shoulder_position,
    wrist_position,
)

__all__ = [
    "LINK_NAMES", "PA10", "Capsule", "SrsArm",
    "capsules_in_world", "elbow_position", "forward_kinematics", "link_poses",
    "shoulder_position", "wrist_position",
]
