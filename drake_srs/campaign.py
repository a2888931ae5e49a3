"""Campaigns: distributions of trials, and the trial of a campaign's index.

A campaign (diagrams/campaigns.yaml maps names to campaigns; dataclasses loaded with
yaml_load_typed, errors naming the key and the file) names a base scenario and draws, per
trial, what the base does not fix: the task (a held flange pose or a line, among poses the arm
reaches at its nominal arm angle), one or more moving objects — each aimed at a point of an
arm link (upper arm, elbow, forearm, wrist, hand) from a direction that does not come through
the floor, at a speed, holding there, then leaving the way it came — a table in some trials,
the camera's placement, its latency, the noise seed and the faults injected. A trial is a
function of the campaign and its index alone (numpy's generator seeded with (seed, index)), so
any number of workers, in any order, on any machine, runs the same trials.

Ranges are [low, high] (drawn uniformly); directions are uniform over the sphere within the
azimuth ranges and the elevation range; `count` is drawn uniformly among its integers.
"""

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed

from drake_srs.control import PoseTrajectory
from drake_srs.control.trajectory import Waypoint
from drake_srs.faults import FAULT_KINDS
from drake_srs.kinematics import PA10, Config, capsules_in_world, link_poses, solve_ik
from drake_srs.scenario import (OBSTACLE_SHAPES, SCENARIOS_DIR, Obstacle, PointWaypoint, Scenario, ScenarioError,
                                StaticObject, descriptions, load_scenario, named_entry, non_finite_keys,
                                schema_problems, yaml_data)
from drake_srs.scene_checks import start_clearance

DEFAULT_CAMPAIGNS = SCENARIOS_DIR / "campaigns.yaml"
APPROACH_LINKS = ("upper_arm", "elbow", "forearm", "wrist", "hand")
"""The points an object may be aimed at: along the upper arm (shoulder to elbow), the elbow
centre, along the forearm (elbow to wrist), the wrist centre, along the hand (wrist to flange)."""
EARLIEST_MOVE_S = 0.2
"""No object starts moving before this time (the camera has sent its first frames)."""
FLOOR_MARGIN_M = 0.02
"""Every object stays this far above the floor along its whole path."""
START_CLEARANCE_M = 0.05
"""Every object starts at least this far from the blind arm (its bounding sphere from the arm's
collision capsules at time 0): a trial does not begin in contact."""
DRAW_ATTEMPTS = 200
"""How often a trial redraws a task or a direction that fails its conditions before giving up."""
_SHOULDER, _ELBOW, _WRIST = 1, 4, 6
"""Indices into kinematics.link_poses: the frames at the shoulder, elbow and wrist centres."""


@dataclass
class Approach:
    """How every moving object comes at the arm."""

    links: list[str] = field(default_factory=lambda: list(APPROACH_LINKS))
    """The links it may be aimed at (APPROACH_LINKS), one drawn uniformly; the point on the link
    is drawn uniformly along it (from 20 % to 80 % of its length)."""
    azimuth_deg: list[list[float]] = field(default_factory=lambda: [[-180.0, 180.0]])
    """Where it comes from, about W's z axis (0: from +x, 90: from +y): a list of ranges, one
    drawn (by its width) then a value in it."""
    elevation_deg: list[float] = field(default_factory=lambda: [-90.0, 90.0])
    """Where it comes from above W's xy plane (+90: from straight above)."""
    speed_m_s: list[float] = field(default_factory=lambda: [0.1, 1.5])
    arrive_s: list[float] = field(default_factory=lambda: [1.0, 2.5])
    """When it reaches the end of its approach."""
    hold_s: list[float] = field(default_factory=lambda: [0.2, 1.0])
    """How long it stays there before leaving the way it came, at the same speed."""
    start_distance_m: list[float] = field(default_factory=lambda: [0.5, 0.8])
    """How far from the end of its approach it starts. An object too slow to come that far
    between EARLIEST_MOVE_S and arrive_s starts nearer, but never nearer than min_travel_m: it
    then arrives later than arrive_s."""
    min_travel_m: float = 0.3
    gap_m: list[float] = field(default_factory=lambda: [-0.05, 0.10])
    """At the end of its approach, the distance from the aimed point (on the link's axis) to the
    object's surface: below the link's radius (4–9 cm), a blind arm is hit."""


