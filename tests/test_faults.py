"""Faults in the running loop (issue 10, item 6): the seeded fault plan, each corruption through
the real camera chain (rejected: a blank frame is not free space), and short simulations in
which the robot module's camera watchdog trips on a stale or blank camera, pauses the task,
holds the arm angle and resumes — while no fault ever makes an exception escape the simulation
loop, and a blind run never trips."""

import dataclasses
import logging

import numpy as np
import pytest

from drake_srs.camera_scene import build_camera_scene
from drake_srs.diagram import initial_configuration
from drake_srs.faults import CORRUPTIONS, FAULT_KINDS, FaultPlan, corrupt_depth, no_valid_return
from drake_srs.ground_truth import columns
from drake_srs.scenario import Faults, ScenarioError, load_scenario
from drake_srs.signals import OBSTACLE_REPORT
from drake_srs.simulation import run

T_C = 0.020
SMALL = ["camera.width=44", "camera.height=36", "duration_s=0.6"]
STALE_FROM_S, STALE_FOR_S = 0.2, 0.16


def test_the_fault_plan_is_reproducible_and_has_the_asked_rates():
    faults = Faults(drop_probability=0.1, late_probability=0.2, late_by_s=0.01, corrupt_probability=0.3,
                    corruption="zeros", stale_start_s=1.0, stale_duration_s=0.1)
    plan = FaultPlan(faults, seed=3, period_s=T_C)
    times = np.arange(10_000) * T_C
    counts = plan.counts(times)
    assert counts == FaultPlan(faults, seed=3, period_s=T_C).counts(times)
    assert counts != FaultPlan(faults, seed=4, period_s=T_C).counts(times)
    assert counts["stale"] == 5  # frames of 1.00 ... 1.08 s
    assert counts["dropped"] == pytest.approx(0.1 * 10_000, rel=0.1)
    arrived = 10_000 - counts["stale"] - counts["dropped"]
    assert counts["late"] == pytest.approx(0.2 * arrived, rel=0.1)
    assert counts["corrupt_zeros"] == pytest.approx(0.3 * arrived, rel=0.1)
    assert {counts[kind] for kind in FAULT_KINDS if kind.startswith("corrupt_") and kind != "corrupt_zeros"} == {0}
    assert plan.at(1.02).kinds() == ("stale",) and plan.at(1.02) == plan.at(1.02)
    assert not FaultPlan(Faults(), seed=0, period_s=T_C).active


def test_the_scenario_checks_its_fault_and_watchdog_keys():
    for override, key in [("faults.drop_probability=1.5", "faults.drop_probability"),
                          ("faults.corruption=melted", "faults.corruption"),
                          ("faults.stale_duration_s=-1", "faults.stale_duration_s"),
                          ("watchdog.max_frame_age_s=-0.1", "watchdog.max_frame_age_s")]:
        with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
            load_scenario("fig7_from_right", [override])
    with pytest.raises(ScenarioError, match="unknown key 'faults.dropped'"):
        load_scenario("fig7_from_right", ["faults.dropped=1"])


def test_corrupt_depth_makes_each_kind():
    depth = np.full((36, 44), 1.5, np.float32)
    assert np.isnan(corrupt_depth(depth, "nan", 10.0)).all()
    assert (corrupt_depth(depth, "zeros", 10.0) == 0).all()
    assert (corrupt_depth(depth, "saturated", 10.0) == 10.0).all()
    assert corrupt_depth(depth, "shape", 10.0).shape == (35, 44)
    assert {corrupt_depth(depth, kind, 10.0).dtype for kind in CORRUPTIONS} == {np.dtype(np.float32)}


def test_a_frame_has_no_valid_return_when_every_pixel_is_nan_0_or_at_full_scale():
    depth = np.full((36, 44), 1.5, np.float32)
    for corruption in ("nan", "zeros", "saturated"):
        blank = corrupt_depth(depth, corruption, 10.0)
        assert no_valid_return(blank, 10.0)
        blank[3:5, 7] = 2.0  # two valid pixels make a frame
        assert not no_valid_return(blank, 10.0)
    assert no_valid_return(np.full((36, 44), np.inf, np.float32), 10.0)
    assert no_valid_return(np.full((36, 44), 12.0, np.float32), 10.0)
    assert not no_valid_return(depth, 10.0)


@pytest.mark.parametrize("corruption", CORRUPTIONS)
def test_each_corruption_is_rejected_by_the_real_camera_chain_without_exception(corruption):
    """Every corruption leaves a frame of no use (a wrong shape, or no valid return): the report
    of no frame, which the boundary treats as missing — never "nothing seen"."""
    scenario = load_scenario("fig7_from_right", SMALL + ["faults.corrupt_probability=1",
                                                          f"faults.corruption={corruption}"])
    scene = build_camera_scene(scenario)
    q = initial_configuration(scenario)
    for t in (0.3, 0.32):
        np.testing.assert_array_equal(scene.frame(t, q).obstacle_W, OBSTACLE_REPORT.empty())


