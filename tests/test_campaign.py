"""Campaigns: loading (errors naming the key and the file) and drawing trials (a function of
the campaign and the index alone, inside the campaign's distributions, physically sensible)."""

import dataclasses
import math

import numpy as np
import pytest

from drake_srs.campaign import (APPROACH_LINKS, DEFAULT_CAMPAIGNS, FLOOR_MARGIN_M, START_CLEARANCE_M, campaign_names,
                                draw_trial, load_campaign)
from drake_srs.control import PoseTrajectory
from drake_srs.faults import FAULT_KINDS
from drake_srs.kinematics import PA10, Config, capsules_in_world, solve_ik
from drake_srs.perception.self_filter import point_capsule_clearance
from drake_srs.scenario import ScenarioError

SHIPPED = ("elbow_sides", "whole_arm")
DRAWN = 40
"""Trials drawn per shipped campaign in the distribution tests."""


@pytest.fixture(scope="module")
def drawn() -> dict:
    """campaign name -> (campaign, its first DRAWN trials)."""
    return {name: (campaign := load_campaign(name), [draw_trial(campaign, i) for i in range(DRAWN)])
            for name in SHIPPED}


def test_the_shipped_campaigns_load():
    assert set(SHIPPED) <= set(campaign_names())
    for name in SHIPPED:
        campaign = load_campaign(name)
        assert campaign.name == name and campaign.trials >= 500


def test_a_trial_is_a_function_of_the_campaign_and_its_index_alone():
    campaign = load_campaign("whole_arm")
    later = [draw_trial(campaign, i) for i in (3, 1, 3)]
    assert later[0].parameters == later[2].parameters and later[0].scenario == later[2].scenario
    assert later[0].parameters != later[1].parameters
    reseeded = load_campaign("whole_arm", ["seed=12"])
    assert draw_trial(reseeded, 3).parameters != later[0].parameters


def _centre(obstacle, t: float) -> np.ndarray:
    times = [w.time_s for w in obstacle.waypoints]
    points = np.array([w.position_m for w in obstacle.waypoints])
    return np.array([np.interp(t, times, points[:, i]) for i in range(3)])


@pytest.mark.parametrize("name", SHIPPED)
def test_trials_stay_inside_their_campaign(drawn, name):
    campaign, trials = drawn[name]
    for trial in trials:
        scenario, parameters = trial.scenario, trial.parameters
        assert scenario.avoidance and scenario.duration_s == campaign.duration_s
        low, high = campaign.objects.count
        assert low <= len(scenario.obstacles) == len(parameters["objects"]) <= high
        for obstacle, drawn_object in zip(scenario.obstacles, parameters["objects"]):
            assert drawn_object["link"] in campaign.approach.links
            assert obstacle.shape in campaign.objects.shapes
            speed = drawn_object["speed_m_s"]
            assert campaign.approach.speed_m_s[0] <= speed <= campaign.approach.speed_m_s[1]
            assert any(a <= drawn_object["azimuth_deg"] <= b for a, b in campaign.approach.azimuth_deg)
            # the object moves at its speed on the way in
            path = np.array([w.position_m for w in obstacle.waypoints])
            times = np.array([w.time_s for w in obstacle.waypoints])
            legs = np.linalg.norm(np.diff(path, axis=0), axis=1) / np.diff(times)
            assert np.all((legs < 1e-9) | np.isclose(legs, speed)), legs
        latency = scenario.rates.camera_latency_s
        assert campaign.camera.latency_s[0] <= latency <= campaign.camera.latency_s[1]
        horizontal = np.hypot(*(np.subtract(scenario.camera.position_m, campaign.camera.look_at_m)[:2]))
        assert campaign.camera.distance_m[0] - 1e-9 <= horizontal <= campaign.camera.distance_m[1] + 1e-9


@pytest.mark.parametrize("name", SHIPPED)
def test_every_object_stays_above_the_floor(drawn, name):
    for trial in drawn[name][1]:
        for obstacle in trial.scenario.obstacles:
            lowest = min(w.position_m[2] for w in obstacle.waypoints)
            reach = {"sphere": obstacle.radius_m, "capsule": obstacle.radius_m + obstacle.length_m / 2,
                     "box": obstacle.size_m[2] / 2}[obstacle.shape]
            assert lowest - reach >= FLOOR_MARGIN_M - 1e-9, trial.index


