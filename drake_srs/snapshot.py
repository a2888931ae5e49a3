"""One camera frame of a scenario run, stage by stage: the paper's Fig. 5 for this system
(`drake-srs snapshot --scenario NAME --time T`).

capture(scenario, time_s) simulates the scenario up to the camera tick nearest time_s
(frame_time) to get the arm's joints q at that tick, then takes that frame in the camera
module's own scene (camera_scene.build_camera_scene: a frame is a function of (t, q) alone,
so it is the frame the run's camera module took) and reads every stage's output by its
system's name: the ToF camera's depth image and points, the jump-edge filter's and the self
filter's keep masks, the cube-world builder's cubes (after the self filter), and the
obstacle extractor's report, the obstacle_W the robot module receives T_c + latency later.
The cube-world with the arm (before the self filter) is built here from the jump-edge
filter's mask with the builder's parameters.

snapshot_figure draws a Snapshot as one matplotlib Figure (Agg canvas, no pyplot):
  (a) the ToF frame coloured by z-depth (colour bar in m, invalid pixels grey);
  (b) the cube-world with the arm and (c) without it, in W, seen from the camera's side, the
      arm's collision capsules drawn, the cubes coloured by z-depth as in (a);
  (d) the frame with the arm's pixels (the self filter's mask) and the jump-edge filter's
      dropped pixels marked;
and in every panel the obstacle report (its balls, the nearest point) and the true centre of
each moving object (projected on the images). snapshot writes it to a file (write_figure:
whole or not at all). The run also says what the robot module was shown once the frame
became visible (Snapshot.received_W), which checks that the frame drawn is the run's own.

The 3D panels show the cubes whose centre lies in view_box (the arm and the objects' paths,
VIEW_MARGIN_M around them); their titles count the cubes beyond it (the room's walls).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from drake_srs.kinematics import PA10, capsules_in_world
from drake_srs.perception import CameraIntrinsics, CubeWorld, build_cube_world, inverse_pose, transform_points
from drake_srs.perception.scenes import look_at
from drake_srs.scenario import Scenario
from drake_srs.signals import OBSTACLE_REPORT

TITLES = {
    "depth": "(a) ToF frame: z-depth",
    "with_arm": "(b) cube-world with the arm (before the self filter)",
    "without_arm": "(c) cube-world without the arm (after the self filter)",
    "mask": "(d) the arm's pixels (self filter mask)",
}
"""The panels' titles, in the figure's reading order (a) (d) / (b) (c) aside."""

DEPTH_CMAP = "turbo_r"
"""Near red, far blue, as the paper's Fig. 5 colours by distance."""
INVALID_COLOUR = "0.6"
ARM_COLOUR, JUMP_EDGE_COLOUR = "red", "royalblue"
CAPSULE_COLOUR = "0.15"
REPORT_COLOUR, TRUE_COLOUR = "magenta", "lime"
ARM_PIXELS_LABEL, JUMP_EDGE_LABEL = "arm (self filter)", "dropped (jump edge / sparse / amplitude)"
TRUE_LABEL, NEAREST_LABEL, BALLS_LABEL = "true obstacle centre", "reported nearest point", "reported balls"
CENTROID_LABEL = "reported tracked centroids"
VIEW_MARGIN_M = 0.2
"""The 3D panels show this much around the arm and the objects' paths."""
SIMULATION_MARGIN_S = 1e-3
"""The shortest simulation: a frame at t = 0 still needs a run that starts (and samples q at 0)."""


