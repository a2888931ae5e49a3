"""Scenarios: what one simulation runs, as dataclasses loaded from YAML with yaml_load_typed.

A scenario file (diagrams/*.scenarios.yaml) maps names to scenarios. Unknown keys and wrong
types are errors that name the key, the scenario and the file; `--set key=value` overrides go
through the same loader.
"""


import dataclasses
import math
import re
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed

from drake_srs.control import AvoidanceParams, PoseTrajectory, WholeArmParams
from drake_srs.control.trajectory import Waypoint
from drake_srs.faults import CORRUPTIONS
from drake_srs.kinematics import LINK_NAMES
from drake_srs.models import MODELS_DIR
from drake_srs.perception import CameraIntrinsics, ConservativeParams, PerceptionParams
from drake_srs.perception.cubeworld import CubeWorldParams
from drake_srs.perception.jump_edge import JumpEdgeParams
from drake_srs.perception.obstacle import ObstacleParams
from drake_srs.perception.self_filter import SelfFilterParams
from drake_srs.signals import MAX_OBSTACLE_POINTS, MAX_TRACKED_OBJECTS

SCENARIOS_DIR = MODELS_DIR.parent / "diagrams"
DEFAULT_FILE = SCENARIOS_DIR / "paper.scenarios.yaml"
DEFAULT_SCENARIO = "fig7_from_right"
_AVOIDANCE, _CUBE_WORLD, _SELF_FILTER, _OBSTACLE = AvoidanceParams(), CubeWorldParams(), SelfFilterParams(), ObstacleParams()
_WHOLE_ARM, _CONSERVATIVE = WholeArmParams(), ConservativeParams()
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
    """A moving object, moved piecewise linearly through its waypoints (held before the first
    and after the last): a sphere (a hand; radius_m), a capsule (a forearm; radius_m and
    length_m, its axis along W's z) or a box (size_m along W's x, y, z); seen by the camera,
    measured by the monitor, kept out of the plant's contact. `name` (default obstacle_<i>,
    i being its index in `obstacles`) names its figures in timeseries.csv and metrics.json."""

    name: str = ""
    shape: str = "sphere"
    radius_m: float = 0.06
    length_m: float = 0.0
    size_m: list[float] = field(default_factory=lambda: [0.1, 0.1, 0.1])
    waypoints: list[PointWaypoint] = field(default_factory=lambda: [PointWaypoint(0.0, [1.5, 0.0, 0.5])])


@dataclass
class StaticObject:
    """A box that does not move (a table, a shelf, a wall): its centre position_m and
    orientation rpy_rad in W, its full size_m along its own axes. Seen by the camera, measured
    by the monitor, kept out of the plant's contact like the moving ones. `name` defaults to
    static_<i>."""

    name: str = ""
    position_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy_rad: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    size_m: list[float] = field(default_factory=lambda: [0.1, 0.1, 0.1])


OBSTACLE_SHAPES = ("sphere", "capsule", "box")
REMOVED_KEYS = {
    "obstacle": "'obstacle' was replaced by 'obstacles' (a list: obstacles: [{shape: ..., waypoints: ...}])"}
"""Top-level keys of earlier versions, and what replaced them (the error a file using one gets)."""
_NAME = re.compile(r"[A-Za-z0-9_]+")


@dataclass
class Camera:
    """Where the ToF camera sits (looking from position_m at look_at_m) and its image."""

    position_m: list[float] = field(default_factory=lambda: [1.8, -1.0, 1.4])
    look_at_m: list[float] = field(default_factory=lambda: [0.3, 0.0, 0.7])
    width: int = 176
    height: int = 144
    fov_y_deg: float = 34.6


