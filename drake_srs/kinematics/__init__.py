"""Kinematics of S-R-S arms in pure numpy: forward kinematics, the arm angle, and Shimizu's
analytic inverse kinematics with joint limits. Nothing here imports pydrake."""

from drake_srs.kinematics.arm import LINK_NAMES, PA10, Capsule, SrsArm
from drake_srs.kinematics.fk import (
    capsules_in_world,
    elbow_position,
    forward_kinematics,
    link_poses,
    rotation_error,
    shoulder_position,
    wrist_position,
)
from drake_srs.kinematics.ik import (
    ALL_CONFIGS,
    Config,
    PoseCoefficients,
    RedundancyCircle,
    arm_angle,
    config_of,
    elbow_on_circle,
    feasible_arm_angles,
    feasible_arm_angles_batch,
    in_intervals,
    pose_coefficients,
    redundancy_circle,
    solve_ik,
    solve_ik_batch,
)

__all__ = [
    "ALL_CONFIGS", "LINK_NAMES", "PA10", "Capsule", "Config", "PoseCoefficients", "RedundancyCircle", "SrsArm",
    "arm_angle", "capsules_in_world", "config_of", "elbow_on_circle", "elbow_position", "feasible_arm_angles",
    "feasible_arm_angles_batch", "forward_kinematics", "in_intervals", "link_poses", "pose_coefficients",
    "redundancy_circle", "rotation_error", "shoulder_position", "solve_ik", "solve_ik_batch", "wrist_position",
]
