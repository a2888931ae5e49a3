"""Timing of the whole-arm arm-angle law's two halves (drake_srs.control.whole_arm, issue 11):
the per-camera-frame plan (plan_arm_angle) and the per-robot-tick tracking (track_step), at the
Fig. 7 task pose (flange [0.6, 0, 0.3], rpy [0, π, 0], ψ nominal 0, config (1, 1, 1)).

Frame situations: nothing seen; one point by the elbow; 16 and 64 points (a hand's cubes, coming
at 0.5 m/s) by the elbow; 16 points with the flange moving along a line (so the pose, and the
cached grid kinematics, change every frame; feasible_arm_angles timed beside it, since the caller
computes it per pose). Tick: 10 000 track_step calls following those plans, a plan every 20
ticks. Figures are wall-clock (perf_counter) and this thread's CPU time (thread_time, less
disturbed when other processes share the CPU), median and p99, beside the time of a plain 3 M
iteration Python loop (`x = 0; for i in range(3_000_000): x += i`) at the start and the end.
Not registered in drake-srs bench yet (the law is not wired); prints only.

    python bench/whole_arm_law.py [--quick]
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from drake_srs.control.trajectory import rotation_from_rpy
from drake_srs.control.whole_arm import ObstaclePoints, TrackState, WholeArmParams, plan_arm_angle, track_step
from drake_srs.kinematics import PA10, Config, elbow_position, feasible_arm_angles, solve_ik

CONFIG = Config(1, 1, 1)
PARAMS = WholeArmParams()
LATENCY_S = 0.04
DT = 1e-3
CAMERA_EVERY = 20


def pose_at(position) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = rotation_from_rpy([0.0, math.pi, 0.0])
    X[:3, 3] = position
    return X


def loop_s() -> float:
    start = time.perf_counter()
    x = 0
    for i in range(3_000_000):
        x += i
    return time.perf_counter() - start


def stats(wall, cpu) -> str:
    wall, cpu = np.asarray(wall) * 1e6, np.asarray(cpu) * 1e6
    return (f"wall median {np.median(wall):8.1f} µs  p99 {np.percentile(wall, 99):8.1f} µs   "
            f"cpu median {np.median(cpu):8.1f} µs  p99 {np.percentile(cpu, 99):8.1f} µs")


def timed(function, calls):
    wall, cpu = [], []
    for args in calls:
        w, c = time.perf_counter(), time.thread_time()
        function(*args)
        cpu.append(time.thread_time() - c)
        wall.append(time.perf_counter() - w)
    return wall, cpu


def main(quick: bool) -> None:
    frames = 30 if quick else 300
    ticks = 1000 if quick else 10_000
    print(f"3 M-iteration loop (x += i): {loop_s():.3f} s at the start")
    X = pose_at([0.6, 0.0, 0.3])
    intervals = feasible_arm_angles(PA10, X, CONFIG)
    p_elbow = elbow_position(PA10, solve_ik(PA10, X, 0.0, CONFIG))
    rng = np.random.default_rng(0)

    def cloud(m, noise=0.003):
        centres = p_elbow + np.array([0.0, 0.12, 0.0]) + rng.normal(0.0, 0.04, (m, 3))
        velocity = np.array([0.0, -0.5, 0.0])  # a hand coming at the elbow at 0.5 m/s, points' estimates noisy
        return [ObstaclePoints.of(centres + rng.normal(0.0, noise, (m, 3)), 0.01,
                                  velocity + rng.normal(0.0, 0.05, (m, 3))) for _ in range(frames)]

    situations = {
        "nothing seen": [ObstaclePoints.none()] * frames,
        "1 point by the elbow": [ObstaclePoints.of(p_elbow + [0.0, 0.12, 0.0] + rng.normal(0, 0.003, 3))
                                 for _ in range(frames)],
        "16 points by the elbow": cloud(16),
        "64 points by the elbow": cloud(64),
    }
    plans = {}
    print(f"\nper camera frame: plan_arm_angle ({frames} frames each)")
    for name, obstacles in situations.items():
        calls = [(PA10, CONFIG, X, 0.0, 0.0, intervals, o, LATENCY_S, PARAMS) for o in obstacles]
        plan_arm_angle(*calls[0])
        wall, cpu = timed(plan_arm_angle, calls)
        plans[name] = plan_arm_angle(*calls[-1])
        print(f"  {name:34s} {stats(wall, cpu)}")
    line = [pose_at([0.6, -0.2 + 0.4 * k / frames, 0.3]) for k in range(frames)]
    obstacles = cloud(16)
    wall, cpu = timed(feasible_arm_angles, [(PA10, pose, CONFIG) for pose in line])
    print(f"  {'feasible_arm_angles, moving pose':34s} {stats(wall, cpu)}")
    line_intervals = [feasible_arm_angles(PA10, pose, CONFIG) for pose in line]
    calls = [(PA10, CONFIG, pose, 0.0, 0.0, iv, o, LATENCY_S, PARAMS) for pose, iv, o in zip(line, line_intervals, obstacles)]
    wall, cpu = timed(plan_arm_angle, calls)
    print(f"  {'16 points, moving pose (no cache)':34s} {stats(wall, cpu)}")

    print(f"\nper robot tick: track_step ({ticks} ticks, a new plan every {CAMERA_EVERY})")
    for name in ("nothing seen", "16 points by the elbow"):
        calls_obstacles = situations[name]
        state = TrackState(0.3 if name == "nothing seen" else 0.0, 0.0)
        plan = None
        wall, cpu = [], []
        for k in range(ticks):
            if k % CAMERA_EVERY == 0:
                o = calls_obstacles[(k // CAMERA_EVERY) % frames]
                plan = plan_arm_angle(PA10, CONFIG, X, state.psi_rad, 0.0, intervals, o, LATENCY_S, PARAMS, plan)
            w, c = time.perf_counter(), time.thread_time()
            result = track_step(plan, state, DT, PARAMS, 0.0)
            cpu.append(time.thread_time() - c)
            wall.append(time.perf_counter() - w)
            state = result.state
        print(f"  {name:34s} {stats(wall, cpu)}   (ψ ends at {state.psi_rad:+.3f} rad)")
    print(f"\n3 M-iteration loop (x += i): {loop_s():.3f} s at the end")


if __name__ == "__main__":
    main("--quick" in sys.argv[1:])