@dataclass
class WholeArm:
    """The whole-arm law's tuning: the fields of drake_srs.control.WholeArmParams but d_st
    (same names, same meaning, the same defaults)."""

    contact_margin_m: float = _WHOLE_ARM.contact_margin_m
    stopping_time_s: float = _WHOLE_ARM.stopping_time_s
    stop_distance_m: float = _WHOLE_ARM.stop_distance_m
    min_approach_speed_m_s: float = _WHOLE_ARM.min_approach_speed_m_s
    comfort_margin_m: float = _WHOLE_ARM.comfort_margin_m
    hysteresis_m: float = _WHOLE_ARM.hysteresis_m
    hysteresis_rad: float = _WHOLE_ARM.hysteresis_rad
    futile_margin_m: float = _WHOLE_ARM.futile_margin_m
    escape_hysteresis_m: float = _WHOLE_ARM.escape_hysteresis_m
    grid_step_rad: float = _WHOLE_ARM.grid_step_rad
    window_rad: float = _WHOLE_ARM.window_rad
    rate_fraction: float = _WHOLE_ARM.rate_fraction
    max_rate_rad_s: float = _WHOLE_ARM.max_rate_rad_s
    max_acceleration_rad_s2: float = _WHOLE_ARM.max_acceleration_rad_s2
    interval_margin_rad: float = _WHOLE_ARM.interval_margin_rad
    memory_s: float = _WHOLE_ARM.memory_s
    anticipated_speed_m_s: float = _WHOLE_ARM.anticipated_speed_m_s
    escape_reserve_s: float = _WHOLE_ARM.escape_reserve_s
    rest_before_contact: bool = _WHOLE_ARM.rest_before_contact
    caught_fall_m: float = _WHOLE_ARM.caught_fall_m
    caught_hold_s: float = _WHOLE_ARM.caught_hold_s
    go_on_horizon_s: float = _WHOLE_ARM.go_on_horizon_s
    go_on_gain_m: float = _WHOLE_ARM.go_on_gain_m


CONTROL_LAWS = ("whole_arm", "paper")
"""The arm-angle laws: the whole-arm law (control.whole_arm, every link against every seen
ball, with the protective stop) and the paper's spring-damper on the elbow (eqs 7-10)."""


@dataclass
class Controller:
    """Which arm-angle law runs (CONTROL_LAWS), the stand-off d_st both keep, the paper's
    spring-damper's tuning (the other fields of drake_srs.control.AvoidanceParams, same names,
    same meaning, the same defaults) and the whole-arm law's (`whole_arm`)."""

    law: str = "whole_arm"
    d_st: float = _AVOIDANCE.d_st
    K_p: float = _AVOIDANCE.K_p
    K_i: float = _AVOIDANCE.K_i
    d0: float = _AVOIDANCE.d0
    response_time_constant_s: float = _AVOIDANCE.response_time_constant_s
    max_rate_rad_s: float = _AVOIDANCE.max_rate_rad_s
    max_acceleration_rad_s2: float = _AVOIDANCE.max_acceleration_rad_s2
    return_time_constant_s: float = _AVOIDANCE.return_time_constant_s
    whole_arm: WholeArm = field(default_factory=WholeArm)


