"""Benchmark of the camera module's stages: each perception stage (and the SR4000 error model that
makes its frames) and the whole module per frame, at the SR4000's 176×144 and at 640×480 (same
fov_y), side by side with the paper-faithful reference cube-world (kd-tree over the viewing
pyramid) in the same run, and how each stage's cost grows with the pixels; and the stages the
default whole-arm law adds or changes (its self filter, its cube-world, the conservative balls),
whose module is what its camera worker runs per frame.

The frames are lab.py's scene. Every stage is called as the public function of
drake_srs.perception it is; everything runs pinned to one core.

    python bench/camera_stages.py [--out bench/results] [--quick]
"""

from __future__ import annotations

import dataclasses

import numpy as np

import harness
import lab
from drake_srs.perception import (
    CameraIntrinsics,
    PerceptionParams,
    apply_sr4000_errors,
    arm_mask,
    build_cube_world,
    depth_to_points,
    jump_edge_filter,
    nearest_obstacle,
    process_frame,
)
from drake_srs.perception.conservative import conservative_obstacles
from drake_srs.perception.reference import reference_cube_world
from drake_srs.scenario import load_scenario

NAME = "camera_stages"
REPEATS = {"176x144": 20, "640x480": 10}
"""Passes over the frames for our stages: 200 and 100 runs."""
REFERENCE_REPEATS = 3
"""Passes over the frames for the reference: 30 runs per figure."""
STAGES = ("sr4000_errors", "depth_to_points", "jump_edge_filter", "self_filter", "cube_world", "nearest_obstacle",
          "module", "whole_arm_jump_edge_filter", "whole_arm_self_filter", "whole_arm_cube_world",
          "conservative_obstacles", "whole_arm_module", "reference_cube_world", "reference_module")
"""sr4000_errors is the camera emulator's stage (ideal depth -> measured depth and amplitude), not
part of the module: module is process_frame on the measured frame. The whole_arm_ stages are the
default law's (the default scenario's perception: the jump-edge filter that keeps the near
side of a jump, the self filter's ray-wise margins and the ring behind the arm's outline, its
cube-world's NP and octants, the conservative balls), its module process_frame with them."""
TARGETS = {"module_176_ms": 2.0, "speedup": 100.0, "module_640_ms": 20.0}
PAPER_MODULE_MS = 1200


def whole_arm_perception() -> PerceptionParams:
    """The default law's perception, as the default scenario builds it."""
    return load_scenario("fig7_from_right").perception_params()


def frame_summary(frames, intrinsics, params) -> dict:
    """What the module sees and finds in the first frame: it is a realistic, non-trivial frame."""
    depth, amplitude = frames[0]
    result = process_frame(depth, lab.X_WC, lab.Q, params=params, amplitude=amplitude)
    reference = reference_cube_world(result.points_C, result.keep, lab.CUBE_WORLD, intrinsics, lab.CHILDREN_SEARCHED)
    return {
        "valid_pixels": float(np.isfinite(depth).mean()),
        "kept_by_jump_edge_filter": float(result.jump_edge_keep.mean()),
        "arm_pixels": float(result.arm.mean()),
        "cubes": len(result.cubes),
        "free_cubes": len(result.free_cubes),
        "found": bool(result.found),
        "distance_m": result.distance_m,
        "obstacle_error_m": float(np.linalg.norm(result.p_WO - lab.P_WObstacle)),
        "reference_same_cubes": bool(
            np.array_equal(reference.indices, result.free_cubes.indices)
            and np.array_equal(reference.counts, result.free_cubes.counts)
        ),
    }


