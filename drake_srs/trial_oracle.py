"""The oracle of a scenario (issue 10, item 2): drake_srs.oracle's verdict on the trial a
Scenario describes, sampled as the simulation's monitor samples it: at the monitor's times, the
flange on the task's trajectory, the obstacles moved as drake_srs.systems.world moves them and
the static boxes where drake_srs.systems.world.add_static_boxes puts them.

Imports drake_srs.scenario (and so pydrake): the oracle itself stays pure.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np

from drake_srs.control import PoseTrajectory, rotation_from_rpy
from drake_srs.models import ROOM_SDF
from drake_srs.oracle import BoxObject, CapsuleObject, Object, OracleVerdict, SphereObject, oracle
from drake_srs.scenario import Obstacle, Scenario


def monitor_times(scenario: Scenario) -> np.ndarray:
    """The monitor's sample times (s): 0, T_m, 2·T_m, ... up to duration_s (included when it
    falls on a sample), T_m = rates.monitor_period_s, as its periodic log records them."""
    period = scenario.rates.monitor_period_s
    return period * np.arange(int(math.floor(scenario.duration_s / period + 1e-9)) + 1)


def obstacle_centres(obstacle: Obstacle, times) -> np.ndarray:
    """The obstacle's centre (K, 3) at `times`: piecewise linear through its waypoints, held
    before the first and after the last (ObstacleMotion.position_at's motion, vectorised)."""
    waypoint_times = [w.time_s for w in obstacle.waypoints]
    positions = np.array([w.position_m for w in obstacle.waypoints], dtype=float).reshape(-1, 3)
    return np.stack([np.interp(times, waypoint_times, positions[:, axis]) for axis in range(3)], axis=1)


def objects_of(scenario: Scenario, times) -> list[Object]:
    """The scenario's objects at `times` as the oracle's: its obstacles (a sphere, a capsule
    along W's z, or a box along W's axes), then its static boxes, named as in the run's
    outputs (Scenario.object_names())."""
    names = scenario.object_names()
    objects: list[Object] = []
    for obstacle, name in zip(scenario.obstacles, names):
        centres = obstacle_centres(obstacle, times)
        if obstacle.shape == "sphere":
            objects.append(SphereObject(centres, obstacle.radius_m, name))
        elif obstacle.shape == "capsule":
            objects.append(CapsuleObject(centres, obstacle.radius_m, obstacle.length_m / 2, name=name))
        else:
            objects.append(BoxObject(np.eye(4), tuple(obstacle.size_m), name, centres))
    for box, name in zip(scenario.static, names[len(scenario.obstacles):]):
        X_WB = np.eye(4)
        X_WB[:3, :3], X_WB[:3, 3] = rotation_from_rpy(box.rpy_rad), box.position_m
        objects.append(BoxObject(X_WB, tuple(box.size_m), name))
    return objects


def room_boxes(path: Path = ROOM_SDF) -> list[BoxObject]:
    """The room's collision boxes (models/scene/room.sdf: the floor, the walls, the far table's
    top and legs; its one link at W's origin) as oracle boxes: no obstacles to the arm, but
    what the camera's rays meet (perception_check's line of sight)."""
    boxes = []
    for collision in ElementTree.parse(path).getroot().iter("collision"):
        size = collision.find("geometry/box/size")
        if size is None:
            raise ValueError(f"{path}: collision {collision.get('name')!r} is not a box")
        pose = [float(v) for v in (collision.findtext("pose") or "0 0 0 0 0 0").split()]
        X_WB = np.eye(4)
        X_WB[:3, :3], X_WB[:3, 3] = rotation_from_rpy(pose[3:]), pose[:3]
        boxes.append(BoxObject(X_WB, tuple(float(v) for v in size.text.split()), collision.get("name")))
    return boxes


def oracle_of(scenario: Scenario, **options) -> OracleVerdict:
    """drake_srs.oracle.oracle's verdict on the scenario's trial: at monitor_times, the flange
    at PoseTrajectory(task.waypoints), the objects of objects_of, from the arm angle
    task.psi_nominal_rad on task.config. `options` go to oracle (psi_step_rad, dp_step_s,
    exact_grid, ...)."""
    times = monitor_times(scenario)
    trajectory = PoseTrajectory(scenario.task.waypoints)
    X_WE = np.stack([trajectory.pose(t) for t in times])
    return oracle(times, X_WE, objects_of(scenario, times), scenario.task.psi_nominal_rad,
                  config=tuple(scenario.task.config), **options)