_PAPER_LAW_KNOBS = tuple(f.name for f in dataclasses.fields(Controller) if f.name not in ("law", "whole_arm"))
"""The Controller fields that are AvoidanceParams'."""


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
    max_obstacle_points: int = _CONSERVATIVE.max_points
    """The whole-arm law's perception (perception.conservative): how many balls a report
    carries (at most signals.MAX_OBSTACLE_POINTS), ..."""
    occlusion_depth_m: float = _CONSERVATIVE.occlusion_depth_m
    """... how far behind a seen surface space counts as occupied, ..."""
    max_object_extent_m: float = _CONSERVATIVE.max_object_extent_m
    """... the largest connected obstacle whose velocity is tracked (larger: static structure), ..."""
    tracked_objects: int = _CONSERVATIVE.tracked_objects
    """... how many such obstacles, nearest the arm first, get a velocity each (at most
    signals.MAX_TRACKED_OBJECTS), ..."""
    conservative_min_points: int = 8
    """... the NP of its cube-world (min_points is the paper's law's: its 20 loses a hand
    2.5 m from the camera, whose ~35 pixels lose their rim to the jump-edge filter and leave
    ~13 in one or two cubes; a missed hand costs the whole-arm law more than a speck of
    noise), ..."""
    conservative_count_blocks: bool = False
    """... whether a cube holding a point also counts when a 2×2×2 block of cubes holding it
    holds that NP and none of its cubes does (CubeWorldParams.count_blocks: a ball smaller than
    a cube, which a corner of the lattice splits into cubes of a few points each, is not lost;
    off by default: the arm's own stray edge pixels, a few a cube, count too and become balls
    on it — 1.0 % of the frames of 33 whole_arm trials, against a 0.1 % target — and so do the
    sparse far walls and floor), ..."""
    conservative_keep_near_edges: bool = True
    """... whether the jump-edge filter drops only the far side of a depth jump
    (JumpEdgeParams.keep_near_side: a ball or a hand a few pixels across keeps its rim, where
    the paper's filter erodes both sides: a 4.3 cm ball 2.7 m from the camera keeps 8 of its 28
    pixels, in two cubes of 4) and the self filter then also the pixels behind the arm's
    outline (SelfFilterParams.ring_behind_outline: the arm's own mixed pixels, which the
    near-side filter leaves; without the ring 0.45 % of the whole_arm frames had a ball on the
    arm), ..."""
    conservative_range_margin_m_per_m2: float = 0.007
    """... how the self filter's margin grows with depth z, × z² (m; the ToF noise's
    growth: see SelfFilterParams.range_margin_m_per_m2; the paper's law keeps the fixed one), ..."""
    conservative_lateral_margin_m: float = 0.03
    """... and its margin across the pixel's ray (SelfFilterParams.lateral_margin_m: the
    margins above then lie along the ray, where the range noise does; the paper's law keeps
    one margin in every direction)."""


@dataclass
class Faults:
    """Camera faults injected into the running loop (all off by default); drawn per frame from
    the scenario's seed, so a run is reproducible (drake_srs.faults.FaultPlan)."""

    drop_probability: float = 0.0
    """A frame is lost (the robot module keeps the last one)."""
    late_probability: float = 0.0
    """A frame arrives late_by_s later than it should."""
    late_by_s: float = 0.0
    stale_start_s: float = -1.0
    """No new frame from this time (-1: never) ..."""
    stale_duration_s: float = 0.0
    """... for this long (k·T_c)."""
    corrupt_probability: float = 0.0
    """A frame's depth image is corrupted ..."""
    corruption: str = "nan"
    """... by "nan", "zeros", "saturated" or "shape" (a wrong image shape); the camera module
    rejects each such frame as missing (no valid return is no evidence of free space)."""


@dataclass
class Watchdog:
    """The robot module's camera watchdog (active with avoidance on): past this frame age the
    task pauses and the arm angle is held, until fresh frames return."""

    max_frame_age_s: float = 0.0
    """The oldest the shown frame may be (s); 0: auto, 3·T_c + camera_latency_s — a healthy
    camera's shown frame is at most 2·T_c + latency old, so one lost frame never trips it."""
    ramp_s: float = 0.2
    """How long the task takes to ease from full speed to a pause and back (a smoothstep of
    the task-time rate, so a moving flange does not jerk)."""


