"""What replay.html shows beyond the scene (issue 12 item 3, a replay that shows the avoidance):

- a default camera that frames the arm and the obstacles' approach from the side
  (camera_view: it looks at the middle of the arm, the flange's waypoints and the obstacles'
  waypoints, across the main approach direction, slightly from above);
- the safety zone: a translucent capsule of radius link radius + d_st around each protected
  link (upper arm S3, elbow E1, forearm E2, wrist W1, hand W2), following the arm;
- the obstacle as the camera module reported it to the robot module (the held report the
  controller or planner reads, as the monitor recorded it): a small red sphere at the first
  (nearest) reported point and a translucent red ball around every reported point, hidden
  while nothing is seen.

The zones and the report are written into the Meshcat's recording from the monitor's record
after the run (decorate), at every monitor sample, so they move with the arm in the
animation and in a live browser; the true obstacle is the scene's own.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from pydrake.geometry import Capsule, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix

from drake_srs.kinematics import PA10, capsules_in_world
from drake_srs.kinematics.arm import LINK_NAMES
from drake_srs.signals import OBSTACLE_REPORT

ROOT = "/drake_srs"
ZONE = f"{ROOT}/safety_zone"
SEEN = f"{ROOT}/obstacle_seen"
MARKER = f"{SEEN}/nearest"
PROTECTED = ("S3", "E1", "E2", "W1", "W2")
"""The links whose safety zone is drawn (upper arm, elbow, forearm, wrist, hand)."""
ZONE_COLOUR = Rgba(1.0, 0.85, 0.2, 0.25)
MARKER_COLOUR = Rgba(0.9, 0.05, 0.05, 1.0)
BALL_COLOUR = Rgba(1.0, 0.1, 0.1, 0.3)
MARKER_RADIUS_M = 0.02
MIN_BALL_RADIUS_M = 0.01
"""A reported point with no (or a tiny) radius is drawn as a ball of this radius."""
FOV_Y_DEG = 75.0
"""Meshcat's default perspective camera's vertical field of view."""
ASPECT = 4 / 3
"""The width over the height of the view the camera is fitted to (a browser window's, at least)."""
FIT_MARGIN = 1.05
ELEVATION_RAD = np.radians(25.0)
"""How far above the horizontal the default camera looks down at the scene."""


def zone_path(link: str) -> str:
    return f"{ZONE}/{link}"


def ball_path(i: int) -> str:
    return f"{SEEN}/ball_{i}"


def _scene_points(scenario, q_initial=None) -> np.ndarray:
    points = [np.zeros(3)]  # the arm's base
    if q_initial is not None:
        p_a, p_b, _ = capsules_in_world(PA10, np.asarray(q_initial, dtype=float))
        points += [*p_a, *p_b]
    points += [np.asarray(w.position_m, dtype=float) for w in scenario.task.waypoints]
    for obstacle in scenario.obstacles:
        points += [np.asarray(w.position_m, dtype=float) for w in obstacle.waypoints]
    return np.array(points)


def approach_direction(scenario) -> np.ndarray:
    """The main horizontal direction (unit, z = 0) the obstacles move along (their waypoint
    steps' principal axis, weighted by length); without moving obstacles the flange's, and
    without either W's y (the arm seen from the side, reaching along x)."""
    for paths in ([[w.position_m for w in o.waypoints] for o in scenario.obstacles],
                  [[w.position_m for w in scenario.task.waypoints]]):
        steps = [np.diff(np.asarray(path, dtype=float).reshape(-1, 3), axis=0) for path in paths if len(path) > 1]
        steps = np.concatenate(steps)[:, :2] if steps else np.zeros((0, 2))
        steps = steps[np.linalg.norm(steps, axis=1) > 1e-6]
        if len(steps):
            direction = np.linalg.svd(steps, full_matrices=False)[2][0]
            return np.array([direction[0], direction[1], 0.0])
    return np.array([0.0, 1.0, 0.0])


def camera_view(scenario, q_initial=None) -> tuple[np.ndarray, np.ndarray]:
    """The default Meshcat camera (camera_in_world, target_in_world) of a scenario: it looks at
    the middle of the bounding box of the arm's base (the origin), the arm at q_initial (its
    capsules' ends, if given), the flange's and the obstacles' waypoints, from across the
    approach direction (perpendicular to it and to z, on the side of the scenario's ToF
    camera), ELEVATION_RAD above the horizontal, far enough back that the box, grown by the
    widest safety zone, fits the view."""
    points = _scene_points(scenario, q_initial)
    pad = max(c.radius for c in PA10.capsules) + scenario.controller.d_st  # the widest safety zone
    low, high = points.min(axis=0) - pad, points.max(axis=0) + pad
    target = (low + high) / 2
    side = np.cross([0.0, 0.0, 1.0], approach_direction(scenario))
    side /= np.linalg.norm(side)
    if np.dot(np.asarray(scenario.camera.position_m, dtype=float) - target, side) < 0:
        side = -side
    view = np.cos(ELEVATION_RAD) * side + np.array([0.0, 0.0, np.sin(ELEVATION_RAD)])  # target to camera
    up = np.array([0.0, 0.0, 1.0]) - np.sin(ELEVATION_RAD) * view
    up /= np.linalg.norm(up)
    right = np.cross(view, up)
    corners = np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1])
                        for z in (low[2], high[2])]) - target
    tan_y = np.tan(np.radians(FOV_Y_DEG) / 2)
    distance = max(0.5, FIT_MARGIN * float(np.max(np.maximum(
        corners @ view + np.abs(corners @ up) / tan_y, corners @ view + np.abs(corners @ right) / (ASPECT * tan_y)))))
    return target + distance * view, target


