"""Warnings for a scene that starts wrong: an object in contact with the arm, a camera inside an
object; logged by a run, which goes on."""

import logging

import pytest

from drake_srs.diagram import initial_configuration
from drake_srs.kinematics import PA10, elbow_position
from drake_srs.scenario import load_scenario
from drake_srs.scene_checks import bounding_radius, start_warnings


def test_the_shipped_scenarios_start_clean():
    for name in ("fig7_from_right", "fig8_from_left", "line_with_crossing_forearm", "fig7_slow_camera"):
        scenario = load_scenario(name)
        assert start_warnings(scenario, initial_configuration(scenario)) == [], name


def test_an_object_at_the_elbow_and_a_camera_inside_an_object_are_warned_of():
    scenario = load_scenario("fig7_from_right")
    elbow = elbow_position(PA10, initial_configuration(scenario)).tolist()
    at_elbow = load_scenario("fig7_from_right", [f"obstacles.0.waypoints=[{{time_s: 0, position_m: {elbow}}}]"])
    (warning,) = start_warnings(at_elbow, initial_configuration(at_elbow))
    assert "'hand' may start in contact with the arm" in warning
    camera = scenario.camera.position_m
    around_camera = load_scenario("fig7_from_right", [f"static=[{{name: crate, position_m: {camera}, size_m: [1, 1, 1]}}]"])
    assert any("inside static box 'crate'" in w for w in start_warnings(around_camera, initial_configuration(scenario)))


def test_bounding_radius_holds_each_shape():
    assert bounding_radius("sphere", 0.1, 0.0, None) == 0.1
    assert bounding_radius("capsule", 0.1, 0.4, None) == pytest.approx(0.3)
    assert bounding_radius("box", 0.0, 0.0, [0.2, 0.2, 0.1]) == pytest.approx(0.15)


def test_a_run_logs_the_warning_and_goes_on(tmp_path, caplog):
    from drake_srs.simulation import run

    scenario = load_scenario("fig7_from_right", ["duration_s=0.1", "avoidance=false"])
    elbow = elbow_position(PA10, initial_configuration(scenario)).tolist()
    scenario = load_scenario("fig7_from_right", ["duration_s=0.1", "avoidance=false",
                                                 f"obstacles.0.waypoints=[{{time_s: 0, position_m: {elbow}}}]"])
    with caplog.at_level(logging.WARNING, logger="drake_srs.simulation"):
        done = run(scenario, camera="off")
    assert "may start in contact with the arm" in caplog.text and done.figures["collision"]
