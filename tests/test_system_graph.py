"""The system graph drawn like the paper's Fig. 4 (issue 12 item 1): drake_srs.system_graph
groups the default diagram's systems into a camera module, a robot module, the world and the
measurement, shows only connected ports, draws the camera chain inside the camera module
(in-process: its real systems; a worker: its stages by name) and renders through Graphviz."""

from __future__ import annotations

import os
import re
import shutil

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_srs.camera_scene import CameraChain
from drake_srs.diagram import build_diagram
from drake_srs.frame_source import CameraFrame
from drake_srs.scenario import DEFAULT_SCENARIO, load_scenario
from drake_srs.signals import OBSTACLE_REPORT
from drake_srs.system_graph import CAMERA_STAGES, system_graph_dot, write_system_graph
from drake_srs.systems import CameraModule

STAGES = [name for name, _ in CAMERA_STAGES]
STAGE_CLASSES = [class_name for _, class_name in CAMERA_STAGES]
ROBOT = ("trajectory_generator", "arm_angle_controller", "arm_angle_planner", "analytic_ik", "frame_watchdog",
         "obstacle_tracker", "task_rate_arbiter")
WORLD = ("plant", "scene_graph", "obstacle_motion_hand", "joint_servo", "joint_positions")
CLUSTER_TITLES = ("camera module", "robot module", "world", "measurement")


@pytest.fixture(scope="module")
def built():
    """The default scenario's diagram as `drake-srs graph` builds it (cli._graph)."""
    result = build_diagram(load_scenario(DEFAULT_SCENARIO), camera="in_process")
    yield result
    result.camera_frames.close()


@pytest.fixture(scope="module")
def dot_text(built):
    return system_graph_dot(built.diagram)


def clusters_of_nodes(text: str) -> tuple[dict[str, list[str]], dict[str, str]]:
    """({node title: [enclosing cluster ids, outermost first]}, {cluster id: its label}) of DOT
    text as system_graph_dot writes it (one subgraph opening or closing per line)."""
    stack, where, labels = [], {}, {}
    for line in text.splitlines():
        line = line.strip()
        opened = re.match(r'subgraph "(cluster_[^"]+)" \{', line)
        if opened:
            stack.append(opened.group(1))
            continue
        if line == "}":
            if stack:
                stack.pop()
            continue
        label = re.match(r"label=(.*?);", line)
        if label and stack and stack[-1] not in labels:
            labels[stack[-1]] = re.sub(r"<[^<>]*>", "", label.group(1)).strip('<>"')
        title = re.search(r"\[label=<<TABLE.*?<B>([^<]+)</B>", line)
        if title:
            where[title.group(1)] = list(stack)
    return where, labels


def node_line(text: str, title: str) -> str:
    lines = [line for line in text.splitlines() if f"<B>{title}</B>" in line]
    assert len(lines) == 1, f"{title}: {len(lines)} nodes"
    return lines[0]


def listed_ports(line: str) -> tuple[dict[int, str], dict[int, str]]:
    """({input index: shown name}, {output index: shown name}) of one node's line."""
    cells = re.findall(r'PORT="([io])(\d+)"[^>]*>([^<]*)</TD>', line)
    return ({int(k): name for kind, k, name in cells if kind == "i"},
            {int(k): name for kind, k, name in cells if kind == "o"})


def module_of(where, labels, title) -> str:
    """The label of the outermost cluster holding the node titled `title`."""
    assert title in where, f"no node {title}"
    assert where[title], f"{title} is in no cluster"
    return labels[where[title][0]].split("(")[0].strip()


def test_the_clusters_are_the_papers_modules(dot_text):
    where, labels = clusters_of_nodes(dot_text)
    titles = {label.split("(")[0].strip() for label in labels.values()}
    assert set(CLUSTER_TITLES) <= titles, titles
    assert "rankdir=LR" in dot_text


def test_each_system_is_in_its_module(dot_text):
    where, labels = clusters_of_nodes(dot_text)
    for name in STAGES + ["camera_module"]:
        assert module_of(where, labels, name) == "camera module", name
    for name in ROBOT:
        assert module_of(where, labels, name) == "robot module", name
    for name in WORLD:
        assert module_of(where, labels, name) == "world", name
    for name in ("monitor", "monitor_log"):
        assert module_of(where, labels, name) == "measurement", name


def test_the_camera_chain_is_drawn_in_order_inside_the_camera_module(built, dot_text):
    where, labels = clusters_of_nodes(dot_text)
    # The chain's stages in their own sub-box, the held boundary beside it.
    sub_boxes = {tuple(where[name]) for name in STAGES}
    assert len(sub_boxes) == 1 and len(next(iter(sub_boxes))) == 2, sub_boxes
    assert "in this process" in labels[next(iter(sub_boxes))[1]]
    assert len(where["camera_module"]) == 1
    # Its stages are the in-process scene's systems, in the paper's order, with their classes.
    scene_names = {system.get_name() for system in built.camera_frames.scene.diagram.GetSystems()}
    assert set(STAGES) <= scene_names
    positions = [dot_text.index(f"<B>{name}</B>") for name in STAGES]
    assert positions == sorted(positions)
    for name, class_name in CAMERA_STAGES:
        assert class_name in node_line(dot_text, name)
    # The chain's own connections: the camera's points reach the jump-edge filter.
    camera_id = node_line(dot_text, "tof_camera").split()[0]
    jump_edge_id = node_line(dot_text, "jump_edge_filter").split()[0]
    assert re.search(rf"{camera_id}:o\d+:e -> {jump_edge_id}:i\d+:w", dot_text)
    # The FrameSource's calls, drawn dashed and labelled.
    assert "submit(t, q)" in dot_text and "result: obstacle_W" in dot_text


