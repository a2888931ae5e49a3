"""Timing of the whole-arm arm-angle law (drake_srs.control.whole_arm, issue 11), the default
law, side by side with the paper's: its per-camera-frame work (what ArmAnglePlanner does at
each frame: plan_arm_angle, plus feasible_arm_angles and task_joint_rates when the flange pose
has moved) and its
per-robot-tick work (what WholeArmController and AnalyticIk do each tick: track_step, then
ik_step at the ψ it commands), beside the paper's law's tick (robot_module_step: eqs 7-10 and
the IK) on the same inputs. At the Fig. 7 task pose (flange [0.6, 0, 0.3], rpy [0, π, 0], ψ
nominal 0, config (1, 1, 1)), pinned to one core.

Situations (each FRAMES camera frames, CAMERA_EVERY = 20 robot ticks per frame, T_r = 1 ms, in
closed loop: each plan is made at the ψ the ticks left, with the last plan as its `previous`,
as the planner does): nothing seen (ψ starting 0.3 rad off the nominal); one point by the
elbow; 16 points (signals.MAX_OBSTACLE_POINTS, what a report of the 176×144 camera carries) of
a hand coming at the elbow at 0.5 m/s; 16 points with the flange moving along a 40 cm line at
5 cm/s (so the pose, the feasible arm angles and the cached grid kinematics change every
frame: the frame's work is feasible_arm_angles + plan_arm_angle, both timed); 64 points (more
than a report carries: a stress case, reported beside the target). The paper's law gets the
points' centroid as its one obstacle point.

Figures: wall clock (perf_counter), median and p99, and this thread's CPU time (thread_time,
less disturbed when other processes share the CPU), beside the harness's yardstick (a plain 3
M-iteration Python loop) at the start and the end. Targets (issue 11): the per-frame work
<= 3 ms (median and p99, the worst situation of at most MAX_OBSTACLE_POINTS points); the robot
module's reaction per tick with the whole-arm law (track_step + ik_step) median <= 60 µs and
p99 <= 250 µs (the worst situation). The same reaction in the whole simulation (the time
series' robot_cycle_s, both laws) is bench/simulation.py's.

    python bench/whole_arm_law.py [--out bench/results] [--quick]
"""

from __future__ import annotations

import math
import time

import numpy as np

import harness
from drake_srs.control import (
    AvoidanceParams,
    IkStatus,
    RobotModuleInputs,
    RobotModuleState,
    ik_step,
    robot_module_step,
)
from drake_srs.control.trajectory import rotation_from_rpy
from drake_srs.control.whole_arm import (ObstaclePoints, TrackState, WholeArmParams, plan_arm_angle, task_joint_rates,
                                        track_step)
from drake_srs.kinematics import PA10, Config, elbow_position, feasible_arm_angles, solve_ik
from drake_srs.signals import MAX_OBSTACLE_POINTS

NAME = "whole_arm_law"
CONFIG = Config(1, 1, 1)
PARAMS = WholeArmParams()
PAPER_PARAMS = AvoidanceParams()
LATENCY_S = 0.04
"""The latency a plan allows for: the frame's age (20 ms) plus T_c (ArmAnglePlanner's)."""
DT = 1e-3
"""T_r (s)."""
CAMERA_EVERY = 20
"""Robot ticks per camera frame (T_c = 20 ms)."""
FRAMES = 500
"""Timed camera frames per situation (10 000 robot ticks: 10 s)."""
WARMUP_FRAMES = 5
SEED = 0
TASK_POSITION = [0.6, 0.0, 0.3]
TASK_RPY = [0.0, math.pi, 0.0]
PSI_NOMINAL = 0.0
LINE_Y_M = (-0.2, 0.2)
LINE_SPEED_M_S = 0.05
HAND_OFFSET_M = [0.0, 0.12, 0.0]
"""Where the hand's points are, from the elbow at the task pose."""
HAND_VELOCITY_M_S = [0.0, -0.5, 0.0]
"""The hand's estimated velocity: coming at the elbow at 0.5 m/s (each point's estimate noisy)."""
TARGET_FRAME_MS = 3.0
TARGET_REACTION_MEDIAN_US = 60.0
TARGET_REACTION_P99_US = 250.0

