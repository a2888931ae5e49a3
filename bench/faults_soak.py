"""Soak of the camera path under random faults of every kind (issue 10, item 6): a few thousand
camera frames of fig7_from_right's scene through the real camera chain (rendered, filtered,
cube-world, extractor) and the camera module's boundary, with frames dropped, late, stale and
corrupted (each corruption kind in turn), read by the robot module's camera watchdog. It
prints the resident memory (current and peak) at intervals, to show that it stays flat, and
fails if any exception escapes the loop.

    python bench/faults_soak.py [--out bench/results] [--quick]
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer

import harness
from drake_srs.camera_scene import CameraScene, InProcessFrames, add_camera_chain
from drake_srs.control import auto_max_frame_age
from drake_srs.diagram import initial_configuration
from drake_srs.faults import CORRUPTIONS, FAULT_KINDS, FaultPlan, FrameFaults
from drake_srs.perception import Sr4000Params
from drake_srs.perception.scenes import look_at
from drake_srs.scenario import Faults, load_scenario
from drake_srs.scene import add_world
from drake_srs.signals import CameraFaults, WatchdogState
from drake_srs.systems import CameraModule, add_renderer
from drake_srs.systems.robot import FrameWatchdog

NAME = "faults_soak"
FRAMES = 3000
QUICK_FRAMES = 200
INTERVALS = 10
FAULTS = Faults(drop_probability=0.05, late_probability=0.1, late_by_s=0.013, corrupt_probability=0.1)
STALE_EVERY_FRAMES, STALE_FRAMES = 150, 8
"""A stale window (no new frame for STALE_FRAMES·T_c, long enough to trip the watchdog) every
STALE_EVERY_FRAMES frames."""
TARGETS = {"rss_growth_mb": 20.0}
"""Current resident memory from the second interval to the last may not grow by more."""


class SoakPlan:
    """The soak's faults: FAULTS from the scenario's seed, the corruption kind rotating over
    CORRUPTIONS frame by frame, and a stale window every STALE_EVERY_FRAMES frames (a FaultPlan
    per corruption kind; the frame's index picks one)."""

    def __init__(self, seed: int, period_s: float):
        self.period_s = period_s
        self._plans = [FaultPlan(dataclasses.replace(FAULTS, corruption=kind), seed, period_s) for kind in CORRUPTIONS]
        self.late_by_s = self._plans[0].late_by_s

    def at(self, t: float):
        index = max(0, round(t / self.period_s))
        faults = self._plans[index % len(self._plans)].at(t)
        if index % STALE_EVERY_FRAMES >= STALE_EVERY_FRAMES - STALE_FRAMES:
            return FrameFaults(stale=True)
        return faults


def camera_scene(scenario, plan) -> CameraScene:
    """build_camera_scene's diagram with the soak's fault plan."""
    builder = DiagramBuilder()
    world = add_world(builder, scenario)
    joints = builder.AddSystem(Demultiplexer([7, 7]))
    builder.Connect(world.plant.get_state_output_port(world.arm), joints.get_input_port())
    add_renderer(world.scene_graph)
    chain = add_camera_chain(
        builder, world.scene_graph, look_at(scenario.camera.position_m, scenario.camera.look_at_m),
        params=scenario.perception_params(), sr4000=Sr4000Params(), period_s=scenario.rates.camera_period_s,
        seed=scenario.seed, q_source=joints.get_output_port(0), faults=plan)
    return CameraScene(builder.Build(), world.plant, world.arm, chain)


def rss_mb() -> tuple[float, float]:
    """(current, peak) resident memory of this process, MB (VmRSS, VmHWM)."""
    fields = dict(line.split(":", 1) for line in Path("/proc/self/status").read_text().splitlines() if ":" in line)
    return float(fields["VmRSS"].split()[0]) / 1024.0, float(fields["VmHWM"].split()[0]) / 1024.0


def add_loop_s() -> float:
    """The brief's yardstick: a plain 3 M-iteration loop `x += i` (s)."""
    start, x = time.perf_counter(), 0
    for i in range(3_000_000):
        x += i
    return time.perf_counter() - start


def soak(frames: int) -> dict:
    scenario = load_scenario("fig7_from_right")
    period_s = scenario.rates.camera_period_s
    plan = SoakPlan(scenario.seed, period_s)
    builder = DiagramBuilder()
    module = builder.AddSystem(CameraModule(InProcessFrames(camera_scene(scenario, plan)), period_s=period_s,
                                            faults=plan))
    q = builder.AddSystem(ConstantVectorSource(initial_configuration(scenario)))
    builder.Connect(q.get_output_port(), module.GetInputPort("q"))
    watchdog = builder.AddSystem(FrameWatchdog(auto_max_frame_age(period_s, 0.0), period_s=period_s / 4))
    builder.Connect(module.GetOutputPort("obstacle_W"), watchdog.GetInputPort("obstacle_W"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_context()
    simulator.Initialize()
    samples = []
    start = time.perf_counter()
    for k in range(1, INTERVALS + 1):
        simulator.AdvanceTo(frames * period_s * k / INTERVALS)
        current, peak = rss_mb()
        shown = module.GetOutputPort("obstacle_W").Eval(module.GetMyContextFromRoot(context))
        samples.append({"frames": round(frames * k / INTERVALS), "wall_s": time.perf_counter() - start,
                        "rss_mb": current, "peak_rss_mb": peak, "shown_finite": bool(np.isfinite(shown[0]))})
        print(f"  {samples[-1]['frames']:5d} frames  {samples[-1]['wall_s']:6.1f} s  RSS {current:7.1f} MB  "
              f"peak {peak:7.1f} MB", flush=True)
    counts = CameraFaults(module.GetOutputPort("fault_counts").Eval(module.GetMyContextFromRoot(context)))
    state = WatchdogState(watchdog.GetOutputPort("watchdog").Eval(watchdog.GetMyContextFromRoot(context)))
    return {
        "frames": frames, "camera_period_s": period_s, "faults": {kind: int(getattr(counts, kind)) for kind in FAULT_KINDS},
        "rejected": int(counts.rejected), "watchdog_trips": int(state.trips),
        "watchdog_tripped_s": float(state.tripped_s), "samples": samples,
        "frame_ms": 1e3 * samples[-1]["wall_s"] / frames,
        "rss_growth_mb": samples[-1]["rss_mb"] - samples[min(1, len(samples) - 1)]["rss_mb"],
        "peak_growth_mb": samples[-1]["peak_rss_mb"] - samples[min(1, len(samples) - 1)]["peak_rss_mb"],
    }


def run(out_dir: str) -> dict:
    bench = harness.BenchRun(NAME)
    loop_before = add_loop_s()
    print(f"a plain 3 M-iteration loop `x += i`: {loop_before:.3f} s")
    result = soak(QUICK_FRAMES if harness.quick() else FRAMES)
    loop_after = add_loop_s()
    result["add_loop_3m_s"] = {"before": loop_before, "after": loop_after}
    result["targets"] = {"rss_growth_mb": harness.target(result["rss_growth_mb"], "<=", TARGETS["rss_growth_mb"])}
    harness.print_table(f"{result['frames']} frames with random faults ({result['frame_ms']:.1f} ms per frame; "
                        f"`x += i` 3 M loop {loop_before:.3f} s before, {loop_after:.3f} s after)", [
        *((kind, count) for kind, count in result["faults"].items()), ("rejected (bad frame)", result["rejected"]),
        ("watchdog trips", result["watchdog_trips"]), ("watchdog tripped s", f"{result['watchdog_tripped_s']:.2f}"),
        ("RSS growth after the first interval, MB", f"{result['rss_growth_mb']:.1f}"),
        ("peak RSS growth after the first interval, MB", f"{result['peak_growth_mb']:.1f}"),
    ], ("fault soak", "count"))
    harness.print_targets(result["targets"])
    if not math.isfinite(result["rss_growth_mb"]):
        raise RuntimeError("no memory samples")
    return bench.finish(out_dir, result)


def main(argv=None):
    harness.main(run, __doc__, argv)


if __name__ == "__main__":
    main()
