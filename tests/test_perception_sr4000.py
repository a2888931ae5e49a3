"""The SR4000 error model: each error on its own, reproducibility, and the noise against the
temporal noise of four real SR4000 frames."""

import math

import numpy as np
import pytest
from tof_data import y1_sequence

from drake_srs.perception import CameraIntrinsics, Sr4000Params, apply_sr4000_errors, depth_to_points
from drake_srs.perception.scenes import look_at, render_depth
from drake_srs.perception.sr4000 import SPEED_OF_LIGHT, fixed_pattern_offsets, noise_sigma

CAMERA = CameraIntrinsics()
RAY_LENGTH = np.linalg.norm(depth_to_points(np.ones(CAMERA.shape, np.float32), CAMERA), axis=-1)


def wall(z_m: float) -> np.ndarray:
    return np.full(CAMERA.shape, z_m, np.float32)


def tilted_plane(distance_m: float, tilt_rad: float) -> np.ndarray:
    """A plane through (0, 0, distance) in C whose normal is tilted by tilt about C's y axis."""
    X_WC = look_at([0, 0, 0], [1, 0, 0])  # C's z is W's x, C's x is W's -y
    normal_W = [-math.cos(tilt_rad), math.sin(tilt_rad), 0.0]
    return render_depth(CAMERA, X_WC, planes=[([distance_m, 0, 0], normal_W)])


def step_scene() -> np.ndarray:
    """A wall at 3 m, and in front of it a 1.5 m plate over the left half of the image."""
    depth = wall(3.0)
    depth[:, :88] = 1.5
    return depth


def emulate(depth, params, seed=0, **kwargs):
    return apply_sr4000_errors(depth, CAMERA, params, np.random.default_rng(seed), **kwargs)


def test_unambiguous_range_is_c_over_2f():
    assert Sr4000Params().unambiguous_range_m == pytest.approx(9.993, abs=1e-3)
    assert Sr4000Params(modulation_frequency_hz=30e6).unambiguous_range_m == pytest.approx(SPEED_OF_LIGHT / 60e6)


def test_ideal_model_returns_the_input_depth_and_the_amplitude_law():
    depth, amplitude = emulate(wall(2.0), Sr4000Params.ideal(), reflectivity=0.5)
    np.testing.assert_allclose(depth, 2.0, rtol=1e-6)
    cosine = 1.0 / RAY_LENGTH  # a wall facing the camera: the angle between ray and axis
    np.testing.assert_allclose(amplitude, 3000.0 * 0.5 * cosine, rtol=1e-4)
    _, signal = emulate(wall(2.0), Sr4000Params.ideal(amplitude_distance_compensated=False), reflectivity=0.5)
    np.testing.assert_allclose(signal, 3000.0 * 0.5 * cosine / (2.0 * RAY_LENGTH) ** 2, rtol=1e-4)


@pytest.mark.parametrize("tilt_deg", [0.0, 30.0, 60.0, 75.0])
def test_amplitude_falls_with_the_cosine_of_incidence(tilt_deg):
    tilt = math.radians(tilt_deg)
    depth = tilted_plane(2.0, tilt)
    _, amplitude = emulate(depth, Sr4000Params.ideal())
    normal_C = np.array([-math.sin(tilt), 0.0, -math.cos(tilt)])  # W's (-cos, sin, 0) seen in C
    rays = depth_to_points(np.ones(CAMERA.shape, np.float32), CAMERA) / RAY_LENGTH[..., None]
    cosine = np.abs(rays @ normal_C)
    seen = np.isfinite(depth) & (depth < 6.0)
    np.testing.assert_allclose(amplitude[seen], 3000.0 * cosine[seen], rtol=0.03)
    seen[[0, -1], :] = seen[:, [0, -1]] = False  # inside, central differences: 1 %
    np.testing.assert_allclose(amplitude[seen], 3000.0 * cosine[seen], rtol=0.01)


def test_amplitude_is_zero_and_depth_nan_where_nothing_returns():
    depth = wall(2.0)
    depth[10, 10:13] = [np.nan, np.inf, 0.0]
    measured, amplitude = emulate(depth, Sr4000Params())
    assert np.all(np.isnan(measured[10, 10:13])) and np.all(amplitude[10, 10:13] == 0)


def test_noise_alone_has_the_calibrated_std():
    params = Sr4000Params.ideal(noise_sigma_ref_m=0.0035)
    frames = np.stack([emulate(wall(3.0), params, seed)[0] for seed in range(40)])
    _, amplitude = emulate(wall(3.0), params)
    signal = amplitude / (3.0 * RAY_LENGTH) ** 2
    expected = 0.0035 * 1000.0 / signal * (30e6 / 15e6)  # twice the 30 MHz noise at 15 MHz
    measured = (frames.std(axis=0, ddof=1) * RAY_LENGTH)  # radial std
    assert np.median(measured / expected) == pytest.approx(1.0, abs=0.05)
    assert np.all(np.abs(frames.mean(axis=0) - 3.0) < 5 * expected / RAY_LENGTH / math.sqrt(40))