@pytest.mark.parametrize("name", SHIPPED)
def test_no_object_starts_in_contact_with_the_arm(drawn, name):
    for trial in drawn[name][1]:
        task = trial.scenario.task
        q = solve_ik(PA10, PoseTrajectory(task.waypoints).pose(0.0), task.psi_nominal_rad, Config(*task.config))
        arm = capsules_in_world(PA10, q)
        for obstacle in trial.scenario.obstacles:
            reach = {"sphere": obstacle.radius_m, "capsule": obstacle.radius_m + obstacle.length_m / 2,
                     "box": np.linalg.norm(obstacle.size_m) / 2}[obstacle.shape]
            start = obstacle.waypoints[0].position_m
            assert np.min(point_capsule_clearance(start, *arm)) - reach >= START_CLEARANCE_M - 1e-9, trial.index


@pytest.mark.parametrize("name", SHIPPED)
def test_the_task_is_reachable_at_the_nominal_arm_angle_throughout(drawn, name):
    for trial in drawn[name][1]:
        task = trial.scenario.task
        trajectory = PoseTrajectory(task.waypoints)
        for t in np.linspace(0, trial.scenario.duration_s, 41):
            assert solve_ik(PA10, trajectory.pose(t), task.psi_nominal_rad, Config(*task.config)) is not None


def test_a_slow_object_starts_far_enough_and_arrives_later():
    campaign = load_campaign("whole_arm", ["approach.speed_m_s=[0.1, 0.1]", "approach.arrive_s=[1.0, 1.0]"])
    for trial in (draw_trial(campaign, i) for i in range(10)):
        for drawn_object in trial.parameters["objects"]:
            assert drawn_object["travel_m"] == pytest.approx(campaign.approach.min_travel_m)
            assert drawn_object["arrive_s"] == pytest.approx(0.2 + campaign.approach.min_travel_m / 0.1)


def test_a_sphere_ends_its_approach_at_the_drawn_gap_from_the_aimed_point(drawn):
    campaign, trials = drawn["elbow_sides"]
    for trial in trials:
        (obstacle,), (drawn_object,) = trial.scenario.obstacles, trial.parameters["objects"]
        centre = _centre(obstacle, drawn_object["arrive_s"])
        gap = np.linalg.norm(centre - drawn_object["target_m"]) - obstacle.radius_m
        assert gap == pytest.approx(drawn_object["gap_m"], abs=1e-9)
        assert campaign.approach.gap_m[0] <= gap <= campaign.approach.gap_m[1] + 1e-9
        assert abs(drawn_object["elevation_deg"]) <= 15 + 1e-9


def test_whole_arm_draws_every_link_shape_task_and_sometimes_two_objects_and_a_table():
    campaign = load_campaign("whole_arm")
    trials = [draw_trial(campaign, i) for i in range(150)]
    links = {o["link"] for t in trials for o in t.parameters["objects"]}
    shapes = {o["shape"] for t in trials for o in t.parameters["objects"]}
    assert links == set(APPROACH_LINKS) and shapes == {"sphere", "capsule", "box"}
    assert {t.parameters["task"]["kind"] for t in trials} == {"held", "line"}
    assert any(len(t.scenario.obstacles) == 2 for t in trials)
    tables = [t for t in trials if t.parameters["table"] is not None]
    assert 0.15 * len(trials) < len(tables) < 0.45 * len(trials)
    elevations = [o["elevation_deg"] for t in trials for o in t.parameters["objects"]]
    assert max(elevations) > 60, "no approach from above"


def test_the_table_is_below_the_blind_arm():
    campaign = load_campaign("whole_arm", ["objects.table_probability=1.0"])
    trial = draw_trial(campaign, 0)
    table = next(s for s in trial.scenario.static if s.name == "table")
    top = table.position_m[2] + table.size_m[2] / 2
    assert top == pytest.approx(trial.parameters["table"]["top_z_m"])
    flange_z = min(w.position_m[2] for w in trial.scenario.task.waypoints)
    assert top < flange_z - campaign.objects.table_gap_m[0] + 1e-9


def test_no_table_stands_in_the_floor_band_and_the_other_draws_stay():
    campaign = load_campaign("whole_arm", ["objects.table_probability=1.0"])
    with_tables = dataclasses.replace(campaign, objects=dataclasses.replace(campaign.objects, table_min_top_m=-math.inf))
    low = 0
    for index in range(40):
        trial, unbounded = draw_trial(campaign, index), draw_trial(with_tables, index)
        top = unbounded.parameters["table"]["top_z_m"]
        assert trial.parameters["camera"] == unbounded.parameters["camera"]
        assert trial.parameters["seed"] == unbounded.parameters["seed"]
        if top < campaign.objects.table_min_top_m:
            low += 1
            assert trial.parameters["table"] is None
            assert not any(s.name == "table" for s in trial.scenario.static)
        else:
            assert trial.parameters["table"]["top_z_m"] == top
    assert low > 0, "no drawn table fell in the floor band: the test proves nothing"


