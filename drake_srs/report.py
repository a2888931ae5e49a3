"""What a simulation leaves behind: metrics.json, timeseries.csv, plots.png, replay.html and
the system graph, computed from the monitor's log."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from drake_srs.faults import FAULT_KINDS
from drake_srs.ground_truth import COLUMN, RUN_COLUMNS, Measurements, columns
from drake_srs.kinematics import PA10
from drake_srs.line_of_sight import CameraView
from drake_srs.perception.scenes import look_at
from drake_srs.perception_check import TrueScene, perception_check
from drake_srs.system_graph import write_system_graph
from drake_srs.trial_oracle import objects_of, room_boxes


def _stats(values: np.ndarray, scale: float) -> dict:
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return {"median": None, "p99": None, "samples": 0}
    return {"median": float(np.median(values) * scale), "p99": float(np.percentile(values, 99) * scale),
            "samples": int(len(values))}


def distinct_runs(values: np.ndarray) -> np.ndarray:
    """The values of a held signal once per change (a camera cycle is logged once per frame,
    not once per monitor sample)."""
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return values
    return values[np.concatenate([[True], np.diff(values) != 0])]


def metrics(scenario, times: np.ndarray, data: np.ndarray, wall_s: float, peak_memory_mb: float,
            stopped_at_contact_s: float | None = None, measured: Measurements | None = None) -> dict:
    """The run's figures (DESIGN.md's keys): ground-truth clearances (min_clearance_m over every
    object, moving and static, and min_clearance_per_object_m: each object's, by name), flange
    error, joint limits, cycle times, realtime factor (of the time simulated: up to
    stopped_at_contact_s when the run stopped there), the camera watchdog and the faults
    (_run_figures), the protective stops (_protective_stops) and, from the measurements the
    table was made of, how conservative the perception was per frame ("perception":
    perception_check.perception_check; None without measured). data: the table of
    ground_truth, whose per-object rows are scenario.object_names()'s."""
    simulated_s = scenario.duration_s if stopped_at_contact_s is None else stopped_at_contact_s
    column = dict(zip(columns(scenario.object_names()), data))
    margins = data[[COLUMN[f"limit_margin_{j}_rad"] for j in PA10.joint_names]]
    min_clearance = float(np.nanmin(column["min_clearance_m"]))
    return {
        "scenario": scenario.name,
        "description": scenario.description,
        "avoidance": bool(scenario.avoidance),
        "duration_s": float(scenario.duration_s),
        "collision": bool(min_clearance <= 0.0),
        "min_clearance_m": min_clearance,
        "min_clearance_per_object_m": {name: float(np.nanmin(column[f"clearance_{name}_m"]))
                                       for name in scenario.object_names()},
        "min_elbow_clearance_m": float(np.nanmin(column["elbow_clearance_m"])),
        "ee_position_error_max_m": float(np.nanmax(column["ee_position_error_m"])),
        "ee_orientation_error_max_rad": float(np.nanmax(column["ee_orientation_error_rad"])),
        "joint_limit_violation": bool(np.nanmin(margins) < 0.0),
        "joint_limit_margin_min_rad": float(np.nanmin(margins)),
        "joint_speed_ratio_max": _joint_speed_ratio(times, data),
        "ik_held_fraction": float(np.mean(column["ik_status"] != 0)),
        "obstacle_seen_fraction": float(np.mean(column["seen"] > 0.5)),
        "max_intrusion_m": float(np.nanmax(column["intrusion_m"])) if np.isfinite(column["intrusion_m"]).any() else None,
        "psi_range_rad": [float(np.nanmin(column["psi_rad"])), float(np.nanmax(column["psi_rad"]))],
        "camera_cycle_ms": _stats(distinct_runs(column["camera_cycle_s"]), 1e3),
        "robot_cycle_us": _stats(column["robot_cycle_s"], 1e6),
        "rates": {"robot_period_s": scenario.rates.robot_period_s, "camera_period_s": scenario.rates.camera_period_s,
                  "camera_latency_s": scenario.rates.camera_latency_s},
        "wall_time_s": float(wall_s),
        "realtime_factor": float(simulated_s / wall_s),
        "stopped_at_contact_s": stopped_at_contact_s,
        "peak_memory_mb": float(peak_memory_mb),
        "samples": int(len(times)),
        **_run_figures(times, column),
        **_protective_stops(column["protective_stop"], scenario.rates.monitor_period_s),
        "perception": None if measured is None else perception_check(measured, true_scene(scenario, measured.times)),
    }


JUMP_EDGE_RING_M = 0.01
"""m: the ring of pixels the jump-edge filter drops around the arm's silhouette, about a pixel
at the campaigns' 2-3 m (176×144 over 34.6°: 1 px ≈ 0.44 cm per m)."""


def true_scene(scenario, times: np.ndarray) -> TrueScene:
    """The scenario's true objects at the monitor's times, its camera, its perception's
    occlusion depth (0 for the paper's law's extraction, which sweeps nothing) and the margin
    about the arm within which its self filter and jump-edge filter keep no pixel: what
    perception_check compares the reported balls with."""
    params = scenario.perception_params()
    camera = scenario.camera
    view = CameraView.of(look_at(camera.position_m, camera.look_at_m), params.intrinsics.fov_x, params.intrinsics.fov_y,
                         params.cube_world.range_of_view_m)
    mask = params.self_filter
    arm_margin = (mask.margin_m if mask.lateral_margin_m is None else mask.lateral_margin_m) + JUMP_EDGE_RING_M
    return TrueScene(objects_of(scenario, times), np.asarray(camera.position_m, dtype=float),
                     0.0 if params.conservative is None else params.conservative.occlusion_depth_m, view, arm_margin,
                     room_boxes())


def _joint_speed_ratio(times: np.ndarray, data: np.ndarray) -> float:
    """The fastest any joint moved between monitor samples, as a share of its speed limit
    (PA10.v_max; above 1: a limit broken); 0 with fewer than two samples."""
    if len(times) < 2:
        return 0.0
    q = data[[COLUMN[f"q_{joint}_rad"] for joint in PA10.joint_names]]
    speed = np.abs(np.diff(q, axis=1)) / np.diff(times)
    return float(np.nanmax(speed / np.asarray(PA10.v_max, dtype=float)[:, None], initial=0.0))


def _protective_stops(stopped: np.ndarray, period_s: float) -> dict:
    """How many times the law's protective stop was raised (its rising edges; raised at the
    first sample counts as one) and for how long in all (s: the samples raised, each standing
    for one monitor period)."""
    raised = np.asarray(stopped) > 0.5
    return {"protective_stops": int(np.count_nonzero(np.diff(raised.astype(int), prepend=0) > 0)),
            "protective_stop_s": float(np.count_nonzero(raised) * period_s)}


def _run_figures(times: np.ndarray, column: dict) -> dict:
    """The camera watchdog's trips and time tripped, how far the task fell behind (s), and the
    count of each injected camera fault kind (faults.FAULT_KINDS) and of the frames the camera
    chain rejected, as of the run's last sample."""
    last = {name: column[name][-1] if len(times) else 0.0 for name in RUN_COLUMNS}
    return {
        "watchdog_trips": int(last["watchdog_trips"]),
        "watchdog_tripped_s": float(last["watchdog_tripped_s"]),
        "task_delay_s": float(times[-1] - last["task_time_s"]) if len(times) else 0.0,
        "faults": {kind: int(last[f"fault_{kind}"]) for kind in FAULT_KINDS},
        "camera_frames_rejected": int(last["fault_rejected"]),
    }


def write_timeseries(path: Path, times: np.ndarray, data: np.ndarray, object_names=()) -> None:
    """timeseries.csv: time_s, then the table's rows (ground_truth.columns(object_names))."""
    header = ",".join(("time_s",) + columns(object_names))
    np.savetxt(path, np.column_stack([times, data.T]), delimiter=",", header=header, comments="", fmt="%.9g")


def write_plots(path: Path, times: np.ndarray, data: np.ndarray, title: str, d_st: float | None = None,
                avoidance: bool | None = None) -> None:
    """plots.png (drake_srs.plots.run_figure): each protected link's clearance with the
    stand-off d_st and contact marked, the obstacle distance the robot module is shown against
    the truth, ψ with the protective stops, the intrusion and the flange error (a blind run:
    avoidance False, or None and nothing seen, has no seen or intrusion panel)."""
    from drake_srs.plots import run_figure, write_figure

    write_figure(run_figure(times, data, title, d_st=d_st, avoidance=avoidance), path)


def write_outputs(out_dir: Path, scenario, times, data, figures: dict, diagram, meshcat=None,
                  plots: bool = True) -> list[Path]:
    """Everything into out_dir (plots.png only with plots, replay.html only with meshcat);
    returns the files written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = [out_dir / "metrics.json", out_dir / "timeseries.csv"]
    written[0].write_text(json.dumps(figures, indent=2) + "\n")
    write_timeseries(written[1], times, data, scenario.object_names())
    if plots:
        written.append(out_dir / "plots.png")
        law = f" ({scenario.controller.law.replace('_', '-')} law)" if scenario.avoidance else ""
        write_plots(written[-1], times, data, scenario.name + law, d_st=scenario.controller.d_st,
                    avoidance=scenario.avoidance)
    written.append(write_system_graph(diagram, out_dir / "system.svg"))
    if meshcat is not None:
        replay = out_dir / "replay.html"
        replay.write_text(meshcat.StaticHtml())
        written.append(replay)
    return written
