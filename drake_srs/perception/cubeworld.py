"""The cube-world of section 3.3: a grid filter that turns points into occupied cubes.

The space in front of the camera is cut into cubes of edge SC on a lattice aligned with C (cube
index = floor(p / SC), so the cube of index i spans [i SC, (i + 1) SC) on each axis). A cube is an
object when it holds at least NP points. The paper searched a kd-tree of all cube centres in the
viewing pyramid for each point (reference.py does that); on a regular lattice the nearest centre
is the cube that contains the point, so here each point's cube is one floor, and the points are
counted per cube with an integer linear index and np.bincount: no search, no sort of floats.
On request the same pass also says which of each cube's eight half-edge octants hold a point:
the conservative extraction's finer occupancy, without a second pass over the points; and a
cube may count by the 2×2×2 blocks that hold it (CubeWorldParams.count_blocks), so that an
object smaller than a cube is not lost to where the lattice cuts it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_DENSE_CELLS_MAX = 1 << 22
"""Largest bounding box (in cells) counted and summed with np.bincount over its cells (32 MB per
bincount); beyond it np.unique counts the distinct cells instead."""


@dataclass(frozen=True)
class CubeWorldParams:
    """Parameters of the cube-world."""

    cube_size_m: float = 0.10
    """SC: the paper's 10 cm (5 cm in its Figs 7-8)."""
    min_points: int = 20
    """NP: the fewest points that make a cube an object."""
    range_of_view_m: float = 8.0
    """Points with 0 < z < range enter the grid. On z-depth, not radial distance: the paper's
    viewing range is a pyramid, which a plane z = range closes, and Drake depth is z-depth."""
    pixel_stride: int = 1
    """Use every nth pixel: rows and columns 0, n, 2n... (n^2 fewer points)."""
    stride_flat: bool = False
    """Stride over the row-major list of all pixels instead (n times fewer points). Table 2's
    cycle times fall roughly as 1/n (1200 ms at n = 1, 580 ms at n = 2, 150 ms at n = 10), which
    fits the paper taking every nth of the 25344 pixels this way."""
    count_blocks: bool = False
    """A cube holding a point is an object also when some 2×2×2 block of cubes that holds it
    holds NP points and none of its cubes does: an object smaller than SC lies whole in such a
    block wherever the lattice cuts it, so its points count together (a 4 cm ball 2.5 m from
    the camera leaves ~25 points, which a corner of the lattice splits into cubes of fewer than
    NP = 8 each), while a stray point beside a cube of NP (a hand, a wall) stays out. False:
    the paper's count, cube by cube."""

    def __post_init__(self):
        if not self.cube_size_m > 0:
            raise ValueError(f"cube_size_m must be > 0, got {self.cube_size_m}")
        if not (int(self.min_points) == self.min_points >= 1):
            raise ValueError(f"min_points must be an integer >= 1, got {self.min_points}")
        if not self.range_of_view_m > 0:
            raise ValueError(f"range_of_view_m must be > 0, got {self.range_of_view_m}")
        if not (int(self.pixel_stride) == self.pixel_stride >= 1):
            raise ValueError(f"pixel_stride must be an integer >= 1, got {self.pixel_stride}")