@dataclass
class Scenario:
    """One simulation: the task, the objects (moving obstacles and static boxes), the camera,
    the rates and the avoidance."""

    description: str = ""
    duration_s: float = 4.0
    seed: int = 0
    avoidance: bool = True
    rates: Rates = field(default_factory=Rates)
    task: Task = field(default_factory=Task)
    obstacles: list[Obstacle] = field(default_factory=lambda: [Obstacle()])
    static: list[StaticObject] = field(default_factory=list)
    camera: Camera = field(default_factory=Camera)
    controller: Controller = field(default_factory=Controller)
    perception: Perception = field(default_factory=Perception)
    faults: Faults = field(default_factory=Faults)
    watchdog: Watchdog = field(default_factory=Watchdog)
    name: str = ""

    def object_names(self) -> list[str]:
        """The names of every object the monitor measures: the moving ones, then the static
        ones, in the file's order (the order of Measurements.object_clearances)."""
        return ([o.name or f"obstacle_{i}" for i, o in enumerate(self.obstacles)]
                + [s.name or f"static_{i}" for i, s in enumerate(self.static)])

    def perception_params(self) -> PerceptionParams:
        """The camera module's parameters: the camera's image and this scenario's knobs."""
        camera, knobs = self.camera, self.perception
        paper = self.controller.law == "paper"
        return PerceptionParams(
            intrinsics=CameraIntrinsics(camera.width, camera.height, math.radians(camera.fov_y_deg)),
            cube_world=CubeWorldParams(cube_size_m=knobs.cube_size_m,
                                       min_points=knobs.min_points if paper else knobs.conservative_min_points,
                                       range_of_view_m=knobs.range_of_view_m, pixel_stride=knobs.pixel_stride,
                                       count_blocks=not paper and knobs.conservative_count_blocks),
            self_filter=SelfFilterParams(
                margin_m=knobs.self_filter_margin_m,
                range_margin_m_per_m2=0.0 if paper else knobs.conservative_range_margin_m_per_m2,
                lateral_margin_m=None if paper else knobs.conservative_lateral_margin_m,
                ring_behind_outline=not paper and knobs.conservative_keep_near_edges),
            jump_edge=JumpEdgeParams(keep_near_side=not paper and knobs.conservative_keep_near_edges),
            obstacle=ObstacleParams(search_distance_m=knobs.search_distance_m),
            conservative=None if paper else ConservativeParams(
                max_points=knobs.max_obstacle_points, occlusion_depth_m=knobs.occlusion_depth_m,
                search_distance_m=knobs.search_distance_m, max_object_extent_m=knobs.max_object_extent_m,
                tracked_objects=knobs.tracked_objects),
        )

    def avoidance_params(self) -> AvoidanceParams:
        """The spring-damper's parameters: AvoidanceParams with this scenario's knobs."""
        knobs = {name: getattr(self.controller, name) for name in _PAPER_LAW_KNOBS}
        return dataclasses.replace(AvoidanceParams(), **knobs)

    def whole_arm_params(self) -> WholeArmParams:
        """The whole-arm law's parameters: WholeArmParams with this scenario's knobs."""
        return WholeArmParams(d_st=self.controller.d_st, **dataclasses.asdict(self.controller.whole_arm))

    def validate(self, where: str) -> "Scenario":
        """Checks values the types cannot: the parameter objects the scenario makes check
        their own (their ValueError names the field), and what only the scenario has here."""
        bad = non_finite_keys(self)
        if bad:
            raise ScenarioError(f"{where}: '{bad[0]}' must be a finite number")
        view = np.subtract(self.camera.look_at_m, self.camera.position_m)
        if len(view) == 3 and not np.linalg.norm(np.cross(view, [0.0, 0.0, 1.0])) > 1e-6 * np.linalg.norm(view):
            raise ScenarioError(f"{where}: 'camera.look_at_m' must differ from camera.position_m and not lie straight "
                                f"above or below it (the image's up is W's z), got {self.camera.look_at_m} from "
                                f"{self.camera.position_m}")
        if self.controller.law not in CONTROL_LAWS:
            raise ScenarioError(f"{where}: 'controller.law' must be one of {', '.join(CONTROL_LAWS)}, "
                                f"got {self.controller.law!r}")
        if not self.perception.max_obstacle_points <= MAX_OBSTACLE_POINTS:
            raise ScenarioError(f"{where}: 'perception.max_obstacle_points' must be at most {MAX_OBSTACLE_POINTS} "
                                f"(the report's capacity), got {self.perception.max_obstacle_points}")
        if not self.perception.tracked_objects <= MAX_TRACKED_OBJECTS:
            raise ScenarioError(f"{where}: 'perception.tracked_objects' must be at most {MAX_TRACKED_OBJECTS} "
                                f"(the report's capacity), got {self.perception.tracked_objects}")
        for section, make in (("camera/perception", self.perception_params), ("controller", self.avoidance_params),
                              ("controller.whole_arm", self.whole_arm_params),
                              ("task.waypoints", lambda: PoseTrajectory(self.task.waypoints))):
            try:
                make()
            except (ValueError, TypeError) as error:
                raise ScenarioError(f"{where}: '{section}': {error}") from None
        checks = [
            (self.duration_s > 0, "duration_s", "must be > 0"),
            (self.rates.robot_period_s > 0, "rates.robot_period_s", "must be > 0"),
            (self.rates.camera_period_s >= self.rates.robot_period_s, "rates.camera_period_s",
             "must be >= rates.robot_period_s"),
            (self.rates.camera_latency_s >= 0, "rates.camera_latency_s", "must be >= 0"),
            (self.rates.monitor_period_s > 0, "rates.monitor_period_s", "must be > 0"),
            (len(self.task.config) == 3 and all(s in (1, -1) for s in self.task.config),
             "task.config", "must be three signs, each 1 or -1"),
            *_fault_checks(self.faults),
            (self.watchdog.max_frame_age_s >= 0, "watchdog.max_frame_age_s", "must be >= 0 (0: auto)"),
            (self.watchdog.ramp_s > 0, "watchdog.ramp_s", "must be > 0"),
            (len(self.obstacles) + len(self.static) >= 1, "obstacles",
             "and 'static' hold no object: the monitor needs one"),
            (len(set(self.object_names())) == len(self.object_names()), "obstacles/static",
             f"names must be unique, got {self.object_names()}"),
        ]
        for i, obstacle in enumerate(self.obstacles):
            checks += _obstacle_checks(obstacle, f"obstacles[{i}]")
        for i, box in enumerate(self.static):
            key = f"static[{i}]"
            checks += [
                (_good_name(box.name), f"{key}.name", _NAME_RULE),
                (len(box.position_m) == 3, f"{key}.position_m", "must be 3 numbers"),
                (len(box.rpy_rad) == 3, f"{key}.rpy_rad", "must be 3 numbers"),
                (_good_size(box.size_m), f"{key}.size_m", "must be 3 sizes > 0"),
            ]
        for ok, key, problem in checks:
            if not ok:
                raise ScenarioError(f"{where}: '{key}' {problem}")
        return self