def test_a_faulty_trial_sets_its_faults():
    campaign = load_campaign("elbow_sides", ["faults.probability=1.0"])
    kinds = {}
    for i in range(40):
        trial = draw_trial(campaign, i)
        kinds[trial.parameters["fault"]] = trial.scenario.faults
    assert set(kinds) <= set(FAULT_KINDS) and len(kinds) >= 5
    for kind, faults in kinds.items():
        if kind.startswith("corrupt_"):
            assert faults.corruption == kind[len("corrupt_"):] and faults.corrupt_probability > 0
        elif kind == "stale":
            assert faults.stale_start_s >= 0 and faults.stale_duration_s > 0
        elif kind == "dropped":
            assert faults.drop_probability > 0
        else:
            assert faults.late_probability > 0 and 0 < faults.late_by_s < trial.scenario.rates.camera_period_s
    assert draw_trial(load_campaign("elbow_sides"), 0).parameters["fault"] is None


# --- bad campaigns -----------------------------------------------------------------------------

@pytest.mark.parametrize("override, message", [
    ("approach.speed_m_s=[1.0, 0.5]", r"'approach\.speed_m_s' must be a range"),
    ("approach.links=[elbow, knee]", r"'approach\.links' must be some of"),
    ("objects.shapes=[cube]", r"'objects\.shapes' must be some of"),
    ("objects.table_probability=2", r"'objects\.table_probability' must be in \[0, 1\]"),
    ("faults.kinds=[gremlins]", r"'faults\.kinds' must be some of"),
    ("trials=0", r"'trials' must be >= 1"),
    ("approach.wings=2", r"unknown key 'approach\.wings'"),
    ("duration_s=soon", r"'duration_s' must be float"),
    ("base=no_such_scenario", r"'base': .*no scenario 'no_such_scenario'"),
    ("base.controller.d_st=-1", r"'base': .*controller"),
])
def test_a_bad_campaign_names_the_key_and_the_file(override, message):
    with pytest.raises(ScenarioError, match=message) as error:
        load_campaign("elbow_sides", [override])
    assert str(DEFAULT_CAMPAIGNS) in str(error.value)


def test_campaign_numbers_in_scientific_notation_are_floats():
    assert load_campaign("elbow_sides", ["approach.speed_m_s=[1e-1, 5e-1]"]).approach.speed_m_s == [0.1, 0.5]
    with pytest.raises(ScenarioError, match="'duration_s' must be a finite number"):
        load_campaign("elbow_sides", ["duration_s=.inf"])


def test_a_bad_campaign_file_names_the_file(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text("mine:\n  approach: {speed_m_s: [0.2]}\n")
    with pytest.raises(ScenarioError, match=rf"{path}.*'approach\.speed_m_s' must be a range"):
        load_campaign(f"{path}:mine")
    with pytest.raises(ScenarioError, match="no such campaigns file"):
        load_campaign(str(tmp_path / "missing.yaml"))
    with pytest.raises(ScenarioError, match="no campaign 'other'"):
        load_campaign(f"{path}:other")
    path.write_text("- a list\n")
    with pytest.raises(ScenarioError, match="maps names to campaigns"):
        load_campaign(str(path))


def test_elbow_sides_trials_come_from_the_side_at_the_papers_speeds(drawn):
    campaign, trials = drawn["elbow_sides"]
    for trial in trials:
        (drawn_object,) = trial.parameters["objects"]
        assert drawn_object["link"] == "elbow" and drawn_object["speed_m_s"] <= 0.5
        assert 70 <= abs(drawn_object["azimuth_deg"]) <= 110
        # the camera looks from the approach's side, as in Figs 7 and 8
        camera_azimuth = math.degrees(math.atan2(trial.scenario.camera.position_m[1] - campaign.camera.look_at_m[1],
                                                 trial.scenario.camera.position_m[0] - campaign.camera.look_at_m[0]))
        assert np.sign(camera_azimuth) == np.sign(drawn_object["azimuth_deg"])