@dataclass
class Objects:
    """What comes at the arm, and the table."""

    count: list[int] = field(default_factory=lambda: [1, 1])
    """The fewest and the most moving objects in a trial."""
    shapes: list[str] = field(default_factory=lambda: ["sphere"])
    radius_m: list[float] = field(default_factory=lambda: [0.04, 0.08])
    """A sphere's or a capsule's radius."""
    length_m: list[float] = field(default_factory=lambda: [0.2, 0.35])
    """A capsule's length (its axis along W's z)."""
    box_side_m: list[float] = field(default_factory=lambda: [0.06, 0.2])
    """Each side of a box (axis-aligned in W)."""
    table_probability: float = 0.0
    """The share of trials with a table under the arm (its top below the arm's lowest point by
    table_gap_m)."""
    table_gap_m: list[float] = field(default_factory=lambda: [0.05, 0.2])
    table_min_top_m: float = 0.06
    """m: no table where its top would lie lower: the perception takes everything below its
    floor band (min_height_m, 5 cm) for the floor, so a table there, within the range noise's
    centimetre of it, is a truth no pipeline of this kind reports."""


@dataclass
class TaskDraw:
    """The flange's task: held, or a line, pointing down with a drawn yaw and tilt."""

    line_probability: float = 0.0
    position_low_m: list[float] = field(default_factory=lambda: [0.45, -0.25, 0.2])
    position_high_m: list[float] = field(default_factory=lambda: [0.7, 0.25, 0.45])
    """The box the flange's (first) position is drawn in, in W."""
    yaw_deg: list[float] = field(default_factory=lambda: [-30.0, 30.0])
    tilt_deg: list[float] = field(default_factory=lambda: [0.0, 0.0])
    """The flange's orientation: rpy [tilt about x, π, yaw] (pointing down when tilt is 0)."""
    line_length_m: list[float] = field(default_factory=lambda: [0.2, 0.4])
    """A line's length, in a horizontal direction drawn uniformly, from 0.5 s to duration - 0.5 s."""
    psi_nominal_rad: float = 0.0


@dataclass
class CameraDraw:
    """Where the ToF camera is placed: on a circle about look_at_m."""

    azimuth_deg: list[list[float]] = field(default_factory=lambda: [[-150.0, 150.0]])
    """Ranges of its azimuth about W's z (as Approach.azimuth_deg); relative to the first
    object's when relative_to_approach."""
    relative_to_approach: bool = False
    distance_m: list[float] = field(default_factory=lambda: [2.0, 2.4])
    """Its horizontal distance from look_at_m."""
    height_m: list[float] = field(default_factory=lambda: [1.2, 1.6])
    look_at_m: list[float] = field(default_factory=lambda: [0.3, 0.0, 0.55])
    latency_s: list[float] = field(default_factory=lambda: [0.0, 0.0])
    """The transport latency (rates.camera_latency_s)."""


@dataclass
class FaultDraw:
    """Camera faults: in a share of trials, one kind drawn uniformly from kinds (of
    drake_srs.faults.FAULT_KINDS: dropped, late or stale frames, or frames corrupted to NaN,
    zeros, saturation or a wrong shape), its strength drawn too (_faults_of)."""

    probability: float = 0.0
    kinds: list[str] = field(default_factory=lambda: list(FAULT_KINDS))