@dataclass(frozen=True, eq=False)
class CubeWorld:
    """Occupied cubes in C, sorted by lattice index: `indices` (M, 3) int, `centres` (M, 3),
    `centroids` (M, 3) of the points in each cube, `counts` (M,) and the edge `cube_size`; and,
    when built with octants, `octants` (M, 8) bool: which half-edge sub-cubes of each cube hold
    a point, octant o having index 2·indices + (o >> 2, o >> 1 & 1, o & 1) on the lattice of
    edge cube_size / 2 (None otherwise)."""

    indices: np.ndarray
    centres: np.ndarray
    centroids: np.ndarray
    counts: np.ndarray
    cube_size: float
    octants: np.ndarray | None = None

    @classmethod
    def empty(cls, cube_size: float, octants: bool = False) -> "CubeWorld":
        return cls(np.empty((0, 3), np.int64), np.empty((0, 3)), np.empty((0, 3)), np.empty(0, np.int64), cube_size,
                   np.empty((0, 8), bool) if octants else None)

    def __len__(self) -> int:
        return len(self.counts)

    def select(self, mask: np.ndarray) -> "CubeWorld":
        """The cubes where `mask` (M,) is True."""
        mask = np.asarray(mask, dtype=bool)
        return CubeWorld(self.indices[mask], self.centres[mask], self.centroids[mask], self.counts[mask],
                         self.cube_size, None if self.octants is None else self.octants[mask])

    def octant_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """The centres (S, 3) in C of the occupied octants (edge cube_size / 2), and each one's
        cube (S,) (index into the cubes), cube by cube. Needs a world built with octants."""
        if self.octants is None:
            raise ValueError("this cube-world has no octants: build it with build_cube_world(..., octants=True)")
        owner, octant = np.nonzero(self.octants)
        index = 2 * self.indices[owner] + (octant[:, None] >> np.array([2, 1, 0])) % 2
        return (index + 0.5) * (self.cube_size / 2.0), owner


def _grid_coordinates(points_C, keep, params: CubeWorldParams) -> np.ndarray:
    """(3, N) x, y, z of the input's dtype: the coordinates of the points that enter the grid,
    in row-major pixel order."""
    points = np.asarray(points_C)
    if points.shape[-1:] != (3,) or points.ndim not in (2, 3):
        raise ValueError(f"points_C must be (H, W, 3) or (N, 3), got shape {points.shape}")
    if keep is not None:
        keep = np.asarray(keep, dtype=bool)
        if keep.shape != points.shape[:-1]:
            raise ValueError(f"keep must have shape {points.shape[:-1]}, got {keep.shape}")
    n = int(params.pixel_stride)
    if points.ndim == 3 and n > 1:
        if params.stride_flat:
            points = points.reshape(-1, 3)[::n]
            keep = None if keep is None else keep.reshape(-1)[::n]
        else:
            points = points[::n, ::n]
            keep = None if keep is None else keep[::n, ::n]
    planes = points.transpose(-1, *range(points.ndim - 1))  # (3, ...) views, contiguous for depth_to_points
    x, y, z = planes
    with np.errstate(invalid="ignore"):
        use = (z > 0) & (z < params.range_of_view_m) & np.isfinite(x) & np.isfinite(y)
    if keep is not None:
        use &= keep
    return np.take(planes.reshape(3, -1), np.flatnonzero(use), axis=1)


def grid_points(points_C, keep=None, params: CubeWorldParams = CubeWorldParams()) -> np.ndarray:
    """(N, 3) float64: the points that enter the grid, in row-major pixel order. Organised points
    (H, W, 3) with a keep mask (H, W) go through the pixel stride; an unorganised (N, 3) array is
    taken as it is. Non-finite points and points outside 0 < z < range are dropped."""
    return np.ascontiguousarray(_grid_coordinates(points_C, keep, params).T, dtype=np.float64)


