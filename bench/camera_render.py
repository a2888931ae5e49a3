"""Benchmark of one emulated camera frame: the shipped TofCamera (Drake's RgbdSensor with
RenderEngineVtk, then the SR4000 error model) at 176×144 on lab.py's scene in a MultibodyPlant
and SceneGraph, timed through its output ports (depth_image_ideal: the render; then depth_image:
the error model, the render cached), with the time and the arm's joints changing every call so
that the render is never a cache hit; then the module on the rendered frame. Pinned to one core.

    python bench/camera_render.py [--out bench/results] [--quick]
"""

from __future__ import annotations

import math
import time

import numpy as np

import harness
import lab
from drake_srs.perception import process_frame

NAME = "camera_render"
RENDER_RUNS = 200
TARGET_EMULATED_FRAME_MS = 10.0


def tof_camera_diagram():
    """The PA-10, the room and the obstacle sphere in a MultibodyPlant and SceneGraph, and the
    shipped TofCamera at lab.X_WC; returns the diagram's context, the plant's context, the
    camera's context, the camera and the plant."""
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    from drake_srs.station import add_pa10, add_room
    from drake_srs.systems import ObstacleMotion, TofCamera, add_renderer

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    add_pa10(plant)
    add_room(plant)
    plant.Finalize()
    obstacle = builder.AddSystem(ObstacleMotion(scene_graph, [0.0, 1.0], [lab.P_WObstacle] * 2,
                                                lab.OBSTACLE_RADIUS_M))
    builder.Connect(obstacle.GetOutputPort("geometry_pose"), scene_graph.get_source_pose_port(obstacle.source_id))
    add_renderer(scene_graph)
    camera = builder.AddSystem(TofCamera(lab.X_WC, intrinsics=lab.SR4000, sr4000=lab.SR4000_ERRORS, seed=lab.SEED,
                                         reflectivity=lab.REFLECTIVITY))
    builder.Connect(scene_graph.get_query_output_port(), camera.GetInputPort("query_object"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return context, plant.GetMyMutableContextFromRoot(context), camera.GetMyContextFromRoot(context), camera, plant


def time_emulated_frame(runs: int) -> dict:
    context, plant_context, camera_context, camera, plant = tof_camera_diagram()
    ideal_port, depth_port = camera.GetOutputPort("depth_image_ideal"), camera.GetOutputPort("depth_image")
    render, errors, distinct, previous = [], [], 0, None
    for i in range(runs + 1):  # the first call sets up VTK's pipeline: not timed
        context.SetTime(i * 0.02)
        q = lab.Q.copy()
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
    plant.SetPositions(plant_context, lab.Q)
    measured = depth_port.Eval(camera_context).data[:, :, 0]
    amplitude = camera.GetOutputPort("amplitude_image").Eval(camera_context).data[:, :, 0]
    result = process_frame(measured, lab.X_WC, lab.Q, amplitude=amplitude)
    return {
        "runs": runs,
        "frames_differing_from_the_previous": distinct,
        "render": harness.stats_us(render),
        "error_model": harness.stats_us(errors),
        "total": harness.stats_us(render + errors),
        "module_on_rendered_frame": {
            "found": bool(result.found), "distance_m": result.distance_m,
            "obstacle_error_m": float(np.linalg.norm(result.p_WO - lab.P_WObstacle)),
        },
    }


def run(out_dir: str) -> dict:
    bench = harness.BenchRun(NAME)
    with harness.one_core() as cpu:
        emulated = time_emulated_frame(harness.reps(RENDER_RUNS))
    results = {"cpu": cpu, "scene": lab.scene(), "emulated_frame": emulated, "targets": {
        "emulated_frame_median_ms": harness.target(emulated["total"]["median_us"] / 1e3, "<=",
                                                   TARGET_EMULATED_FRAME_MS)}}
    harness.print_table(f"One emulated frame at 176x144, one core ({emulated['runs']} runs, "
                        f"{emulated['frames_differing_from_the_previous']} differing from the previous)", [
        (part, harness.ms(emulated[part]), harness.p99_ms(emulated[part])) for part in ("render", "error_model", "total")
    ], ("RgbdSensor (RenderEngineVtk) + SR4000 errors", "median ms", "p99 ms"))
    check = emulated["module_on_rendered_frame"]
    print(f"process_frame on the rendered frame: found {check['found']}, {check['distance_m']:.3f} m from the "
          f"elbow, {check['obstacle_error_m']:.3f} m from the sphere's centre")
    harness.print_targets(results["targets"])
    return bench.finish(out_dir, results)


def main(argv=None):
    harness.main(run, __doc__, argv)


if __name__ == "__main__":
    main()
