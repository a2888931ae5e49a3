"""The jump-edge filter of the paper (section 3.4, eqs 2-6), on organised points.

The paper's eqs 3-5 read literally keep the sparse points and drop every point with a far
neighbour; this implements their evident intent (DESIGN.md):

* sparse points (eqs 2-3): drop p_i when the mean distance to its valid 8-neighbours exceeds
  d_th, or when it has no valid neighbour at all;
* jump edges (eqs 4-5, the paper's cheap stand-in for the angle test): drop p_i when the largest
  |z_i - z_n| over its valid 8-neighbours exceeds Z_th;
* optionally the angle test of May et al. [13], in the shadow-point form used by laser-scan
  filters: xi is the angle at p_i between the plane normal to the viewing ray and the vector to a
  neighbour, sin(xi) = |(p_n - p_i) . p_i| / (|p_n - p_i| |p_i|). A surface seen face-on gives
  xi ~ 0, a mixed pixel strung along the ray between two surfaces gives xi ~ 90 deg; drop p_i
  when the largest xi exceeds xi_th. Compared in sine form, so no trigonometric function is
  evaluated per pixel;
* an amplitude gate when an amplitude image is given: drop pixels below `min_amplitude` (low
  signal, and wrapped ranges, whose distance-compensated amplitude is near zero).

Both ends of a depth jump lose their boundary pixel (the max is over all neighbours), which
erodes object outlines by one pixel; that is the paper's filter. With keep_near_side only the
far end does: a pixel fails the dz test only for a neighbour nearer than it by more than Z_th,
and the sparse test counts only the neighbours not behind it by more than Z_th (the background
beyond a silhouette says nothing of whether a pixel is stray). A mixed pixel lies behind its
foreground neighbour, so it still goes where it strays more than Z_th behind it; the
foreground's boundary pixel stays, unless its own mixed return pulled it back by more than
near_side_max_dz_m behind a neighbour. A hand or a ball 2-3 m from the camera is a few pixels
across, and the paper's erosion takes most of them (a 4.3 cm ball: 8 of its 28).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

@dataclass(frozen=True)
class JumpEdgeParams:
    """Thresholds of the jump-edge filter. `inf` (or 0 for the amplitude) switches a test off.

    Why these defaults: on a noise-free plane tilted 60 deg the largest neighbour |dz| within
    1-5 m is 0.04 m, so 0.15 m leaves room for the SR4000's range noise (a few cm within 3 m);
    a mixed pixel sits between its foreground and background neighbours, so one of them is at
    least half the jump away in z, and every mixed pixel of a jump deeper than 2 Z_th = 0.3 m is
    removed (in the tests, those of 0.5 m jumps too). Beyond ~5 m at 15 MHz the noise (5-10 cm)
    makes the filter drop most points of a surface; raise the thresholds to keep them.
    """

    enabled: bool = True
    max_mean_neighbour_distance_m: float = 0.15
    """d_th of eq 3."""
    max_neighbour_dz_m: float = 0.15
    """Z_th of eq 5."""
    angle_test: bool = False
    """Also run the angle test of May et al. (about doubles the filter's time)."""
    max_edge_angle_rad: float = math.radians(85.0)
    """xi_th: the largest accepted angle between a neighbour vector and the plane normal to the
    ray, which on a smooth surface is the incidence angle; 85 deg keeps noise-free planes seen
    at up to ~80 deg."""
    keep_near_side: bool = False
    """Drop only the far side of a depth jump (see the module docstring); False: the paper's
    filter, which drops both."""
    near_side_max_dz_m: float = 0.05
    """With keep_near_side, a pixel on the near side of a jump (a neighbour farther than Z_th
    behind it) is kept only while no neighbour is nearer than it by more than this: the
    foreground's boundary pixel, whose mixed return pulls it back towards the background by up
    to Z_th, is its own surface only where it was not pulled back (a 5 cm limb 2.5 m away lies
    within 3.3 cm of its inner neighbours, and the background beyond it would lengthen a pulled
    pixel's shadow by as much as it was pulled)."""
    min_amplitude: float = 100.0
    """Amplitude gate, in the SR4000 .dat export's units (0..~3500). In the real frames pixels
    below ~100 have a temporal range noise of 0.2-2.5 m; wrapped pixels read ~0."""

    def __post_init__(self):
        for name in ("max_mean_neighbour_distance_m", "max_neighbour_dz_m", "max_edge_angle_rad"):
            if not getattr(self, name) > 0:
                raise ValueError(f"JumpEdgeParams.{name} must be > 0 (inf: off), got {getattr(self, name)}")
        for name in ("near_side_max_dz_m", "min_amplitude"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"JumpEdgeParams.{name} must be >= 0, got {getattr(self, name)}")


def jump_edge_filter(points_C, params: JumpEdgeParams = JumpEdgeParams(), amplitude=None) -> np.ndarray:
    """Keep mask (H, W) for organised points (H, W, 3): True where the point is finite and passes
    every enabled test. NaN neighbours and neighbours outside the image are ignored. A point with
    no valid neighbour is dropped as sparse whenever any neighbour test is enabled."""
    points = np.asarray(points_C)
    if points.ndim != 3 or points.shape[2] != 3:
        raise ValueError(f"points_C must be organised as (H, W, 3), got shape {points.shape}")
    height, width = points.shape[:2]
    # Work on flat float32 planes of width W + 1: the extra NaN column makes every neighbour pair
    # that would wrap around a row invalid, so each neighbour direction is one contiguous shift.
    row = width + 1
    planes = np.empty((3, height, row), np.float32)
    planes[:, :, :width] = points.transpose(2, 0, 1)
    planes[:, :, width] = np.nan
    x, y, z = planes.reshape(3, -1)
    keep = np.isfinite(x) & np.isfinite(y) & np.isfinite(z)
    if amplitude is not None:
        amplitude = np.asarray(amplitude)
        if amplitude.shape != (height, width):
            raise ValueError(f"amplitude must have shape {(height, width)}, got {amplitude.shape}")
        if params.enabled and params.min_amplitude > 0:
            keep.reshape(height, row)[:, :width] &= amplitude >= params.min_amplitude

    test_distance = bool(np.isfinite(params.max_mean_neighbour_distance_m))
    test_dz = bool(np.isfinite(params.max_neighbour_dz_m))
    if params.enabled and (test_distance or test_dz or params.angle_test):
        dropped = np.flatnonzero(~keep)
        x[dropped] = z[dropped] = np.nan  # gated and invalid pixels are no one's neighbour
        keep &= _neighbour_tests(x, y, z, keep, row, params, test_distance, test_dz)
    return np.ascontiguousarray(keep.reshape(height, row)[:, :width])


def _kept_neighbours(keep: np.ndarray, row: int) -> np.ndarray:
    """(size,) uint8: how many of each pixel's 8 neighbours are kept, on a flat mask of row
    length `row` whose last column is never kept: a 3x3 box sum minus the pixel itself."""
    kept = keep.view(np.uint8)
    across = kept.copy()
    across[1:] += kept[:-1]
    across[:-1] += kept[1:]
    counts = across.copy()
    counts[row:] += across[:-row]
    counts[:-row] += across[row:]
    counts -= kept
    return counts


def _neighbour_tests(x, y, z, keep, row, params: JumpEdgeParams, test_distance: bool, test_dz: bool) -> np.ndarray:
    """The pass mask of the neighbour tests on flat planes of row length `row`, where x and z
    are NaN wherever `keep` is False. Each unordered neighbour pair (right, down, down-right,
    down-left) is visited once and credited to both; a pair with a NaN end is no pair. The dz
    test needs no maximum: a pixel fails it when any of its pairs' |dz| exceeds Z_th (with
    keep_near_side, when a neighbour is nearer by more than Z_th, or by more than
    near_side_max_dz_m on the near side of a jump; then the sparse test counts only the
    neighbours not behind it by more than Z_th)."""
    size = x.size
    near_side = params.keep_near_side
    neighbours = np.zeros(size, np.uint8) if near_side else _kept_neighbours(keep, row)
    dz_threshold = np.float32(params.max_neighbour_dz_m)
    if near_side:
        pull_threshold = np.float32(params.near_side_max_dz_m)
        near_edge, pulled_back = np.zeros(size, bool), np.zeros(size, bool)
        # Scratch for each shift's pair masks and masked lengths (sliced to the pairs' count).
        b_behind_buf, a_behind_buf, finite_buf, for_a_buf, for_b_buf, pulled_buf = np.empty((6, size), bool)
        masked_length = np.empty(size, np.float32)
    if test_distance:
        distance_sum = np.zeros(size, np.float32)
    if test_dz:
        steep_dz = np.zeros(size, bool)
    if params.angle_test:
        ray_norm = np.sqrt(x * x + y * y + z * z)
        sin_threshold = np.float32(math.sin(params.max_edge_angle_rad))
        steep = np.zeros(size, bool)
    for shift in (1, row, row + 1, row - 1):
        a, b = slice(0, size - shift), slice(shift, size)
        ex = x[b] - x[a]
        ey = y[b] - y[a]
        ez = z[b] - z[a]
        if near_side:  # which end of the pair lies behind the other by more than Z_th
            pairs = size - shift
            b_behind = np.greater(ez, dz_threshold, out=b_behind_buf[:pairs])  # False where NaN
            a_behind = np.less(ez, -dz_threshold, out=a_behind_buf[:pairs])
            finite = np.isfinite(ez, out=finite_buf[:pairs])
            counts_for_a = np.greater(finite, b_behind, out=for_a_buf[:pairs])  # finite and not behind
            counts_for_b = np.greater(finite, a_behind, out=for_b_buf[:pairs])
            neighbours[a] += counts_for_a
            neighbours[b] += counts_for_b
            near_edge[a] |= b_behind
            near_edge[b] |= a_behind
            pulled = pulled_buf[:pairs]
            pulled_back[a] |= np.less(ez, -pull_threshold, out=pulled)
            pulled_back[b] |= np.greater(ez, pull_threshold, out=pulled)
        if test_distance or params.angle_test:
            length = ex * ex
            length += ey * ey
            length += ez * ez
            np.sqrt(length, out=length)
        if params.angle_test:
            limit = sin_threshold * length
            steep[a] |= np.abs(ex * x[a] + ey * y[a] + ez * z[a]) > limit * ray_norm[a]
            steep[b] |= np.abs(ex * x[b] + ey * y[b] + ez * z[b]) > limit * ray_norm[b]
        if test_distance:
            np.fmax(length, np.float32(0), out=length)  # NaN -> 0
            if near_side:
                distance_sum[a] += np.multiply(length, counts_for_a, out=masked_length[:pairs])
                distance_sum[b] += np.multiply(length, counts_for_b, out=masked_length[:pairs])
            else:
                distance_sum[a] += length
                distance_sum[b] += length
        if test_dz:
            if near_side:
                steep_dz[a] |= a_behind
                steep_dz[b] |= b_behind
            else:
                too_deep = np.abs(ez, out=ez) > dz_threshold  # False where NaN
                steep_dz[a] |= too_deep
                steep_dz[b] |= too_deep
    passed = neighbours > 0
    if test_distance:
        passed &= distance_sum <= np.float32(params.max_mean_neighbour_distance_m) * neighbours
    if test_dz:
        passed &= ~steep_dz
    if near_side:
        passed &= ~(near_edge & pulled_back)
    if params.angle_test:
        passed &= ~steep
    return passed
