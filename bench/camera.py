"""Benchmark of the camera module: each perception stage (and the SR4000 error model that makes
its frames) and the whole module per frame, at the SR4000's 176×144 and at 640×480 (same fov_y), side by side with the paper-faithful reference
cube-world (kd-tree over the viewing pyramid) in the same run; one emulated camera frame (Drake's
RenderEngineVtk depth camera plus the SR4000 error model); and the paper's Tables 1 and 2.

The frames are a lab scene: room.sdf's floor and four walls (3 m from the base; its table is
left out, render_depth has no boxes), the PA-10 at a fixed configuration and a sphere (a hand)
beside its elbow, seen by a camera 2.1 m from the elbow, ray cast ideal and then passed through
the SR4000 error model (noise, mixed pixels, invalid pixels) with a seeded generator. Tables 1
and 2 time the cube-world alone on every valid pixel of those frames, as the paper's "every nth
pixel out of 25344". Everything runs pinned to one core.

    python bench/camera.py [--out bench/results]
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

import numpy as np

from common import one_core, print_table, stats_us, time_calls, write_json
from drake_srs.kinematics import PA10, capsules_in_world, elbow_position
from drake_srs.perception import (
    CameraIntrinsics,
    CubeWorldParams,
    JumpEdgeParams,
    PerceptionParams,
    Sr4000Params,
    apply_sr4000_errors,
    arm_mask,
    build_cube_world,
    depth_to_points,
    grid_points,
    jump_edge_filter,
    nearest_obstacle,
    process_frame,
)
from drake_srs.perception.reference import pyramid_cube_indices, reference_cube_world
from drake_srs.perception.scenes import look_at, render_depth

SEED = 0
N_FRAMES = 10
"""Distinct noisy frames per resolution; each timing cycles through them."""
REPEATS = {"176x144": 20, "640x480": 10}
"""Passes over the frames for our stages: 200 and 100 runs."""
REFERENCE_REPEATS = 3
"""Passes over the frames for the reference: 30 runs per figure."""
TABLE_REPEATS = 20
"""Passes over the frames for our cube-world in Tables 1 and 2 (200 runs per row); the
reference makes one pass (10 runs per row)."""
RENDER_RUNS = 200

SR4000 = CameraIntrinsics()
VGA = CameraIntrinsics(640, 480, SR4000.fov_y)
CUBE_WORLD = CubeWorldParams(cube_size_m=0.10, min_points=20, range_of_view_m=8.0, pixel_stride=1)
JUMP_EDGE = JumpEdgeParams()
CHILDREN_SEARCHED = 25
"""The paper's CS for its timings (the reference's kd-tree leaf size)."""
SR4000_ERRORS = Sr4000Params()
REFLECTIVITY = 0.8
"""Light-coloured walls and arm."""

Q = np.array([0.3, 0.6, 0.0, 1.2, 0.0, 0.5, 0.0])
CAMERA_POSITION_W = np.array([2.2, 0.5, 1.2])
CAMERA_TARGET_W = np.array([0.0, 0.0, 0.6])
X_WC = look_at(CAMERA_POSITION_W, CAMERA_TARGET_W)
ROOM_HALF_WIDTH_M = 3.0
"""The inner faces of room.sdf's walls."""
ROOM_PLANES = [([0.0, 0.0, 0.0], [0.0, 0.0, 1.0])] + [
    (-ROOM_HALF_WIDTH_M * np.array(n), n) for n in ([1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0])
]
OBSTACLE_RADIUS_M = 0.08
P_WObstacle = elbow_position(PA10, Q) + [0.0, 0.3, 0.0]

