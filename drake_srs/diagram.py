"""The whole system as one Drake Diagram, built from a Scenario. This module only wires.

    SceneGraph (PA-10, room, obstacle) ─► camera module (every T_c, on its own copy of the
        scene: in a worker process, or here) ─► obstacle_W (held)
    trajectory ─► arm-angle controller ─► analytic IK (every T_r) ─► q, q̇ desired (held)
        (controller.law whole_arm: an arm-angle planner, once per frame, plans ψ for every link
        and may pause the task, the protective stop; the controller tracks its plan each tick;
        paper: the spring-damper of eqs 7-10 on the elbow)
    ─► joint servo (PD, implicit) ─► MultibodyPlant PA-10 (discrete at T_r, gravity off for the arm)
    camera watchdog (with avoidance on): a too old obstacle_W pauses the trajectory's task
        clock and holds the controller's arm angle
    monitor: records every monitor period (C++); the ground truth is computed from the record
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.geometry import MeshcatVisualizer
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer

from drake_srs.camera_scene import InProcessFrames, build_camera_scene, fault_plan
from drake_srs.camera_worker import WorkerFrames
from drake_srs.control import PoseTrajectory, auto_max_frame_age, go_on_offsets
from drake_srs.frame_source import FrameSource
from drake_srs.kinematics import PA10, Config, solve_ik
from drake_srs.perception.tracking import TrackerParams
from drake_srs.scenario import Scenario, ScenarioError
from drake_srs.scene import World, add_world
from drake_srs.signals import OBSTACLE_REPORT, CameraFaults, WatchdogState
from drake_srs.station import make_pa10_plant
from drake_srs.systems import (
    AnalyticIk,
    ArmAngleController,
    ArmAnglePlanner,
    CameraModule,
    FrameWatchdog,
    ObstacleTracker,
    TaskRateArbiter,
    TrajectoryGenerator,
    WholeArmController,
)
from drake_srs.systems.monitor import Monitor, add_monitor
from drake_srs.systems.servo import add_joint_servo, servo_gains


class Built(NamedTuple):
    """The diagram and the parts a caller reads: the plant, the arm's model instance, the
    monitor (its measurements are the run's ground truth), the initial joint positions, the
    camera module's frame source (close() it when done: it may be a worker process; None with
    the camera off), the
    desired flange trajectory and the Meshcat visualizer (or None)."""

    diagram: Diagram
    plant: MultibodyPlant
    arm: object
    monitor: Monitor
    q_initial: np.ndarray
    camera_frames: FrameSource | None
    trajectory: PoseTrajectory
    visualizer: MeshcatVisualizer | None = None


def initial_configuration(scenario: Scenario) -> np.ndarray:
    """The joints at the task's first pose and nominal arm angle (the arm starts there, at rest)."""
    X_WE = PoseTrajectory(scenario.task.waypoints).pose(0.0)
    q = solve_ik(PA10, X_WE, scenario.task.psi_nominal_rad, Config(*scenario.task.config))
    if q is None:
        raise ScenarioError(f"scenario '{scenario.name}': the first task pose has no solution at "
                            f"psi_nominal_rad = {scenario.task.psi_nominal_rad} on config {scenario.task.config}")
    return q


def add_servoed_world(builder: DiagramBuilder, scenario: Scenario, q_initial) -> tuple[World, Diagram]:
    """add_world with the arm starting at q_initial (7,) and its joint servo, whose gains come
    from the PA-10's mass matrix there; the servo's desired_state input is left to connect."""
    gains = servo_gains(*make_pa10_plant(), q_initial, scenario.rates.robot_period_s)
    world = add_world(builder, scenario, joint_damping=gains.joint_damping)
    world.plant.SetDefaultPositions(world.arm, q_initial)
    return world, add_joint_servo(builder, world.plant, world.arm, gains)


TRACKER_WINDOW_FRAMES = 8
"""The obstacle tracker's window: 8 frames (0.16 s at 50 Hz) trade the velocity's noise (about
0.06 m/s per axis at 1 cm of centroid noise) against its lag."""

CAMERAS = ("worker", "in_process", "off")
"""Where build_diagram's camera frames are computed: in a worker process (on the other core,
while the simulation goes on), in this process (the same results), or nowhere (a blind run)."""


