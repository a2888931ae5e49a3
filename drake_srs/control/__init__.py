"""The robot module's math in pure numpy (no pydrake): the arm-angle spring-damper of section
4.1 (eqs 7-10), the IK tick that holds its last safe command, one robot cycle as a function,
the whole-arm arm-angle law with its protective stop, the desired flange trajectory, and the camera watchdog with the task clock it pauses."""

from drake_srs.control.arm_angle import (
    ArmAngleInputs,
    ArmAngleResult,
    ArmAngleState,
    AvoidanceParams,
    arm_angle_step,
    avoidance_direction,
    clamp_into_interval,
    intrusion,
    nonlinear_gain,
    wrap_angle,
)
from drake_srs.kinematics import RedundancyCircle, redundancy_circle  # the circle the law moves the elbow on
from drake_srs.control.robot_cycle import (
    DEFAULT_MAX_JOINT_STEP_RAD,
    ControllerTick,
    FeasibleIntervalCache,
    IkResult,
    IkStatus,
    RobotModuleInputs,
    RobotModuleResult,
    RobotModuleState,
    controller_tick,
    current_interval,
    held_tick,
    ik_step,
    interval_holding,
    nearest_interval,
    robot_module_step,
)
from drake_srs.control.whole_arm import (
    ObstaclePoints,
    TrackResult,
    TrackState,
    WholeArmParams,
    WholeArmPlan,
    go_on_offsets,
    hold_plan,
    plan_arm_angle,
    speed_budget,
    task_joint_rates,
    track_step,
)
from drake_srs.control.obstacle_memory import (
    HeldVelocity,
    ObstacleMemory,
    Recalled,
    held_velocity,
    joined,
    recall,
    remember,
)
from drake_srs.control.watchdog import TaskClock, auto_max_frame_age, frame_age, task_clock_step, tripped
from drake_srs.control.trajectory import PoseTrajectory, Waypoint, minimum_jerk, rotation_from_rpy, rpy_from_rotation

__all__ = [
    "DEFAULT_MAX_JOINT_STEP_RAD", "ArmAngleInputs", "ArmAngleResult", "ArmAngleState", "AvoidanceParams",
    "ControllerTick", "FeasibleIntervalCache", "IkResult", "IkStatus", "PoseTrajectory", "RedundancyCircle",
    "RobotModuleInputs", "RobotModuleResult", "RobotModuleState", "TaskClock", "Waypoint", "auto_max_frame_age",
    "frame_age", "task_clock_step", "tripped", "arm_angle_step",
    "avoidance_direction", "clamp_into_interval", "controller_tick", "current_interval", "held_tick", "ik_step",
    "interval_holding", "intrusion", "minimum_jerk", "nonlinear_gain", "redundancy_circle", "robot_module_step",
    "rotation_from_rpy", "rpy_from_rotation", "wrap_angle",
    "ObstaclePoints", "TrackResult", "TrackState", "WholeArmParams", "WholeArmPlan", "go_on_offsets", "hold_plan",
    "nearest_interval", "plan_arm_angle", "speed_budget", "task_joint_rates", "track_step", "HeldVelocity",
    "ObstacleMemory", "Recalled",
    "held_velocity", "joined", "recall", "remember",
]
