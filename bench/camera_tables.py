"""Benchmark of the cube-world against the paper's Tables 1 and 2: its cycle time against the range
of view and against the pixel stride, ours and the paper-faithful reference, on every valid pixel
of lab.py's 176×144 frames (the paper's "every nth pixel out of 25344"), and the number of cubes
in the viewing pyramid at 8 m. Pinned to one core.

    python bench/camera_tables.py [--out bench/results] [--quick]
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

import harness
import lab
from drake_srs.perception import build_cube_world, depth_to_points, grid_points
from drake_srs.perception.reference import pyramid_cube_indices, reference_cube_world

NAME = "camera_tables"
TABLE_REPEATS = 20
"""Passes over the frames for our cube-world (200 runs per row); the reference makes one pass
(10 runs per row)."""
PAPER_TABLE_1_MS = {1: 130, 2: 280, 3: 650, 4: 1380, 5: 2540}
"""Cycle time of the cube-world against the range of view (m), Intel Core Duo 2.1 GHz."""
PAPER_TABLE_2_MS = {1: 1200, 2: 580, 5: 270, 10: 150, 20: 89}
"""Cycle time of the cube-world against the pixel stride n at 8 m."""
PAPER_PYRAMID_CUBES = 102_554


def cube_world_rows(points, key: str, settings) -> list[dict]:
    """Times of the reference and of our cube-world on every valid pixel of each frame's points,
    for each (value of `key`, CubeWorldParams) in settings."""
    arguments = [(p, None) for p in points]
    rows = []
    for value, params in settings:
        ours = harness.time_calls(lambda p, k: build_cube_world(p, k, params), arguments, harness.reps(TABLE_REPEATS))
        reference_cube_world(*arguments[0], params, lab.SR4000, lab.CHILDREN_SEARCHED)
        reference = harness.time_calls(
            lambda p, k: reference_cube_world(p, k, params, lab.SR4000, lab.CHILDREN_SEARCHED), arguments)
        rows.append({
            key: value,
            "points": len(grid_points(*arguments[0], params)),
            "pyramid_cubes": len(pyramid_cube_indices(lab.SR4000, params)),
            "reference": {**harness.stats_us(reference), "runs": len(reference)},
            "ours": {**harness.stats_us(ours), "runs": len(ours)},
        })
    return rows


def print_report(results: dict) -> None:
    ms = harness.ms
    harness.print_table("Table 1: cube-world cycle time vs range of view (176x144, every valid pixel, stride 1)", [
        (row["range_m"], row["points"], row["pyramid_cubes"], row["paper_ms"], ms(row["reference"]),
         ms(row["ours"]), f"{row['reference']['median_us'] / row['ours']['median_us']:.0f}x")
        for row in results["table_1"]
    ], ("range m", "points", "pyramid cubes", "paper ms", "reference ms", "ours ms", "reference/ours"))
    harness.print_table("Table 2: cube-world cycle time vs pixel stride n (range 8 m; every nth of the 25344 pixels)", [
        (row["stride"], row["points"], row["paper_ms"], ms(row["reference"]), ms(row["ours"]),
         f"{row['reference']['median_us'] / row['ours']['median_us']:.0f}x", row["points_square_stride"],
         ms(row["ours_square_stride"]))
        for row in results["table_2"]
    ], ("n", "points", "paper ms", "reference ms", "ours ms", "reference/ours", "points (n x n)", "ours n x n ms"))
    cubes = results["pyramid_cubes_8m"]
    print(f"\nPyramid cubes at 8 m (SC = 10 cm, {math.degrees(lab.SR4000.fov_x):.1f} x "
          f"{math.degrees(lab.SR4000.fov_y):.1f} deg): {cubes['reference']} from the reference; the paper's eq. 1 "
          f"(about 45 deg): {cubes['paper']}")


def run(out_dir: str) -> dict:
    bench = harness.BenchRun(NAME)
    frames = lab.frames(lab.ideal(lab.SR4000), lab.SR4000, np.random.default_rng(lab.SEED))
    points = [depth_to_points(depth, lab.SR4000) for depth, _ in frames]
    base = lab.CUBE_WORLD
    with harness.one_core() as cpu:
        table_1 = cube_world_rows(points, "range_m", [(r, replace(base, range_of_view_m=float(r)))
                                                      for r in PAPER_TABLE_1_MS])
        table_2 = cube_world_rows(points, "stride", [(n, replace(base, pixel_stride=n, stride_flat=True))
                                                     for n in PAPER_TABLE_2_MS])
        table_2_square = cube_world_rows(points, "stride", [(n, replace(base, pixel_stride=n))
                                                            for n in PAPER_TABLE_2_MS])
    results = {
        "cpu": cpu,
        "scene": lab.scene(),
        "parameters": lab.parameters(),
        "pyramid_cubes_8m": {"reference": len(pyramid_cube_indices(lab.SR4000, base)), "paper": PAPER_PYRAMID_CUBES},
        "table_1": [{**row, "paper_ms": PAPER_TABLE_1_MS[row["range_m"]]} for row in table_1],
        "table_2": [
            {**row, "paper_ms": PAPER_TABLE_2_MS[row["stride"]], "points_square_stride": square["points"],
             "ours_square_stride": square["ours"]}
            for row, square in zip(table_2, table_2_square)
        ],
    }
    return bench.finish(out_dir, results, print_report)


def main(argv=None):
    harness.main(run, __doc__, argv)


if __name__ == "__main__":
    main()