PAPER_TABLE_1_MS = {1: 130, 2: 280, 3: 650, 4: 1380, 5: 2540}
"""Cycle time of the cube-world against the range of view (m), Intel Core Duo 2.1 GHz."""
PAPER_TABLE_2_MS = {1: 1200, 2: 580, 5: 270, 10: 150, 20: 89}
"""Cycle time of the cube-world against the pixel stride n at 8 m."""
PAPER_PYRAMID_CUBES = 102_554
PAPER_MODULE_MS = 1200
STAGES = ("sr4000_errors", "depth_to_points", "jump_edge_filter", "self_filter", "cube_world", "nearest_obstacle",
          "module", "reference_cube_world", "reference_module")
"""sr4000_errors is the camera emulator's stage (ideal depth -> measured depth and amplitude), not
part of the module: module is process_frame on the measured frame."""
TARGETS = {"module_176_ms": 2.0, "speedup": 100.0, "module_640_ms": 20.0, "emulated_frame_ms": 10.0}


def ms(stats: dict) -> str:
    return f"{stats['median_us'] / 1e3:.3f}"


def p99_ms(stats: dict) -> str:
    return f"{stats['p99_us'] / 1e3:.3f}"


def lab_ideal(intrinsics: CameraIntrinsics) -> np.ndarray:
    """The ideal ray-cast z-depth of the lab scene."""
    return render_depth(
        intrinsics, X_WC, planes=ROOM_PLANES, spheres=[(P_WObstacle, OBSTACLE_RADIUS_M)],
        capsules=capsules_in_world(PA10, Q),
    )


def lab_frames(ideal: np.ndarray, intrinsics: CameraIntrinsics, rng: np.random.Generator) -> list:
    """N_FRAMES (depth, amplitude) of the lab scene: its ideal frame measured N_FRAMES times by
    the SR4000 error model, as a camera stream of a still scene."""
    return [apply_sr4000_errors(ideal, intrinsics, SR4000_ERRORS, rng, REFLECTIVITY) for _ in range(N_FRAMES)]


def reference_module(depth, amplitude, intrinsics):
    """The whole module with the reference cube-world in place of ours."""
    points = depth_to_points(depth, intrinsics)
    keep = jump_edge_filter(points, JUMP_EDGE, amplitude) & ~arm_mask(points, X_WC, Q, intrinsics=intrinsics)
    cubes = reference_cube_world(points, keep, CUBE_WORLD, intrinsics, CHILDREN_SEARCHED)
    return nearest_obstacle(cubes, X_WC, Q)


def frame_summary(frames, intrinsics, params) -> dict:
    """What the module sees and finds in the first frame: it is a realistic, non-trivial frame."""
    depth, amplitude = frames[0]
    result = process_frame(depth, X_WC, Q, params=params, amplitude=amplitude)
    reference = reference_cube_world(result.points_C, result.keep, CUBE_WORLD, intrinsics, CHILDREN_SEARCHED)
    return {
        "valid_pixels": float(np.isfinite(depth).mean()),
        "kept_by_jump_edge_filter": float(result.jump_edge_keep.mean()),
        "arm_pixels": float(result.arm.mean()),
        "cubes": len(result.cubes),
        "free_cubes": len(result.free_cubes),
        "found": bool(result.found),
        "distance_m": result.distance_m,
        "obstacle_error_m": float(np.linalg.norm(result.p_WO - P_WObstacle)),
        "reference_same_cubes": bool(
            np.array_equal(reference.indices, result.free_cubes.indices)
            and np.array_equal(reference.counts, result.free_cubes.counts)
        ),
    }


