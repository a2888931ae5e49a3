"""The system graph drawn like the paper's Fig. 4: a block diagram of the simulated Diagram with
its systems grouped into the modules they belong to, instead of Drake's own Graphviz (which
shows all ~40 ports of the plant and no modules).

    camera module:  tof_camera -> jump_edge_filter -> self_filter -> cube_world_builder
                    -> obstacle_extractor -> camera_module (the held boundary)
    robot module:   trajectory_generator, frame_watchdog, obstacle_tracker, arm_angle_planner,
                    task_rate_arbiter, arm_angle_controller -> analytic_ik
    world:          joint_servo -> plant <-> scene_graph <- obstacle_motion_*, joint_positions
    measurement:    monitor -> monitor_log (kept, as a small cluster on the right; its 12
                    incoming edges are not drawn: each input port names its source instead,
                    "psi_command \u2190 arm_angle_controller", so they do not cross the picture)

Each system is one node labelled with its name (and, small, its class), listing only its
connected ports, inputs on the left and outputs on the right. The camera chain does not run in
the simulated diagram: build_diagram puts a CameraModule there, whose FrameSource computes each
frame on the module's own copy of the scene, in this process (InProcessFrames) or in a worker
process (WorkerFrames). The chain is drawn inside the camera module cluster as a sub-box: with
its real systems and connections where they are at hand (the in-process source's scene, or
camera_chain), else as the five stages in order (the worker's, which live in another process).
The dashed edges between the boundary and that sub-box are the FrameSource's calls, not Drake
connections. Edges carry no labels (both ends of a Drake connection already name their ports)
except those dashed ones and the long feedback of the measured q from the world to the modules.

system_graph_dot(diagram) is the DOT text; write_system_graph(diagram, path) draws it as .svg
or .png through Graphviz's dot (or writes .dot): every run's system.svg, `drake-srs graph` and
`make graph`.
"""

from __future__ import annotations

import html
import re
import shutil
import subprocess
from pathlib import Path

CAMERA_STAGES = (
    ("tof_camera", "TofCamera"),
    ("jump_edge_filter", "JumpEdgeFilter"),
    ("self_filter", "SelfFilter"),
    ("cube_world_builder", "CubeWorldBuilder"),
    ("obstacle_extractor", "ObstacleExtractor"),
)
"""The camera chain's stages in order, as camera_scene.add_camera_chain names them."""

CAMERA_MODULE = ("camera_module", "obstacle_hold", "camera_off", "camera_off_faults")
"""The camera module's boundary systems (or build_diagram's stand-ins with the camera off)."""
ROBOT_MODULE = ("trajectory_generator", "frame_watchdog", "obstacle_tracker", "arm_angle_planner",
                "task_rate_arbiter", "arm_angle_controller", "analytic_ik",
                "avoidance_off", "watchdog_off", "paper_law_safety")
"""The robot module's systems (and build_diagram's stand-ins with avoidance off / the paper's law)."""
WORLD = ("plant", "scene_graph", "joint_servo", "joint_positions")
"""The simulated world: the PA-10 with its joint servo and encoders, the scene, the objects' motions."""
WORLD_PREFIXES = ("obstacle_motion", "meshcat")
MEASUREMENT = ("monitor", "monitor_log")

CLUSTERS = (
    ("camera", "camera module", "#e3f0fb", "every T_c"),
    ("robot", "robot module", "#e6f4e4", "every T_r"),
    ("world", "world", "#f2f2f2", None),
    ("measurement", "measurement", "#ffffff", None),
)
"""(key, title, fill, note) of the clusters, left to right."""
CHAIN_FILL = "#cfe3f5"
_RANK = {key: rank for rank, (key, *_) in enumerate(CLUSTERS)}

CHAIN_SOURCE_NOTES = {
    "InProcessFrames": "camera chain (in this process, on its own copy of the scene)",
    "WorkerFrames": "camera chain (in a worker process, on its own copy of the scene)",
}


