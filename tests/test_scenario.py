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
    assert scenario.obstacles[0].waypoints[2].position_m == [0.25, -0.10, 0.69]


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
        ("obstacles.0.waypoints=[{time_s: x}]", r"'obstacles\[0\].waypoints\[0\].time_s' must be float"),
        ("obstacles.0.shape=cube", r"'obstacles\[0\].shape' must be 'sphere', 'capsule' or 'box'"),
        ("duration_s=-1", "'duration_s' must be > 0"),
        ("task.config=[1, 0, 1]", "'task.config' must be three signs"),
        ("controller.K_i=0", "'controller': AvoidanceParams.K_i must be > 0"),
        ("perception.cube_size_m=-0.1", "'camera/perception': cube_size_m must be > 0"),
        ("obstacles.0.waypoints=[{time_s: 0.0, position_m: [.nan, 0.0, 0.5]}]",
         r"'obstacles\[0\].waypoints\[0\].position_m\[0\]' must be a finite number"),
        ("obstacles.0.waypoints=[{time_s: 0.0, position_m: [0.0, 0.5]}]", "need positions of 3 entries"),
        ("obstacles.0.shape=capsule", r"'obstacles\[0\].length_m' must be > 0 for a capsule"),
        ("obstacles=[{shape: box, size_m: [0.1, 0.0, 0.1]}]", r"'obstacles\[0\].size_m' must be 3 sizes > 0 for a box"),
        ("obstacles.1.radius_m=0.1", r"'obstacles' has 1 entries, '1' is not an index"),
        ("obstacles.0.name=E1", r"'obstacles\[0\].name' must be letters"),
        ("obstacles=[{name: a}, {name: a}]", "names must be unique"),
        ("obstacles=[]", "'obstacles' and 'static' hold no object"),
        ("static=[{size_m: [1.0, -1.0, 1.0]}]", r"'static\[0\].size_m' must be 3 sizes > 0"),
        ("static=[{shape: box}]", r"unknown key 'static\[0\].shape'"),
        ("obstacle.shape=sphere", "'obstacle' was replaced by 'obstacles' \\(a list"),
        ("rates.camera_period_s=0.0001", "'rates.camera_period_s' must be >= rates.robot_period_s"),
        ("avoidance", "expected key=value"),
        ("duration_s=.inf", "'duration_s' must be a finite number"),
        ("task.psi_nominal_rad=.nan", "'task.psi_nominal_rad' must be a finite number"),
        ("obstacles.0.radius_m=.inf", r"'obstacles\[0\].radius_m' must be a finite number"),
        ("camera.look_at_m=[1.6, -1.6, 1.3]", "'camera.look_at_m' must differ from camera.position_m"),
        ("camera.look_at_m=[1.6, -1.6, 0.0]", "not lie straight above or below it"),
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


def test_the_controller_section_mirrors_the_laws_params():
    """Same names, same defaults: the scenario's knobs are AvoidanceParams' fields (the paper's
    law) and, under whole_arm, WholeArmParams' (d_st is shared); the whole-arm law is the default."""
    import dataclasses

    from drake_srs.control import AvoidanceParams, WholeArmParams
    from drake_srs.scenario import Controller, WholeArm

    assert Controller().law == "whole_arm"
    defaults = AvoidanceParams()
    for knob in dataclasses.fields(Controller):
        if knob.name not in ("law", "whole_arm"):
            assert getattr(Controller(), knob.name) == getattr(defaults, knob.name), knob.name
    whole_arm = WholeArmParams()
    assert {f.name for f in dataclasses.fields(WholeArm)} == {f.name for f in dataclasses.fields(WholeArmParams)} - {"d_st"}
    for knob in dataclasses.fields(WholeArm):
        assert getattr(WholeArm(), knob.name) == getattr(whole_arm, knob.name), knob.name
    scenario = load_scenario("fig7_from_right", ["controller.d_st=0.2", "controller.whole_arm.stop_distance_m=0.08"])
    assert scenario.whole_arm_params().d_st == 0.2 and scenario.whole_arm_params().stop_distance_m == 0.08
    assert scenario.avoidance_params().d_st == 0.2


@pytest.mark.parametrize("override, key", [("controller.law=fast", "controller.law"),
                                           ("perception.max_obstacle_points=17", "perception.max_obstacle_points"),
                                           ("controller.whole_arm.stop_distance_m=0.5", "controller.whole_arm")])
def test_bad_law_settings_name_the_key(override, key):
    with pytest.raises(ScenarioError, match=key):
        load_scenario("fig7_from_right", [override])


