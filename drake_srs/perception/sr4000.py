"""An SR4000-like error model that turns an ideal z-depth image into a measured one.

The error sources are those the paper and the SR4000 literature list (reference/pa10.md): the
amplitude falling with reflectivity, incidence and distance, range noise growing as the amplitude
falls, the distance-related "wiggling", a fixed per-pixel offset, mixed pixels at depth jumps,
invalid low-amplitude pixels and phase wrapping beyond the unambiguous range. All are applied to
the radial distance along each pixel's ray, as an AMCW camera measures it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from drake_srs.perception.camera import CameraIntrinsics, pixel_rays, validate_depth

SPEED_OF_LIGHT = 299_792_458.0


@dataclass(frozen=True)
class Sr4000Params:
    """Parameters of the SR4000 error model. Each error switches off on its own: a zero
    amplitude/sigma/threshold or a False flag.

    Amplitudes are in the units of the SR4000 .dat export (0..~3500). The *signal* amplitude is
    a = amplitude_white_at_1m * reflectivity * cos(incidence) / (distance / 1 m)^2; it sets the
    noise and the invalid threshold. The *reported* amplitude is distance-compensated by default,
    A = a * (measured distance / 1 m)^2, because that is what the real export holds: on the
    floor of frame Y1 A/cos(incidence) stays within 1150..880 from 1.2 to 2.0 m (a raw amplitude
    would fall 2.8x), and the temporal noise fits r^2/A, not 1/A.

    Noise, calibrated on the four consecutive real frames Y1_frm_0001..0004 (30 MHz): the
    per-pixel std of the radial distance over the 4 frames, divided by 0.888 (the median of
    s/sigma for n = 4), median per bin of A x r (A >= 100, z > 0.5 m in all frames, bins of >= 30
    pixels: 52 bins). With the noise law sigma = c / a, c = 3.5 m (3.5 mm at a = 1000) puts the
    measured/model ratio of every bin within 0.67-1.38; a free fit gives sigma ~ a^-0.91
    (ratios 0.72-1.36). Measured (A, r -> sigma): 400-600, 1.0-1.5 m -> 17 mm; 400-600,
    2.0-2.5 m -> 34 mm; 800-1200, 3.0-3.5 m -> 33 mm; 2400-3500, 4.5-5.0 m -> 26 mm; 100-150,
    2.0-2.5 m -> 0.12 m. Binned by A alone the best fit (sigma ~ A^-0.62) is off by 0.33-4.1x,
    because the export's A hides the 1/r^2. Range noise scales with the modulation wavelength,
    so at the default 15 MHz it is twice the 30 MHz figure at the same amplitude.
    """

    modulation_frequency_hz: float = 15e6
    """15 MHz: unambiguous range c/2f = 10 m, enough for the paper's 8 m range of view."""
    amplitude_white_at_1m: float = 3000.0
    """k: the signal amplitude of a white (reflectivity 1) surface seen face-on at 1 m. The white
    boxes of frame Y1, face-on at 4.6 m, report 2000-2900."""
    amplitude_distance_compensated: bool = True
    """Report A = a * d^2 like the real .dat export; False reports the signal amplitude a."""
    noise_sigma_ref_m: float = 0.0035
    """Range noise std at `noise_amplitude_ref` and `noise_frequency_ref_hz` (0 = no noise)."""
    noise_amplitude_ref: float = 1000.0
    noise_frequency_ref_hz: float = 30e6
    """The modulation frequency of the calibration frames."""
    wiggling_amplitude_m: float = 0.004
    """Distance-related systematic error, a sinusoid in distance of a few mm (0 = off)."""
    wiggling_period_m: float | None = None
    """None: a quarter of the unambiguous range, c/8f (2.5 m at 15 MHz, 1.25 m at 30 MHz): the
    odd harmonics of a non-sinusoidal modulation, sampled 4 times a period, alias to a phase
    error 4 times per phase cycle."""
    wiggling_phase_rad: float = 0.0
    fixed_pattern_sigma_m: float = 0.003
    """Std of the per-pixel offset (0 = off), drawn once from `fixed_pattern_seed`."""
    fixed_pattern_seed: int = 0
    mixed_pixels: bool = True
    """Pixels at a depth jump see both surfaces and measure the phase of the sum of the two
    returns: a depth between foreground and background, the "jumping edges"."""
    mixed_edge_threshold_m: float = 0.10
    """A pixel straddles a depth edge when its range jump to a 4-neighbour exceeds the jump to
    the opposite neighbour by more than this."""
    min_signal_amplitude: float = 20.0
    """Pixels whose signal amplitude a is below this are invalid (NaN); at the threshold the noise
    is 0.18 m at 30 MHz, 0.35 m at 15 MHz, and a white surface face-on reaches it at 12 m
    (0 = off)."""
    phase_wrap: bool = True
    """Distances beyond the unambiguous range wrap to distance mod c/2f."""

    def __post_init__(self):
        if not self.modulation_frequency_hz > 0:
            raise ValueError("modulation_frequency_hz must be > 0")
        if self.noise_sigma_ref_m > 0 and not (self.noise_amplitude_ref > 0 and self.noise_frequency_ref_hz > 0):
            raise ValueError("noise_amplitude_ref and noise_frequency_ref_hz must be > 0")
        if self.wiggling_period_m is not None and not self.wiggling_period_m > 0:
            raise ValueError("wiggling_period_m must be > 0 or None")

    @property
    def unambiguous_range_m(self) -> float:
        """c / 2f: the distance at which the measured phase wraps."""
        return SPEED_OF_LIGHT / (2.0 * self.modulation_frequency_hz)

    @classmethod
    def ideal(cls, **overrides) -> "Sr4000Params":
        """Every error off (only the amplitude is computed); `overrides` switch some back on."""
        off = cls(
            noise_sigma_ref_m=0.0,
            wiggling_amplitude_m=0.0,
            fixed_pattern_sigma_m=0.0,
            mixed_pixels=False,
            min_signal_amplitude=0.0,
            phase_wrap=False,
        )
        return replace(off, **overrides)