def _module_of(name: str) -> str | None:
    stages = {stage for stage, _ in CAMERA_STAGES}
    if name in stages or name in CAMERA_MODULE:
        return "camera"
    if name in ROBOT_MODULE:
        return "robot"
    if name in WORLD or name.startswith(WORLD_PREFIXES):
        return "world"
    if name in MEASUREMENT:
        return "measurement"
    return None


def _port_aliases(system) -> dict[tuple[str, str], str]:
    """Readable names for ports of primitives whose own names say nothing (u0, y0)."""
    name = system.get_name()
    if name == "monitor" and type(system).__name__ == "Multiplexer":
        from drake_srs.signals import MONITOR_SIGNALS

        if system.num_input_ports() == len(MONITOR_SIGNALS):
            return {("in", f"u{i}"): signal for i, signal in enumerate(MONITOR_SIGNALS)} | {("out", "y0"): "record"}
    if name == "joint_positions" and type(system).__name__ == "Demultiplexer":
        return {("in", "u0"): "state", ("out", "y0"): "q", ("out", "y1"): "v"}
    return {}


def _shown_name(system) -> str:
    """The system's name, or "(unnamed)" for Drake's default one (drake/systems/Class@address)."""
    name = system.get_name()
    return "(unnamed)" if re.fullmatch(r"drake/.+@[0-9a-fA-F]+", name) else name


def _snake(name: str) -> str:
    """A port name as shown: Drake's own (snake_case, with monogram frames such as X_WE or _W
    kept), anything else in it turned into underscores."""
    return re.sub(r"[^0-9A-Za-z_]+", "_", name).strip("_") or name


class _Graph:
    def __init__(self):
        self.nodes: dict[str, list[str]] = {key: [] for key, *_ in CLUSTERS} | {None: []}
        self.subclusters: dict[str, list[str]] = {}
        self.edges: list[str] = []

    def node(self, module: str | None, text: str) -> None:
        self.nodes[module].append(text)

    def edge(self, text: str) -> None:
        self.edges.append(text)


def _node_text(node_id: str, name: str, class_name: str, inputs: list[tuple[int, str]],
               outputs: list[tuple[int, str]], fill: str = "white") -> str:
    """A node as an HTML table: the title row, then its connected inputs (left, port i<k>) and
    outputs (right, port o<k>)."""
    esc = html.escape
    title = f"<B>{esc(name)}</B>"
    if class_name and class_name != name:
        title += f'<BR/><FONT POINT-SIZE="9" COLOR="#555555">{esc(class_name)}</FONT>'
    columns = (1 if inputs else 0) + (1 if outputs else 0)
    rows = [f'<TR><TD COLSPAN="{max(columns, 1)}" BGCOLOR="{fill}">{title}</TD></TR>']
    for row in range(max(len(inputs), len(outputs))):
        cells = []
        if inputs:
            cells.append(f'<TD PORT="i{inputs[row][0]}" ALIGN="LEFT">{esc(inputs[row][1])}</TD>'
                         if row < len(inputs) else '<TD BORDER="0"></TD>')
        if outputs:
            cells.append(f'<TD PORT="o{outputs[row][0]}" ALIGN="RIGHT">{esc(outputs[row][1])}</TD>'
                         if row < len(outputs) else '<TD BORDER="0"></TD>')
        rows.append(f"<TR>{''.join(cells)}</TR>")
    table = ('<<TABLE BORDER="0" CELLBORDER="1" CELLSPACING="0" CELLPADDING="3">'
             + "".join(rows) + "</TABLE>>")
    return f'{node_id} [label={table}];'


def _connections(diagram) -> list[tuple[object, int, object, int]]:
    """(source system, output index, sink system, input index) of every connection among the
    diagram's own subsystems, in a stable order."""
    order = {id(system): k for k, system in enumerate(diagram.GetSystems())}
    found = [(source, int(out), sink, int(inp))
             for (sink, inp), (source, out) in diagram.connection_map().items()]
    return sorted(found, key=lambda c: (order[id(c[0])], c[1], order[id(c[2])], c[3]))