def test_blank_frames_are_counted_as_rejected_and_trip_the_watchdog():
    scenario = load_scenario("fig7_from_right", SMALL + [
        "duration_s=0.3", "faults.corrupt_probability=1", "faults.corruption=nan"])
    figures = run(scenario, camera="in_process").figures
    assert figures["faults"]["corrupt_nan"] == figures["camera_frames_rejected"] > 0
    assert figures["watchdog_trips"] == 1 and figures["watchdog_tripped_s"] > 0


def run_log(done, scenario) -> dict:
    """The run's columns by name, and time_s."""
    return {"time_s": done.times, **dict(zip(columns(scenario.object_names()), done.data))}


@pytest.fixture(scope="module")
def stale_run():
    scenario = load_scenario("fig7_from_right", SMALL + [
        f"faults.stale_start_s={STALE_FROM_S}", f"faults.stale_duration_s={STALE_FOR_S}"])
    return scenario, run(scenario, camera="in_process")


def test_the_watchdog_trips_on_a_stale_camera_pauses_the_task_holds_psi_and_resumes(stale_run):
    scenario, done = stale_run
    log = run_log(done, scenario)
    t, tripped, task_time = log["time_s"], log["watchdog_tripped"] > 0.5, log["task_time_s"]
    max_age = 3 * T_C  # auto
    # the last fresh frame, taken just before the window, is shown from its t + T_c: it is too
    # old max_age after it was taken; the first frame after the window shows T_c after it ends
    trip_s, resume_s = STALE_FROM_S - T_C + max_age, STALE_FROM_S + STALE_FOR_S + T_C
    trip_s, resume_s = trip_s + 0.001, resume_s + 0.001  # seen by the watchdog's tick after the instant
    assert not tripped[t < trip_s - 0.006].any() and tripped[(t > trip_s + 0.006) & (t < resume_s - 0.006)].all()
    assert not tripped[t > resume_s + 0.006].any()
    figures = done.figures
    assert figures["watchdog_trips"] == 1
    assert figures["watchdog_tripped_s"] == pytest.approx(resume_s - trip_s, abs=0.003)
    assert figures["faults"]["stale"] == round(STALE_FOR_S / T_C) and figures["camera_frames_rejected"] == 0
    # the task eases to a stop within ramp_s, stands still while tripped, and keeps its delay after
    ramp_s = scenario.watchdog.ramp_s
    assert np.all(np.diff(task_time) >= -1e-12)
    np.testing.assert_array_equal(task_time[t <= trip_s - 0.002], t[t <= trip_s - 0.002])
    standing = (t > trip_s + ramp_s + 0.002) & (t < resume_s)
    if standing.any():
        assert np.ptp(task_time[standing]) < 1e-9
    assert 0 < figures["task_delay_s"] < resume_s - trip_s
    # the arm angle command is held while tripped
    psi = log["psi_command_rad"]
    held = tripped & np.roll(tripped, 1)
    assert np.ptp(psi[held]) < 1e-12


def test_the_watchdog_logs_its_trip_and_resume(caplog):
    scenario = load_scenario("fig7_from_right", SMALL + ["duration_s=0.3", "faults.stale_start_s=0.05",
                                                          "faults.stale_duration_s=0.1"])
    with caplog.at_level(logging.WARNING, logger="drake_srs.systems.robot"):
        run(scenario, camera="in_process")
    messages = [record.getMessage() for record in caplog.records]
    assert any("tripped at t = " in m for m in messages) and any("resumes" in m for m in messages)


def test_random_faults_of_every_kind_never_raise_and_are_counted():
    scenario = load_scenario("fig7_from_right", SMALL + [
        "duration_s=0.5", "faults.drop_probability=0.2", "faults.late_probability=0.3", "faults.late_by_s=0.013",
        "faults.corrupt_probability=0.3", "faults.corruption=shape", "faults.stale_start_s=0.3",
        "faults.stale_duration_s=0.06"])
    figures = run(scenario, camera="in_process").figures
    faults = figures["faults"]
    assert faults["dropped"] > 0 and faults["late"] > 0 and faults["corrupt_shape"] > 0 and faults["stale"] == 3
    assert figures["camera_frames_rejected"] == faults["corrupt_shape"]
    assert np.isfinite(figures["min_clearance_m"])


def test_a_blind_run_never_trips_even_with_a_dead_camera():
    scenario = load_scenario("fig7_from_right", SMALL + [
        "avoidance=false", "duration_s=0.4", "faults.stale_start_s=0.0", "faults.stale_duration_s=1.0"])
    figures = run(scenario, camera="in_process").figures
    assert figures["faults"]["stale"] > 0
    assert figures["watchdog_trips"] == 0 and figures["watchdog_tripped_s"] == 0 and figures["task_delay_s"] == 0
    off = run(dataclasses.replace(scenario, faults=Faults()), camera="off").figures
    assert off["watchdog_trips"] == 0 and off["faults"] == dict.fromkeys(FAULT_KINDS, 0)
