"""Benchmark of the analytic IK against Drake's numerical InverseKinematics, in one run.

Times solve_ik at a given arm angle (the robot module's use), feasible_arm_angles, the batched
forms at N = 10 000, and the pose-only use (feasible arm angles, then a solve). On the same 200
random reachable poses it runs Drake's InverseKinematics (position and orientation equality
constraints, its default solver, its default start) and compares speed, success and pose error.

    python bench/ik.py [--out bench/results] [--quick]
"""

from __future__ import annotations

import math
import time

import numpy as np

import harness
from harness import print_table, stats_us, time_calls
from drake_srs.kinematics import (
    PA10,
    arm_angle,
    config_of,
    feasible_arm_angles,
    feasible_arm_angles_batch,
    forward_kinematics,
    in_intervals,
    rotation_error,
    solve_ik,
    solve_ik_batch,
)

NAME = "ik"
N_POSES = 200
N_FRESH = 5000
"""New random poses for the single-call timings."""
N_BATCH = 10_000
SEED = 0


def pose_errors(X_target, q) -> tuple[float, float]:
    """Position (m) and orientation (rad) error of the flange at q against X_target."""
    X = forward_kinematics(PA10, q)
    return float(np.linalg.norm(X[:3, 3] - X_target[:3, 3])), rotation_error(X_target[:3, :3], X[:3, :3])


def nearest_feasible(intervals, psi):
    """The arm angle in the intervals nearest psi (psi itself where it is feasible)."""
    if in_intervals(intervals, psi):
        return psi
    ends = [end for interval in intervals for end in interval]
    return min(ends, key=lambda end: abs((end - psi + math.pi) % (2 * math.pi) - math.pi))


def solve_from_pose(X, config, psi_wanted=0.0):
    """IK from a pose alone (and a configuration): the feasible ψ nearest psi_wanted, then q."""
    intervals = feasible_arm_angles(PA10, X, config)
    return solve_ik(PA10, X, nearest_feasible(intervals, psi_wanted), config) if intervals else None


def drake_ik(poses):
    """Drake's InverseKinematics on each pose: seconds to build and solve, success, q."""
    from pydrake.math import RotationMatrix
    from pydrake.multibody.inverse_kinematics import InverseKinematics
    from pydrake.solvers import Solve

    from drake_srs.station import FLANGE_FRAME, make_pa10_plant

    plant, _ = make_pa10_plant()
    context = plant.CreateDefaultContext()
    flange, world = plant.GetFrameByName(FLANGE_FRAME), plant.world_frame()
    seconds, success, solutions, solver = [], [], [], None
    for X in poses:
        start = time.perf_counter()
        ik = InverseKinematics(plant, context)
        ik.AddPositionConstraint(flange, np.zeros(3), world, X[:3, 3], X[:3, 3])
        ik.AddOrientationConstraint(world, RotationMatrix(X[:3, :3]), flange, RotationMatrix(), 0.0)
        result = Solve(ik.prog())
        seconds.append(time.perf_counter() - start)
        success.append(result.is_success())
        solutions.append(result.GetSolution(ik.q()))
        solver = result.get_solver_id().name()
    return np.array(seconds), np.array(success), np.array(solutions), solver


def summary(name, seconds, solutions, poses, success=None):
    errors = np.array([pose_errors(X, q) if q is not None else (np.inf, np.inf) for X, q in zip(poses, solutions)])
    solved = np.array([q is not None for q in solutions]) if success is None else success
    return {
        "method": name,
        **stats_us(seconds),
        "success_rate": float(np.mean(solved)),
        "position_error_max_m": float(errors[solved, 0].max()) if solved.any() else None,
        "orientation_error_max_rad": float(errors[solved, 1].max()) if solved.any() else None,
    }