def build_diagram(scenario: Scenario, meshcat=None, camera: str = "worker") -> Built:
    """The diagram of `scenario` (its `avoidance` flag decides whether the camera's obstacle
    reaches the controller; the camera module runs either way unless camera is "off"), drawn in
    `meshcat` if given. camera: one of CAMERAS; "off" only for a blind scenario (avoidance
    false), whose runs it makes cheaper (no rendering) and leaves otherwise identical."""
    if camera not in CAMERAS:
        raise ValueError(f"camera must be one of {CAMERAS}, got {camera!r}")
    if camera == "off" and scenario.avoidance:
        raise ValueError("camera='off' needs a blind scenario (avoidance false): the controller reads the camera")
    rates, config = scenario.rates, Config(*scenario.task.config)
    q_initial = initial_configuration(scenario)
    frames = {"worker": lambda: WorkerFrames(scenario), "off": lambda: None,
              "in_process": lambda: InProcessFrames(build_camera_scene(scenario))}[camera]()
    builder = DiagramBuilder()
    world, servo = add_servoed_world(builder, scenario, q_initial)
    plant, arm = world.plant, world.arm

    joints = builder.AddSystem(Demultiplexer([7, 7]))
    joints.set_name("joint_positions")
    builder.Connect(plant.get_state_output_port(arm), joints.get_input_port())
    q_measured = joints.get_output_port(0)

    if frames is None:
        no_camera = builder.AddSystem(ConstantVectorSource([np.nan]))
        no_camera.set_name("camera_off")
        camera_cycle = no_camera.get_output_port()
        no_faults = builder.AddSystem(ConstantVectorSource(np.zeros(len(CameraFaults.get_fields()))))
        no_faults.set_name("camera_off_faults")
        fault_counts = no_faults.get_output_port()
    else:
        camera_module = builder.AddSystem(CameraModule(
            frames, period_s=rates.camera_period_s, offset_s=rates.camera_offset_s, latency_s=rates.camera_latency_s,
            faults=fault_plan(scenario)))
        builder.Connect(q_measured, camera_module.GetInputPort("q"))
        camera_cycle = camera_module.GetOutputPort("camera_cycle_s")
        fault_counts = camera_module.GetOutputPort("fault_counts")

    whole_arm = scenario.avoidance and scenario.controller.law == "whole_arm"
    params = scenario.whole_arm_params() if whole_arm else None
    trajectory = builder.AddSystem(TrajectoryGenerator(
        scenario.task.waypoints, scenario.task.psi_nominal_rad, ramp_s=scenario.watchdog.ramp_s,
        period_s=rates.robot_period_s if scenario.avoidance else None,
        preview_s=go_on_offsets(params) if whole_arm else ()))
    psi0 = scenario.task.psi_nominal_rad
    if whole_arm:
        controller = builder.AddSystem(WholeArmController(params, rates.robot_period_s, psi_initial_rad=psi0))
        planner = builder.AddSystem(ArmAnglePlanner(
            PA10, config, params, rates.robot_period_s, camera_period_s=rates.camera_period_s, psi_initial_rad=psi0))
        builder.Connect(trajectory.GetOutputPort("X_WE_desired"), planner.GetInputPort("X_WE_desired"))
        builder.Connect(trajectory.GetOutputPort("psi_nominal"), planner.GetInputPort("psi_nominal"))
        builder.Connect(trajectory.GetOutputPort("X_WE_ahead"), planner.GetInputPort("X_WE_ahead"))
        builder.Connect(controller.GetOutputPort("psi_applied"), planner.GetInputPort("psi_current"))
        builder.Connect(planner.GetOutputPort("plan"), controller.GetInputPort("plan"))
    else:
        controller = builder.AddSystem(ArmAngleController(
            PA10, config, scenario.avoidance_params(), rates.robot_period_s, psi_initial_rad=psi0))
        builder.Connect(trajectory.GetOutputPort("X_WE_desired"), controller.GetInputPort("X_WE_desired"))
    ik = builder.AddSystem(AnalyticIk(PA10, config, rates.robot_period_s, q_initial=q_initial))
    builder.Connect(trajectory.GetOutputPort("X_WE_desired"), ik.GetInputPort("X_WE_desired"))
    builder.Connect(trajectory.GetOutputPort("psi_nominal"), controller.GetInputPort("psi_nominal"))
    if scenario.avoidance:
        obstacle_seen = camera_module.GetOutputPort("obstacle_W")
        watchdog = builder.AddSystem(FrameWatchdog(
            scenario.watchdog.max_frame_age_s or auto_max_frame_age(rates.camera_period_s, rates.camera_latency_s),
            first_frame_s=rates.camera_offset_s, period_s=rates.robot_period_s))
        builder.Connect(obstacle_seen, watchdog.GetInputPort("obstacle_W"))
        builder.Connect(watchdog.GetOutputPort("hold"), controller.GetInputPort("hold"))
        watchdog_state = watchdog.GetOutputPort("watchdog")
    else:
        blind = builder.AddSystem(ConstantVectorSource(OBSTACLE_REPORT.empty()))
        blind.set_name("avoidance_off")
        obstacle_seen = blind.get_output_port()
        no_watchdog = builder.AddSystem(ConstantVectorSource(np.zeros(len(WatchdogState.get_fields()))))
        no_watchdog.set_name("watchdog_off")
        watchdog_state = no_watchdog.get_output_port()
    if whole_arm:
        tracker = builder.AddSystem(ObstacleTracker(TrackerParams(window_frames=TRACKER_WINDOW_FRAMES),
                                                    rates.robot_period_s))
        builder.Connect(obstacle_seen, tracker.GetInputPort("obstacle_W"))
        obstacle_seen = tracker.GetOutputPort("obstacle_W")
        builder.Connect(obstacle_seen, planner.GetInputPort("obstacle_W"))
        arbiter = builder.AddSystem(TaskRateArbiter(2))
        builder.Connect(watchdog.GetOutputPort("task_rate"), arbiter.GetInputPort("task_rate_0"))
        builder.Connect(planner.GetOutputPort("task_rate"), arbiter.GetInputPort("task_rate_1"))
        builder.Connect(arbiter.GetOutputPort("task_rate"), trajectory.GetInputPort("task_rate"))
        safety_status = planner.GetOutputPort("safety")
    else:
        builder.Connect(obstacle_seen, controller.GetInputPort("obstacle_W"))
        if scenario.avoidance:
            builder.Connect(watchdog.GetOutputPort("task_rate"), trajectory.GetInputPort("task_rate"))
        no_safety = builder.AddSystem(ConstantVectorSource([0.0, -1.0]))
        no_safety.set_name("paper_law_safety")
        safety_status = no_safety.get_output_port()
    builder.Connect(controller.GetOutputPort("psi_command"), ik.GetInputPort("psi_command"))
    builder.Connect(ik.GetOutputPort("ik_status"), controller.GetInputPort("ik_status"))
    builder.Connect(ik.GetOutputPort("state_command"), servo.GetInputPort("desired_state"))

    monitor = add_monitor(builder, rates.monitor_period_s, {
        "q": q_measured,
        "psi_command": controller.GetOutputPort("psi_command"),
        "intrusion": controller.GetOutputPort("intrusion"),
        "ik_status": ik.GetOutputPort("ik_status"),
        "controller_compute_s": controller.GetOutputPort("compute_s"),
        "ik_compute_s": ik.GetOutputPort("compute_s"),
        "camera_cycle_s": camera_cycle,
        "obstacle_W": obstacle_seen,
        "safety": safety_status,
        "watchdog": watchdog_state,
        "task_time_s": trajectory.GetOutputPort("task_time_s"),
        "camera_faults": fault_counts,
    }, world)
    visualizer = None if meshcat is None else MeshcatVisualizer.AddToBuilder(builder, world.scene_graph, meshcat)

    diagram = builder.Build()
    diagram.set_name(f"drake_srs_{scenario.name or 'scenario'}")
    if camera == "worker":
        frames.wait_ready()
    return Built(diagram, plant, arm, monitor, q_initial, frames, PoseTrajectory(scenario.task.waypoints), visualizer)