def _connected_ports(systems, connections):
    """{id(system): ([(input index, shown name)], [(output index, shown name)])}: only the
    ports that take part in a connection."""
    used_in: dict[int, set[int]] = {}
    used_out: dict[int, set[int]] = {}
    for source, out, sink, inp in connections:
        used_out.setdefault(id(source), set()).add(out)
        used_in.setdefault(id(sink), set()).add(inp)
    ports = {}
    for system in systems:
        aliases = _port_aliases(system)
        inputs = [(i, aliases.get(("in", system.get_input_port(i).get_name()),
                                  _snake(system.get_input_port(i).get_name())))
                  for i in sorted(used_in.get(id(system), ()))]
        outputs = [(o, aliases.get(("out", system.get_output_port(o).get_name()),
                                   _snake(system.get_output_port(o).get_name())))
                   for o in sorted(used_out.get(id(system), ()))]
        ports[id(system)] = (inputs, outputs)
    return ports


def _chain_diagram(camera_chain, diagram):
    """The diagram holding the camera chain's systems, or None: camera_chain may be a Diagram
    (build_camera_scene's), a camera_scene.CameraScene, a FrameSource with a .scene, a
    camera_scene.CameraChain (its systems are then looked up in no diagram: returned as a tuple),
    or None: the in-process frame source of the diagram's CameraModule, if it has one."""
    from pydrake.systems.framework import Diagram

    if camera_chain is None:
        for system in diagram.GetSystems():
            source = getattr(system, "frame_source", None)
            if source is not None and hasattr(source, "scene"):
                return source.scene.diagram
        return None
    if isinstance(camera_chain, Diagram):
        return camera_chain
    if hasattr(camera_chain, "scene"):
        return camera_chain.scene.diagram
    if hasattr(camera_chain, "diagram"):
        return camera_chain.diagram
    if hasattr(camera_chain, "obstacle_extractor"):  # a CameraChain
        return tuple(getattr(camera_chain, field) for field in
                     ("camera", "jump_edge_filter", "self_filter", "cube_world_builder", "obstacle_extractor"))
    raise TypeError(f"camera_chain must be a camera scene Diagram, CameraScene, FrameSource with a scene or "
                    f"CameraChain, got {type(camera_chain).__name__}")


def _draw_chain(graph: _Graph, chain, boundary_id: str, note: str) -> None:
    """The camera chain as a sub-box of the camera module cluster: its stages with their
    connected ports and connections where chain is a diagram, the stages in order where it is
    a tuple of them, the five stages by name where it is None; the scene copy the chain looks
    at as a note; the boundary's FrameSource calls as dashed edges."""
    lines, scene_id, call = [], "chain_scene", 'style=dashed, color="#1f5f99", fontcolor="#1f5f99", fontsize=9'
    from_scene = []  # the heads of the edges from the scene copy
    if chain is None or isinstance(chain, tuple):
        named = [(name, class_name, None) for name, class_name in CAMERA_STAGES] if chain is None else [
            (system.get_name(), type(system).__name__, system) for system in chain]
        stage_ids = [f"chain_{k}" for k in range(len(named))]
        for node_id, (name, class_name, _) in zip(stage_ids, named):
            lines.append(_node_text(node_id, name, class_name, [], [], fill=CHAIN_FILL))
        for a, b in zip(stage_ids, stage_ids[1:]):
            graph.edge(f"{a} -> {b};")
        from_scene.append(stage_ids[0])
        last_id = stage_ids[-1]
    else:
        by_name = {system.get_name(): system for system in chain.GetSystems()}
        stages = [by_name[name] for name, _ in CAMERA_STAGES if name in by_name]
        stage_ids = {id(system): f"chain_{k}" for k, system in enumerate(stages)}
        connections = [c for c in _connections(chain) if id(c[2]) in stage_ids]
        ports = _connected_ports(stages, connections)
        for system in stages:
            inputs, outputs = ports[id(system)]
            lines.append(_node_text(stage_ids[id(system)], system.get_name(), type(system).__name__,
                                    inputs, outputs, fill=CHAIN_FILL))
        for source, out, sink, inp in connections:
            head = f"{stage_ids[id(sink)]}:i{inp}:w"
            if id(source) in stage_ids:
                graph.edge(f"{stage_ids[id(source)]}:o{out}:e -> {head};")
            else:
                from_scene.append(head)
        last_id = stage_ids[id(stages[-1])] if stages else None
    lines.append(f'{scene_id} [shape=note, style=filled, fillcolor="#fffbe6", fontsize=9, '
                 f'label="own copy of the scene\\n(arm at the frame\'s q,\\nobjects at its t)"];')
    for head in from_scene:
        graph.edge(f'{scene_id} -> {head} [color="#777777"];')
    graph.edge(f'{boundary_id} -> {scene_id} [{call}, label="submit(t, q)", constraint=false];')
    if last_id is not None:
        graph.edge(f'{last_id} -> {boundary_id} [{call}, label="result: obstacle_W"];')
    graph.subclusters[note] = lines


