"""The oracle of a scenario (drake_srs.trial_oracle): its times are the monitor's, its objects
move as the simulation moves them, and at the held arm angle ψ0 its clearance is the blind
arm's ground truth (a blind simulation's timeseries.csv), on Fig. 7 and on a scene with a
sphere, a capsule, a moving box and a rotated static table."""

import csv
import math

import numpy as np
import pytest

from drake_srs.oracle import BoxObject, CapsuleObject, SphereObject
from drake_srs.scenario import load_scenario
from drake_srs.simulation import simulate
from drake_srs.trial_oracle import monitor_times, objects_of, oracle_of

SCENE = [
    "duration_s=1.0",
    "obstacles=[{name: hand, shape: sphere, radius_m: 0.06,"
    "  waypoints: [{time_s: 0.0, position_m: [0.25, -0.6, 0.69]}, {time_s: 0.8, position_m: [0.25, -0.2, 0.69]}]},"
    " {name: arm2, shape: capsule, radius_m: 0.05, length_m: 0.3,"
    "  waypoints: [{time_s: 0.0, position_m: [0.5, 0.5, 0.8]}]},"
    " {name: crate, shape: box, size_m: [0.1, 0.12, 0.14],"
    "  waypoints: [{time_s: 0.0, position_m: [0.25, 0.0, 1.2]}, {time_s: 0.8, position_m: [0.25, 0.0, 0.95]}]}]",
    "static=[{name: table, position_m: [0.6, 0.0, 0.1], rpy_rad: [0.0, 0.0, 0.3], size_m: [0.4, 0.6, 0.04]}]",
]
"""Fig. 7's held flange among four objects, none touching the arm's start."""


def blind_run(tmp_path_factory, name, overrides=()):
    """A blind simulation's time series (columns as arrays), stopped at contact."""
    out = tmp_path_factory.mktemp(name)
    simulate(load_scenario("fig7_from_right", ["avoidance=false", *overrides]), out, replay=False, progress=None,
             camera="off", plots=False, stop_at_contact=True)
    with open(out / "timeseries.csv") as file:
        rows = list(csv.DictReader(file))
    return {key: np.array([float(row[key]) for row in rows]) for key in rows[0]}


@pytest.fixture(scope="module")
def fig7_blind(tmp_path_factory):
    return blind_run(tmp_path_factory, "fig7_blind")


def test_fig7_is_avoidable_and_its_held_clearance_is_the_blind_runs(fig7_blind):
    scenario = load_scenario("fig7_from_right")
    verdict = oracle_of(scenario)
    assert verdict.avoidable and verdict.latest_start_s is not None and verdict.best_min_clearance_m > 0
    times = fig7_blind["time_s"]
    np.testing.assert_allclose(verdict.times[:len(times)], times, atol=1e-9)  # the monitor's samples
    held = verdict.clearance[:len(times), 0]
    assert verdict.exact[:, 0].all()
    np.testing.assert_allclose(held, fig7_blind["min_clearance_m"], atol=1e-5)  # measured: 5e-10
    assert fig7_blind["min_clearance_m"][-1] < 0  # the blind arm is hit: the oracle's verdict matters


def test_monitor_times_cover_the_duration_at_the_monitor_period():
    scenario = load_scenario("fig7_from_right", ["rates.monitor_period_s=0.01", "duration_s=0.5"])
    np.testing.assert_allclose(monitor_times(scenario), np.arange(51) * 0.01)


def test_objects_move_through_their_waypoints_held_outside():
    scenario = load_scenario("fig7_from_right", SCENE)
    times = np.array([0.0, 0.4, 0.8, 1.0])
    hand, arm2, crate, table = objects_of(scenario, times)
    assert isinstance(hand, SphereObject) and isinstance(arm2, CapsuleObject) and isinstance(crate, BoxObject)
    assert [o.name for o in (hand, arm2, crate, table)] == ["hand", "arm2", "crate", "table"]
    np.testing.assert_allclose(hand.centres[:, 1], [-0.6, -0.4, -0.2, -0.2])
    assert arm2.half_length == pytest.approx(0.15) and arm2.axis == (0.0, 0.0, 1.0)
    np.testing.assert_allclose(crate.centres[:, 2], [1.2, 1.075, 0.95, 0.95])
    assert table.centres is None and table.X_WB[:3, 3].tolist() == [0.6, 0.0, 0.1]
    yaw = table.X_WB[:3, :3]
    np.testing.assert_allclose(yaw[:2, :2], [[math.cos(0.3), -math.sin(0.3)], [math.sin(0.3), math.cos(0.3)]])


def test_every_objects_held_clearance_is_the_blind_runs(tmp_path_factory):
    series = blind_run(tmp_path_factory, "scene_blind", SCENE)
    verdict = oracle_of(load_scenario("fig7_from_right", SCENE), psi_step_rad=math.radians(5.0), exact_grid=True)
    n = len(series["time_s"])
    for m, name in enumerate(["hand", "arm2", "crate", "table"]):
        np.testing.assert_allclose(verdict.object_clearance[:n, 0, m], series[f"clearance_{name}_m"], atol=1e-5,
                                   err_msg=name)