SITUATIONS = [
    ("nothing_seen", "nothing seen", 0),
    ("one_point", "1 point by the elbow", 1),
    ("points_16", f"{MAX_OBSTACLE_POINTS} points by the elbow", MAX_OBSTACLE_POINTS),
    ("points_16_moving_pose", f"{MAX_OBSTACLE_POINTS} points, flange moving along a line", MAX_OBSTACLE_POINTS),
    ("points_64", "64 points by the elbow (beyond a report)", 64),
]
"""(key, label, points per frame)."""


def pose_at(position) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = rotation_from_rpy(TASK_RPY)
    X[:3, 3] = position
    return X


def line_y(t: float) -> float:
    """The moving flange's y (m) at time t: to and fro along LINE_Y_M at LINE_SPEED_M_S."""
    lo, hi = LINE_Y_M
    period = 2.0 * (hi - lo) / LINE_SPEED_M_S
    phase = (t % period) / period
    return lo + (hi - lo) * (2.0 * phase if phase < 0.5 else 2.0 - 2.0 * phase)


def frames_of(points: int, frames: int, rng) -> list:
    """The obstacle of each frame: `points` points near the elbow (at the task pose) with the
    camera's noise, and the hand's velocity; ObstaclePoints.none() for 0 points."""
    if points == 0:
        return [ObstaclePoints.none()] * frames
    p_elbow = elbow_position(PA10, solve_ik(PA10, pose_at(TASK_POSITION), PSI_NOMINAL, CONFIG))
    if points == 1:
        return [ObstaclePoints.of(p_elbow + HAND_OFFSET_M + rng.normal(0.0, 0.003, 3)) for _ in range(frames)]
    centres = p_elbow + HAND_OFFSET_M + rng.normal(0.0, 0.04, (points, 3))
    return [ObstaclePoints.of(centres + rng.normal(0.0, 0.003, (points, 3)), 0.01,
                              np.asarray(HAND_VELOCITY_M_S) + rng.normal(0.0, 0.05, (points, 3)))
            for _ in range(frames)]


class Clock:
    """Wall and thread-CPU seconds of the timed blocks, per name."""

    def __init__(self):
        self.wall, self.cpu = {}, {}

    def add(self, name: str, wall: float, cpu: float) -> None:
        self.wall.setdefault(name, []).append(wall)
        self.cpu.setdefault(name, []).append(cpu)

    def stats(self, name: str) -> dict:
        return {**harness.stats_us(self.wall[name]),
                "cpu_median_us": float(np.median(self.cpu[name]) * 1e6),
                "cpu_p99_us": float(np.percentile(self.cpu[name], 99) * 1e6),
                "samples": len(self.wall[name])}