_NAME_RULE = "must be letters, digits and '_' only, and not a link's name"


def _good_name(name: str) -> bool:
    """An object's name: empty (the default) or one that makes a plain column name."""
    return name == "" or (_NAME.fullmatch(name) is not None and name not in LINK_NAMES)


def _good_size(size) -> bool:
    return len(size) == 3 and all(math.isfinite(v) and v > 0 for v in size)


def _fault_checks(faults: Faults) -> list:
    """(ok, key, problem) of the Faults section."""
    return [
        *((0.0 <= getattr(faults, name) <= 1.0, f"faults.{name}", "must be in [0, 1]")
          for name in ("drop_probability", "late_probability", "corrupt_probability")),
        (faults.late_by_s >= 0, "faults.late_by_s", "must be >= 0"),
        (faults.stale_start_s == -1 or faults.stale_start_s >= 0, "faults.stale_start_s", "must be >= 0 or -1 (never)"),
        (faults.stale_duration_s >= 0, "faults.stale_duration_s", "must be >= 0"),
        (faults.corruption in CORRUPTIONS, "faults.corruption", f"must be one of {', '.join(CORRUPTIONS)}"),
    ]


def _obstacle_checks(obstacle: Obstacle, key: str) -> list:
    """(ok, key, problem) of one moving object."""
    times = [w.time_s for w in obstacle.waypoints]
    points = [w.position_m for w in obstacle.waypoints]
    return [
        (_good_name(obstacle.name), f"{key}.name", _NAME_RULE),
        (obstacle.shape in OBSTACLE_SHAPES, f"{key}.shape", "must be 'sphere', 'capsule' or 'box'"),
        (obstacle.shape == "box" or obstacle.radius_m > 0, f"{key}.radius_m", "must be > 0"),
        (obstacle.shape != "capsule" or obstacle.length_m > 0, f"{key}.length_m", "must be > 0 for a capsule"),
        (obstacle.shape != "box" or _good_size(obstacle.size_m), f"{key}.size_m", "must be 3 sizes > 0 for a box"),
        (len(obstacle.waypoints) >= 1, f"{key}.waypoints", "needs at least one waypoint"),
        (all(a < b for a, b in zip(times, times[1:])), f"{key}.waypoints", "times must increase"),
        (all(len(p) == 3 for p in points), f"{key}.waypoints", "need positions of 3 entries"),
    ]


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader, reading 1e6 and 2E-3 as floats as YAML 1.2 does (YAML 1.1 needs
    a dot: 1.0e+6), so a user's plain scientific notation is a number, not a string."""


