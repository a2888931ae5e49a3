"""The run log: what the diagram records beside the ground-truth monitor (signals.RUN_SIGNALS:
the camera watchdog, the task's time, the camera faults), at the monitor's period and with no
Python call per sample (a Multiplexer and a VectorLogSink, both C++). RecordingMonitor is the
monitor whose measurements carry it (Measurements.run: ground_truth.RUN_COLUMNS)."""

from __future__ import annotations

from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import LogVectorOutput, Multiplexer

from drake_srs.ground_truth import Measurements
from drake_srs.signals import RUN_SIGNALS
from drake_srs.systems.monitor import Monitor


class RecordingMonitor(Monitor):
    """A Monitor whose measurements also hold the run log's record (Measurements.run)."""

    def __init__(self, monitor: Monitor, run_log):
        super().__init__(monitor.log, monitor._world)
        self.run_log = run_log

    def measurements(self, diagram, root_context) -> Measurements:
        measured = super().measurements(diagram, root_context)
        return measured._replace(run=self.run_log.FindLog(root_context).data().T)


def add_run_log(builder: DiagramBuilder, monitor: Monitor, period_s: float,
                signals: dict[str, OutputPort]) -> RecordingMonitor:
    """Records `signals` (one OutputPort per name of signals.RUN_SIGNALS, in that order, of its
    size) every period_s, the monitor's; returns the monitor that reports them too."""
    if list(signals) != list(RUN_SIGNALS):
        raise ValueError(f"the run log records {list(RUN_SIGNALS)}, in that order; got {list(signals)}")
    sizes = [len(fields) for fields in RUN_SIGNALS.values()]
    record = builder.AddSystem(Multiplexer(sizes))
    record.set_name("run_record")
    for index, ((name, port), size) in enumerate(zip(signals.items(), sizes)):
        if port.size() != size:
            raise ValueError(f"run log signal '{name}' must have size {size}, got {port.size()}")
        builder.Connect(port, record.get_input_port(index))
    log = LogVectorOutput(record.get_output_port(), builder, period_s)
    log.set_name("run_log")
    return RecordingMonitor(monitor, log)