def closed_loop(key: str, points: int, frames: int, rng) -> dict:
    """WARMUP_FRAMES + frames camera frames of a situation, CAMERA_EVERY ticks each, the
    whole-arm law and the paper's side by side on the same poses and points."""
    total = WARMUP_FRAMES + frames
    moving = key.endswith("moving_pose")
    poses = [pose_at([TASK_POSITION[0], line_y(k * DT), TASK_POSITION[2]]) if moving else pose_at(TASK_POSITION)
             for k in range(total * CAMERA_EVERY)]
    obstacles = frames_of(points, total, rng)
    psi0 = 0.3 if key == "nothing_seen" else PSI_NOMINAL
    q = solve_ik(PA10, poses[0], psi0, CONFIG)
    state, applied = TrackState(psi0, 0.0), psi0
    paper_state = RobotModuleState.at_rest(PA10, solve_ik(PA10, poses[0], PSI_NOMINAL, CONFIG))
    plan, pose_key, intervals = None, None, None
    clock = Clock()
    log = {"stop": [], "margin": [], "psi": [], "ik_held": [], "paper_psi": []}
    for f in range(total):
        timed = f >= WARMUP_FRAMES
        X = poses[f * CAMERA_EVERY]
        o = obstacles[f]
        # --- the frame: ArmAnglePlanner._update's work
        w, c = time.perf_counter(), time.thread_time()
        recomputed = X.tobytes() != pose_key
        task_rates = None
        if recomputed:
            if pose_key is not None:  # the flange's own joint motion since the last frame, as the planner finds it
                task_rates = task_joint_rates(PA10, CONFIG, np.frombuffer(pose_key).reshape(4, 4), X, applied,
                                              CAMERA_EVERY * DT)
            pose_key, intervals = X.tobytes(), feasible_arm_angles(PA10, X, CONFIG)
        w1, c1 = time.perf_counter(), time.thread_time()
        plan = plan_arm_angle(PA10, CONFIG, X, applied, PSI_NOMINAL, intervals, o, LATENCY_S, PARAMS, previous=plan,
                              task_rates=task_rates)
        w2, c2 = time.perf_counter(), time.thread_time()
        if timed:
            clock.add("frame", w2 - w, c2 - c)
            clock.add("plan_arm_angle", w2 - w1, c2 - c1)
            if recomputed:
                clock.add("feasible_arm_angles", w1 - w, c1 - c)
            log["stop"].append(plan.protective_stop)
            log["margin"].append(plan.margin_current_m)
        seen = len(o.p_W) > 0
        p_paper = o.p_W.mean(axis=0) if seen else np.full(3, np.nan)
        # --- the ticks: WholeArmController + AnalyticIk; the paper's robot_module_step
        for t in range(CAMERA_EVERY):
            X_t = poses[f * CAMERA_EVERY + t]
            w, c = time.perf_counter(), time.thread_time()
            result = track_step(plan, state, DT, PARAMS, PSI_NOMINAL)
            w1, c1 = time.perf_counter(), time.thread_time()
            ik = ik_step(PA10, CONFIG, X_t, result.psi_command_rad, q)
            w2, c2 = time.perf_counter(), time.thread_time()
            if ik.status == IkStatus.OK:  # the controller's next tick starts from what the IK carried out
                state, applied = result.state, result.psi_command_rad
            else:
                state = TrackState(applied, 0.0)
            q = ik.q_command
            inputs = RobotModuleInputs(X_t, PSI_NOMINAL, p_paper, seen)
            w3, c3 = time.perf_counter(), time.thread_time()
            paper = robot_module_step(PA10, CONFIG, paper_state, inputs, PAPER_PARAMS, DT)
            w4, c4 = time.perf_counter(), time.thread_time()
            paper_state = paper.state
            if timed:
                clock.add("track_step", w1 - w, c1 - c)
                clock.add("ik_step", w2 - w1, c2 - c1)
                clock.add("reaction", w2 - w, c2 - c)
                clock.add("paper_robot_module_step", w4 - w3, c4 - c3)
                log["psi"].append(applied)
                log["ik_held"].append(ik.status != IkStatus.OK)
                log["paper_psi"].append(paper.psi_command_rad)
    margins = np.array(log["margin"], dtype=float)
    finite = margins[np.isfinite(margins)]
    entry = {
        "points": points,
        "frames": frames,
        "ticks": frames * CAMERA_EVERY,
        "frame": clock.stats("frame"),
        "plan_arm_angle": clock.stats("plan_arm_angle"),
        "feasible_arm_angles": clock.stats("feasible_arm_angles") if "feasible_arm_angles" in clock.wall else None,
        "feasible_recomputed_frames": len(clock.wall.get("feasible_arm_angles", [])),
        "track_step": clock.stats("track_step"),
        "ik_step": clock.stats("ik_step"),
        "reaction": clock.stats("reaction"),
        "paper_robot_module_step": clock.stats("paper_robot_module_step"),
        "protective_stop_fraction": float(np.mean(log["stop"])),
        "margin_current_min_m": float(finite.min()) if len(finite) else None,
        "ik_held_fraction": float(np.mean(log["ik_held"])),
        "psi_range_rad": [float(min(log["psi"])), float(max(log["psi"]))],
        "psi_end_rad": float(log["psi"][-1]),
        "paper_psi_range_rad": [float(min(log["paper_psi"])), float(max(log["paper_psi"]))],
    }
    whole, paper = entry["reaction"], entry["paper_robot_module_step"]
    entry["reaction_ratio_whole_arm_over_paper"] = {"median": whole["median_us"] / paper["median_us"],
                                                    "p99": whole["p99_us"] / paper["p99_us"]}
    return entry