@dataclass(frozen=True, eq=False)
class Snapshot:
    """One camera frame, stage by stage. time_s: asked for; frame_time_s: the camera tick nearest
    it. q (7,) rad: the arm's joints at the tick (the run's, interpolated between monitor
    samples). X_WC (4, 4), intrinsics: the camera. depth_m (H, W): the measured z-depth, NaN
    where invalid. jump_edge_keep, self_filter_keep (H, W) bool: the stages' keep masks (the
    self filter's includes the jump-edge filter's). cubes_with_arm, cubes_without_arm:
    CubeWorlds in C of the points kept by the jump-edge filter and by the self filter.
    report: obstacle_W of this frame (signals.OBSTACLE_REPORT). objects_W: name -> the true
    centre (3,) of each moving object at the tick; object_radii: name -> its radius (m; a
    box's half diagonal). capsules: the arm's (p_a, p_b, radii) in W at q. true_clearance_m:
    the run's least clearance of the arm's links to any object at the tick (the monitor's
    ground truth; NaN when q was given, not simulated). received_W, received_at_s: the nearest
    obstacle point the robot module of the run was shown once this frame became visible (NaN
    for an empty report), and when (the first monitor sample after tick + T_c + latency);
    None, NaN without avoidance or when q was given."""

    scenario: Scenario
    time_s: float
    frame_time_s: float
    q: np.ndarray
    X_WC: np.ndarray
    intrinsics: CameraIntrinsics
    depth_m: np.ndarray
    jump_edge_keep: np.ndarray
    self_filter_keep: np.ndarray
    cubes_with_arm: CubeWorld
    cubes_without_arm: CubeWorld
    report: np.ndarray
    objects_W: dict
    object_radii: dict
    capsules: tuple
    true_clearance_m: float = math.nan
    received_W: np.ndarray | None = None
    received_at_s: float = math.nan

    @property
    def arm_pixels(self) -> np.ndarray:
        """(H, W) bool: the pixels the self filter removed (kept by the jump-edge filter, on the arm)."""
        return self.jump_edge_keep & ~self.self_filter_keep

    @property
    def dropped_pixels(self) -> np.ndarray:
        """(H, W) bool: valid pixels the jump-edge filter removed."""
        return np.isfinite(self.depth_m) & ~self.jump_edge_keep

    def report_points(self):
        """The report's points: p_W (k, 3), radius (k,), distance (k,), tracked obstacle (k,) int (-1: none), nearest first."""
        return OBSTACLE_REPORT.points(self.report)

    def project(self, p_W) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (u, v) (..., 2) of points p_W (..., 3) and their z-depth (...) in C
        (u right, v down, Drake's pixel-centre convention: pixel (0, 0)'s centre is at 0, 0)."""
        p_C = transform_points(inverse_pose(self.X_WC), np.asarray(p_W, dtype=float))
        z = p_C[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.intrinsics.fx * p_C[..., 0] / z + self.intrinsics.cx
            v = self.intrinsics.fy * p_C[..., 1] / z + self.intrinsics.cy
        return np.stack([u, v], axis=-1), z

    def in_image(self, p_W) -> np.ndarray:
        """Whether each point p_W (..., 3) lies in front of the camera and inside the image."""
        uv, z = self.project(p_W)
        height, width = self.intrinsics.shape
        return ((z > 0) & (uv[..., 0] >= -0.5) & (uv[..., 0] <= width - 0.5)
                & (uv[..., 1] >= -0.5) & (uv[..., 1] <= height - 0.5))


def frame_time(scenario: Scenario, time_s: float) -> float:
    """The camera tick (rates.camera_offset_s + k rates.camera_period_s, k >= 0) nearest time_s,
    not beyond the run's end; ValueError naming time_s when it is not a time of the run
    (0 <= time_s <= duration_s)."""
    duration = float(scenario.duration_s)
    if not (isinstance(time_s, (int, float, np.floating, np.integer)) and math.isfinite(time_s)
            and 0.0 <= time_s <= duration):
        raise ValueError(f"time_s must be a time of the run of scenario {scenario.name or '(unnamed)'!r}, "
                         f"0 <= time_s <= duration_s = {duration:g} s; got {time_s!r}")
    period, offset = float(scenario.rates.camera_period_s), float(scenario.rates.camera_offset_s)
    k = max(0, round((time_s - offset) / period))
    tick = offset + k * period
    if tick > duration and k > 0:
        tick -= period
    return float(tick)


class _RunAtFrame(NamedTuple):
    q: np.ndarray
    true_clearance_m: float
    received_W: np.ndarray | None
    received_at_s: float


def _run_to_frame(scenario: Scenario, tick: float) -> _RunAtFrame:
    """The scenario's run up to the frame of time `tick` (a blind scenario's without a camera:
    the same joints, no frames): the arm's joints q (7,) at the tick and the least clearance of
    its links to the objects (the monitor's ground truth), interpolated between the monitor's
    samples; and, with avoidance, the nearest obstacle point the robot module was shown at
    the first monitor sample after the frame became visible (tick + T_c + latency: the camera
    module computes a frame during the next cycle) and that sample's time (None, NaN when the
    run shows no sample before the next frame; the point NaN when the report was empty)."""
    from drake_srs.ground_truth import columns
    from drake_srs.simulation import run

    rates = scenario.rates
    shown_at = tick + rates.camera_period_s + rates.camera_latency_s
    sample_at = shown_at + 1.5 * rates.monitor_period_s if scenario.avoidance else tick  # past the sample after
    short = dataclasses.replace(scenario, duration_s=max(sample_at, SIMULATION_MARGIN_S))
    done = run(short, camera="in_process" if scenario.avoidance else "off")
    names = columns(scenario.object_names())
    rows = [names.index(f"q_{joint}_rad") for joint in PA10.joint_names]
    q = np.array([np.interp(tick, done.times, done.data[row]) for row in rows])
    clearance = float(np.interp(tick, done.times, done.data[names.index("min_clearance_m")]))
    received, received_at = None, math.nan
    if scenario.avoidance:
        after = np.flatnonzero((done.times > shown_at + 1e-9) & (done.times < shown_at + rates.camera_period_s - 1e-9))
        if len(after):
            k = after[0]
            received_at = float(done.times[k])
            received = np.array([done.data[names.index(f"seen_{axis}_m"), k] for axis in "xyz"])
    return _RunAtFrame(q, clearance, received, received_at)


def _stage(diagram, context, name: str, port: str):
    """The output `port` of the system named `name` of the diagram, evaluated in its context."""
    systems = {system.get_name(): system for system in diagram.GetSystems()}
    system = systems[name]
    return system.GetOutputPort(port).Eval(system.GetMyContextFromRoot(context))


def capture(scenario: Scenario | str, time_s: float, q=None) -> Snapshot:
    """The camera frame nearest time_s of the scenario's run (a Scenario, or a name or FILE:NAME
    for scenario.load_scenario), stage by stage. q (7,): the joints at the tick, if known
    (None: simulated)."""
    from drake_srs.camera_scene import build_camera_scene
    from drake_srs.scenario import load_scenario

    if isinstance(scenario, str):
        scenario = load_scenario(scenario)
    tick = frame_time(scenario, time_s)
    ran = _RunAtFrame(q, math.nan, None, math.nan) if q is not None else _run_to_frame(scenario, tick)
    q = np.asarray(ran.q, dtype=float).reshape(7)
    scene = build_camera_scene(scenario)
    diagram = scene.diagram
    context = diagram.CreateDefaultContext()
    context.SetTime(tick)
    systems = {system.get_name(): system for system in diagram.GetSystems()}
    plant = systems["plant"]
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), q)
    params = scenario.perception_params()
    points_C = np.asarray(_stage(diagram, context, "tof_camera", "points_C"))
    depth = np.array(_stage(diagram, context, "tof_camera", "depth_image").data[:, :, 0], dtype=float)
    depth[~np.isfinite(depth) | (depth <= 0)] = np.nan
    jump_keep = np.array(_stage(diagram, context, "jump_edge_filter", "keep_mask"), dtype=bool)
    self_keep = np.array(_stage(diagram, context, "self_filter", "keep_mask"), dtype=bool)
    cubes = _stage(diagram, context, "cube_world_builder", "cubes")
    report = np.array(_stage(diagram, context, "obstacle_extractor", "obstacle_W"), dtype=float)
    objects, radii = {}, {}
    for name, obstacle in zip(scenario.object_names(), scenario.obstacles):
        motion = systems[f"obstacle_motion_{name}"]
        objects[name] = np.array(motion.GetOutputPort("p_WO").Eval(motion.GetMyContextFromRoot(context)))
        radii[name] = (float(np.linalg.norm(obstacle.size_m)) / 2 if obstacle.shape == "box"
                       else float(obstacle.radius_m))
    return Snapshot(
        scenario=scenario, time_s=float(time_s), frame_time_s=tick, q=q,
        X_WC=look_at(scenario.camera.position_m, scenario.camera.look_at_m), intrinsics=params.intrinsics,
        depth_m=depth, jump_edge_keep=jump_keep, self_filter_keep=self_keep,
        cubes_with_arm=build_cube_world(points_C, jump_keep, params.cube_world), cubes_without_arm=cubes,
        report=report, objects_W=objects, object_radii=radii, capsules=capsules_in_world(PA10, q),
        true_clearance_m=ran.true_clearance_m, received_W=ran.received_W, received_at_s=ran.received_at_s)


# --- the figure ---------------------------------------------------------------------------------

_CUBE_FACES = np.array([[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]])
_CUBE_CORNERS = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)


def view_box(snap: Snapshot) -> np.ndarray:
    """(2, 3): the lower and upper corner in W of what the 3D panels show: the arm's capsules
    at the frame and every moving object along its whole path (its waypoints, so the box is
    the same at every frame of an arm at rest), VIEW_MARGIN_M around them, down to just below
    the floor."""
    p_a, p_b, radii = snap.capsules
    ends = np.concatenate([p_a, p_b])
    reach = np.concatenate([radii, radii])
    low, high = (ends - reach[:, None]).min(axis=0), (ends + reach[:, None]).max(axis=0)
    for name, obstacle in zip(snap.scenario.object_names(), snap.scenario.obstacles):
        path = np.array([w.position_m for w in obstacle.waypoints], dtype=float).reshape(-1, 3)
        r = snap.object_radii[name]
        low, high = np.minimum(low, path.min(axis=0) - r), np.maximum(high, path.max(axis=0) + r)
    low, high = low - VIEW_MARGIN_M, high + VIEW_MARGIN_M
    low[2] = -0.05
    return np.stack([low, high])


def _cube_polygons(snap: Snapshot, cubes: CubeWorld, box: np.ndarray):
    """The faces (F, 4, 3) in W of the cubes whose centre lies in box, and each face's cube's
    z-depth (F,) in C; and how many cubes lay outside."""
    if len(cubes) == 0:
        return np.zeros((0, 4, 3)), np.zeros(0), 0
    centres_W = transform_points(snap.X_WC, cubes.centres)
    inside = np.all((centres_W >= box[0]) & (centres_W <= box[1]), axis=1)
    corners_C = (cubes.indices[inside, None, :] + _CUBE_CORNERS[None]) * cubes.cube_size  # (M, 8, 3)
    corners_W = transform_points(snap.X_WC, corners_C.reshape(-1, 3)).reshape(corners_C.shape)
    faces = corners_W[:, _CUBE_FACES]  # (M, 6, 4, 3)
    depth = np.repeat(cubes.centres[inside, 2], 6)
    return faces.reshape(-1, 4, 3), depth, int((~inside).sum())


def _sphere(centre, radius, n: int = 12):
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n), np.linspace(0, np.pi, n // 2 + 1))
    return (centre[0] + radius * np.cos(u) * np.sin(v), centre[1] + radius * np.sin(u) * np.sin(v),
            centre[2] + radius * np.cos(v))


def _tube(p_a, p_b, radius, n: int = 12):
    axis = p_b - p_a
    length = np.linalg.norm(axis)
    if length < 1e-9:
        return None
    axis = axis / length
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    angle, s = np.meshgrid(np.linspace(0, 2 * np.pi, n), [0.0, length])
    ring = radius * (np.cos(angle)[..., None] * e1 + np.sin(angle)[..., None] * e2)
    points = p_a + s[..., None] * axis + ring
    return points[..., 0], points[..., 1], points[..., 2]


def _draw_capsules(axis, capsules):
    p_a, p_b, radii = capsules
    for a, b, r in zip(p_a, p_b, radii):
        tube = _tube(a, b, r)
        if tube is not None:
            axis.plot_wireframe(*tube, color=CAPSULE_COLOUR, lw=0.5, alpha=0.6, zorder=2)
        for end in (a, b):
            axis.plot_wireframe(*_sphere(end, r, 10), color=CAPSULE_COLOUR, lw=0.3, alpha=0.35, zorder=2)
        axis.plot(*np.stack([a, b]).T, color=CAPSULE_COLOUR, lw=2.5, zorder=3)
    axis.plot([], [], color=CAPSULE_COLOUR, lw=2.5, label="arm capsules")


def _draw_obstacles_3d(axis, snap: Snapshot):
    p_W, radius, _, _ = snap.report_points()
    for centre, r in zip(p_W, radius):
        if r > 0:
            axis.plot_wireframe(*_sphere(centre, r), color=REPORT_COLOUR, lw=0.5, alpha=0.7, zorder=4)
    if len(p_W) > 1:
        axis.scatter(*p_W[1:].T, color=REPORT_COLOUR, s=12, depthshade=False, label=BALLS_LABEL, zorder=5)
    if len(p_W):
        axis.scatter(*p_W[0], color=REPORT_COLOUR, edgecolor="black", marker="X", s=120, depthshade=False,
                     label=NEAREST_LABEL, zorder=10)
    centroids = OBSTACLE_REPORT.centroids(snap.report)
    centroids = centroids[np.isfinite(centroids).all(axis=1)]
    if len(centroids):
        axis.scatter(*centroids.T, color=REPORT_COLOUR, edgecolor="black", marker="P", s=90, depthshade=False,
                     label=CENTROID_LABEL, zorder=10)
    for name, centre in snap.objects_W.items():
        axis.plot_wireframe(*_sphere(centre, snap.object_radii[name]), color="green", lw=0.4, alpha=0.5, zorder=4)
    if snap.objects_W:
        centres = np.array(list(snap.objects_W.values()))
        axis.scatter(*centres.T, color=TRUE_COLOUR, edgecolor="black", marker="*", s=220, depthshade=False,
                     label=TRUE_LABEL, zorder=11)


def _draw_cube_panel(axis, snap: Snapshot, cubes: CubeWorld, title: str, norm, cmap, box):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    faces, depth, outside = _cube_polygons(snap, cubes, box)
    if len(faces):
        colours = cmap(norm(depth))
        colours[:, 3] = 0.55
        axis.add_collection3d(Poly3DCollection(faces, facecolors=colours, edgecolors=(0, 0, 0, 0.25), linewidths=0.2))
    _draw_capsules(axis, snap.capsules)
    _draw_obstacles_3d(axis, snap)
    axis.set_xlim(box[0, 0], box[1, 0])
    axis.set_ylim(box[0, 1], box[1, 1])
    axis.set_zlim(box[0, 2], box[1, 2])
    axis.set_box_aspect(tuple(box[1] - box[0]))
    axis.set_xlabel("x_W (m)")
    axis.set_ylabel("y_W (m)")
    axis.set_zlabel("z_W (m)")
    p_WC = snap.X_WC[:3, 3]
    centre = box.mean(axis=0)
    offset = p_WC - centre
    axis.view_init(elev=math.degrees(math.atan2(offset[2], math.hypot(offset[0], offset[1]))),
                   azim=math.degrees(math.atan2(offset[1], offset[0])))
    shown = len(cubes) - outside
    axis.set_title(f"{title}\n{shown} cubes of {cubes.cube_size * 100:g} cm shown"
                   + (f" ({outside} beyond the view)" if outside else ""), fontsize=10)


def _draw_image_marks(axis, snap: Snapshot):
    """The report (balls as circles of their projected radius, the nearest point) and the true
    centres, projected on an image panel."""
    from matplotlib.patches import Circle

    p_W, radius, _, _ = snap.report_points()
    if len(p_W):
        uv, z = snap.project(p_W)
        for (u, v), r, depth in zip(uv, radius, z):
            if depth > 0 and r > 0:
                axis.add_patch(Circle((u, v), snap.intrinsics.fx * r / depth, fill=False, color=REPORT_COLOUR, lw=0.8))
        axis.plot(*uv[0], "X", color=REPORT_COLOUR, mec="black", ms=10, label=NEAREST_LABEL)
    if snap.objects_W:
        uv, _ = snap.project(np.array(list(snap.objects_W.values())))
        axis.plot(uv[:, 0], uv[:, 1], "*", color=TRUE_COLOUR, mec="black", ms=14, ls="none", label=TRUE_LABEL)
    height, width = snap.intrinsics.shape
    axis.set_xlim(-0.5, width - 0.5)
    axis.set_ylim(height - 0.5, -0.5)


def snapshot_figure(scenario: Scenario | str | Snapshot, time_s: float | None = None):
    """The figure (matplotlib Figure on an Agg canvas) of the camera frame nearest time_s of the
    scenario's run (capture), or of a Snapshot already taken (time_s then unused): the panels
    of TITLES, each titled so."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import ListedColormap, Normalize, to_rgb
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    snap = scenario if isinstance(scenario, Snapshot) else capture(scenario, time_s)
    cmap = matplotlib.colormaps[DEPTH_CMAP].with_extremes(bad=INVALID_COLOUR)
    finite = snap.depth_m[np.isfinite(snap.depth_m)]
    norm = Normalize(*(np.percentile(finite, [0.5, 99.5]) if len(finite) else (0.0, 1.0)))

    figure = Figure(figsize=(15, 11.5), layout="constrained")
    FigureCanvasAgg(figure)
    grid = figure.add_gridspec(2, 2, height_ratios=(1, 1.25))
    depth_axis, mask_axis = figure.add_subplot(grid[0, 0]), figure.add_subplot(grid[0, 1])
    # computed_zorder off: the arm and the marks are drawn over the cubes, not sorted among them
    with_axis = figure.add_subplot(grid[1, 0], projection="3d", computed_zorder=False)
    without_axis = figure.add_subplot(grid[1, 1], projection="3d", computed_zorder=False)

    image = depth_axis.imshow(np.ma.masked_invalid(snap.depth_m), cmap=cmap, norm=norm, interpolation="nearest")
    colour_bar = figure.colorbar(image, ax=depth_axis, shrink=0.9)
    colour_bar.set_label("z-depth (m)")
    _draw_image_marks(depth_axis, snap)
    invalid = int((~np.isfinite(snap.depth_m)).sum())
    depth_axis.set_title(f"{TITLES['depth']} (m); {invalid} invalid pixels grey", fontsize=10)
    depth_axis.set_xlabel("u (px)")
    depth_axis.set_ylabel("v (px)")

    mask_axis.imshow(np.ma.masked_invalid(snap.depth_m), cmap="gray_r", norm=norm, interpolation="nearest", alpha=0.6)
    overlay = np.zeros(snap.depth_m.shape, dtype=int)
    overlay[snap.dropped_pixels] = 1
    overlay[snap.arm_pixels] = 2
    colours = ListedColormap([(*to_rgb(JUMP_EDGE_COLOUR), 0.3), (*to_rgb(ARM_COLOUR), 0.8)])
    mask_axis.imshow(np.ma.masked_equal(overlay, 0), cmap=colours, vmin=0.5, vmax=2.5, interpolation="nearest")
    _draw_image_marks(mask_axis, snap)
    arm, dropped = int(snap.arm_pixels.sum()), int(snap.dropped_pixels.sum())
    mask_axis.set_title(f"{TITLES['mask']}: {arm} arm pixels, {dropped} dropped by the jump-edge filter",
                        fontsize=10)
    mask_axis.set_xlabel("u (px)")
    handles = [Patch(color=ARM_COLOUR, alpha=0.8, label=ARM_PIXELS_LABEL),
               Patch(color=JUMP_EDGE_COLOUR, alpha=0.3, label=JUMP_EDGE_LABEL),
               Line2D([], [], color=REPORT_COLOUR, marker="X", mec="black", ls="none", ms=9, label=NEAREST_LABEL),
               Line2D([], [], color=REPORT_COLOUR, marker="o", mfc="none", ls="none", ms=9, label=BALLS_LABEL),
               Line2D([], [], color=TRUE_COLOUR, marker="*", mec="black", ls="none", ms=12, label=TRUE_LABEL)]
    mask_axis.legend(handles=handles, loc="lower left", fontsize=7, framealpha=0.8)

    box = view_box(snap)
    _draw_cube_panel(with_axis, snap, snap.cubes_with_arm, TITLES["with_arm"], norm, cmap, box)
    _draw_cube_panel(without_axis, snap, snap.cubes_without_arm, TITLES["without_arm"], norm, cmap, box)
    without_axis.legend(loc="upper right", fontsize=7, framealpha=0.8)

    figure.suptitle(_summary(snap), fontsize=11)
    return figure