def time_resolution(name: str, intrinsics: CameraIntrinsics, rng) -> dict:
    """Median and p99 of each stage, the whole module, the reference cube-world and the reference
    module on lab.N_FRAMES frames."""
    ideal = lab.ideal(intrinsics)
    frames = lab.frames(ideal, intrinsics, rng)
    params = PerceptionParams(intrinsics=intrinsics, jump_edge=lab.JUMP_EDGE, cube_world=lab.CUBE_WORLD)
    whole_arm = dataclasses.replace(whole_arm_perception(), intrinsics=intrinsics)
    points = [depth_to_points(depth, intrinsics) for depth, _ in frames]
    jump_edge_keeps = [jump_edge_filter(p, lab.JUMP_EDGE, amplitude) for p, (_, amplitude) in zip(points, frames)]
    keeps = [k & ~arm_mask(p, lab.X_WC, lab.Q, intrinsics=intrinsics) for p, k in zip(points, jump_edge_keeps)]
    free = [build_cube_world(p, k, lab.CUBE_WORLD) for p, k in zip(points, keeps)]
    whole_arm_keeps = [jump_edge_filter(p, whole_arm.jump_edge, a)
                       & ~arm_mask(p, lab.X_WC, lab.Q, intrinsics=intrinsics, params=whole_arm.self_filter)
                       for p, (_, a) in zip(points, frames)]
    whole_arm_free = [build_cube_world(p, k, whole_arm.cube_world, octants=True)
                      for p, k in zip(points, whole_arm_keeps)]
    generators = [(np.random.default_rng([lab.SEED, k]),) for k in range(lab.N_FRAMES)]  # not rng: keep the frames
    stages = {
        "sr4000_errors": (lambda g: apply_sr4000_errors(ideal, intrinsics, lab.SR4000_ERRORS, g, lab.REFLECTIVITY),
                          generators),
        "depth_to_points": (lambda d: depth_to_points(d, intrinsics), [(d,) for d, _ in frames]),
        "jump_edge_filter": (lambda p, a: jump_edge_filter(p, lab.JUMP_EDGE, a),
                             [(p, a) for p, (_, a) in zip(points, frames)]),
        "self_filter": (lambda p: arm_mask(p, lab.X_WC, lab.Q, intrinsics=intrinsics), [(p,) for p in points]),
        "cube_world": (lambda p, k: build_cube_world(p, k, lab.CUBE_WORLD), list(zip(points, keeps))),
        "nearest_obstacle": (lambda c: nearest_obstacle(c, lab.X_WC, lab.Q), [(c,) for c in free]),
        "module": (lambda d, a: process_frame(d, lab.X_WC, lab.Q, params=params, amplitude=a), frames),
        "whole_arm_jump_edge_filter": (lambda p, a: jump_edge_filter(p, whole_arm.jump_edge, a),
                                       [(p, a) for p, (_, a) in zip(points, frames)]),
        "whole_arm_self_filter": (lambda p: arm_mask(p, lab.X_WC, lab.Q, intrinsics=intrinsics,
                                                     params=whole_arm.self_filter), [(p,) for p in points]),
        "whole_arm_cube_world": (lambda p, k: build_cube_world(p, k, whole_arm.cube_world, octants=True),
                                 list(zip(points, whole_arm_keeps))),
        "conservative_obstacles": (
            lambda c: conservative_obstacles(c, lab.X_WC, lab.Q, params=whole_arm.conservative),
            [(c,) for c in whole_arm_free]),
        "whole_arm_module": (lambda d, a: process_frame(d, lab.X_WC, lab.Q, params=whole_arm, amplitude=a), frames),
        "reference_cube_world": (
            lambda p, k: reference_cube_world(p, k, lab.CUBE_WORLD, intrinsics, lab.CHILDREN_SEARCHED),
            list(zip(points, keeps)),
        ),
        "reference_module": (lambda d, a: lab.reference_module(d, a, intrinsics), frames),
    }
    results = {"pixels": intrinsics.width * intrinsics.height, "scene": frame_summary(frames, intrinsics, params)}
    for stage, (function, arguments) in stages.items():
        repeats = harness.reps(REFERENCE_REPEATS if stage.startswith("reference") else REPEATS[name])
        function(*arguments[0])
        results[stage] = {**harness.stats_us(harness.time_calls(function, arguments, repeats)),
                          "runs": repeats * len(arguments)}
    results["speedup_cube_world"] = results["reference_cube_world"]["median_us"] / results["cube_world"]["median_us"]
    results["speedup_module"] = results["reference_module"]["median_us"] / results["module"]["median_us"]
    return results