@dataclass
class Campaign:
    """A distribution of trials over a base scenario (see the module docstring)."""

    description: str = ""
    base: str = "fig7_from_right"
    """The base scenario: a name in diagrams/paper.scenarios.yaml or FILE:NAME; its rates,
    controller, perception and camera image are every trial's; its task, obstacles and camera
    placement are drawn."""
    base_set: list[str] = field(default_factory=list)
    """key=value overrides of the base scenario (as `simulate --set`)."""
    trials: int = 500
    seed: int = 0
    duration_s: float = 4.0
    approach: Approach = field(default_factory=Approach)
    objects: Objects = field(default_factory=Objects)
    task: TaskDraw = field(default_factory=TaskDraw)
    camera: CameraDraw = field(default_factory=CameraDraw)
    faults: FaultDraw = field(default_factory=FaultDraw)
    name: str = ""

    def validate(self, where: str) -> "Campaign":
        """Checks the values the types cannot (ranges, names, probabilities) and that the base
        scenario loads; raises ScenarioError naming the key and where."""
        ranges = {
            "approach.elevation_deg": self.approach.elevation_deg, "approach.speed_m_s": self.approach.speed_m_s,
            "approach.arrive_s": self.approach.arrive_s, "approach.hold_s": self.approach.hold_s,
            "approach.start_distance_m": self.approach.start_distance_m, "approach.gap_m": self.approach.gap_m,
            "objects.count": self.objects.count, "objects.radius_m": self.objects.radius_m,
            "objects.length_m": self.objects.length_m, "objects.box_side_m": self.objects.box_side_m,
            "objects.table_gap_m": self.objects.table_gap_m, "task.yaw_deg": self.task.yaw_deg,
            "task.tilt_deg": self.task.tilt_deg, "task.line_length_m": self.task.line_length_m,
            "camera.distance_m": self.camera.distance_m, "camera.height_m": self.camera.height_m,
            "camera.latency_s": self.camera.latency_s,
            **{f"approach.azimuth_deg[{i}]": r for i, r in enumerate(self.approach.azimuth_deg)},
            **{f"camera.azimuth_deg[{i}]": r for i, r in enumerate(self.camera.azimuth_deg)},
        }
        checks = [(len(r) == 2 and r[0] <= r[1], key, f"must be a range [low, high], low <= high, got {r}")
                  for key, r in ranges.items()]
        checks += [
            (self.trials >= 1, "trials", "must be >= 1"),
            (self.duration_s > 0, "duration_s", "must be > 0"),
            (bool(self.approach.links) and set(self.approach.links) <= set(APPROACH_LINKS), "approach.links",
             f"must be some of {list(APPROACH_LINKS)}, got {self.approach.links}"),
            (bool(self.approach.azimuth_deg), "approach.azimuth_deg", "needs at least one range"),
            (bool(self.camera.azimuth_deg), "camera.azimuth_deg", "needs at least one range"),
            (-90 <= self.approach.elevation_deg[0] and self.approach.elevation_deg[-1] <= 90,
             "approach.elevation_deg", "must lie in [-90, 90]"),
            (self.approach.speed_m_s[0] > 0, "approach.speed_m_s", "must be > 0"),
            (self.approach.arrive_s[0] > EARLIEST_MOVE_S, "approach.arrive_s", f"must be > {EARLIEST_MOVE_S} s"),
            (self.approach.hold_s[0] >= 0 and self.approach.start_distance_m[0] > 0, "approach.hold_s",
             "and approach.start_distance_m must be >= 0 and > 0"),
            (self.approach.min_travel_m >= 0, "approach.min_travel_m", "must be >= 0"),
            (1 <= self.objects.count[0], "objects.count", "must be at least 1"),
            (bool(self.objects.shapes) and set(self.objects.shapes) <= set(OBSTACLE_SHAPES), "objects.shapes",
             f"must be some of {list(OBSTACLE_SHAPES)}, got {self.objects.shapes}"),
            (self.objects.radius_m[0] > 0 and self.objects.length_m[0] > 0 and self.objects.box_side_m[0] > 0,
             "objects.radius_m", "and objects.length_m and objects.box_side_m must be > 0"),
            (0 <= self.objects.table_probability <= 1, "objects.table_probability", "must be in [0, 1]"),
            (self.objects.table_min_top_m >= 0, "objects.table_min_top_m", "must be >= 0"),
            (0 <= self.task.line_probability <= 1, "task.line_probability", "must be in [0, 1]"),
            (len(self.task.position_low_m) == 3 and len(self.task.position_high_m) == 3
             and all(a <= b for a, b in zip(self.task.position_low_m, self.task.position_high_m)),
             "task.position_low_m", "and task.position_high_m must be 3 numbers each, low <= high"),
            (len(self.camera.look_at_m) == 3, "camera.look_at_m", "must be 3 numbers"),
            (self.camera.latency_s[0] >= 0, "camera.latency_s", "must be >= 0"),
            (0 <= self.faults.probability <= 1, "faults.probability", "must be in [0, 1]"),
            (bool(self.faults.kinds) and set(self.faults.kinds) <= set(FAULT_KINDS), "faults.kinds",
             f"must be some of {list(FAULT_KINDS)}, got {self.faults.kinds}"),
        ]
        bad = non_finite_keys(self)
        if bad:
            raise ScenarioError(f"{where}: '{bad[0]}' must be a finite number")
        for ok, key, problem in checks:
            if not ok:
                raise ScenarioError(f"{where}: '{key}' {problem}")
        try:
            base_scenario(self.base, tuple(self.base_set))
        except ScenarioError as error:
            raise ScenarioError(f"{where}: 'base': {error}") from None
        return self