def test_noise_grows_as_the_amplitude_falls():
    params = Sr4000Params.ideal(noise_sigma_ref_m=0.0035)
    bright = np.std([emulate(wall(3.0), params, s, reflectivity=1.0)[0] for s in range(20)], axis=0)
    dark = np.std([emulate(wall(3.0), params, s, reflectivity=0.25)[0] for s in range(20)], axis=0)
    assert np.median(dark / bright) == pytest.approx(4.0, rel=0.1)
    assert noise_sigma(params, 0.0) == pytest.approx(params.unambiguous_range_m / math.sqrt(12))


def test_wiggling_alone_is_a_sinusoid_in_distance():
    params = Sr4000Params.ideal(wiggling_amplitude_m=0.004)
    for z in (1.0, 1.6, 2.5, 4.0):
        depth, _ = emulate(wall(z), params)
        distance = z * RAY_LENGTH
        period = params.unambiguous_range_m / 4
        expected = distance + 0.004 * np.sin(2 * math.pi * distance / period)
        np.testing.assert_allclose(depth * RAY_LENGTH, expected, atol=2e-6)
    assert period == pytest.approx(2.498, abs=1e-3)


def test_fixed_pattern_is_the_same_every_frame_and_set_by_its_seed():
    params = Sr4000Params.ideal(fixed_pattern_sigma_m=0.003)
    first, _ = emulate(wall(2.0), params, seed=1)
    second, _ = emulate(wall(2.0), params, seed=2)
    np.testing.assert_array_equal(first, second)
    offset = first * RAY_LENGTH - 2.0 * RAY_LENGTH
    assert np.std(offset) == pytest.approx(0.003, rel=0.05)
    np.testing.assert_allclose(offset, fixed_pattern_offsets(params, CAMERA.shape), atol=2e-6)
    other, _ = emulate(wall(2.0), Sr4000Params.ideal(fixed_pattern_sigma_m=0.003, fixed_pattern_seed=7))
    assert not np.allclose(other, first)


def test_mixed_pixels_lie_between_foreground_and_background_at_the_edge_only():
    depth, _ = emulate(step_scene(), Sr4000Params.ideal(mixed_pixels=True))
    changed = np.abs(depth - step_scene()) > 1e-4
    assert changed.any()
    assert set(np.unique(np.nonzero(changed)[1])) <= {87, 88}  # the two columns at the edge
    assert np.all((depth[changed] > 1.5) & (depth[changed] < 3.0))
    # A column only partly covered by the other surface: the two edge columns straddle midway.
    assert np.all(depth[:, 87] < 2.25 + 1e-4) and np.all(depth[:, 88] > 1.5)


def test_mixed_pixels_leave_a_steep_continuous_surface_alone():
    depth = tilted_plane(2.0, math.radians(75.0))
    measured, _ = emulate(depth, Sr4000Params.ideal(mixed_pixels=True))
    returns = depth < 6.0  # beyond, the plane is so oblique that a pixel spans > 0.5 m of depth
    assert returns.mean() > 0.5
    np.testing.assert_allclose(measured[returns], depth[returns], rtol=1e-5)


def test_invalid_pixels_are_those_below_the_signal_threshold():
    depth = wall(3.0)
    reflectivity = np.linspace(0.05, 1.0, CAMERA.width, dtype=np.float32)[None, :].repeat(CAMERA.height, 0)
    params = Sr4000Params.ideal(min_signal_amplitude=100.0, amplitude_distance_compensated=False)
    measured, signal = emulate(depth, params, reflectivity=reflectivity)
    np.testing.assert_array_equal(np.isnan(measured), signal < 100.0)
    assert 0 < np.isnan(measured).mean() < 1


def test_phase_wraps_beyond_the_unambiguous_range():
    params = Sr4000Params.ideal(phase_wrap=True)
    depth, amplitude = emulate(wall(12.0), params)
    expected = np.mod(12.0 * RAY_LENGTH, params.unambiguous_range_m) / RAY_LENGTH
    np.testing.assert_allclose(depth, expected, rtol=1e-5)
    assert depth[72, 88] == pytest.approx(12.0 - params.unambiguous_range_m, abs=1e-3)
    # The distance-compensated amplitude uses the wrapped distance: wrapped pixels look dark.
    unwrapped_amplitude = emulate(wall(12.0), Sr4000Params.ideal())[1]
    np.testing.assert_allclose(amplitude, unwrapped_amplitude * (depth / 12.0) ** 2, rtol=1e-4)
    assert np.all(amplitude < 0.07 * unwrapped_amplitude)
    unwrapped, _ = emulate(wall(12.0), Sr4000Params.ideal())
    np.testing.assert_allclose(unwrapped, 12.0, rtol=1e-6)


