"""Scenarios: the shipped file loads, overrides go through the same loader, bad input names the
key and the file."""

import pytest

from drake_srs.scenario import DEFAULT_FILE, DEFAULT_SCENARIO, Scenario, ScenarioError, load_scenario, scenario_names


def test_every_shipped_scenario_loads_and_validates():
    names = scenario_names()
    assert {"fig7_from_right", "fig8_from_left", "line_with_crossing_forearm", "fig7_slow_camera"} <= set(names)
    assert DEFAULT_SCENARIO in names
    for name in names:
        scenario = load_scenario(name)
        assert isinstance(scenario, Scenario) and scenario.name == name and scenario.description


def test_slow_camera_variant_sets_the_papers_cycle():
    assert load_scenario("fig7_slow_camera").rates.camera_period_s == pytest.approx(0.1)
    assert load_scenario("fig7_from_right").rates.camera_period_s == pytest.approx(0.02)


def test_overrides_go_through_the_loader():
    scenario = load_scenario("fig7_from_right", ["rates.camera_period_s=0.05", "avoidance=false", "seed=7"])
    assert scenario.rates.camera_period_s == 0.05 and scenario.avoidance is False and scenario.seed == 7
    # Untouched values keep the file's.
    assert scenario.obstacle.waypoints[2].position_m == [0.25, -0.10, 0.69]


def test_a_scenario_file_by_path(tmp_path):
    path = tmp_path / "mine.scenarios.yaml"
    path.write_text("quick:\n  duration_s: 0.5\n  description: short\n")
    assert load_scenario(str(path)).duration_s == 0.5
    assert load_scenario(f"{path}:quick").name == "quick"


@pytest.mark.parametrize(
    "override, message",
    [
        ("rates.camera_perio=1", "unknown key 'rates.camera_perio'"),
        ("duration_s=abc", "'duration_s' must be float"),
        ("seed=1.5", "'seed' must be int"),
        ("task.waypoints=3", "'task.waypoints' must be a list"),
        ("obstacle.waypoints=[{time_s: x}]", r"'obstacle.waypoints\[0\].time_s' must be float"),
        ("obstacle.shape=cube", "'obstacle.shape' must be 'sphere' or 'capsule'"),
        ("duration_s=-1", "'duration_s' must be > 0"),
        ("task.config=[1, 0, 1]", "'task.config' must be three signs"),
        ("controller.K_i=0", "'controller': AvoidanceParams.K_i must be > 0"),
        ("perception.cube_size_m=-0.1", "'camera/perception': cube_size_m must be > 0"),
        ("obstacle.waypoints=[{time_s: 0.0, position_m: [.nan, 0.0, 0.5]}]", "need finite times and positions"),
        ("obstacle.shape=capsule", "'obstacle.length_m' must be > 0 for a capsule"),
        ("rates.camera_period_s=0.0001", "'rates.camera_period_s' must be >= rates.robot_period_s"),
        ("avoidance", "expected key=value"),
    ],
)
def test_bad_overrides_name_the_key_and_the_file(override, message):
    with pytest.raises(ScenarioError, match=message) as error:
        load_scenario("fig7_from_right", [override])
    assert str(DEFAULT_FILE) in str(error.value) or "--set" in str(error.value)


def test_bad_file_names_the_key_and_the_file(tmp_path):
    path = tmp_path / "bad.scenarios.yaml"
    path.write_text("oops:\n  rates:\n    camera_hz: 50\n")
    with pytest.raises(ScenarioError, match=rf"{path}.*'oops'.*unknown key 'rates.camera_hz'"):
        load_scenario(str(path))
    path.write_text("- not a mapping\n")
    with pytest.raises(ScenarioError, match="maps names to scenarios"):
        load_scenario(str(path))
    with pytest.raises(ScenarioError, match="no such scenarios file"):
        load_scenario(str(tmp_path / "missing.yaml"))
    with pytest.raises(ScenarioError, match="no scenario 'nope'"):
        load_scenario("nope")


def test_the_controller_section_mirrors_avoidance_params():
    """Same names, same defaults: the scenario's knobs are AvoidanceParams' fields."""
    import dataclasses

    from drake_srs.control import AvoidanceParams
    from drake_srs.scenario import Controller

    defaults = AvoidanceParams()
    for knob in dataclasses.fields(Controller):
        assert getattr(Controller(), knob.name) == getattr(defaults, knob.name), knob.name


def test_the_perception_section_reaches_the_camera_module():
    scenario = load_scenario("fig7_from_right", ["perception.cube_size_m=0.05", "perception.pixel_stride=2",
                                                 "perception.search_distance_m=0.7", "camera.width=320"])
    params = scenario.perception_params()
    assert params.cube_world.cube_size_m == 0.05 and params.cube_world.pixel_stride == 2
    assert params.obstacle.search_distance_m == 0.7 and params.intrinsics.width == 320