@lru_cache(maxsize=8)
def _unit_fixed_pattern(seed: int, shape: tuple[int, int]) -> np.ndarray:
    pattern = np.random.default_rng(seed).standard_normal(shape).astype(np.float32)
    pattern.flags.writeable = False
    return pattern


def fixed_pattern_offsets(params: Sr4000Params, shape: tuple[int, int]) -> np.ndarray:
    """(H, W) per-pixel range offsets in metres: the same for every frame of one camera (seed)."""
    return params.fixed_pattern_sigma_m * _unit_fixed_pattern(params.fixed_pattern_seed, shape)


def noise_sigma(params: Sr4000Params, signal_amplitude) -> np.ndarray:
    """Range noise std (m) at a signal amplitude: sigma_ref * (a_ref / a) * (f_ref / f), capped at
    the std of a uniformly random phase, c/2f / sqrt(12)."""
    scale = params.noise_sigma_ref_m * params.noise_amplitude_ref
    scale *= params.noise_frequency_ref_hz / params.modulation_frequency_hz
    cap = params.unambiguous_range_m / math.sqrt(12.0)
    with np.errstate(divide="ignore"):
        return np.minimum(scale / np.asarray(signal_amplitude), cap)


@lru_cache(maxsize=16)
def _ray_geometry(intrinsics: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    """(rays at z = 1 (3, H, W), their lengths (H, W)), float32, read-only: radial distance =
    z-depth * ray length."""
    rays = np.ascontiguousarray(np.moveaxis(pixel_rays(intrinsics), 2, 0))
    length = np.sqrt(np.sum(rays * rays, axis=0))
    rays.flags.writeable = False
    length.flags.writeable = False
    return rays, length


def _smooth_side_difference(z: np.ndarray, axis: int) -> np.ndarray:
    """dz per pixel step along `axis` (0 = v, 1 = u): the central difference where the surface
    is smooth (the two one-sided differences agree within a factor of 3), otherwise the
    one-sided difference of smaller magnitude, so that it is never taken across a depth edge.
    NaN without a valid neighbour.

    Computed on the flat image: step[k] = z[k] - z[k - shift], NaN where pixel k - shift is
    off the image (or, along u, on the previous row), so pixel k's backward difference is step[k]
    and its forward one step[k + shift]. The smooth test |f - b| <= (|f| + |b|) / 2 is made as
    |f - b| <= |f + b| / 2, with the central difference: the two agree in floating point
    whenever f and b cannot overflow, as for depths >= 0 (with f and b of one sign, |f| + |b|
    rounds as |f + b|; otherwise both tests fail, unless f = b = 0). The ideal depth is smooth
    almost everywhere, so the one-sided choice is only made on the few pixels that are not."""
    height, width = z.shape
    size = z.size
    shift = width if axis == 0 else 1
    flat = z.reshape(-1)
    step = np.empty(size + shift, z.dtype)
    step[:shift] = step[size:] = np.nan
    np.subtract(flat[shift:], flat[:-shift], out=step[shift:size])
    if axis == 1:
        step[::width] = np.nan  # a row's first pixel has no left neighbour
    forward, backward = step[shift:], step[:size]
    central = np.add(forward, backward)
    central *= np.float32(0.5)
    spread = np.subtract(forward, backward)
    np.abs(spread, out=spread)
    smooth = spread <= np.abs(central)  # False where a side is NaN
    rough = np.flatnonzero(~smooth)
    f, b = forward[rough], backward[rough]
    central[rough] = np.where((np.abs(b) < np.abs(f)) | np.isnan(f), b, f)
    return central.reshape(height, width)


def incidence_cosine(z: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """|cos| (H, W) of the angle between each pixel's ray and the surface normal, from the
    z-depth image alone. For a pinhole with f = fx = fy, the surface p = z (x~, y~, 1) has the
    normal n ~ (-f z_u, -f z_v, f (x~ z_u + y~ z_v) + z) with n . (x~, y~, 1) = z, so
    cos = z / (|n| |ray|), with z_u and z_v the pixel differences of _smooth_side_difference.
    1 where no normal can be estimated (an isolated pixel). Computed in place in the buffers of
    z_u and z_v."""
    rays, ray_length = _ray_geometry(intrinsics)
    f = np.float32(intrinsics.fx)
    z_u = _smooth_side_difference(z, 1)
    z_v = _smooth_side_difference(z, 0)
    n_z = rays[0] * z_u
    n_z += rays[1] * z_v
    n_z *= f
    n_z += z
    norm = np.multiply(z_u, z_u, out=z_u)
    norm += np.multiply(z_v, z_v, out=z_v)
    norm *= f * f
    norm += np.multiply(n_z, n_z, out=n_z)
    np.sqrt(norm, out=norm)
    norm *= ray_length
    with np.errstate(invalid="ignore", divide="ignore"):
        cosine = np.divide(z, norm, out=norm)
    return np.fmin(cosine, np.float32(1), out=cosine)  # NaN (no normal) and rounding above 1 -> 1


def _range_jumps(distance: np.ndarray, shift: int) -> np.ndarray:
    """|distance[k] - distance[k - shift]| on the flat image, of length size + shift, NaN where
    pixel k - shift is off the image (along u, shift 1, also across a row's start): pixel k's
    jump to its neighbour at -shift is jumps[k], to its neighbour at +shift jumps[k + shift]."""
    size, width = distance.size, distance.shape[1]
    flat = distance.reshape(-1)
    jumps = np.empty(size + shift, distance.dtype)
    jumps[:shift] = jumps[size:] = np.nan
    np.abs(np.subtract(flat[shift:], flat[:-shift], out=jumps[shift:size]), out=jumps[shift:size])
    if shift == 1:
        jumps[::width] = np.nan
    return jumps


def _mix_edge_pixels(distance, signal, params: Sr4000Params, rng: np.random.Generator) -> None:
    """Mixed pixels at depth discontinuities, in place on distance and signal. A pixel is on an
    edge when the range jump to a 4-neighbour exceeds the jump to the opposite neighbour by more
    than the threshold (a steep but continuous surface, whose jumps grow smoothly, is no edge).
    It is covered by its own surface for a fraction w ~ U(0.5, 1) (the edge lies between the two
    pixel centres) and by the neighbour's surface for 1 - w, and measures the phase and
    magnitude of the sum of the two returns.

    The excess never exceeds the jump, so only the few pixels with a jump above the threshold
    are candidates; the excess test runs on those alone."""
    width = distance.shape[1]
    threshold = np.float32(params.mixed_edge_threshold_m)
    size = distance.size
    jumps_v, jumps_u = _range_jumps(distance, width), _range_jumps(distance, 1)
    large_v, large_u = jumps_v > threshold, jumps_u > threshold  # False where NaN
    candidate = large_v[:size] | large_v[width:]
    candidate |= large_u[:size]
    candidate |= large_u[1:]
    pixels = np.flatnonzero(candidate)
    # Up, down, left, right: k ^ 1 is the opposite of k.
    jumps = (jumps_v[pixels], jumps_v[pixels + width], jumps_u[pixels], jumps_u[pixels + 1])
    largest = np.full(pixels.size, threshold)
    direction = np.full(pixels.size, -1, np.intp)
    for k, jump in enumerate(jumps):
        excess = jump - np.fmax(jumps[k ^ 1], np.float32(0))  # no opposite neighbour: excess = jump
        larger = excess > largest  # False where this neighbour is NaN
        np.fmax(largest, excess, out=largest)
        direction[larger] = k
    on_edge = direction >= 0
    edge, direction = pixels[on_edge], direction[on_edge]
    if edge.size == 0:
        return
    other = edge + np.array([-width, width, -1, 1])[direction]
    flat_distance, flat_signal = distance.reshape(-1), signal.reshape(-1)
    d_own, a_own = flat_distance[edge].astype(float), flat_signal[edge].astype(float)
    d_other, a_other = flat_distance[other].astype(float), flat_signal[other].astype(float)
    w = rng.uniform(0.5, 1.0, edge.size)
    phase_per_metre = 2.0 * math.pi / params.unambiguous_range_m
    # The sum of the two returns, its phase taken relative to the pixel's own surface so that
    # wrapping is left to the phase_wrap stage.
    mixed = w * a_own + (1.0 - w) * a_other * np.exp(1j * phase_per_metre * (d_other - d_own))
    flat_distance[edge] = d_own + np.angle(mixed) / phase_per_metre
    flat_signal[edge] = np.abs(mixed)


def apply_sr4000_errors(
    depth_ideal,
    intrinsics: CameraIntrinsics,
    params: Sr4000Params,
    rng: np.random.Generator,
    reflectivity=1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """(depth_m, amplitude), both (H, W) of the input's float dtype (computed in float32): an
    SR4000-like measurement of the ideal z-depth image `depth_ideal` (NaN/inf/<=0 = no return).

    `reflectivity` is a scalar or an (H, W) image in [0, 1]. Every random draw comes from `rng`
    (seed it for reproducible frames); the fixed pattern comes from params.fixed_pattern_seed.
    Invalid output pixels are NaN; their amplitude is still reported (0 where nothing returns).

    Each stage works in place on full-frame float32 buffers; the pixels without a return (few,
    usually) are set by index rather than with a full-frame np.where.
    """
    depth = validate_depth(depth_ideal, intrinsics, "depth_ideal")
    if not isinstance(rng, np.random.Generator):
        raise ValueError("apply_sr4000_errors needs a numpy Generator, e.g. np.random.default_rng(seed)")
    reflectivity = np.asarray(reflectivity, dtype=np.float32)
    if reflectivity.shape not in ((), depth.shape):
        raise ValueError(f"reflectivity must be a scalar or of shape {depth.shape}, got {reflectivity.shape}")
    out_dtype = np.float64 if depth.dtype == np.float64 else np.float32
    _, ray_length = _ray_geometry(intrinsics)
    no_return = np.flatnonzero(~((depth > 0) & (depth < np.inf)))  # NaN in z, so NaN to the end
    z = depth.astype(np.float32, order="C")
    z.reshape(-1)[no_return] = np.nan
    distance = z * ray_length  # radial, along the ray

    signal = incidence_cosine(z, intrinsics)
    signal *= np.float32(params.amplitude_white_at_1m) * reflectivity
    with np.errstate(invalid="ignore"):
        signal /= np.multiply(distance, distance, out=z)  # z is not needed any more
    signal.reshape(-1)[no_return] = 0

    if params.mixed_pixels:
        _mix_edge_pixels(distance, signal, params, rng)
    measured = distance  # from here on, in place
    if params.wiggling_amplitude_m != 0:
        period = params.wiggling_period_m or params.unambiguous_range_m / 4.0
        phase = np.float32(2.0 * math.pi / period) * distance
        phase += np.float32(params.wiggling_phase_rad)
        wiggle = np.sin(phase, out=phase)
        wiggle *= np.float32(params.wiggling_amplitude_m)
        measured += wiggle
    if params.fixed_pattern_sigma_m != 0:
        measured += fixed_pattern_offsets(params, depth.shape)
    if params.noise_sigma_ref_m != 0:
        sigma = noise_sigma(params, signal).astype(np.float32, copy=False)
        noise = rng.standard_normal(depth.shape, dtype=np.float32)
        noise *= sigma
        measured += noise
    if params.phase_wrap:
        # np.mod leaves 0 < d < c/2f as it is: apply it only to the other pixels (NaN stays).
        range_m = np.float32(params.unambiguous_range_m)
        wrap = np.flatnonzero((measured <= 0) | (measured >= range_m))
        flat = measured.reshape(-1)
        flat[wrap] = np.mod(flat[wrap], range_m)

    with np.errstate(invalid="ignore"):
        valid = (measured > 0) & (signal >= params.min_signal_amplitude)  # False where no return
    if params.amplitude_distance_compensated:
        amplitude = signal * measured
        amplitude *= measured
        amplitude.reshape(-1)[no_return] = 0
    else:
        amplitude = signal
    depth_out = np.divide(measured, ray_length, out=measured)
    depth_out[~valid] = np.nan
    return depth_out.astype(out_dtype, copy=False), amplitude.astype(out_dtype, copy=False)