def time_resolution(name: str, intrinsics: CameraIntrinsics, rng) -> tuple[dict, list]:
    """Median and p99 of each stage, the whole module, the reference cube-world and the reference
    module on N_FRAMES frames; also returns the frames' points for the tables."""
    ideal = lab_ideal(intrinsics)
    frames = lab_frames(ideal, intrinsics, rng)
    params = PerceptionParams(intrinsics=intrinsics, jump_edge=JUMP_EDGE, cube_world=CUBE_WORLD)
    points = [depth_to_points(depth, intrinsics) for depth, _ in frames]
    jump_edge_keeps = [jump_edge_filter(p, JUMP_EDGE, amplitude) for p, (_, amplitude) in zip(points, frames)]
    keeps = [k & ~arm_mask(p, X_WC, Q, intrinsics=intrinsics) for p, k in zip(points, jump_edge_keeps)]
    free = [build_cube_world(p, k, CUBE_WORLD) for p, k in zip(points, keeps)]
    repeats = REPEATS[name]
    generators = [(np.random.default_rng([SEED, k]),) for k in range(N_FRAMES)]  # not rng: keep the frames
    stages = {
        "sr4000_errors": (lambda g: apply_sr4000_errors(ideal, intrinsics, SR4000_ERRORS, g, REFLECTIVITY),
                          generators),
        "depth_to_points": (lambda d: depth_to_points(d, intrinsics), [(d,) for d, _ in frames]),
        "jump_edge_filter": (lambda p, a: jump_edge_filter(p, JUMP_EDGE, a),
                             [(p, a) for p, (_, a) in zip(points, frames)]),
        "self_filter": (lambda p: arm_mask(p, X_WC, Q, intrinsics=intrinsics), [(p,) for p in points]),
        "cube_world": (lambda p, k: build_cube_world(p, k, CUBE_WORLD), list(zip(points, keeps))),
        "nearest_obstacle": (lambda c: nearest_obstacle(c, X_WC, Q), [(c,) for c in free]),
        "module": (lambda d, a: process_frame(d, X_WC, Q, params=params, amplitude=a), frames),
    }
    reference = {
        "reference_cube_world": (
            lambda p, k: reference_cube_world(p, k, CUBE_WORLD, intrinsics, CHILDREN_SEARCHED),
            list(zip(points, keeps)),
        ),
        "reference_module": (lambda d, a: reference_module(d, a, intrinsics), frames),
    }
    results = {"pixels": intrinsics.width * intrinsics.height, "scene": frame_summary(frames, intrinsics, params)}
    for stage, (function, arguments) in stages.items():
        function(*arguments[0])
        results[stage] = {**stats_us(time_calls(function, arguments, repeats)), "runs": repeats * len(arguments)}
    for stage, (function, arguments) in reference.items():
        function(*arguments[0])
        results[stage] = {**stats_us(time_calls(function, arguments, REFERENCE_REPEATS)),
                          "runs": REFERENCE_REPEATS * len(arguments)}
    results["speedup_cube_world"] = results["reference_cube_world"]["median_us"] / results["cube_world"]["median_us"]
    results["speedup_module"] = results["reference_module"]["median_us"] / results["module"]["median_us"]
    return results, points


def cube_world_rows(points, key: str, settings) -> list[dict]:
    """Times of the reference and of our cube-world on every valid pixel of each frame's points,
    for each (value of `key`, CubeWorldParams) in settings."""
    arguments = [(p, None) for p in points]
    rows = []
    for value, params in settings:
        ours = time_calls(lambda p, k: build_cube_world(p, k, params), arguments, TABLE_REPEATS)
        reference_cube_world(*arguments[0], params, SR4000, CHILDREN_SEARCHED)
        reference = time_calls(lambda p, k: reference_cube_world(p, k, params, SR4000, CHILDREN_SEARCHED), arguments)
        rows.append({
            key: value,
            "points": len(grid_points(*arguments[0], params)),
            "pyramid_cubes": len(pyramid_cube_indices(SR4000, params)),
            "reference": {**stats_us(reference), "runs": len(reference)},
            "ours": {**stats_us(ours), "runs": len(ours)},
        })
    return rows


