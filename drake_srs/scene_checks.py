"""What is wrong with a scene at its start that a run would not otherwise say: an object that
starts in contact with the arm, or a camera inside an object (it sees nothing but the object's
inside). Pure numpy over the kinematics; the objects are taken by their bounding spheres, so a
warning may come early, never late."""

from __future__ import annotations

import numpy as np

from drake_srs.kinematics import PA10, SrsArm, capsules_in_world
from drake_srs.perception.self_filter import point_capsule_clearance


def bounding_radius(shape: str, radius: float, length: float, size) -> float:
    """The radius of the smallest sphere about an object's centre that holds it: a sphere (its
    radius), a capsule (radius and length along its axis) or a box (its size)."""
    if shape == "sphere":
        return radius
    if shape == "capsule":
        return radius + 0.5 * length
    return 0.5 * float(np.linalg.norm(size))


def start_clearance(centre, shape: str, radius: float, length: float, size, capsules) -> float:
    """The clearance (m) of the object's bounding sphere at centre (3,) from the arm's
    capsules (capsules_in_world's p_a, p_b, radii); <= 0: it may touch the arm."""
    return float(np.min(point_capsule_clearance(centre, *capsules))) - bounding_radius(shape, radius, length, size)


def start_warnings(scenario, q_initial, arm: SrsArm = PA10) -> list[str]:
    """The warnings of a scenario whose arm starts at q_initial (7,): each moving object that
    may start in contact with the arm, each object the camera starts inside."""
    capsules = capsules_in_world(arm, q_initial)
    camera = np.asarray(scenario.camera.position_m, dtype=float)
    names = scenario.object_names()
    found = []
    for obstacle, name in zip(scenario.obstacles, names):
        centre = np.asarray(obstacle.waypoints[0].position_m, dtype=float)
        shape = (obstacle.shape, obstacle.radius_m, obstacle.length_m, obstacle.size_m)
        if start_clearance(centre, *shape, capsules) <= 0.0:
            found.append(f"object '{name}' may start in contact with the arm (its bounding sphere at "
                         f"{centre.tolist()} reaches a link): the run begins in collision")
        if np.linalg.norm(camera - centre) < bounding_radius(*shape):
            found.append(f"the camera at {camera.tolist()} may start inside object '{name}': it sees little else")
    for box, name in zip(scenario.static, names[len(scenario.obstacles):]):
        if np.linalg.norm(camera - np.asarray(box.position_m)) < bounding_radius("box", 0.0, 0.0, box.size_m):
            found.append(f"the camera at {camera.tolist()} may be inside static box '{name}'")
    return found
