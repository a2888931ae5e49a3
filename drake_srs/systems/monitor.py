"""The ground-truth monitor: what really happened, sampled at a fixed rate.

In the diagram the monitor only records, with no Python call per sample (a Multiplexer and a
VectorLogSink, both C++): the joints, what the robot and camera modules output and how long
their cycles took (signals.MonitorSample). What that means is computed from the record
afterwards: Monitor.measurements poses the arm at each recorded q and the obstacle at each
sample's time on a context of the diagram's own and asks SceneGraph for the signed distance of
the obstacle to every link (the simulator's own ground truth); drake_srs.ground_truth turns
the measurements into the run's table.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, OutputPort
from pydrake.systems.primitives import LogVectorOutput, Multiplexer

from drake_srs.ground_truth import Measurements
from drake_srs.signals import MONITOR_SIGNALS, OBSTACLE_REPORT, MonitorSample, fields_slice
from drake_srs.station import LINK_BODIES

if TYPE_CHECKING:
    from drake_srs.scene import World

_Q = fields_slice(MonitorSample, MONITOR_SIGNALS["q"][0], len(MONITOR_SIGNALS["q"]))
_OBSTACLE = fields_slice(MonitorSample, MONITOR_SIGNALS["obstacle_W"][0], OBSTACLE_REPORT.size)


class Monitor:
    """What add_monitor added: the log (a VectorLogSink named monitor_log) and the geometry
    its measurements are taken on (the world's obstacle against each arm link's collision
    geometry, LINK_NAMES order)."""

    def __init__(self, log, world: "World"):
        self.log, self._world = log, world
        plant = world.plant
        self._links = tuple(plant.GetCollisionGeometriesForBody(plant.GetBodyByName(body, world.arm))[0]
                            for body in LINK_BODIES)

    def link_clearances(self, root_context) -> list[float]:
        """The signed distance (m) of the obstacle to every link in the state of root_context
        (the running simulation's: a run can stop at contact)."""
        scene_graph = self._world.scene_graph
        query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(root_context))
        obstacle = self._world.obstacle.geometry_id
        return [query.ComputeSignedDistancePairClosestPoints(obstacle, link).distance for link in self._links]

    def measurements(self, diagram: Diagram, root_context) -> Measurements:
        """The measurements of the run whose root context is root_context."""
        record = self.log.FindLog(root_context)
        times, samples = record.sample_times(), record.data().T
        context = diagram.CreateDefaultContext()
        plant, arm = self._world.plant, self._world.arm
        plant_context = plant.GetMyMutableContextFromRoot(context)
        clearances = []
        for t, sample in zip(times, samples):
            context.SetTime(t)
            plant.SetPositions(plant_context, arm, sample[_Q])
            clearances.append(self.link_clearances(context))
        sample = MonitorSample(samples.T)
        obstacle = samples[:, _OBSTACLE]
        return Measurements(
            times, samples[:, _Q], sample.psi_command, sample.intrusion, sample.ik_status,
            sample.controller_compute_s + sample.ik_compute_s, sample.camera_cycle_s,
            (obstacle[:, OBSTACLE_REPORT.count_index] > 0).astype(float), obstacle[:, OBSTACLE_REPORT.position_slice(0)],
            np.reshape(clearances, (len(times), len(self._links))),
            np.reshape([self._world.obstacle.position_at(t) for t in times], (len(times), 3)))


def add_monitor(builder: DiagramBuilder, period_s: float, signals: dict[str, OutputPort], world: "World") -> Monitor:
    """Records `signals` (one OutputPort per name of signals.MONITOR_SIGNALS, in that order, of
    its size) every period_s; the world is the diagram's (add_world), whose obstacle and arm
    links the measurements are taken on."""
    if list(signals) != list(MONITOR_SIGNALS):
        raise ValueError(f"the monitor records {list(MONITOR_SIGNALS)}, in that order; got {list(signals)}")
    sizes = [len(fields) for fields in MONITOR_SIGNALS.values()]
    record = builder.AddSystem(Multiplexer(sizes))
    record.set_name("monitor")
    for index, ((name, port), size) in enumerate(zip(signals.items(), sizes)):
        if port.size() != size:
            raise ValueError(f"monitor signal '{name}' must have size {size}, got {port.size()}")
        builder.Connect(port, record.get_input_port(index))
    log = LogVectorOutput(record.get_output_port(), builder, period_s)
    log.set_name("monitor_log")
    return Monitor(log, world)