def test_the_perception_section_reaches_the_camera_module():
    scenario = load_scenario("fig7_from_right", ["perception.cube_size_m=0.05", "perception.pixel_stride=2",
                                                 "perception.search_distance_m=0.7", "camera.width=320"])
    params = scenario.perception_params()
    assert params.cube_world.cube_size_m == 0.05 and params.cube_world.pixel_stride == 2
    assert params.obstacle.search_distance_m == 0.7 and params.intrinsics.width == 320
    assert not params.cube_world.count_blocks  # by default, cube by cube
    blocks = load_scenario("fig7_from_right", ["perception.conservative_count_blocks=true"]).perception_params()
    assert blocks.cube_world.count_blocks
    paper = load_scenario("fig7_from_right", ["perception.conservative_count_blocks=true", "controller.law=paper"])
    assert not paper.perception_params().cube_world.count_blocks  # the paper's law counts per cube
    for law, near_side in (("whole_arm", True), ("paper", False)):  # the paper's law: the paper's filter
        knobs = ["perception.conservative_keep_near_edges=true", f"controller.law={law}"]
        params = load_scenario("fig7_from_right", knobs).perception_params()
        assert params.jump_edge.keep_near_side == params.self_filter.ring_behind_outline == near_side


# --- several objects -------------------------------------------------------------------------

SCENE = """\
two_and_a_table:
  description: a hand, a box and a table
  obstacles:
    - {name: hand, shape: sphere, radius_m: 0.05, waypoints: [{time_s: 0.0, position_m: [0.3, -0.6, 0.7]}]}
    - shape: box
      size_m: [0.1, 0.2, 0.3]
      waypoints:
        - {time_s: 0.0, position_m: [0.3, 0.6, 0.7]}
        - {time_s: 1.0, position_m: [0.3, 0.4, 0.7]}
  static:
    - {name: table, position_m: [0.7, 0.0, 0.1], rpy_rad: [0.0, 0.0, 0.5], size_m: [0.4, 0.8, 0.04]}
    - {size_m: [0.1, 1.0, 1.0], position_m: [-0.6, 0.0, 0.5]}
"""


def test_several_obstacles_and_static_boxes_load_with_their_names(tmp_path):
    path = tmp_path / "scene.scenarios.yaml"
    path.write_text(SCENE)
    scenario = load_scenario(str(path))
    assert [o.shape for o in scenario.obstacles] == ["sphere", "box"]
    assert scenario.obstacles[1].size_m == [0.1, 0.2, 0.3] and len(scenario.obstacles[1].waypoints) == 2
    assert scenario.static[0].rpy_rad == [0.0, 0.0, 0.5] and scenario.static[1].size_m == [0.1, 1.0, 1.0]
    assert scenario.object_names() == ["hand", "obstacle_1", "table", "static_1"]  # moving, then static
    # An override reaches into one entry of a list and leaves the others as they were.
    changed = load_scenario(str(path), ["obstacles.1.size_m=[0.2, 0.2, 0.2]", "static.0.name=desk"])
    assert changed.obstacles[1].size_m == [0.2, 0.2, 0.2] and changed.obstacles[0] == scenario.obstacles[0]
    assert changed.object_names() == ["hand", "obstacle_1", "desk", "static_1"]
    assert changed.static[1] == scenario.static[1]


def test_a_static_only_scene_loads(tmp_path):
    path = tmp_path / "scene.scenarios.yaml"
    path.write_text("shelf:\n  obstacles: []\n  static: [{name: shelf, position_m: [0.5, 0.5, 0.5]}]\n")
    assert load_scenario(str(path)).object_names() == ["shelf"]


def test_the_removed_obstacle_key_names_its_replacement_and_the_file(tmp_path):
    path = tmp_path / "old.scenarios.yaml"
    path.write_text("old:\n  obstacle:\n    shape: sphere\n    radius_m: 0.06\n")
    with pytest.raises(ScenarioError, match="'obstacle' was replaced by 'obstacles'") as error:
        load_scenario(str(path))
    assert str(path) in str(error.value)


def test_numbers_in_scientific_notation_are_floats(tmp_path):
    assert load_scenario("fig7_from_right", ["duration_s=1e6"]).duration_s == 1e6
    path = tmp_path / "mine.scenarios.yaml"
    path.write_text("mine:\n  duration_s: 2E0\n  obstacles: [{radius_m: 6e-2}]\n")
    scenario = load_scenario(f"{path}:mine")
    assert scenario.duration_s == 2.0 and scenario.obstacles[0].radius_m == 0.06
    assert load_scenario("fig7_from_right", ["description=1e"]).description == "1e"  # not a number: a string