def load_campaign(name_or_file: str, overrides: list[str] = ()) -> Campaign:
    """A campaign by name (from diagrams/campaigns.yaml), or FILE (its first), or FILE:NAME;
    then `key=value` overrides of its keys (e.g. "trials=50", "approach.speed_m_s=[0.5, 1.5]"),
    where a key base.<scenario key> adds to base_set (e.g. "base.controller.d_st=0.2")."""
    path, name, entry = named_entry(name_or_file, DEFAULT_CAMPAIGNS, "campaign")
    data = dict(entry)
    where = f"{path}, campaign '{name}'"
    for override in overrides:
        key, sep, value = override.partition("=")
        if not sep or not key:
            raise ScenarioError(f"--set {override!r}: expected key=value")
        if key.startswith("base."):
            data["base_set"] = [*data.get("base_set", []), f"{key[len('base.'):]}={value}"]
            continue
        node = data
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ScenarioError(f"--set {override!r} on {where}: '{part}' has no keys")
        node[parts[-1]] = yaml_data(value)
        where = f"{path}, campaign '{name}' with --set"
    problems = schema_problems(data, Campaign)
    if problems:
        raise ScenarioError(f"{where}: {'; '.join(problems)}")
    campaign = yaml_load_typed(schema=Campaign, data=yaml.safe_dump(data))
    campaign.name = name
    return campaign.validate(where)


def campaign_names(path: str | Path = DEFAULT_CAMPAIGNS) -> dict[str, str]:
    """name -> description of every campaign in a file."""
    return descriptions(path, "campaign")


@functools.lru_cache(maxsize=8)
def base_scenario(base: str, base_set: tuple[str, ...]) -> Scenario:
    """The campaign's base scenario (loaded once per process; trials copy it)."""
    return load_scenario(base, list(base_set))


@dataclass(frozen=True)
class Trial:
    """One trial: its index, the scenario it runs (with avoidance; its blind twin is the same
    with avoidance off) and what was drawn for it (plain data, for trials.jsonl)."""

    index: int
    scenario: Scenario
    parameters: dict