def system_graph_dot(diagram, *, camera_chain=None) -> str:
    """The DOT text of `diagram` drawn like the paper's Fig. 4 (see the module's docstring):
    one node per subsystem with its connected ports only, in clusters "camera module",
    "robot module", "world" and "measurement" (the monitor and its log: kept, small, on the
    right; the monitor's input ports name their sources instead of 12 edges), left to right;
    the measured q fed back from the world is a thin labelled edge that does not constrain
    the layout. Systems of no module
    (a diagram other than build_diagram's) are drawn outside the clusters.

    camera_chain: where the camera chain's systems are, to draw them inside the camera module
    (a camera scene Diagram, a camera_scene.CameraScene, a FrameSource with a .scene, or a
    camera_scene.CameraChain); None: the in-process FrameSource's scene if the diagram's
    CameraModule has one, else (a worker process) the five stages by name, in order. A diagram
    that holds the stages itself (build_camera_scene's) draws them as they are."""
    systems = list(diagram.GetSystems())
    connections = _connections(diagram)
    ports = _connected_ports(systems, connections)
    ids = {id(system): f"s{k}" for k, system in enumerate(systems)}
    module = {id(system): _module_of(system.get_name()) for system in systems}
    graph = _Graph()
    fills = {key: fill for key, _, fill, _ in CLUSTERS}

    stage_rank = {name: k for k, (name, _) in enumerate(CAMERA_STAGES)}
    ordered = sorted(systems, key=lambda s: (stage_rank.get(s.get_name(), -1), ids[id(s)]))
    recorded = {(id(sink), inp): source.get_name() for source, out, sink, inp in connections
                if module[id(sink)] == "measurement" and module[id(source)] != "measurement"}
    boundary = None
    for system in ordered:
        inputs, outputs = ports[id(system)]
        inputs = [(i, f"{name} \u2190 {recorded[id(system), i]}" if (id(system), i) in recorded else name)
                  for i, name in inputs]
        graph.node(module[id(system)], _node_text(ids[id(system)], _shown_name(system), type(system).__name__,
                                                  inputs, outputs))
        if type(system).__name__ == "CameraModule" and boundary is None:
            boundary = system

    for source, out, sink, inp in connections:
        tail_module, head_module = module[id(source)], module[id(sink)]
        attributes = []
        if head_module == "measurement" and tail_module != "measurement":
            attributes += ["style=invis", "weight=0"]  # the monitor's port names its source instead
        elif (tail_module in _RANK and head_module in _RANK and _RANK[tail_module] > _RANK[head_module]):
            # feedback (the measured q back to the modules): labelled, its long way is hard to follow
            label = ports[id(source)][1][[o for o, _ in ports[id(source)][1]].index(out)][1]
            attributes += ["constraint=false", 'color="#555555"', f'label="{label}"', 'fontcolor="#555555"']
        elif tail_module != head_module:
            attributes += ["penwidth=1.6"]
        suffix = f" [{', '.join(attributes)}]" if attributes else ""
        graph.edge(f"{ids[id(source)]}:o{out}:e -> {ids[id(sink)]}:i{inp}:w{suffix};")

    holds_stages = any(system.get_name() in stage_rank for system in systems)
    if boundary is not None and not holds_stages:
        source = getattr(boundary, "frame_source", None)
        note = CHAIN_SOURCE_NOTES.get(type(source).__name__,
                                      f"camera chain (frames from {type(source).__name__})")
        chain = _chain_diagram(camera_chain, diagram)
        _draw_chain(graph, chain, ids[id(boundary)], note)

    return _render(diagram.get_name(), graph, fills)