def build_cube_world(
    points_C, keep=None, params: CubeWorldParams = CubeWorldParams(), *, octants: bool = False,
) -> CubeWorld:
    """The occupied cubes (>= NP points, or with count_blocks a point in a split block of >= NP)
    of the points that pass `keep` (see grid_points); with octants, which octants of each cube
    hold one of those points (CubeWorld.octants)."""
    coordinates = _grid_coordinates(points_C, keep, params).astype(np.float64, copy=False)
    size = float(params.cube_size_m)
    if coordinates.shape[1] < params.min_points:
        return CubeWorld.empty(size, octants)
    scaled = coordinates / size
    floored = np.floor(scaled)  # floor(p / SC), in float64
    index = floored.astype(np.int64)
    low = index.min(axis=1)
    extent = index.max(axis=1) - low + 1
    if params.count_blocks:  # a cell of margin all round: a cube's 26 neighbours are in the box
        low -= 1
        extent += 2
    index -= low[:, None]
    linear = index[0] * extent[1]  # ((i - i0) * ny + (j - j0)) * nz + (k - k0), in place
    linear += index[1]
    linear *= extent[2]
    linear += index[2]
    cells = int(np.prod(extent))
    if cells <= _DENSE_CELLS_MAX:  # count over the bounding box of the points
        bins, bin_count = linear, cells
        counts = np.bincount(linear, minlength=cells)
        dense = counts >= params.min_points
        if params.count_blocks:
            weak = np.flatnonzero((counts > 0) & ~dense)
            neighbours = counts[weak[:, None] + _neighbour_offsets(extent)]
            dense[weak[_split_object(neighbours, params.min_points)]] = True
        occupied = dense = np.flatnonzero(dense)
    else:  # a box too large to count densely (far outliers): count the distinct cells
        cells_seen, bins, counts = np.unique(linear, return_inverse=True, return_counts=True)
        bin_count = len(cells_seen)
        dense = counts >= params.min_points
        if params.count_blocks:
            weak = np.flatnonzero(~dense)
            keys = cells_seen[weak][:, None] + _neighbour_offsets(extent)
            found = np.minimum(np.searchsorted(cells_seen, keys), len(cells_seen) - 1)
            neighbours = np.where(cells_seen[found] == keys, counts[found], 0)
            dense[weak[_split_object(neighbours, params.min_points)]] = True
        dense = np.flatnonzero(dense)
        occupied = cells_seen[dense]
    if len(occupied) == 0:
        return CubeWorld.empty(size, octants)
    counts = counts[dense]
    indices = np.stack(
        [occupied // (extent[1] * extent[2]), (occupied // extent[2]) % extent[1], occupied % extent[2]], axis=1
    ) + low
    # Summed per bin (cell) in point order: each cube's sum is the same as with a bin per cube.
    sums = np.stack([np.bincount(bins, weights=c, minlength=bin_count)[dense] for c in coordinates], axis=1)
    return CubeWorld(indices, (indices + 0.5) * size, sums / counts[:, None], counts, size,
                     _octants(scaled, floored, bins, bin_count, dense) if octants else None)


def _neighbour_offsets(extent) -> np.ndarray:
    """(27,): the linear offsets of a cell's 3×3×3 neighbourhood in a box of this extent, x
    slowest (the order of a reshape to (3, 3, 3))."""
    d = np.arange(-1, 2)
    return ((d[:, None, None] * extent[1] + d[None, :, None]) * extent[2] + d[None, None, :]).ravel()


def _split_object(neighbours: np.ndarray, min_points: int) -> np.ndarray:
    """(W,) bool: whether some 2×2×2 block of cubes holding the centre cell holds min_points
    points while none of its cubes does (an object the lattice split), from the counts of each
    cell's 3×3×3 neighbourhood (W, 27). A block with a cube of its own is left to that cube: a
    stray point beside a hand does not widen it."""
    total = most = neighbours.reshape(-1, 3, 3, 3)
    for axis in (1, 2, 3):  # the 2×2×2 sums and maxima, one axis at a time
        lower, upper = (slice(None),) * axis + (slice(None, -1),), (slice(None),) * axis + (slice(1, None),)
        total, most = total[lower] + total[upper], np.maximum(most[lower], most[upper])
    return np.any((total >= min_points) & (most < min_points), axis=(1, 2, 3))


def _octants(scaled, floored, bins, bin_count, dense) -> np.ndarray:
    """(M, 8) bool: the octants holding a point, for the M cubes whose bins are `dense`, from
    each point's p / SC (scaled, (3, N)) and its floor. A point is in the upper half of its cube
    on an axis when p / SC - floor(p / SC) >= 1/2 (the subtraction is exact): exactly when
    floor(p / (SC/2)) is odd, as p / (SC/2) is exactly twice p / SC in floating point, so the
    octants are the cubes of edge SC/2 that a grid of that edge would find."""
    cube_of_bin = np.full(bin_count, len(dense))  # len(dense): not an occupied cube
    cube_of_bin[dense] = np.arange(len(dense))
    upper = (scaled - floored) >= 0.5
    key = cube_of_bin[bins] * 8 + (4 * upper[0] + 2 * upper[1] + upper[2])
    return np.bincount(key, minlength=8 * len(dense) + 8)[: 8 * len(dense)].reshape(-1, 8) > 0