def draw_trial(campaign: Campaign, index: int) -> Trial:
    """The trial `index` of the campaign: a function of the campaign and the index alone."""
    rng = np.random.default_rng([campaign.seed, index])
    base = base_scenario(campaign.base, tuple(campaign.base_set))
    config = Config(*base.task.config)
    waypoints, task = _draw_task(rng, campaign.task, campaign.duration_s, config)
    trajectory = PoseTrajectory(waypoints)
    psi = campaign.task.psi_nominal_rad
    count = int(rng.integers(campaign.objects.count[0], campaign.objects.count[1] + 1))
    obstacles, drawn = [], []
    for i in range(count):
        obstacle, parameters = _draw_obstacle(rng, campaign, f"obstacle_{i}", trajectory, psi, config)
        obstacles.append(obstacle)
        drawn.append(parameters)
    static = list(base.static)
    table = None
    if rng.random() < campaign.objects.table_probability:
        table = _draw_table(rng, campaign.objects, trajectory, psi, config, campaign.duration_s)
        if table is not None:
            static.append(table)
    camera_azimuth = _uniform_in_ranges(rng, campaign.camera.azimuth_deg)
    if campaign.camera.relative_to_approach:
        camera_azimuth += drawn[0]["azimuth_deg"]
    camera = _camera_at(campaign.camera, camera_azimuth, _uniform(rng, campaign.camera.distance_m),
                        _uniform(rng, campaign.camera.height_m), base.camera)
    latency = _uniform(rng, campaign.camera.latency_s)
    seed = int(rng.integers(0, 2**31 - 1))
    fault, faults = None, base.faults
    if rng.random() < campaign.faults.probability:
        fault = str(rng.choice(campaign.faults.kinds))
        faults = _faults_of(fault, rng, base, campaign.duration_s)
    scenario = dataclasses.replace(
        base, name=f"{campaign.name or 'campaign'}_{index}", description=f"trial {index} of campaign {campaign.name}",
        duration_s=campaign.duration_s, seed=seed, avoidance=True, obstacles=obstacles, static=static, camera=camera,
        rates=dataclasses.replace(base.rates, camera_latency_s=latency),
        task=dataclasses.replace(base.task, waypoints=waypoints, psi_nominal_rad=psi), faults=faults)
    scenario.validate(f"campaign '{campaign.name}', trial {index}")
    parameters = {
        "index": index, "task": task, "objects": drawn,
        "table": None if table is None else {"top_z_m": table.position_m[2] + table.size_m[2] / 2},
        "camera": {"position_m": camera.position_m, "azimuth_deg": camera_azimuth}, "camera_latency_s": latency,
        "seed": seed, "fault": fault,
    }
    return Trial(index, scenario, parameters)


def _uniform(rng, bounds) -> float:
    return float(rng.uniform(bounds[0], bounds[1])) if bounds[1] > bounds[0] else float(bounds[0])


def _uniform_in_ranges(rng, ranges) -> float:
    """A value uniform over the union of ranges (each [low, high]); a zero-width range is a point."""
    widths = np.array([high - low for low, high in ranges], dtype=float)
    weights = widths / widths.sum() if widths.sum() > 0 else np.full(len(ranges), 1.0 / len(ranges))
    low, high = ranges[int(rng.choice(len(ranges), p=weights))]
    return _uniform(rng, (low, high))


def _flange_pose(position, yaw_rad: float, tilt_rad: float) -> Waypoint:
    return Waypoint(0.0, [float(v) for v in position], [tilt_rad, math.pi, yaw_rad])


def _draw_task(rng, draw: TaskDraw, duration_s: float, config: Config) -> tuple[list[Waypoint], dict]:
    """The flange's waypoints (held, or a line from 0.5 s to duration - 0.5 s) and what was drawn;
    redrawn until every pose along it is reachable at the nominal arm angle."""
    for _ in range(DRAW_ATTEMPTS):
        start = rng.uniform(draw.position_low_m, draw.position_high_m)
        yaw, tilt = math.radians(_uniform(rng, draw.yaw_deg)), math.radians(_uniform(rng, draw.tilt_deg))
        first = _flange_pose(start, yaw, tilt)
        if rng.random() < draw.line_probability and duration_s > 1.0:
            heading = rng.uniform(-math.pi, math.pi)
            end = start + _uniform(rng, draw.line_length_m) * np.array([math.cos(heading), math.sin(heading), 0.0])
            last = _flange_pose(end, yaw, tilt)
            waypoints = [dataclasses.replace(first, time_s=0.5), dataclasses.replace(last, time_s=duration_s - 0.5)]
            task = {"kind": "line", "start_m": first.position_m, "end_m": last.position_m}
        else:
            waypoints = [first]
            task = {"kind": "held", "start_m": first.position_m}
        task["rpy_rad"] = first.rpy_rad
        trajectory = PoseTrajectory(waypoints)
        if all(solve_ik(PA10, trajectory.pose(t), draw.psi_nominal_rad, config) is not None
               for t in np.linspace(0.0, duration_s, 21)):
            return waypoints, task
    raise ScenarioError(f"no reachable task drawn in {DRAW_ATTEMPTS} attempts: "
                        "widen task.position_low_m/position_high_m or change task.psi_nominal_rad")


