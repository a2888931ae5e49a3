"""Kinematics of S-R-S arms in pure numpy: forward kinematics, the arm angle, and Shimizu's
analytic inverse kinematics with joint limits. Nothing here imports pydrake.

arm.py: the arm's parameters (SrsArm, PA10). fk.py: forward kinematics and link poses.
pose.py: one flange pose's geometry, shared by the rest (Shimizu's A, B, C). ik.py: the joints
at an arm angle within their limits, and the arm angle of joints. intervals.py: the feasible arm
angles. redundancy.py: the circle the elbow moves on.
"""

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
from drake_srs.kinematics.ik import arm_angle, solve_ik, solve_ik_batch
from drake_srs.kinematics.intervals import feasible_arm_angles, feasible_arm_angles_batch, in_intervals
from drake_srs.kinematics.pose import ALL_CONFIGS, Config, PoseCoefficients, config_of, pose_coefficients
from drake_srs.kinematics.redundancy import RedundancyCircle, elbow_on_circle, redundancy_circle

__all__ = [
    "ALL_CONFIGS", "LINK_NAMES", "PA10", "Capsule", "Config", "PoseCoefficients", "RedundancyCircle", "SrsArm",
    "arm_angle", "capsules_in_world", "config_of", "elbow_on_circle", "elbow_position", "feasible_arm_angles",
    "feasible_arm_angles_batch", "forward_kinematics", "in_intervals", "link_poses", "pose_coefficients",
    "redundancy_circle", "rotation_error", "shoulder_position", "solve_ik", "solve_ik_batch", "wrist_position",
]
