"""Conservative obstacle points for the whole arm (issue 11): what the camera sees, and what it
cannot see behind it, as balls that every link must keep clear of.

The paper reports the centroid of the cube nearest the elbow. That point lies on the side of
the obstacle the camera sees, often the side away from the arm, and it says nothing about the
other links. Here, from the same kept points (the arm's own pixels already out):

1. Occupied space, finely. The cube-world of edge SC (NP points a cube; the whole-arm law's
   scenarios use fewer than the paper's: scenario.Perception.conservative_min_points) says
   where objects are; each of its cubes is split into 2×2×2 octants (the cube-world's own,
   found in the same pass over the points), and each octant holding a point is a ball at its
   centre of radius ρ = (SC/2)·√3/2, which holds every point of it.
2. What lies behind (Flacco et al. 2012, depth-space distances): the space behind an obstacle
   pixel, up to occlusion_depth_m = D along the ray from the camera, counts as occupied — the
   camera sees the near face of a hand, and its far face may be next to the arm. The arm's own
   pixels are out before this, so the arm and what it hides never become obstacles. Behind a
   point x of an octant (centre c, so x in B(c, ρ)) lie the points λx, 1 ≤ λ ≤ 1 + D/|x|: all
   in the balls B(λc, λρ), a cone along c's ray reaching U = D·|c|/(|c| - ρ) beyond c, its
   radius r(u) = ρ(1 + u/|c|) at u beyond c (the rays diverge). Balls on the ray at u_j =
   j·U/n (n = ⌈D/(ρ/2)⌉ steps, spacing s) of radius √(r(u_j + s/2 + r(U))² + (s/2)²) cover
   the cone: a point within r(u) of the axis at u has its foot on the axis within r(u) of u,
   and within s/2 of some u_j. At 2.5 m from the camera that is 1.05ρ at the front and 1.11ρ
   at the back (octants nearer the camera than 2ρ, which the SR4000 does not range, count as
   at 2ρ).
3. What matters to every link. Each candidate ball's clearance to every capsule of the arm at
   the frame's q, and to the circle the elbow can move on (ψ moves it there). The nearest
   ball to each capsule and to the circle is kept, then each tracked obstacle's (step 4) ball
   nearest the circle and nearest the arm (a hand half a metre off, beyond a table that is
   nearer every link, is what may come), then the nearest others, up to max_points (with
   fewer points than capsules + 1, the nearest of the links' own).
4. The tracked obstacles: the connected sets of cubes no larger than an object that moves
   (max_object_extent_m; a table is larger), up to tracked_objects of them, nearest the arm
   first; each one's centroid (by point count) goes in the report for the robot module's
   velocity tracker, and the kept balls of its cubes are marked as its own (its velocity
   applies to them: a second hand coming while the first holds is no static thing).

Floor cubes (below min_height_m in W, as for the paper's search) are no obstacles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_srs.kinematics.arm import LINK_NAMES, PA10, SrsArm
from drake_srs.kinematics.fk import capsules_in_world, elbow_position, shoulder_position, wrist_position
from drake_srs.perception.cubeworld import CubeWorld
from drake_srs.perception.frames import as_configuration, as_pose, transform_points
from drake_srs.perception.self_filter import point_capsule_clearance


@dataclass(frozen=True)
class ConservativeParams:
    """The conservative extraction's knobs (SI units)."""

    max_points: int = 16
    """How many balls the report carries (at most signals.MAX_OBSTACLE_POINTS)."""
    occlusion_depth_m: float = 0.2
    """How far behind a seen surface, along the camera's ray, space counts as occupied: the
    thickest object expected (a hand 0.1 m, a forearm 0.16 m, a box 0.2 m)."""
    search_distance_m: float = 1.0
    """Balls farther than this from every link and from the elbow's circle are not reported."""
    min_height_m: float = 0.05
    """Cubes whose centroid is lower than this in W are the floor, not obstacles."""
    max_object_extent_m: float = 0.6
    """A tracked obstacle is a connected set of cubes no larger than this (a hand, a forearm,
    a box; larger sets — a table, a wall — are static structure)."""
    tracked_objects: int = 3
    """How many of those, nearest the arm first, are tracked (the report carries at most
    signals.MAX_TRACKED_OBJECTS)."""

    def __post_init__(self):
        for name in ("max_points", "tracked_objects"):
            if not (int(getattr(self, name)) == getattr(self, name) >= 1):
                raise ValueError(f"ConservativeParams.{name} must be an integer >= 1, got {getattr(self, name)}")
        for name in ("search_distance_m", "max_object_extent_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"ConservativeParams.{name} must be > 0, got {getattr(self, name)}")
        if not self.occlusion_depth_m >= 0:
            raise ValueError(f"ConservativeParams.occlusion_depth_m must be >= 0, got {self.occlusion_depth_m}")


@dataclass(frozen=True, eq=False)
class ConservativeObstacles:
    """The balls to report, nearest the arm first: centres p_W (k, 3), radii (k,), clearance
    (k,) to the nearest link (or the elbow's circle) at the frame's q, the tracked obstacle
    each belongs to (k,) int (-1: none); and the tracked obstacles' centroids (n, 3) in W,
    nearest the arm first (n ≤ tracked_objects)."""

    p_W: np.ndarray
    radius: np.ndarray
    clearance: np.ndarray
    objects: np.ndarray
    centroids_W: np.ndarray

    @classmethod
    def none(cls) -> "ConservativeObstacles":
        return cls(np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros(0, int), np.zeros((0, 3)))


def _elbow_circle(arm: SrsArm, q: np.ndarray):
    """The circle the elbow moves on when the flange holds its pose at q (about the
    shoulder-wrist axis u, through the elbow): its centre (3,), u (3,) and radius."""
    p_S, p_E, p_Wr = shoulder_position(arm), elbow_position(arm, q), wrist_position(arm, q)
    u = p_Wr - p_S
    u /= np.linalg.norm(u)
    centre = p_S + np.dot(p_E - p_S, u) * u
    return centre, u, float(np.linalg.norm(p_E - centre))


def _circle_distance(p_W: np.ndarray, circle) -> np.ndarray:
    """(N,): the distance from each point to the circle (centre, u, radius)."""
    centre, u, radius = circle
    offset = p_W - centre
    along = offset @ u
    across = np.linalg.norm(offset - along[:, None] * u, axis=1)
    return np.hypot(across - radius, along)


def conservative_obstacles(
    cubes: CubeWorld, X_WC, q, *, arm: SrsArm = PA10, params: ConservativeParams = ConservativeParams(),
) -> ConservativeObstacles:
    """The balls of the obstacles seen in one frame (see the module docstring): cubes the
    cube-world of the pixels off the arm that passed the filters, built with octants
    (build_cube_world(..., octants=True)), camera at X_WC, the arm at q."""
    X_WC, q = as_pose(X_WC), as_configuration(q)
    if len(cubes) == 0:
        return ConservativeObstacles.none()
    height_W = cubes.centroids @ X_WC[2, :3] + X_WC[2, 3]
    cubes = cubes.select(height_W >= params.min_height_m)
    if len(cubes) == 0:
        return ConservativeObstacles.none()
    rho = 0.5 * cubes.cube_size * np.sqrt(3.0) / 2.0
    capsules, circle = capsules_in_world(arm, q), _elbow_circle(arm, q)
    # A swept ball u beyond its octant's centre is no nearer the arm than that centre (with the
    # widest ball's radius) less u, and an octant's centre no nearer the camera or the arm than
    # its cube's less (SC/4)·√3 (the nearer the camera, the longer and wider the shadow): cubes,
    # then octants, whose every ball lies beyond the search distance are not swept (the far
    # walls and floor of a room).
    octant_offset = 0.25 * np.sqrt(3.0) * cubes.cube_size
    longest, widest = _shadow(np.linalg.norm(cubes.centres, axis=1) - octant_offset, rho, params.occlusion_depth_m)
    cube_clearance = _clearances(transform_points(X_WC, cubes.centres), arm, capsules, circle, widest[:, -1])
    near_cubes = cube_clearance.min(axis=1) - longest[:, -1] <= params.search_distance_m + octant_offset
    centres_C, owner = cubes.select(near_cubes).octant_centres()
    owner = np.flatnonzero(near_cubes)[owner]
    distance_C = np.linalg.norm(centres_C, axis=1)
    along, radii = _shadow(distance_C, rho, params.occlusion_depth_m)
    unswept = _clearances(transform_points(X_WC, centres_C), arm, capsules, circle, radii[:, -1]).min(axis=1)
    reachable = unswept - along[:, -1] <= params.search_distance_m
    centres_C, owner, distance_C = centres_C[reachable], owner[reachable], distance_C[reachable]
    along, radius = along[reachable], radii[reachable].reshape(-1)
    swept_C = (centres_C[:, None, :] + (along / distance_C[:, None])[..., None] * centres_C[:, None, :]).reshape(-1, 3)
    owner = np.repeat(owner, along.shape[1])
    p_W = transform_points(X_WC, swept_C)

    distance = _clearances(p_W, arm, capsules, circle, radius)
    nearest = distance.min(axis=1)
    near = nearest <= params.search_distance_m
    if not near.any():
        return ConservativeObstacles.none()
    candidates = np.flatnonzero(near)
    objects, centroids = _tracked_objects(cubes, X_WC, owner[candidates[np.argsort(nearest[candidates])]], params)
    ball_object = objects[owner]
    is_links = np.zeros(len(near), bool)
    is_links[candidates[np.argmin(distance[candidates], axis=0)]] = True
    is_objects = np.zeros(len(near), bool)  # each tracked obstacle's nearest to the elbow's circle and to the arm
    for j in range(len(centroids)):
        mine = candidates[ball_object[candidates] == j]
        if len(mine):
            is_objects[mine[np.argmin(distance[mine, -1])]] = is_objects[mine[np.argmin(nearest[mine])]] = True
    groups = (np.flatnonzero(is_links), np.flatnonzero(is_objects & ~is_links),
              np.flatnonzero(near & ~is_links & ~is_objects))
    by_distance = [group[np.argsort(nearest[group], kind="stable")] for group in groups]
    chosen = np.concatenate(by_distance)[: params.max_points]  # each link's nearest, each object's, the nearest others
    chosen = chosen[np.argsort(nearest[chosen], kind="stable")]
    return ConservativeObstacles(p_W[chosen], radius[chosen], nearest[chosen], ball_object[chosen], centroids)


def _shadow(distance: np.ndarray, rho: float, depth_m: float) -> tuple[np.ndarray, np.ndarray]:
    """For octants whose centres lie `distance` (S,) from the camera: the offsets beyond the
    centre along its ray (S, n + 1) and the radii (S, n + 1) of the balls that cover the octant
    and the space behind it up to depth_m (the module docstring's cone, n = ⌈depth_m/(ρ/2)⌉
    steps; depth 0: the octant's ball alone)."""
    steps = int(np.ceil(depth_m / (0.5 * rho)))
    if steps == 0:
        return np.zeros((len(distance), 1)), np.full((len(distance), 1), rho)
    distance = np.maximum(distance, 2.0 * rho)[:, None]
    length = depth_m * distance / (distance - rho)  # U
    spacing = length / steps
    along = spacing * np.arange(steps + 1)
    covered_to = np.minimum(along + 0.5 * spacing + rho * (1.0 + length / distance), length)
    return along, np.hypot(rho * (1.0 + covered_to / distance), 0.5 * spacing)


def _clearances(p_W: np.ndarray, arm: SrsArm, capsules, circle, radius) -> np.ndarray:
    """(N, K + 1): the clearance of balls at p_W (N, 3) of `radius` ((N,) or a scalar) to each
    capsule and to the elbow's circle (with the elbow's radius)."""
    p_a, p_b, radii = capsules
    radius = np.broadcast_to(np.asarray(radius, dtype=float), p_W.shape[:1])
    to_links = point_capsule_clearance(p_W[:, None, :], p_a[None], p_b[None], radii[None]) - radius[:, None]
    to_circle = _circle_distance(p_W, circle) - arm.capsules[_elbow_capsule(arm)].radius - radius
    return np.column_stack([to_links, to_circle])


def _tracked_objects(cubes: CubeWorld, X_WC, owners_by_distance: np.ndarray, params: ConservativeParams):
    """Which tracked obstacle each cube (M,) belongs to (-1: none), and their centroids (n, 3)
    in W: the connected sets of cubes (26-neighbours on the lattice) that span at most
    max_object_extent_m — a hand, a forearm, a box; a table or a wall is larger, static
    structure whose velocity is not tracked — in the order their nearest balls come in
    owners_by_distance (the cube of each candidate ball, nearest the arm first), up to
    tracked_objects of them."""
    from scipy import ndimage  # here: importing drake_srs.perception stays numpy alone

    grid_index = cubes.indices - cubes.indices.min(axis=0)
    occupied = np.zeros(grid_index.max(axis=0) + 1, dtype=bool)
    occupied[tuple(grid_index.T)] = True
    labels = ndimage.label(occupied, structure=np.ones((3, 3, 3), dtype=bool))[0][tuple(grid_index.T)]
    high = np.full((labels.max() + 1, 3), -1)
    low = np.full((labels.max() + 1, 3), occupied.size)
    np.maximum.at(high, labels, grid_index)
    np.minimum.at(low, labels, grid_index)
    extent = (high - low + 1).max(axis=1) * cubes.cube_size  # per label
    by_distance = labels[owners_by_distance]
    small = by_distance[extent[by_distance] <= params.max_object_extent_m]
    _, first = np.unique(small, return_index=True)
    tracked = small[np.sort(first)][: params.tracked_objects]  # labels, nearest the arm first
    objects = np.full(len(cubes), -1)
    centroids = np.zeros((len(tracked), 3))
    for j, label in enumerate(tracked):
        mine = labels == label
        objects[mine] = j
        cube_W = transform_points(X_WC, cubes.centroids[mine])
        centroids[j] = (cube_W * cubes.counts[mine, None]).sum(axis=0) / cubes.counts[mine].sum()
    return objects, centroids


def _elbow_capsule(arm: SrsArm) -> int:
    """The index in arm.capsules of the elbow's (link E1's) capsule."""
    return next(k for k, capsule in enumerate(arm.capsules) if capsule.link == LINK_NAMES.index("E1"))