def targets_of(situations: dict) -> dict:
    within = {key: s for key, s in situations.items() if s["points"] <= MAX_OBSTACLE_POINTS}
    frame_median = {key: s["frame"]["median_us"] / 1e3 for key, s in within.items()}
    frame_p99 = {key: s["frame"]["p99_us"] / 1e3 for key, s in within.items()}
    reaction_median = {key: s["reaction"]["median_us"] for key, s in within.items()}
    reaction_p99 = {key: s["reaction"]["p99_us"] for key, s in within.items()}
    beyond = {key: s["frame"]["p99_us"] / 1e3 for key, s in situations.items() if key not in within}

    def cpu(part, stat, scale=1.0):  # the thread's CPU time beside the wall clock's (worst situation)
        return max(s[part][stat] * scale for s in within.values())

    return {
        "per_frame_median_ms": harness.target(max(frame_median.values()), "<=", TARGET_FRAME_MS,
                                              per_situation=frame_median,
                                              thread_cpu_ms=cpu("frame", "cpu_median_us", 1e-3)),
        "per_frame_p99_ms": harness.target(max(frame_p99.values()), "<=", TARGET_FRAME_MS,
                                           per_situation=frame_p99, beyond_a_report_p99_ms=beyond,
                                           thread_cpu_ms=cpu("frame", "cpu_p99_us", 1e-3)),
        "reaction_median_us": harness.target(max(reaction_median.values()), "<=", TARGET_REACTION_MEDIAN_US,
                                             per_situation=reaction_median,
                                             thread_cpu_us=cpu("reaction", "cpu_median_us")),
        "reaction_p99_us": harness.target(max(reaction_p99.values()), "<=", TARGET_REACTION_P99_US,
                                          per_situation=reaction_p99, thread_cpu_us=cpu("reaction", "cpu_p99_us")),
    }