def growth_of(low: dict, high: dict) -> dict:
    growth = {"pixel_ratio": high["pixels"] / low["pixels"]}
    for stage in STAGES:
        growth[stage] = {
            "ns_per_pixel_176x144": low[stage]["median_us"] * 1e3 / low["pixels"],
            "ns_per_pixel_640x480": high[stage]["median_us"] * 1e3 / high["pixels"],
            "time_ratio": high[stage]["median_us"] / low[stage]["median_us"],
        }
    return growth


def targets_of(low: dict, high: dict, growth: dict) -> dict:
    return {
        "module_176x144_median_ms": harness.target(low["module"]["median_us"] / 1e3, "<=", TARGETS["module_176_ms"]),
        "speedup_over_reference_module_176x144": harness.target(low["speedup_module"], ">=", TARGETS["speedup"]),
        "module_640x480_median_ms": harness.target(high["module"]["median_us"] / 1e3, "<=", TARGETS["module_640_ms"]),
        "module_time_ratio_640x480_to_176x144": harness.target(growth["module"]["time_ratio"], "<=",
                                                               growth["pixel_ratio"]),
    }


def print_report(results: dict) -> None:
    low, high, growth = results["176x144"], results["640x480"], results["growth"]
    ms, p99_ms = harness.ms, harness.p99_ms
    harness.print_table(
        f"Camera module per frame, one core (SC = 10 cm, NP = 20, range 8 m, stride 1; reference CS = "
        f"{lab.CHILDREN_SEARCHED})",
        [(stage, ms(low[stage]), p99_ms(low[stage]), low[stage]["runs"], ms(high[stage]), p99_ms(high[stage]),
          high[stage]["runs"]) for stage in STAGES],
        ("stage", "176x144 median ms", "p99 ms", "runs", "640x480 median ms", "p99 ms", "runs"),
    )
    harness.print_table("Reference / ours (median against median)", [
        ("cube-world", f"{low['speedup_cube_world']:.0f}x", f"{high['speedup_cube_world']:.0f}x"),
        ("whole module", f"{low['speedup_module']:.0f}x", f"{high['speedup_module']:.0f}x"),
        ("whole module, the paper's 1200 ms / ours", f"{PAPER_MODULE_MS * 1e3 / low['module']['median_us']:.0f}x", ""),
    ], ("", "176x144", "640x480"))
    harness.print_table(f"Cost growth: 640x480 has {growth['pixel_ratio']:.2f}x the pixels of 176x144", [
        (stage, f"{growth[stage]['ns_per_pixel_176x144']:.1f}", f"{growth[stage]['ns_per_pixel_640x480']:.1f}",
         f"{growth[stage]['time_ratio']:.2f}x") for stage in STAGES
    ], ("stage", "ns/pixel 176x144", "ns/pixel 640x480", "time ratio"))
    harness.print_table("The frames (the first of each resolution)", [
        (name, f"{100 * s['valid_pixels']:.1f} %", f"{100 * s['kept_by_jump_edge_filter']:.1f} %",
         f"{100 * s['arm_pixels']:.1f} %", s["cubes"],
         s["free_cubes"], s["found"], f"{s['distance_m']:.3f}", f"{s['obstacle_error_m']:.3f}",
         s["reference_same_cubes"])
        for name, s in (("176x144", low["scene"]), ("640x480", high["scene"]))
    ], ("frame", "valid", "kept", "arm", "cubes (with the arm)", "off the arm", "found", "distance m",
        "|p_WO - sphere centre| m", "reference = ours"))
    harness.print_targets(results["targets"])


def run(out_dir: str) -> dict:
    bench = harness.BenchRun(NAME)
    rng = np.random.default_rng(lab.SEED)
    with harness.one_core() as cpu:
        low = time_resolution("176x144", lab.SR4000, rng)
        high = time_resolution("640x480", lab.VGA, rng)
    growth = growth_of(low, high)
    results = {"cpu": cpu, "scene": lab.scene(), "parameters": lab.parameters(), "176x144": low, "640x480": high,
               "growth": growth, "targets": targets_of(low, high, growth)}
    return bench.finish(out_dir, results, print_report)


def main(argv=None):
    harness.main(run, __doc__, argv)


if __name__ == "__main__":
    main()