_Loader.add_implicit_resolver("tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$"),
                              list("-+0123456789"))


def yaml_data(text: str):
    """The plain data of a YAML text (scenario and campaign files, --set values)."""
    return yaml.load(text, Loader=_Loader)


def non_finite_keys(section, path: str = "") -> list[str]:
    """The dotted keys of a dataclass (nested sections and lists included) whose float values
    are NaN or infinite: no scenario or campaign value means those."""
    if dataclasses.is_dataclass(section):
        return [key for f in dataclasses.fields(section)
                for key in non_finite_keys(getattr(section, f.name), f"{path}{f.name}.")]
    key = path.rstrip(".")
    if isinstance(section, list):
        return [k for i, item in enumerate(section) for k in non_finite_keys(item, f"{key}[{i}].")]
    return [key] if isinstance(section, float) and not math.isfinite(section) else []


_SCALARS = {float: (int, float), int: (int,), bool: (bool,), str: (str,)}


def schema_problems(data, schema, path=""):
    """What is wrong with YAML data against a schema (a dataclass, list[...] or a scalar
    type): unknown keys and wrong types, each naming its dotted key."""
    if dataclasses.is_dataclass(schema):
        if not isinstance(data, dict):
            return [f"'{path.rstrip('.') or 'scenario'}' must be a mapping, got {data!r}"]
        hints = typing.get_type_hints(schema)
        removed = REMOVED_KEYS if schema is Scenario else {}
        problems = [removed[key] if key in removed else f"unknown key '{path}{key}'"
                    for key in data if key not in hints]
        for key, value in data.items():
            if key in hints:
                problems += schema_problems(value, hints[key], f"{path}{key}.")
        return problems
    key = path.rstrip(".")
    if typing.get_origin(schema) is list:
        if not isinstance(data, list):
            return [f"'{key}' must be a list, got {data!r}"]
        (item,) = typing.get_args(schema)
        return [problem for i, element in enumerate(data) for problem in schema_problems(element, item, f"{key}[{i}].")]
    allowed = _SCALARS[schema]
    if not isinstance(data, allowed) or (schema is not bool and isinstance(data, bool)):
        return [f"'{key}' must be {schema.__name__}, got {data!r}"]
    return []


def _load(data: dict, where: str, defaults: Scenario | None = None) -> Scenario:
    problems = schema_problems(data, Scenario)
    if problems:
        raise ScenarioError(f"{where}: {'; '.join(problems)}")
    return yaml_load_typed(schema=Scenario, data=yaml.safe_dump(data), defaults=defaults)


