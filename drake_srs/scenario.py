"""Scenarios: what one simulation runs, as dataclasses loaded from YAML with yaml_load_typed.

A scenario file (diagrams/*.scenarios.yaml) maps names to scenarios. Unknown keys and wrong
types are errors that name the key, the scenario and the file; `--set key=value` overrides go
through the same loader.
"""


import dataclasses
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed

from drake_srs.control import AvoidanceParams, PoseTrajectory
from drake_srs.control.trajectory import Waypoint
from drake_srs.models import MODELS_DIR
from drake_srs.perception import CameraIntrinsics, PerceptionParams
from drake_srs.perception.cubeworld import CubeWorldParams
from drake_srs.perception.obstacle import ObstacleParams
from drake_srs.perception.self_filter import SelfFilterParams

SCENARIOS_DIR = MODELS_DIR.parent / "diagrams"
DEFAULT_FILE = SCENARIOS_DIR / "paper.scenarios.yaml"
DEFAULT_SCENARIO = "fig7_from_right"
_AVOIDANCE, _CUBE_WORLD, _SELF_FILTER, _OBSTACLE = AvoidanceParams(), CubeWorldParams(), SelfFilterParams(), ObstacleParams()
"""Where the Controller and Perception sections take their defaults from (one place for each)."""


class ScenarioError(ValueError):
    """A scenario that cannot be loaded; the message names the key and the file."""


@dataclass
class Rates:
    """The scheduler: every module system takes its period from here."""

    robot_period_s: float = 0.001
    """T_r: the robot module (controller, IK) and the plant's discrete step."""
    camera_period_s: float = 0.020
    """T_c: one SR4000 frame (50 fps), and one cycle of the camera module, which processes a
    frame while the next one is taken: the frame of t_k reaches the robot module at t_k + T_c
    (+ camera_latency_s)."""
    camera_latency_s: float = 0.0
    """Transport delay on top of the camera cycle (the paper's camera PC, 50 ms in
    fig7_slow_camera)."""
    camera_offset_s: float = 0.0
    """Time of the first camera frame."""
    monitor_period_s: float = 0.005
    """The ground-truth monitor's sampling period."""


@dataclass
class Task:
    """The flange's path (held, a line, or piecewise poses, with minimum-jerk timing between
    waypoints) and the arm angle the arm keeps when nothing is near."""

    waypoints: list[Waypoint] = field(
        default_factory=lambda: [Waypoint(0.0, [0.6, 0.0, 0.3], [0.0, 3.141592653589793, 0.0])])
    psi_nominal_rad: float = 0.0
    config: list[int] = field(default_factory=lambda: [1, 1, 1])
    """Global configuration: the signs of θ2, θ4, θ6."""


@dataclass
class PointWaypoint:
    time_s: float = 0.0
    position_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class Obstacle:
    """The moving obstacle (a hand: a sphere; a forearm: a capsule along its path's z), moved
    piecewise linearly through its waypoints; seen by the camera, with proximity geometry."""

    shape: str = "sphere"
    radius_m: float = 0.06
    length_m: float = 0.0
    waypoints: list[PointWaypoint] = field(default_factory=lambda: [PointWaypoint(0.0, [1.5, 0.0, 0.5])])


@dataclass
class Camera:
    """Where the ToF camera sits (looking from position_m at look_at_m) and its image."""

    position_m: list[float] = field(default_factory=lambda: [1.8, -1.0, 1.4])
    look_at_m: list[float] = field(default_factory=lambda: [0.3, 0.0, 0.7])
    width: int = 176
    height: int = 144
    fov_y_deg: float = 34.6


@dataclass
class Controller:
    """The arm-angle spring-damper's tuning: the fields of drake_srs.control.AvoidanceParams
    that a scenario may set (same names, same meaning, the same defaults)."""

    d_st: float = _AVOIDANCE.d_st
    K_p: float = _AVOIDANCE.K_p
    K_i: float = _AVOIDANCE.K_i
    d0: float = _AVOIDANCE.d0
    response_time_constant_s: float = _AVOIDANCE.response_time_constant_s
    max_rate_rad_s: float = _AVOIDANCE.max_rate_rad_s
    max_acceleration_rad_s2: float = _AVOIDANCE.max_acceleration_rad_s2
    return_time_constant_s: float = _AVOIDANCE.return_time_constant_s


