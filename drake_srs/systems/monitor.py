"""The ground-truth monitor: what really happened, sampled at a fixed rate.

In the diagram the monitor only records, with no Python call per sample (a Multiplexer and a
VectorLogSink, both C++): the joints, what the robot and camera modules output and how long
their cycles took, the camera watchdog, the task's time and the camera faults
(signals.MonitorSample). What that means is computed from the record afterwards:
Monitor.measurements poses the arm at each recorded q and the moving obstacles at
each sample's time on a context of the diagram's own and asks SceneGraph for the signed
distance of every object (moving and static, World.object_ids) to every link (the simulator's
own ground truth); drake_srs.ground_truth turns the measurements into the run's table.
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
_FAULTS = fields_slice(MonitorSample, MONITOR_SIGNALS["camera_faults"][0], len(MONITOR_SIGNALS["camera_faults"]))


class Monitor:
    """What add_monitor added: the log (a VectorLogSink named monitor_log) and the geometry
    its measurements are taken on (each of the world's objects against each arm link's
    collision geometry, LINK_NAMES order)."""

    def __init__(self, log, world: "World"):
        self.log, self._world = log, world
        plant = world.plant
        self._links = tuple(plant.GetCollisionGeometriesForBody(plant.GetBodyByName(body, world.arm))[0]
                            for body in LINK_BODIES)

    def object_clearances(self, root_context) -> np.ndarray:
        """The signed distance (m) of every object (World.object_ids, rows) to every link
        (columns) in the state of root_context."""
        scene_graph = self._world.scene_graph
        query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(root_context))
        return np.array([[query.ComputeSignedDistancePairClosestPoints(obj, link).distance for link in self._links]
                         for obj in self._world.object_ids]).reshape(len(self._world.object_ids), len(self._links))

    def link_clearances(self, root_context) -> list[float]:
        """The signed distance (m) of the nearest object to every link in the state of
        root_context (the running simulation's: a run can stop at contact)."""
        return self.object_clearances(root_context).min(axis=0).tolist()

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
            clearances.append(self.object_clearances(context))
        n, objects, links = len(times), len(self._world.object_ids), len(self._links)
        clearances = np.reshape(clearances, (n, objects, links))
        sample = MonitorSample(samples.T)
        obstacle = samples[:, _OBSTACLE]
        first = self._world.obstacles[0] if self._world.obstacles else None
        centre = (np.reshape([first.position_at(t) for t in times], (n, 3)) if first is not None
                  else np.full((n, 3), np.nan))
        return Measurements(
            times=times, q=samples[:, _Q], psi_command=sample.psi_command, intrusion=sample.intrusion,
            ik_status=sample.ik_status, robot_cycle_s=sample.controller_compute_s + sample.ik_compute_s,
            camera_cycle_s=sample.camera_cycle_s,
            seen=(obstacle[:, OBSTACLE_REPORT.count_index] > 0).astype(float),
            seen_W=obstacle[:, OBSTACLE_REPORT.position_slice(0)],
            link_clearances=clearances.min(axis=1) if objects else np.full((n, links), np.inf), obstacle_W=centre,
            protective_stop=sample.protective_stop, threatened_link=sample.threatened_link,
            watchdog_tripped=sample.watchdog_tripped, watchdog_trips=sample.watchdog_trips,
            watchdog_tripped_s=sample.watchdog_tripped_s, task_time_s=sample.task_time_s,
            camera_faults=samples[:, _FAULTS],
            object_clearances=clearances.min(axis=2), object_names=self._world.object_names,
            obstacle_reports=obstacle)


def add_monitor(builder: DiagramBuilder, period_s: float, signals: dict[str, OutputPort], world: "World") -> Monitor:
    """Records `signals` (one OutputPort per name of signals.MONITOR_SIGNALS, in that order, of
    its size) every period_s; the world is the diagram's (add_world), whose objects and arm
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
