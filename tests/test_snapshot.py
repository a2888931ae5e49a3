"""drake_srs.snapshot: the paper's Fig. 5 for one camera frame of a run (issue 12 item 2).

One frame of fig7_from_right is simulated and drawn once for the module (1.5 s: the hand,
on its way from y = -0.75 at 0.5 s to y = -0.10 at 2.0 s, is at y = -0.32, near the elbow)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from drake_srs.scenario import load_scenario
from drake_srs.snapshot import (
    ARM_PIXELS_LABEL,
    TITLES,
    TRUE_LABEL,
    capture,
    check_out_path,
    frame_time,
    snapshot,
    snapshot_figure,
    write_figure,
)
from drake_srs.snapshot import _summary as summary

TIME_S = 1.5


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("fig7_from_right")


@pytest.fixture(scope="module")
def snap(scenario):
    return capture(scenario, TIME_S)


@pytest.fixture(scope="module")
def figure(snap):
    return snapshot_figure(snap)


@pytest.fixture(scope="module")
def png(figure, tmp_path_factory):
    return write_figure(figure, tmp_path_factory.mktemp("snapshot") / "fig7.png")


def _panel(figure, key):
    (axis,) = [a for a in figure.axes if a.get_title().startswith(TITLES[key])]
    return axis


def test_the_figure_has_the_four_panels(figure):
    titles = [axis.get_title() for axis in figure.axes]
    for key, title in TITLES.items():
        assert sum(t.startswith(title) for t in titles) == 1, (key, titles)
    assert "fig7_from_right" in figure.get_suptitle() and "t = 1.500 s" in figure.get_suptitle()


def test_the_frame_is_the_camera_tick_nearest_the_time(scenario):
    assert frame_time(scenario, 1.5) == pytest.approx(1.5)
    assert frame_time(scenario, 1.509) == pytest.approx(1.5)
    assert frame_time(scenario, 1.511) == pytest.approx(1.52)
    assert frame_time(scenario, 0.0) == 0.0
    assert frame_time(scenario, scenario.duration_s) == pytest.approx(scenario.duration_s)
    slow = dataclasses.replace(scenario, rates=dataclasses.replace(scenario.rates, camera_period_s=0.3))
    assert frame_time(slow, 3.99) == pytest.approx(3.9)  # the tick nearest, 4.2 s, is past the run's end


@pytest.mark.parametrize("time_s", [-0.1, 4.01, math.nan, math.inf])
def test_a_time_outside_the_run_is_an_error_naming_time_s(scenario, time_s):
    with pytest.raises(ValueError, match="time_s"):
        frame_time(scenario, time_s)
    with pytest.raises(ValueError, match="time_s"):
        snapshot(scenario, time_s, "/nonexistent/never_written.png")  # before any work


def test_a_bad_out_path_is_an_error_naming_out_path(scenario, tmp_path):
    with pytest.raises(ValueError, match="out_path"):
        snapshot(scenario, 1.0, tmp_path / "snapshot.xyz")
    with pytest.raises(ValueError, match="out_path"):
        check_out_path(tmp_path)
    (tmp_path / "a_file").write_text("")
    with pytest.raises(ValueError, match="out_path"):
        check_out_path(tmp_path / "a_file" / "snapshot.png")


def test_the_depth_panel_shows_plausible_distances(snap, figure):
    (image,) = _panel(figure, "depth").get_images()
    depth = np.ma.masked_invalid(image.get_array())
    values = depth.compressed()
    assert len(values) > 0.9 * depth.size  # a few invalid pixels at most
    assert 0.5 < values.min() and values.max() < 8.0
    assert image.get_cmap().get_bad()[:3] == pytest.approx((0.6, 0.6, 0.6))  # invalid pixels grey
    assert np.array_equal(np.isnan(snap.depth_m), np.ma.getmaskarray(depth))


def test_the_self_filter_mask_marks_the_arm(snap, figure):
    arm = snap.arm_pixels
    assert 200 < arm.sum() < 0.5 * arm.size
    assert not (arm & snap.self_filter_keep).any() and (arm <= snap.jump_edge_keep).all()
    # the arm is nearer the camera than the room behind it
    assert np.nanmedian(snap.depth_m[arm]) < np.nanmedian(snap.depth_m[~arm]) - 0.5
    overlay = _panel(figure, "mask").get_images()[1].get_array()
    assert np.array_equal(np.ma.filled(overlay, 0) == 2, arm)
    labels = [h.get_label() for h in _panel(figure, "mask").get_legend().legend_handles]
    assert ARM_PIXELS_LABEL in labels and TRUE_LABEL in labels


def test_the_cube_world_loses_the_arm_in_the_self_filter(snap):
    with_arm = {tuple(i) for i in snap.cubes_with_arm.indices}
    without_arm = {tuple(i) for i in snap.cubes_without_arm.indices}
    assert without_arm < with_arm  # fewer points: no cube can appear, the arm's go
    assert len(with_arm) - len(without_arm) >= 5


def test_the_true_obstacle_projects_inside_the_image_where_the_hand_is_seen(snap, figure):
    hand = snap.objects_W["hand"]
    assert hand == pytest.approx([0.25, -0.75 + (TIME_S - 0.5) / 1.5 * 0.65, 0.69])
    assert snap.in_image(hand)
    (u, v), z = snap.project(hand)
    for key in ("mask", "depth"):
        (marker,) = [line for line in _panel(figure, key).get_lines() if line.get_label() == TRUE_LABEL]
        assert marker.get_xdata()[0] == pytest.approx(u) and marker.get_ydata()[0] == pytest.approx(v)
    height, width = snap.intrinsics.shape
    assert 0 <= u < width and 0 <= v < height
    # the hand's near face is what the pixel under its centre sees (radius 6 cm, SR4000 noise)
    assert snap.depth_m[round(v), round(u)] == pytest.approx(z - 0.06, abs=0.05)


def test_the_report_is_what_the_robot_module_was_shown(snap):
    p_W, radius, distance, tracked = snap.report_points()
    assert len(p_W) > 0 and (radius > 0).all()  # the whole-arm law's conservative balls
    assert np.linalg.norm(p_W[0] - snap.objects_W["hand"]) < 0.25  # near the hand, not the arm or the room
    assert snap.received_at_s == pytest.approx(TIME_S + 0.025)  # shown at t + T_c, sampled 5 ms on
    np.testing.assert_allclose(snap.received_W, p_W[0], atol=1e-9)  # the run's own frame, recomputed
    assert snap.true_clearance_m > 0


def test_the_png_is_not_blank(png):
    from matplotlib.image import imread

    pixels = imread(png)
    assert pixels.shape[0] > 800 and pixels.shape[1] > 1000
    rgb = np.round(pixels[..., :3] * 255).astype(np.uint32)
    colours = np.unique(rgb[..., 0] << 16 | rgb[..., 1] << 8 | rgb[..., 2])
    assert len(colours) > 100
    assert not list(png.parent.glob(".*"))  # no staging file left


def test_a_blind_scenario_still_renders_the_frame(tmp_path):
    blind = load_scenario("fig7_from_right", ["avoidance=false"])
    written = snapshot(blind, 0.1, tmp_path / "out" / "blind.png")
    assert written == tmp_path / "out" / "blind.png" and written.stat().st_size > 10_000
    snap = capture(blind, 0.1, q=np.zeros(7))  # given joints: nothing simulated
    assert snap.received_W is None and math.isnan(snap.true_clearance_m)
    assert snap.arm_pixels.any() and np.isfinite(snap.depth_m).mean() > 0.9
    assert "avoidance off" in summary(snap)
