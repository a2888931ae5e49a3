"""Benchmark of the floor under the simulation loop's C++ part: the scenario's MultibodyPlant alone
(PA-10 and room, discrete at T_r, gravity off for the arm, with drake_srs.diagram's joint servo:
add_servoed_world) and its SceneGraph, a constant desired state (the arm held at its start),
advanced over the scenario's duration in simulate()'s steps. Nothing of the robot or camera
module runs.

    python bench/plant_floor.py [--out bench/results] [--quick]
"""

from __future__ import annotations

import numpy as np

import harness

NAME = "plant_floor"
SCENARIO = "fig7_from_right"
QUICK_OVERRIDES = ["duration_s=1.0"]


def plant_alone(scenario_name: str, overrides: list[str]) -> dict:
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from drake_srs.diagram import add_servoed_world, initial_configuration
    from drake_srs.scenario import load_scenario

    scenario = load_scenario(scenario_name, overrides)
    q_initial = initial_configuration(scenario)
    builder = DiagramBuilder()
    _, servo = add_servoed_world(builder, scenario, q_initial)
    source = builder.AddSystem(ConstantVectorSource(np.concatenate([q_initial, np.zeros(7)])))
    builder.Connect(source.get_output_port(), servo.GetInputPort("desired_state"))
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    loop_s = harness.advance_as_simulate(simulator, scenario.duration_s)
    return {"scenario": scenario_name, "duration_s": scenario.duration_s, "loop_s": loop_s,
            "realtime_factor": scenario.duration_s / loop_s,
            "us_per_step": 1e6 * loop_s / round(scenario.duration_s / scenario.rates.robot_period_s)}


def run(out_dir: str) -> dict:
    bench = harness.BenchRun(NAME)
    floor = plant_alone(SCENARIO, QUICK_OVERRIDES if harness.quick() else [])
    print(f"\nthe plant alone ({SCENARIO}: PA-10 + room, SceneGraph, joint servo, T_r = 1 ms, nothing else): "
          f"{floor['loop_s']:.2f} s for {floor['duration_s']:.0f} s simulated ({floor['us_per_step']:.0f} µs a "
          f"step, realtime factor {floor['realtime_factor']:.1f})")
    return bench.finish(out_dir, {"plant_alone": floor})


def main(argv=None):
    harness.main(run, __doc__, argv)


if __name__ == "__main__":
    main()