def _segment_pose(p_a, p_b) -> RigidTransform:
    """The pose whose z axis runs from p_a to p_b, at their midpoint (a Drake capsule's frame)."""
    axis = p_b - p_a
    length = np.linalg.norm(axis)
    if length < 1e-9:
        return RigidTransform(RotationMatrix(), (p_a + p_b) / 2)
    z = axis / length
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return RigidTransform(RotationMatrix(np.column_stack([x, np.cross(z, x), z])), (p_a + p_b) / 2)


def add_zones(meshcat, d_st: float) -> None:
    """The protected links' safety zones (capsules of radius link radius + d_st) in meshcat."""
    p_a, p_b, radii = capsules_in_world(PA10, np.zeros(7))
    for k, capsule in enumerate(PA10.capsules):
        link = LINK_NAMES[capsule.link]
        if link not in PROTECTED:
            continue
        length = float(np.linalg.norm(p_b[k] - p_a[k]))
        shape = Capsule(radii[k] + d_st, length) if length > 1e-9 else Sphere(radii[k] + d_st)
        meshcat.SetObject(zone_path(link), shape, ZONE_COLOUR)


def decorate(meshcat, scenario, times, q, reports, *, recording: bool = True) -> None:
    """Draws the safety zones and the reported obstacle in meshcat and, with recording, writes
    them into its recording at every sample: times (n,), q (n, 7) and reports (n,
    OBSTACLE_REPORT.size) are the monitor's record. Without recording only the last sample is
    drawn (a live Meshcat that records nothing)."""
    times, q, reports = np.asarray(times), np.asarray(q).reshape(-1, 7), np.asarray(reports).reshape(len(times), -1)
    add_zones(meshcat, scenario.controller.d_st)
    counts = np.nan_to_num(reports[:, OBSTACLE_REPORT.count_index]).astype(int) if len(times) else np.zeros(0, int)
    balls = int(min(max(counts.max(initial=0), 1), OBSTACLE_REPORT.max_points))
    meshcat.SetObject(MARKER, Sphere(MARKER_RADIUS_M), MARKER_COLOUR)
    for i in range(balls):
        meshcat.SetObject(f"{ball_path(i)}/ball", Sphere(1.0), BALL_COLOUR)  # scaled to the point's radius
    links = [(k, LINK_NAMES[c.link]) for k, c in enumerate(PA10.capsules) if LINK_NAMES[c.link] in PROTECTED]
    samples = range(len(times)) if recording else range(len(times) - 1, len(times))
    for n in samples:
        at = float(times[n]) if recording else None
        p_a, p_b, _ = capsules_in_world(PA10, q[n])
        for k, link in links:
            meshcat.SetTransform(zone_path(link), _segment_pose(p_a[k], p_b[k]), at)
        points, radii, _, _ = OBSTACLE_REPORT.points(reports[n]) if counts[n] > 0 else (np.zeros((0, 3)), [], [], [])
        meshcat.SetProperty(MARKER, "visible", bool(len(points)), at)
        if len(points):
            meshcat.SetTransform(MARKER, RigidTransform(points[0]), at)
        for i in range(balls):
            shown = i < len(points)
            meshcat.SetProperty(ball_path(i), "visible", shown, at)
            if shown:
                meshcat.SetTransform(ball_path(i), RigidTransform(points[i]), at)
                r = float(max(radii[i], MIN_BALL_RADIUS_M))
                meshcat.SetProperty(f"{ball_path(i)}/ball", "scale", [r, r, r], at)


def set_default_camera(meshcat, scenario, q_initial=None) -> None:
    """camera_view(scenario, q_initial) as meshcat's camera (before recording: replay.html
    opens with it)."""
    camera, target = camera_view(scenario, q_initial)
    meshcat.SetCameraPose(camera, target)


def serve_until_interrupt(meshcat, stream=None) -> int:
    """Keeps meshcat's server up (its URL printed on stream, default stderr) until Ctrl-C;
    returns 0."""
    stream = sys.stderr if stream is None else stream
    print(f"Meshcat is live at {meshcat.web_url()} (the run's recording: Animations, play); "
          "Ctrl-C to end", file=stream, flush=True)
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        print("", file=stream)
    return 0