def test_a_worker_chain_is_drawn_by_its_stage_names():
    """A CameraModule whose frames come from another process: the stages by name, in order."""

    class WorkerFrames:  # the name the graph reads; computes nothing
        def submit(self, t, q):
            pass

        def result(self, t, q):
            return CameraFrame(OBSTACLE_REPORT.empty(), 0.0)

    builder = DiagramBuilder()
    q = builder.AddSystem(ConstantVectorSource(np.zeros(7)))
    q.set_name("joint_positions")
    module = builder.AddSystem(CameraModule(WorkerFrames()))
    builder.Connect(q.get_output_port(), module.GetInputPort("q"))
    text = system_graph_dot(builder.Build())
    where, labels = clusters_of_nodes(text)
    for name, class_name in CAMERA_STAGES:
        assert module_of(where, labels, name) == "camera module"
        assert class_name in node_line(text, name)
        assert "PORT=" not in node_line(text, name)  # its ports live in the worker
    assert "in a worker process" in labels[where["tof_camera"][1]]
    positions = [text.index(f"<B>{name}</B>") for name in STAGES]
    assert positions == sorted(positions)
    ids = [node_line(text, name).split()[0] for name in STAGES]
    for a, b in zip(ids, ids[1:]):
        assert f"{a} -> {b};" in text


def test_a_camera_chain_of_systems_is_drawn_in_order(built):
    """camera_chain given as a CameraChain (its systems, not their diagram): the stages in order."""
    by_name = {system.get_name(): system for system in built.camera_frames.scene.diagram.GetSystems()}
    chain = CameraChain(*(by_name[name] for name in STAGES), q_inputs=(None, None), frame_obstacle_W=None)
    text = system_graph_dot(built.diagram, camera_chain=chain)
    where, labels = clusters_of_nodes(text)
    ids = [node_line(text, name).split()[0] for name in STAGES]
    for name, (a, b) in zip(STAGES, zip(ids, ids[1:])):
        assert module_of(where, labels, name) == "camera module" and f"{a} -> {b};" in text


def test_the_plant_lists_only_its_connected_ports(built, dot_text):
    plant = built.plant
    inputs, outputs = listed_ports(node_line(dot_text, "plant"))
    assert 0 < len(inputs) + len(outputs) < 12, (inputs, outputs)
    connections = built.diagram.connection_map()
    connected_in = {int(index) for (sink, index) in connections if sink is plant}
    connected_out = {int(index) for (source, index) in connections.values() if source is plant}
    assert set(inputs) == connected_in and set(outputs) == connected_out
    for index, name in inputs.items():
        assert name == plant.get_input_port(index).get_name()
    for index, name in outputs.items():
        assert name == plant.get_output_port(index).get_name()
    assert "pa10_actuation" in inputs.values() and "pa10_state" in outputs.values()


def test_every_listed_port_of_every_system_is_connected(built, dot_text):
    connections = built.diagram.connection_map()
    for system in built.diagram.GetSystems():
        inputs, outputs = listed_ports(node_line(dot_text, system.get_name()))
        assert set(inputs) == {int(i) for (sink, i) in connections if sink is system}, system.get_name()
        assert set(outputs) == {int(o) for (source, o) in connections.values() if source is system}, \
            system.get_name()


def test_the_monitors_ports_name_the_signals_it_records(dot_text):
    inputs, _ = listed_ports(node_line(dot_text, "monitor"))
    shown = [name.replace("&lt;", "<").split(" ")[0] for name in inputs.values()]
    assert shown[:2] == ["q", "psi_command"] and "camera_faults" in shown
    assert any("analytic_ik" in name for name in inputs.values())


def test_explicit_camera_chain_draws_the_same(built, dot_text):
    assert system_graph_dot(built.diagram, camera_chain=built.camera_frames.scene) == dot_text
    assert system_graph_dot(built.diagram, camera_chain=built.camera_frames) == dot_text


def test_dot_file_where_asked_or_where_dot_is_missing(built, tmp_path, monkeypatch):
    written = write_system_graph(built.diagram, tmp_path / "system.dot")
    assert written == tmp_path / "system.dot" and written.read_text().startswith("digraph")
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    assert shutil.which("dot") is None
    written = write_system_graph(built.diagram, tmp_path / "other.svg")
    assert written == tmp_path / "other.dot" and "robot module" in written.read_text()


def test_a_failing_dot_falls_back_to_the_dot_file_and_says_why(built, tmp_path, monkeypatch):
    folder = tmp_path / "bin"
    folder.mkdir()
    (folder / "dot").write_text("#!/bin/sh\necho 'this dot is broken' >&2\nexit 1\n")
    (folder / "dot").chmod(0o755)
    monkeypatch.setenv("PATH", f"{folder}{os.pathsep}{os.environ['PATH']}")
    with pytest.warns(RuntimeWarning) as caught:
        written = write_system_graph(built.diagram, tmp_path / "system.svg")
    assert written == tmp_path / "system.dot" and not (tmp_path / "system.svg").exists()
    message = str(caught[0].message)
    assert "exit status 1" in message and "this dot is broken" in message
    assert "dot -Tsvg system.dot -o system.svg" in message


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz's dot is not installed: no SVG to check")
def test_the_svg_renders_and_names_the_modules_and_systems(built, tmp_path):
    path = write_system_graph(built.diagram, tmp_path / "system.svg")
    assert path == tmp_path / "system.svg"
    svg = path.read_text()
    assert "<svg" in svg and "</svg>" in svg
    for name in CLUSTER_TITLES + tuple(STAGES) + tuple(STAGE_CLASSES) + ("analytic_ik", "arm_angle_controller"):
        assert name in svg, name