def read_named_file(path: str | Path, kind: str = "scenario") -> dict:
    """The raw mapping name -> data of a file of named scenarios or campaigns (kind says which,
    for the messages)."""
    path = Path(path)
    try:
        document = yaml_data(path.read_text())
    except (OSError, yaml.YAMLError) as error:
        raise ScenarioError(f"{path}: cannot read {kind}s: {error}") from None
    if not isinstance(document, dict) or not all(isinstance(v, dict) for v in document.values()):
        raise ScenarioError(f"{path}: a {kind}s file maps names to {kind}s")
    return document


def named_entry(name_or_file: str, default_file: Path, kind: str = "scenario") -> tuple[Path, str, dict]:
    """(file, name, data) of `NAME` (in default_file), `FILE` (its first entry) or `FILE:NAME`."""
    file, _, name = name_or_file.partition(":")
    if file.endswith((".yaml", ".yml")):
        path = Path(file)
        if not path.is_file():
            raise ScenarioError(f"{file}: no such {kind}s file")
    else:
        path, name = default_file, name_or_file
    entries = read_named_file(path, kind)
    name = name or next(iter(entries))
    if name not in entries:
        raise ScenarioError(f"{path}: no {kind} '{name}' (there are: {', '.join(entries)})")
    return path, name, entries[name]


def descriptions(path: str | Path, kind: str = "scenario") -> dict[str, str]:
    """name -> description of every entry of a file of named scenarios or campaigns."""
    return {name: data.get("description", "") for name, data in read_named_file(path, kind).items()}


def scenario_names(path: str | Path = DEFAULT_FILE) -> dict[str, str]:
    """name -> description of every scenario in a file."""
    return descriptions(path)


def load_scenario(name_or_file: str = DEFAULT_SCENARIO, overrides: list[str] = ()) -> Scenario:
    """A scenario by name (from diagrams/paper.scenarios.yaml), or `FILE` (its only or first
    scenario), or `FILE:NAME`; then `key=value` overrides, e.g. "rates.camera_period_s=0.1" or
    "obstacles.0.radius_m=0.08" (see _override_data)."""
    path, name, data = named_entry(name_or_file, DEFAULT_FILE)
    where = f"{path}, scenario '{name}'"
    scenario = _load(data, where)
    scenario.name = name
    for override in overrides:
        key, sep, value = override.partition("=")
        if not sep or not key:
            raise ScenarioError(f"--set {override!r}: expected key=value")
        try:
            nested = _override_data(scenario, key, yaml_data(value))
        except ScenarioError as error:
            raise ScenarioError(f"--set {override!r} on {where}: {error}") from None
        scenario = _load(nested, f"--set {override!r} on {where}", defaults=scenario)
    return scenario.validate(where)


def _override_data(scenario: Scenario, key: str, value) -> dict:
    """The YAML data that sets the dotted `key` to value on top of scenario. The key's section
    (its first part) is given whole, as scenario has it, with the one value changed, so a part
    that is a number indexes a list, e.g. "obstacles.0.radius_m" (yaml_load_typed replaces a
    list whole). Unknown and removed keys are left for the loader to name."""
    parts = key.split(".")
    known = parts[0] in {f.name for f in dataclasses.fields(Scenario)}
    data = {parts[0]: _as_data(getattr(scenario, parts[0]))} if known and len(parts) > 1 else {}
    node = data
    for depth, part in enumerate(parts):
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise ScenarioError(f"'{'.'.join(parts[:depth])}' has {len(node)} entries, "
                                    f"'{part}' is not an index of one")
            part = int(part)
        elif not isinstance(node, dict):
            raise ScenarioError(f"'{'.'.join(parts[:depth])}' has no keys")
        if depth == len(parts) - 1:
            node[part] = value
        else:
            node = node.setdefault(part, {}) if isinstance(node, dict) else node[part]
    return data


def _as_data(section):
    """A scenario section (a dataclass, a list of them or a value) as the plain data YAML gives."""
    if dataclasses.is_dataclass(section):
        return dataclasses.asdict(section)
    if isinstance(section, list):
        return [_as_data(item) for item in section]
    return section