def _point(p) -> str:
    return "(" + ", ".join(f"{c:+.3f}" for c in p) + ") m"


def _summary(snap: Snapshot) -> str:
    """The figure's title: the frame, what the camera module reported and what the robot module
    was shown, the truth."""
    scenario, rates = snap.scenario, snap.scenario.rates
    p_W, _, distance, _ = snap.report_points()
    measured = ("clearance to the nearest link or the elbow's circle"
                if scenario.perception_params().conservative is not None else "distance from the elbow")
    if not np.isfinite(snap.report[OBSTACLE_REPORT.fields.index("frame_time")]):
        seen = "the frame was rejected as bad: no report"
    elif len(p_W) == 0:
        seen = "no obstacle reported"
    else:
        seen = (f"{len(p_W)} obstacle point{'s' if len(p_W) > 1 else ''} reported, nearest {_point(p_W[0])}, "
                f"its {measured} {distance[0] * 100:+.1f} cm")
    if not scenario.avoidance:
        shown = "avoidance off: the robot module is shown nothing"
    elif snap.received_W is None:
        shown = f"the robot module is shown it {(rates.camera_period_s + rates.camera_latency_s) * 1000:g} ms later"
    elif not np.isfinite(snap.received_W).all():
        shown = f"the robot module was shown no obstacle at t = {snap.received_at_s:.3f} s"
    else:
        shown = f"the robot module was shown nearest {_point(snap.received_W)} at t = {snap.received_at_s:.3f} s"
    truths = "; ".join(f"{name} at {_point(p)}" for name, p in snap.objects_W.items())
    return (f"{scenario.name or 'scenario'}: camera frame at t = {snap.frame_time_s:.3f} s (asked {snap.time_s:g} s; "
            f"T_c = {rates.camera_period_s * 1000:g} ms, {scenario.controller.law} law)\n{seen}\n{shown}\n"
            f"true: {truths or 'no moving object'}"
            + ("" if math.isnan(snap.true_clearance_m) else
               f"; the arm's least clearance to any object {snap.true_clearance_m * 100:+.1f} cm"))