def print_report(results: dict) -> None:
    situations = results["situations"]
    labels = {key: label for key, label, _ in SITUATIONS}

    def ms_pair(stats):
        return f"{stats['median_us'] / 1e3:.3f} / {stats['p99_us'] / 1e3:.3f}"

    def us_pair(stats):
        return f"{stats['median_us']:.1f} / {stats['p99_us']:.1f}"

    frames = next(iter(situations.values()))["frames"]
    harness.print_table(
        f"Per camera frame (ArmAnglePlanner's work), {frames} frames each, one core: ms, median / p99 "
        f"(target <= {TARGET_FRAME_MS:g} ms)",
        [(labels[key], ms_pair(s["frame"]), ms_pair(s["plan_arm_angle"]),
          "" if s["feasible_arm_angles"] is None or s["feasible_recomputed_frames"] < 2
          else ms_pair(s["feasible_arm_angles"]),
          f"{s['frame']['cpu_median_us'] / 1e3:.3f} / {s['frame']['cpu_p99_us'] / 1e3:.3f}")
         for key, s in situations.items()],
        ("situation", "frame (wall)", "plan_arm_angle", "feasible_arm_angles (per pose)", "frame (thread CPU)"))
    ticks = next(iter(situations.values()))["ticks"]
    harness.print_table(
        f"Per robot tick, {ticks} ticks each, one core: µs, median / p99 (target: whole-arm reaction median <= "
        f"{TARGET_REACTION_MEDIAN_US:g}, p99 <= {TARGET_REACTION_P99_US:g})",
        [(labels[key], us_pair(s["reaction"]), us_pair(s["track_step"]), us_pair(s["ik_step"]),
          f"{s['reaction']['cpu_median_us']:.1f} / {s['reaction']['cpu_p99_us']:.1f}",
          us_pair(s["paper_robot_module_step"]),
          f"{s['reaction_ratio_whole_arm_over_paper']['median']:.2f} / "
          f"{s['reaction_ratio_whole_arm_over_paper']['p99']:.2f}")
         for key, s in situations.items()],
        ("situation", "whole-arm reaction", "track_step", "ik_step", "reaction (thread CPU)",
         "paper: robot_module_step", "ratio whole / paper"))
    harness.print_table(
        "What the law did",
        [(labels[key], f"{100 * s['protective_stop_fraction']:.1f} %",
          "" if s["margin_current_min_m"] is None else f"{100 * s['margin_current_min_m']:.1f}",
          f"{100 * s['ik_held_fraction']:.1f} %",
          f"[{s['psi_range_rad'][0]:+.3f}, {s['psi_range_rad'][1]:+.3f}]",
          f"[{s['paper_psi_range_rad'][0]:+.3f}, {s['paper_psi_range_rad'][1]:+.3f}]")
         for key, s in situations.items()],
        ("situation", "protective stop", "min margin cm", "IK held", "ψ range rad (whole arm)",
         "ψ range rad (paper)"))
    harness.print_targets(results["targets"], "Targets (issue 11): per-frame work (worst situation of <= "
                                              f"{MAX_OBSTACLE_POINTS} points, ms); reaction per tick (µs)")
    t = results["targets"]
    print(f"the same on this thread's CPU time (less disturbed by other processes): frame "
          f"{t['per_frame_median_ms']['thread_cpu_ms']:.3f} / {t['per_frame_p99_ms']['thread_cpu_ms']:.3f} ms, "
          f"reaction {t['reaction_median_us']['thread_cpu_us']:.1f} / {t['reaction_p99_us']['thread_cpu_us']:.1f} µs "
          "(median / p99, worst situation)")


def run(out_dir: str) -> dict:
    bench = harness.BenchRun(NAME)
    frames = harness.reps(FRAMES, 50)
    rng = np.random.default_rng(SEED)
    situations = {}
    with harness.one_core() as cpu:
        for key, label, points in SITUATIONS:
            situations[key] = {"label": label, **closed_loop(key, points, frames, rng)}
            s = situations[key]
            print(f"  {label}: frame {s['frame']['median_us'] / 1e3:.3f} / {s['frame']['p99_us'] / 1e3:.3f} ms, "
                  f"tick {s['reaction']['median_us']:.1f} / {s['reaction']['p99_us']:.1f} µs "
                  f"(paper {s['paper_robot_module_step']['median_us']:.1f} / "
                  f"{s['paper_robot_module_step']['p99_us']:.1f} µs)", flush=True)
    results = {
        "cpu": cpu,
        "situations": situations,
        "targets": targets_of(situations),
        "settings": {"frames": frames, "warmup_frames": WARMUP_FRAMES, "camera_every_ticks": CAMERA_EVERY,
                     "dt_s": DT, "latency_s": LATENCY_S, "task_position_m": TASK_POSITION,
                     "task_rpy_rad": TASK_RPY, "config": list(CONFIG), "psi_nominal_rad": PSI_NOMINAL,
                     "line_y_m": list(LINE_Y_M), "line_speed_m_s": LINE_SPEED_M_S,
                     "max_obstacle_points": MAX_OBSTACLE_POINTS},
    }
    return bench.finish(out_dir, results, print_report)


def main(argv=None):
    harness.main(run, __doc__, argv)


if __name__ == "__main__":
    main()