def test_every_error_can_be_switched_off_alone():
    scene = step_scene()
    full, _ = emulate(scene, Sr4000Params(), seed=3)
    for off in (
        dict(noise_sigma_ref_m=0.0),
        dict(wiggling_amplitude_m=0.0),
        dict(fixed_pattern_sigma_m=0.0),
        dict(mixed_pixels=False),
    ):
        without, _ = emulate(scene, Sr4000Params(**off), seed=3)
        assert not np.allclose(without, full, equal_nan=True), off


def test_the_same_seed_gives_the_same_frame():
    scene = step_scene()
    a = emulate(scene, Sr4000Params(), seed=11)
    b = emulate(scene, Sr4000Params(), seed=11)
    c = emulate(scene, Sr4000Params(), seed=12)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.allclose(a[0], c[0], equal_nan=True)


def test_outputs_keep_the_input_float_type():
    depth, amplitude = emulate(wall(2.0).astype(np.float64), Sr4000Params())
    assert depth.dtype == amplitude.dtype == np.float64
    depth, amplitude = emulate(wall(2.0), Sr4000Params())
    assert depth.dtype == amplitude.dtype == np.float32


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match=r"\(144, 176\)"):
        emulate(np.ones((10, 10), np.float32), Sr4000Params())
    with pytest.raises(ValueError, match="Generator"):
        apply_sr4000_errors(wall(2.0), CAMERA, Sr4000Params(), None)
    with pytest.raises(ValueError, match="reflectivity"):
        emulate(wall(2.0), Sr4000Params(), reflectivity=np.ones(5))
    with pytest.raises(ValueError):
        Sr4000Params(modulation_frequency_hz=0.0)


MEDIAN_S_OVER_SIGMA = {4: 0.888, 8: 0.952}
"""Median of the sample std over sigma for n Gaussian samples: sqrt(median chi2(n-1) / (n-1))."""


def robust_temporal_sigma(frames: np.ndarray) -> np.ndarray:
    """Per-pixel sigma estimated from the std over the first axis (n frames)."""
    return frames.std(axis=0, ddof=1) / MEDIAN_S_OVER_SIGMA[len(frames)]


def test_emulated_noise_is_within_2x_of_the_real_sr4000_temporal_noise():
    frames = y1_sequence()
    distance = np.stack([f.distance for f in frames])
    z = np.stack([f.points_C[..., 2] for f in frames])
    amplitude = np.mean([f.amplitude for f in frames], axis=0)
    sigma_real = robust_temporal_sigma(distance)
    mean_distance = distance.mean(axis=0)
    usable = (z.min(axis=0) > 0.5) & (amplitude >= 100)  # no wrapped pixels, above the gate
    # The real frames: 30 MHz; the camera reports even its lowest-amplitude pixels.
    params = Sr4000Params(modulation_frequency_hz=30e6, phase_wrap=False, min_signal_amplitude=0.0)
    amplitude_edges = [100, 150, 200, 300, 400, 600, 800, 1200, 1600, 2400, 3500]
    distance_edges = np.arange(1.0, 5.01, 0.5)
    ratios = []
    for a0, a1 in zip(amplitude_edges[:-1], amplitude_edges[1:]):
        for r0, r1 in zip(distance_edges[:-1], distance_edges[1:]):
            in_bin = usable & (amplitude >= a0) & (amplitude < a1) & (mean_distance >= r0) & (mean_distance < r1)
            if in_bin.sum() < 30:
                continue
            a_c, r_c = np.median(amplitude[in_bin]), np.median(mean_distance[in_bin])
            # A face-on wall at r_c whose reported amplitude is a_c, seen 8 times.
            reflectivity = a_c / params.amplitude_white_at_1m
            emulated = np.stack([emulate(wall(r_c), params, seed, reflectivity=reflectivity)[0] for seed in range(8)])
            patch = (slice(64, 80), slice(80, 96))
            sigma_model = np.median(robust_temporal_sigma(emulated[:, patch[0], patch[1]] * RAY_LENGTH[patch]))
            ratios.append(np.median(sigma_real[in_bin]) / sigma_model)
    ratios = np.array(ratios)
    assert len(ratios) >= 40
    assert np.all((ratios > 0.5) & (ratios < 2.0)), np.round(ratios, 2)