@dataclass
class Perception:
    """The camera module's knobs: the cube-world (SC, NP, range of view, pixel stride n of
    Table 2), the self filter's margin, the obstacle search distance around the elbow, and
    whether the SR4000 error model runs (off: the ideal rendered depth). The defaults are
    those of the perception parameter classes."""

    cube_size_m: float = _CUBE_WORLD.cube_size_m
    min_points: int = _CUBE_WORLD.min_points
    range_of_view_m: float = _CUBE_WORLD.range_of_view_m
    pixel_stride: int = _CUBE_WORLD.pixel_stride
    self_filter_margin_m: float = _SELF_FILTER.margin_m
    search_distance_m: float = _OBSTACLE.search_distance_m
    sr4000_errors: bool = True


@dataclass
class Scenario:
    """One simulation: the task, the obstacle, the camera, the rates and the avoidance."""

    description: str = ""
    duration_s: float = 4.0
    seed: int = 0
    avoidance: bool = True
    rates: Rates = field(default_factory=Rates)
    task: Task = field(default_factory=Task)
    obstacle: Obstacle = field(default_factory=Obstacle)
    camera: Camera = field(default_factory=Camera)
    controller: Controller = field(default_factory=Controller)
    perception: Perception = field(default_factory=Perception)
    name: str = ""

    def perception_params(self) -> PerceptionParams:
        """The camera module's parameters: the camera's image and this scenario's knobs."""
        camera, knobs = self.camera, self.perception
        return PerceptionParams(
            intrinsics=CameraIntrinsics(camera.width, camera.height, math.radians(camera.fov_y_deg)),
            cube_world=CubeWorldParams(cube_size_m=knobs.cube_size_m, min_points=knobs.min_points,
                                       range_of_view_m=knobs.range_of_view_m, pixel_stride=knobs.pixel_stride),
            self_filter=SelfFilterParams(margin_m=knobs.self_filter_margin_m),
            obstacle=ObstacleParams(search_distance_m=knobs.search_distance_m),
        )

    def avoidance_params(self) -> AvoidanceParams:
        """The spring-damper's parameters: AvoidanceParams with this scenario's knobs."""
        return dataclasses.replace(AvoidanceParams(), **dataclasses.asdict(self.controller))

    def validate(self, where: str) -> "Scenario":
        """Checks values the types cannot: the parameter objects the scenario makes check
        their own (their ValueError names the field), and what only the scenario has here."""
        for section, make in (("camera/perception", self.perception_params), ("controller", self.avoidance_params),
                              ("task.waypoints", lambda: PoseTrajectory(self.task.waypoints))):
            try:
                make()
            except (ValueError, TypeError) as error:
                raise ScenarioError(f"{where}: '{section}': {error}") from None
        obstacle_times = [w.time_s for w in self.obstacle.waypoints]
        obstacle_points = [w.position_m for w in self.obstacle.waypoints]
        checks = [
            (self.duration_s > 0, "duration_s", "must be > 0"),
            (self.rates.robot_period_s > 0, "rates.robot_period_s", "must be > 0"),
            (self.rates.camera_period_s >= self.rates.robot_period_s, "rates.camera_period_s",
             "must be >= rates.robot_period_s"),
            (self.rates.camera_latency_s >= 0, "rates.camera_latency_s", "must be >= 0"),
            (self.rates.monitor_period_s > 0, "rates.monitor_period_s", "must be > 0"),
            (len(self.task.config) == 3 and all(s in (1, -1) for s in self.task.config),
             "task.config", "must be three signs, each 1 or -1"),
            (self.obstacle.shape in ("sphere", "capsule"), "obstacle.shape", "must be 'sphere' or 'capsule'"),
            (self.obstacle.radius_m > 0, "obstacle.radius_m", "must be > 0"),
            (self.obstacle.shape == "sphere" or self.obstacle.length_m > 0, "obstacle.length_m",
             "must be > 0 for a capsule"),
            (len(self.obstacle.waypoints) >= 1, "obstacle.waypoints", "needs at least one waypoint"),
            (all(a < b for a, b in zip(obstacle_times, obstacle_times[1:])), "obstacle.waypoints",
             "times must increase"),
            (all(len(p) == 3 for p in obstacle_points) and np.all(np.isfinite(obstacle_times))
             and np.all(np.isfinite(np.array(obstacle_points, dtype=float))), "obstacle.waypoints",
             "need finite times and positions of 3 entries"),
        ]
        for ok, key, problem in checks:
            if not ok:
                raise ScenarioError(f"{where}: '{key}' {problem}")
        return self