def _blind_links(trajectory: PoseTrajectory, t: float, psi: float, config: Config) -> np.ndarray:
    """The link frames (8, 4, 4) of the blind arm (at ψ nominal) at time t."""
    return link_poses(PA10, solve_ik(PA10, trajectory.pose(t), psi, config))


def _aim_point(rng, link: str, X: np.ndarray, flange: np.ndarray) -> np.ndarray:
    """A point of `link` on the arm posed as X (link frames), flange (3,) its flange position."""
    shoulder, elbow, wrist = X[_SHOULDER, :3, 3], X[_ELBOW, :3, 3], X[_WRIST, :3, 3]
    u = rng.uniform(0.2, 0.8)
    return {"upper_arm": lambda: shoulder + u * (elbow - shoulder), "elbow": lambda: elbow,
            "forearm": lambda: elbow + u * (wrist - elbow), "wrist": lambda: wrist,
            "hand": lambda: wrist + u * (flange - wrist)}[link]()


def _support(shape: str, radius: float, length: float, size, direction) -> float:
    """How far the object's surface reaches from its centre along the unit direction."""
    if shape == "sphere":
        return radius
    if shape == "capsule":
        return radius + 0.5 * length * abs(direction[2])
    return 0.5 * float(np.dot(np.abs(direction), size))


def _draw_obstacle(rng, campaign: Campaign, name: str, trajectory: PoseTrajectory, psi: float,
                   config: Config) -> tuple[Obstacle, dict]:
    """One moving object aimed at a point of a link of the blind arm, and what was drawn."""
    approach, objects = campaign.approach, campaign.objects
    link = str(rng.choice(approach.links))
    shape = str(rng.choice(objects.shapes))
    radius, length = _uniform(rng, objects.radius_m), _uniform(rng, objects.length_m)
    size = [_uniform(rng, objects.box_side_m) for _ in range(3)]
    speed, arrive = _uniform(rng, approach.speed_m_s), _uniform(rng, approach.arrive_s)
    hold, gap = _uniform(rng, approach.hold_s), _uniform(rng, approach.gap_m)
    travel = _uniform(rng, approach.start_distance_m)
    room = speed * (arrive - EARLIEST_MOVE_S)
    if room < travel:
        travel = max(room, min(travel, approach.min_travel_m))
        arrive = EARLIEST_MOVE_S + travel / speed
    X = _blind_links(trajectory, arrive, psi, config)
    target = _aim_point(rng, link, X, trajectory.pose(arrive)[:3, 3])
    arm_at_start = capsules_in_world(PA10, solve_ik(PA10, trajectory.pose(0.0), psi, config))
    lowest = np.array([0.0, 0.0, -1.0])

    def bottom(centre) -> float:
        """The height of the object's lowest point with its centre at `centre`."""
        return centre[2] - _support(shape, radius, length, size, lowest)

    for _ in range(DRAW_ATTEMPTS):
        azimuth = _uniform_in_ranges(rng, approach.azimuth_deg)
        sin_low, sin_high = (math.sin(math.radians(e)) for e in approach.elevation_deg)
        elevation = math.degrees(math.asin(_uniform(rng, (sin_low, sin_high))))
        a, e = math.radians(azimuth), math.radians(elevation)
        direction = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
        end = target + direction * (_support(shape, radius, length, size, -direction) + gap)
        start = end + direction * travel
        starts_clear = start_clearance(start, shape, radius, length, size, arm_at_start) >= START_CLEARANCE_M
        if min(bottom(end), bottom(start)) >= FLOOR_MARGIN_M and starts_clear:
            break
    else:
        raise ScenarioError(f"no direction above the floor and clear of the arm at the start drawn in "
                            f"{DRAW_ATTEMPTS} attempts for {link}: widen approach.elevation_deg or azimuth_deg")
    move = arrive - travel / speed
    path = [(0.0, start), (move, start), (arrive, end)]
    path += [(arrive + hold, end)] if hold > 0 else []
    path += [(arrive + hold + travel / speed, start)]
    if move <= 0.0:
        path = path[1:]
    obstacle = Obstacle(name=name, shape=shape, radius_m=radius, length_m=length, size_m=size,
                        waypoints=[PointWaypoint(float(t), [float(v) for v in p]) for t, p in path])
    parameters = {"name": name, "link": link, "shape": shape, "size_m": _size_of(shape, radius, length, size),
                  "azimuth_deg": azimuth, "elevation_deg": elevation, "speed_m_s": speed, "arrive_s": arrive,
                  "hold_s": hold, "gap_m": gap, "travel_m": travel, "target_m": target.tolist()}
    return obstacle, parameters