def _render(title: str, graph: _Graph, fills: dict) -> str:
    heading = f", labelloc=t, label=<<B>{html.escape(title)}</B>>" if title else ""
    out = [
        f'digraph "{title.replace(chr(34), "")}" {{',
        '  graph [rankdir=LR, compound=true, newrank=true, nodesep=0.25, ranksep=0.45, fontname="Helvetica", '
        f'fontsize=12{heading}];',
        '  node [shape=plaintext, fontname="Helvetica", fontsize=10];',
        '  edge [fontname="Helvetica", fontsize=9, arrowsize=0.7];',
    ]
    for key, name, fill, note in CLUSTERS:
        nodes = graph.nodes[key]
        sub = graph.subclusters if key == "camera" else {}
        if not nodes and not sub:
            continue
        label = html.escape(name) + ("" if note is None else f' <FONT POINT-SIZE="9">({html.escape(note)})</FONT>')
        out.append(f'  subgraph "cluster_{key}" {{')
        out.append(f'    label=<<B>{label}</B>>; style="rounded,filled"; fillcolor="{fill}"; color="#888888";'
                   + (" fontsize=10;" if key == "measurement" else ""))
        for k, (sub_label, lines) in enumerate(sub.items()):
            out.append(f'    subgraph "cluster_camera_chain_{k}" {{')
            out.append(f'      label="{sub_label}"; labelloc=b; style="rounded,dashed,filled"; fillcolor="#f4f9fe"; '
                       f'color="#1f5f99"; fontsize=10;')
            out += [f"      {line}" for line in lines]
            out.append("    }")
        out += [f"    {line}" for line in nodes]
        out.append("  }")
    out += [f"  {line}" for line in graph.nodes[None]]
    out += [f"  {line}" for line in graph.edges]
    out.append("}")
    return "\n".join(out) + "\n"


def write_system_graph(diagram, path: Path, **kw) -> Path:
    """system_graph_dot(diagram, **kw) as SVG or PNG (by path's suffix) through Graphviz's dot,
    or as .dot where asked for, where dot is missing, or where it fails (a warning then says
    why; `dot -Tsvg system.dot -o system.svg` makes the picture later); returns the file
    written. A failing dot never costs the caller its other outputs."""
    import warnings

    path = Path(path)
    dot_text = system_graph_dot(diagram, **kw)
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix.lower()
    dot = shutil.which("dot")
    if suffix != ".dot" and dot is not None:
        try:
            done = subprocess.run([dot, f"-T{suffix[1:]}", "-o", str(path)], input=dot_text.encode(),
                                  capture_output=True, timeout=120)
            failure = None if done.returncode == 0 else (
                f"exit status {done.returncode}: {done.stderr.decode(errors='replace').strip()[-300:] or 'no message'}")
        except (OSError, subprocess.SubprocessError) as error:
            failure = f"{type(error).__name__}: {error}"
        if failure is None:
            return path
        path.unlink(missing_ok=True)
        warnings.warn(f"Graphviz's dot ({dot}) failed to draw {path.name} ({failure}); wrote "
                      f"{path.with_suffix('.dot').name} instead: to make the picture later, run "
                      f"`dot -T{suffix[1:]} {path.with_suffix('.dot').name} -o {path.name}` in its folder",
                      RuntimeWarning, stacklevel=2)
    path = path.with_suffix(".dot")
    path.write_text(dot_text)
    return path