def tof_camera_diagram():
    """The PA-10, the room and the obstacle sphere in a MultibodyPlant and SceneGraph, and the
    shipped TofCamera (RgbdSensor with RenderEngineVtk, then the SR4000 emulator) at X_WC;
    returns the diagram's context, the plant's context, the camera's context, the camera and
    the plant."""
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    from drake_srs.station import add_pa10, add_room
    from drake_srs.systems import ObstacleMotion, TofCamera, add_renderer

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    add_pa10(plant)
    add_room(plant)
    plant.Finalize()
    obstacle = builder.AddSystem(ObstacleMotion(scene_graph, [0.0, 1.0], [P_WObstacle] * 2, OBSTACLE_RADIUS_M))
    builder.Connect(obstacle.GetOutputPort("geometry_pose"), scene_graph.get_source_pose_port(obstacle.source_id))
    add_renderer(scene_graph)
    camera = builder.AddSystem(TofCamera(X_WC, intrinsics=SR4000, sr4000=SR4000_ERRORS, seed=SEED,
                                         reflectivity=REFLECTIVITY))
    builder.Connect(scene_graph.get_query_output_port(), camera.GetInputPort("query_object"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return context, plant.GetMyMutableContextFromRoot(context), camera.GetMyContextFromRoot(context), camera, plant


def time_emulated_frame() -> dict:
    """The TofCamera at 176×144: its render (depth_image_ideal) and then its SR4000 emulator
    (depth_image, the render cached), with the time and the arm's joints changing every call so
    the render is never a cache hit."""
    context, plant_context, camera_context, camera, plant = tof_camera_diagram()
    ideal_port, depth_port = camera.GetOutputPort("depth_image_ideal"), camera.GetOutputPort("depth_image")
    render, errors, distinct, previous = [], [], 0, None
    for i in range(RENDER_RUNS + 1):  # the first call sets up VTK's pipeline: not timed
        context.SetTime(i * 0.02)
        q = Q.copy()
        q[0] += 0.2 * math.sin(i)  # never the same twice in a row
        plant.SetPositions(plant_context, q)
        start = time.perf_counter()
        ideal = ideal_port.Eval(camera_context).data
        rendered = time.perf_counter()
        depth_port.Eval(camera_context)
        done = time.perf_counter()
        if i:
            render.append(rendered - start)
            errors.append(done - rendered)
            distinct += not np.array_equal(ideal, previous)
        previous = ideal.copy()
    render, errors = np.array(render), np.array(errors)
    plant.SetPositions(plant_context, Q)
    measured = depth_port.Eval(camera_context).data[:, :, 0]
    amplitude = camera.GetOutputPort("amplitude_image").Eval(camera_context).data[:, :, 0]
    result = process_frame(measured, X_WC, Q, amplitude=amplitude)
    return {
        "runs": RENDER_RUNS,
        "frames_differing_from_the_previous": distinct,
        "render": stats_us(render),
        "error_model": stats_us(errors),
        "total": stats_us(render + errors),
        "module_on_rendered_frame": {
            "found": bool(result.found), "distance_m": result.distance_m,
            "obstacle_error_m": float(np.linalg.norm(result.p_WO - P_WObstacle)),
        },
    }


def targets_of(low: dict, high: dict, growth: dict, emulated: dict) -> dict:
    """The issue's targets: our figure, the bound and whether it is met."""
    targets = {
        "module_176x144_median_ms": (low["module"]["median_us"] / 1e3, "<=", TARGETS["module_176_ms"]),
        "speedup_over_reference_module_176x144": (low["speedup_module"], ">=", TARGETS["speedup"]),
        "module_640x480_median_ms": (high["module"]["median_us"] / 1e3, "<=", TARGETS["module_640_ms"]),
        "module_time_ratio_640x480_to_176x144": (growth["module"]["time_ratio"], "<=", growth["pixel_ratio"]),
        "emulated_frame_median_ms": (emulated["total"]["median_us"] / 1e3, "<=", TARGETS["emulated_frame_ms"]),
    }
    return {
        name: {"value": value, "bound": f"{sense} {bound:.3g}",
               "met": bool(value <= bound if sense == "<=" else value >= bound)}
        for name, (value, sense, bound) in targets.items()
    }


def print_report(results: dict) -> None:
    low, high, growth, emulated = results["176x144"], results["640x480"], results["growth"], results["emulated_frame"]
    print_table(
        f"Camera module per frame, one core (SC = 10 cm, NP = 20, range 8 m, stride 1; reference CS = "
        f"{CHILDREN_SEARCHED})",
        [(stage, ms(low[stage]), p99_ms(low[stage]), low[stage]["runs"], ms(high[stage]), p99_ms(high[stage]),
          high[stage]["runs"]) for stage in STAGES],
        ("stage", "176x144 median ms", "p99 ms", "runs", "640x480 median ms", "p99 ms", "runs"),
    )
    print_table("Reference / ours (median against median)", [
        ("cube-world", f"{low['speedup_cube_world']:.0f}x", f"{high['speedup_cube_world']:.0f}x"),
        ("whole module", f"{low['speedup_module']:.0f}x", f"{high['speedup_module']:.0f}x"),
        ("whole module, the paper's 1200 ms / ours", f"{PAPER_MODULE_MS * 1e3 / low['module']['median_us']:.0f}x", ""),
    ], ("", "176x144", "640x480"))
    print_table(f"Cost growth: 640x480 has {growth['pixel_ratio']:.2f}x the pixels of 176x144", [
        (stage, f"{growth[stage]['ns_per_pixel_176x144']:.1f}", f"{growth[stage]['ns_per_pixel_640x480']:.1f}",
         f"{growth[stage]['time_ratio']:.2f}x") for stage in STAGES
    ], ("stage", "ns/pixel 176x144", "ns/pixel 640x480", "time ratio"))
    print_table("The frames (the first of each resolution)", [
        (name, f"{100 * s['valid_pixels']:.1f} %", f"{100 * s['kept_by_jump_edge_filter']:.1f} %",
         f"{100 * s['arm_pixels']:.1f} %", s["cubes"],
         s["free_cubes"], s["found"], f"{s['distance_m']:.3f}", f"{s['obstacle_error_m']:.3f}",
         s["reference_same_cubes"])
        for name, s in (("176x144", low["scene"]), ("640x480", high["scene"]))
    ], ("frame", "valid", "kept", "arm", "cubes (with the arm)", "off the arm", "found", "distance m",
        "|p_WO - sphere centre| m", "reference = ours"))
    print_table("Table 1: cube-world cycle time vs range of view (176x144, every valid pixel, stride 1)", [
        (row["range_m"], row["points"], row["pyramid_cubes"], row["paper_ms"], ms(row["reference"]),
         ms(row["ours"]), f"{row['reference']['median_us'] / row['ours']['median_us']:.0f}x")
        for row in results["table_1"]
    ], ("range m", "points", "pyramid cubes", "paper ms", "reference ms", "ours ms", "reference/ours"))
    print_table("Table 2: cube-world cycle time vs pixel stride n (range 8 m; every nth of the 25344 pixels)", [
        (row["stride"], row["points"], row["paper_ms"], ms(row["reference"]), ms(row["ours"]),
         f"{row['reference']['median_us'] / row['ours']['median_us']:.0f}x", row["points_square_stride"],
         ms(row["ours_square_stride"]))
        for row in results["table_2"]
    ], ("n", "points", "paper ms", "reference ms", "ours ms", "reference/ours", "points (n x n)", "ours n x n ms"))
    cubes = results["pyramid_cubes_8m"]
    print(f"\nPyramid cubes at 8 m (SC = 10 cm, {math.degrees(SR4000.fov_x):.1f} x {math.degrees(SR4000.fov_y):.1f} "
          f"deg): {cubes['reference']} from the reference; the paper's eq. 1 (about 45 deg): {cubes['paper']}")
    print_table(f"One emulated frame at 176x144, one core ({emulated['runs']} runs, "
                f"{emulated['frames_differing_from_the_previous']} differing from the previous)", [
        (part, ms(emulated[part]), p99_ms(emulated[part])) for part in ("render", "error_model", "total")
    ], ("RgbdSensor (RenderEngineVtk) + SR4000 errors", "median ms", "p99 ms"))
    check = emulated["module_on_rendered_frame"]
    print(f"process_frame on the rendered frame: found {check['found']}, {check['distance_m']:.3f} m from the "
          f"elbow, {check['obstacle_error_m']:.3f} m from the sphere's centre")
    print_table("Targets", [
        (name, f"{t['value']:.3g}", t["bound"], "met" if t["met"] else "NOT met")
        for name, t in results["targets"].items()
    ], ("figure", "ours", "target", ""))
    print(f"\n(benchmark took {results['seconds']:.0f} s, pinned to CPU {results['cpu']})")


def run(out_dir: str) -> dict:
    rng = np.random.default_rng(SEED)
    with one_core() as cpu:
        start = time.perf_counter()
        low, low_points = time_resolution("176x144", SR4000, rng)
        high, _ = time_resolution("640x480", VGA, rng)
        ranges = [(r, replace(CUBE_WORLD, range_of_view_m=float(r))) for r in PAPER_TABLE_1_MS]
        flat = [(n, replace(CUBE_WORLD, pixel_stride=n, stride_flat=True)) for n in PAPER_TABLE_2_MS]
        square = [(n, replace(CUBE_WORLD, pixel_stride=n)) for n in PAPER_TABLE_2_MS]
        table_1 = cube_world_rows(low_points, "range_m", ranges)
        table_2 = cube_world_rows(low_points, "stride", flat)
        table_2_square = cube_world_rows(low_points, "stride", square)
        emulated = time_emulated_frame()
        seconds = time.perf_counter() - start

    growth = {"pixel_ratio": high["pixels"] / low["pixels"]}
    for stage in STAGES:
        growth[stage] = {
            "ns_per_pixel_176x144": low[stage]["median_us"] * 1e3 / low["pixels"],
            "ns_per_pixel_640x480": high[stage]["median_us"] * 1e3 / high["pixels"],
            "time_ratio": high[stage]["median_us"] / low[stage]["median_us"],
        }
    results = {
        "cpu": cpu,
        "seconds": seconds,
        "scene": {
            "camera_position_W": CAMERA_POSITION_W.tolist(), "camera_target_W": CAMERA_TARGET_W.tolist(),
            "q": Q.tolist(), "obstacle_W": P_WObstacle.tolist(), "obstacle_radius_m": OBSTACLE_RADIUS_M,
            "reflectivity": REFLECTIVITY, "frames": N_FRAMES, "seed": SEED,
        },
        "parameters": {
            "cube_size_m": CUBE_WORLD.cube_size_m, "min_points": CUBE_WORLD.min_points,
            "range_of_view_m": CUBE_WORLD.range_of_view_m, "pixel_stride": CUBE_WORLD.pixel_stride,
            "children_searched": CHILDREN_SEARCHED,
        },
        "176x144": low,
        "640x480": high,
        "growth": growth,
        "pyramid_cubes_8m": {"reference": len(pyramid_cube_indices(SR4000, CUBE_WORLD)), "paper": PAPER_PYRAMID_CUBES},
        "table_1": [{**row, "paper_ms": PAPER_TABLE_1_MS[row["range_m"]]} for row in table_1],
        "table_2": [
            {**row, "paper_ms": PAPER_TABLE_2_MS[row["stride"]], "points_square_stride": sq["points"],
             "ours_square_stride": sq["ours"]}
            for row, sq in zip(table_2, table_2_square)
        ],
        "emulated_frame": emulated,
        "targets": targets_of(low, high, growth, emulated),
    }
    print_report(results)
    write_json(out_dir, "camera", results)
    return results


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="bench/results", help="folder for camera.json")
    run(parser.parse_args(argv).out)


if __name__ == "__main__":
    main()