def snapshot(scenario: Scenario | str, time_s: float, out_path: str | Path) -> Path:
    """Writes snapshot_figure(scenario, time_s) to out_path (its format by its ending, e.g. .png;
    write_figure) and returns the path. ValueError naming time_s or out_path when either is
    unusable, before simulating."""
    from drake_srs.scenario import load_scenario

    if isinstance(scenario, str):
        scenario = load_scenario(scenario)
    frame_time(scenario, time_s)  # a bad time or path fails before the work
    check_out_path(out_path)
    return write_figure(snapshot_figure(scenario, time_s), out_path)


def check_out_path(out_path: str | Path) -> Path:
    """out_path as a Path, or ValueError naming out_path: its ending is no format matplotlib
    writes, it is a folder, or its folder cannot be made (the folder is made here)."""
    out_path = Path(out_path)
    formats = _savefig_formats()
    if out_path.suffix.lower().lstrip(".") not in formats:
        raise ValueError(f"out_path {str(out_path)!r}: the ending must be one of "
                         f"{', '.join('.' + f for f in sorted(formats))} (e.g. .png)")
    if out_path.is_dir():
        raise ValueError(f"out_path {str(out_path)!r} is a folder; give a file, e.g. {out_path / 'snapshot.png'}")
    try:
        out_path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ValueError(f"out_path {str(out_path)!r}: cannot make its folder ({error.strerror or error})") from None
    return out_path


def write_figure(figure, out_path: str | Path, dpi: int = 100) -> Path:
    """Saves figure to out_path (check_out_path first) whole or not at all (plots.write_figure)."""
    from drake_srs.plots import write_figure as write_whole

    return write_whole(figure, check_out_path(out_path), dpi)


def _savefig_formats() -> set[str]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    return set(FigureCanvasAgg(Figure()).get_supported_filetypes())


def default_out_path(scenario: Scenario, time_s: float) -> Path:
    """Where `drake-srs snapshot` writes without --out: out/snapshot_<scenario>_<T>s.png (beside
    the run folders, not in one: a run folder holds only what a run writes)."""
    blind = "" if scenario.avoidance else "_no_avoidance"
    return Path("out") / f"snapshot_{scenario.name or 'scenario'}{blind}_{time_s:g}s.png"