_SCALARS = {float: (int, float), int: (int,), bool: (bool,), str: (str,)}


def _schema_problems(data, schema, path=""):
    """What is wrong with YAML data against a schema (a dataclass, list[...] or a scalar
    type): unknown keys and wrong types, each naming its dotted key."""
    if dataclasses.is_dataclass(schema):
        if not isinstance(data, dict):
            return [f"'{path.rstrip('.') or 'scenario'}' must be a mapping, got {data!r}"]
        hints = typing.get_type_hints(schema)
        problems = [f"unknown key '{path}{key}'" for key in data if key not in hints]
        for key, value in data.items():
            if key in hints:
                problems += _schema_problems(value, hints[key], f"{path}{key}.")
        return problems
    key = path.rstrip(".")
    if typing.get_origin(schema) is list:
        if not isinstance(data, list):
            return [f"'{key}' must be a list, got {data!r}"]
        (item,) = typing.get_args(schema)
        return [problem for i, element in enumerate(data) for problem in _schema_problems(element, item, f"{key}[{i}].")]
    allowed = _SCALARS[schema]
    if not isinstance(data, allowed) or (schema is not bool and isinstance(data, bool)):
        return [f"'{key}' must be {schema.__name__}, got {data!r}"]
    return []


def _load(data: dict, where: str, defaults: Scenario | None = None) -> Scenario:
    problems = _schema_problems(data, Scenario)
    if problems:
        raise ScenarioError(f"{where}: {'; '.join(problems)}")
    return yaml_load_typed(schema=Scenario, data=yaml.safe_dump(data), defaults=defaults)


def read_scenario_file(path: str | Path) -> dict:
    """The raw mapping name -> scenario data of a scenarios file."""
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as error:
        raise ScenarioError(f"{path}: cannot read scenarios: {error}") from None
    if not isinstance(document, dict) or not all(isinstance(v, dict) for v in document.values()):
        raise ScenarioError(f"{path}: a scenarios file maps names to scenarios")
    return document


def scenario_names(path: str | Path = DEFAULT_FILE) -> dict[str, str]:
    """name -> description of every scenario in a file."""
    return {name: data.get("description", "") for name, data in read_scenario_file(path).items()}


def load_scenario(name_or_file: str = DEFAULT_SCENARIO, overrides: list[str] = ()) -> Scenario:
    """A scenario by name (from diagrams/paper.scenarios.yaml), or `FILE` (its only or first
    scenario), or `FILE:NAME`; then `key=value` overrides, e.g. "rates.camera_period_s=0.1"."""
    path, name = _locate(name_or_file)
    scenarios = read_scenario_file(path)
    if name is None:
        name = next(iter(scenarios))
    if name not in scenarios:
        raise ScenarioError(f"{path}: no scenario '{name}' (there are: {', '.join(scenarios)})")
    where = f"{path}, scenario '{name}'"
    scenario = _load(scenarios[name], where)
    scenario.name = name
    for override in overrides:
        key, sep, value = override.partition("=")
        if not sep or not key:
            raise ScenarioError(f"--set {override!r}: expected key=value")
        nested: dict = {}
        node = nested
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = yaml.safe_load(value)
        scenario = _load(nested, f"--set {override!r} on {where}", defaults=scenario)
    return scenario.validate(where)


def _locate(name_or_file: str) -> tuple[Path, str | None]:
    file, _, name = name_or_file.partition(":")
    if file.endswith((".yaml", ".yml")):
        if not Path(file).is_file():
            raise ScenarioError(f"{file}: no such scenarios file")
        return Path(file), name or None
    return DEFAULT_FILE, name_or_file