def run(out_dir: str) -> dict:
    bench = harness.BenchRun(NAME)
    rng = np.random.default_rng(SEED)
    q_gen = rng.uniform(PA10.lower, PA10.upper, (N_POSES, 7))
    poses = forward_kinematics(PA10, q_gen)
    psis = arm_angle(PA10, q_gen)
    configs = [config_of(q) for q in q_gen]
    cases = list(zip(poses, psis, configs))

    def ik_at(X, psi, config):
        return solve_ik(PA10, X, psi, config)

    # A new pose each call (solve_ik remembers the last 1024 poses' geometry, so repeats
    # of the 200 would time the cache): N_FRESH more random poses. Then the robot module's use:
    # one held pose at a new arm angle each call.
    n_fresh = harness.reps(N_FRESH)
    q_fresh = rng.uniform(PA10.lower, PA10.upper, (n_fresh, 7))
    fresh = list(zip(forward_kinematics(PA10, q_fresh), arm_angle(PA10, q_fresh), [config_of(q) for q in q_fresh]))
    single = time_calls(ik_at, fresh)
    held_pose, _, held_config = cases[0]
    held = time_calls(ik_at, [(held_pose, psi, held_config) for psi in np.linspace(-0.5, 0.5, n_fresh) + psis[0]])
    feasible = time_calls(lambda X, psi, config: feasible_arm_angles(PA10, X, config), cases, repeats=harness.reps(10))
    pose_only = time_calls(lambda X, psi, config: solve_from_pose(X, config), cases, repeats=harness.reps(5))

    q_batch = rng.uniform(PA10.lower, PA10.upper, (N_BATCH, 7))
    q_batch[:, [1, 3, 5]] = np.abs(q_batch[:, [1, 3, 5]])  # one configuration for the batch
    poses_batch, psi_batch = forward_kinematics(PA10, q_batch), arm_angle(PA10, q_batch)
    batch = time_calls(lambda: solve_ik_batch(PA10, poses_batch, psi_batch), [()] * harness.reps(7)) / N_BATCH
    _, batch_ok = solve_ik_batch(PA10, poses_batch, psi_batch)
    feasible_batch = time_calls(lambda: feasible_arm_angles_batch(PA10, poses_batch[:1000]), [()] * harness.reps(3)) / 1000

    drake_seconds, drake_success, drake_q, solver = drake_ik(poses)

    analytic = summary("solve_ik at a given psi (new pose)", single, [ik_at(*case) for case in cases], poses)
    from_pose = summary("feasible_arm_angles + solve_ik (pose only)", pose_only,
                        [solve_from_pose(X, config) for X, _, config in cases], poses)
    drake = summary(f"Drake InverseKinematics ({solver})", drake_seconds, list(drake_q), poses, drake_success)
    results = {
        "poses": N_POSES,
        "solve_ik": analytic,
        "pose_only": from_pose,
        "solve_ik_held_pose": stats_us(held),
        "feasible_arm_angles": stats_us(feasible),
        "solve_ik_batch": {"n": N_BATCH, **stats_us(batch), "success_rate": float(batch_ok.mean())},
        "feasible_arm_angles_batch": {"n": 1000, **stats_us(feasible_batch)},
        "drake_ik": drake,
        "speedup_single": drake["median_us"] / analytic["median_us"],
        "speedup_pose_only": drake["median_us"] / from_pose["median_us"],
        "speedup_batch_per_pose": drake["median_us"] / stats_us(batch)["median_us"],
    }
    rows = [
        (r["method"], f"{r['median_us']:.1f}", f"{r['p99_us']:.1f}", f"{100 * r['success_rate']:.1f} %",
         f"{r['position_error_max_m']:.1e}", f"{r['orientation_error_max_rad']:.1e}")
        for r in (analytic, from_pose, drake)
    ]
    print_table(f"IK on the same {N_POSES} random reachable PA-10 poses", rows,
                ("method", "median µs", "p99 µs", "success", "max pos err m", "max rot err rad"))
    print_table("Analytic IK, other forms", [
        ("solve_ik, one held pose, new psi each call", f"{results['solve_ik_held_pose']['median_us']:.1f}",
         f"{results['solve_ik_held_pose']['p99_us']:.1f}"),
        ("feasible_arm_angles (one pose)", f"{results['feasible_arm_angles']['median_us']:.1f}",
         f"{results['feasible_arm_angles']['p99_us']:.1f}"),
        (f"solve_ik_batch, per pose (N = {N_BATCH})", f"{results['solve_ik_batch']['median_us']:.3f}",
         f"{results['solve_ik_batch']['p99_us']:.3f}"),
        ("feasible_arm_angles_batch, per pose (N = 1000)", f"{results['feasible_arm_angles_batch']['median_us']:.1f}",
         f"{results['feasible_arm_angles_batch']['p99_us']:.1f}"),
    ], ("form", "median µs", "p99 µs"))
    print_table("Speed-up over Drake's numerical IK (median against median)", [
        ("solve_ik at a given psi", f"{results['speedup_single']:.0f}x"),
        ("pose only (feasible + solve)", f"{results['speedup_pose_only']:.0f}x"),
        ("solve_ik_batch per pose", f"{results['speedup_batch_per_pose']:.0f}x"),
    ], ("form", "speed-up"))
    return bench.finish(out_dir, results)


def main(argv=None):
    harness.main(run, __doc__, argv)


if __name__ == "__main__":
    main()