def _size_of(shape: str, radius: float, length: float, size) -> dict:
    return {"sphere": {"radius_m": radius}, "capsule": {"radius_m": radius, "length_m": length},
            "box": {"size_m": size}}[shape]


def _draw_table(rng, objects: Objects, trajectory: PoseTrajectory, psi: float, config: Config,
                duration_s: float) -> StaticObject | None:
    """A table (1.2 m × 0.8 m, 4 cm thick) in front of the arm, its top table_gap_m below the
    lowest point of the blind arm's links from the upper arm to the flange over the task; None
    where that top lies below table_min_top_m (the gap is drawn either way, so that the draws
    after it stay the same)."""
    lowest = min(float(np.min(np.concatenate([p_a[3:, 2] - radii[3:], p_b[3:, 2] - radii[3:]])))
                 for p_a, p_b, radii in (capsules_in_world(PA10, solve_ik(PA10, trajectory.pose(t), psi, config))
                                         for t in np.linspace(0.0, duration_s, 21)))
    top = lowest - _uniform(rng, objects.table_gap_m)
    if top < objects.table_min_top_m:
        return None
    thickness = 0.04
    return StaticObject(name="table", position_m=[0.75, 0.0, top - thickness / 2], size_m=[0.8, 1.2, thickness])


def _camera_at(draw: CameraDraw, azimuth_deg: float, distance: float, height: float, camera):
    """The base scenario's camera placed on the circle about draw.look_at_m."""
    a = math.radians(azimuth_deg)
    look_at = [float(v) for v in draw.look_at_m]
    position = [look_at[0] + distance * math.cos(a), look_at[1] + distance * math.sin(a), height]
    return dataclasses.replace(camera, position_m=position, look_at_m=look_at)


def _faults_of(kind: str, rng, base: Scenario, duration_s: float):
    """The scenario.Faults of one fault kind (FAULT_KINDS) with drawn strength: 10-50 % of the
    frames dropped, or late by 20-90 % of a camera period (later still, the next frame would
    overtake it: a drop), a stale window of 3-25 periods, or 5-30 % of the frames corrupted."""
    period = base.rates.camera_period_s
    faults = dataclasses.replace(base.faults)
    if kind == "dropped":
        faults.drop_probability = _uniform(rng, (0.1, 0.5))
    elif kind == "late":
        faults.late_probability, faults.late_by_s = _uniform(rng, (0.1, 0.5)), period * _uniform(rng, (0.2, 0.9))
    elif kind == "stale":
        faults.stale_start_s = _uniform(rng, (0.5, max(0.5, duration_s - 1.0)))
        faults.stale_duration_s = period * int(rng.integers(3, 26))
    else:
        faults.corrupt_probability, faults.corruption = _uniform(rng, (0.05, 0.3)), kind[len("corrupt_"):]
    return faults
