"""The camera path in one place: the camera module's chain of systems (add_camera_chain,
add_camera_module), the module's own copy of the scene that computes one frame at (t, q)
(CameraScene, build_camera_scene), and the FrameSource that runs it in this process
(InProcessFrames; drake_srs.camera_worker runs it in a worker process).

The camera renders its own copy of the scene (the PA-10 at the frame's q, the room, the moving
objects at the frame's time, the static boxes) rather than the simulation's SceneGraph: a
render engine in that SceneGraph would have its poses updated at every 1 ms plant step, though
it renders only once per T_c. A frame is a function of (t, q) alone (the noise is seeded by the frame index), so the
same frame comes out wherever it is computed.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.systems.framework import Diagram, DiagramBuilder, InputPort, OutputPort
from pydrake.systems.primitives import Demultiplexer

from drake_srs.faults import FaultPlan
from drake_srs.frame_source import CameraFrame
from drake_srs.kinematics import PA10, SrsArm
from drake_srs.perception import PerceptionParams, Sr4000Params
from drake_srs.perception.scenes import look_at
from drake_srs.scenario import Scenario
from drake_srs.scene import add_world
from drake_srs.signals import OBSTACLE_REPORT, ObstacleReport
from drake_srs.systems import (
    DEFAULT_RENDERER,
    CubeWorldBuilder,
    JumpEdgeFilter,
    ObstacleExtractor,
    ObstacleHold,
    SelfFilter,
    TofCamera,
    add_renderer,
)


class CameraChain(NamedTuple):
    """What add_camera_chain added: its systems, the two q inputs (the self filter's and the
    extractor's; already connected when q_source was given) and the report of the frame
    taken at the context's time (the extractor's obstacle_W, no state)."""

    camera: TofCamera
    jump_edge_filter: JumpEdgeFilter
    self_filter: SelfFilter
    cube_world_builder: CubeWorldBuilder
    obstacle_extractor: ObstacleExtractor
    q_inputs: tuple[InputPort, InputPort]
    frame_obstacle_W: OutputPort


def add_camera_chain(
    builder: DiagramBuilder, scene_graph: SceneGraph, X_WC, *, params: PerceptionParams = PerceptionParams(),
    sr4000: Sr4000Params = Sr4000Params(), period_s: float = 0.020, offset_s: float = 0.0, seed: int = 0,
    arm: SrsArm = PA10, renderer_name: str = DEFAULT_RENDERER, reflectivity=1.0,
    q_source: OutputPort | None = None, report: ObstacleReport = OBSTACLE_REPORT, faults: FaultPlan | None = None,
) -> CameraChain:
    """Adds TofCamera at X_WC -> JumpEdgeFilter -> SelfFilter -> CubeWorldBuilder ->
    ObstacleExtractor, connects SceneGraph's query output to the camera and, when given,
    q_source (a (7,) output: the arm's joint positions) to both q inputs. The renderer
    `renderer_name` must already be in scene_graph (add_renderer). The camera's intrinsics and
    the stages' parameters come from params, the noise from (seed, frame index of the tick
    period_s / offset_s); faults (a faults.FaultPlan, or None) corrupts the camera's frames
    (see Sr4000Emulator), and a frame the camera rejects reaches the extractor as invalid."""
    if not scene_graph.HasRenderer(renderer_name):
        raise ValueError(
            f"SceneGraph has no renderer named {renderer_name!r}; call add_renderer(scene_graph, {renderer_name!r}) first"
        )
    camera = builder.AddSystem(TofCamera(
        X_WC, intrinsics=params.intrinsics, sr4000=sr4000, seed=seed, frame_period_s=period_s,
        frame_offset_s=offset_s, reflectivity=reflectivity, renderer_name=renderer_name, faults=faults,
    ))
    jump_edge = builder.AddSystem(JumpEdgeFilter(params.jump_edge))
    self_filter = builder.AddSystem(SelfFilter(X_WC, arm=arm, intrinsics=params.intrinsics, params=params.self_filter))
    cube_world = builder.AddSystem(CubeWorldBuilder(params.cube_world, octants=params.conservative is not None))
    extractor = builder.AddSystem(ObstacleExtractor(
        X_WC, arm=arm, params=params.obstacle, conservative=params.conservative, report=report))
    builder.Connect(scene_graph.get_query_output_port(), camera.GetInputPort("query_object"))
    builder.Connect(camera.GetOutputPort("points_C"), jump_edge.GetInputPort("points_C"))
    builder.Connect(camera.GetOutputPort("amplitude_image"), jump_edge.GetInputPort("amplitude_image"))
    builder.Connect(camera.GetOutputPort("points_C"), self_filter.GetInputPort("points_C"))
    builder.Connect(jump_edge.GetOutputPort("keep_mask"), self_filter.GetInputPort("keep_mask"))
    builder.Connect(camera.GetOutputPort("points_C"), cube_world.GetInputPort("points_C"))
    builder.Connect(self_filter.GetOutputPort("keep_mask"), cube_world.GetInputPort("keep_mask"))
    builder.Connect(cube_world.GetOutputPort("cubes"), extractor.GetInputPort("free_cubes"))
    builder.Connect(camera.GetOutputPort("frame_valid"), extractor.GetInputPort("frame_valid"))
    q_inputs = (self_filter.GetInputPort("q"), extractor.GetInputPort("q"))
    if q_source is not None:
        for q_input in q_inputs:
            builder.Connect(q_source, q_input)
    return CameraChain(camera, jump_edge, self_filter, cube_world, extractor, q_inputs,
                       extractor.GetOutputPort("obstacle_W"))


class CameraModulePorts(NamedTuple):
    """What add_camera_module added: the chain, its held boundary and the boundary's outputs."""

    chain: CameraChain
    hold: ObstacleHold
    obstacle_W: OutputPort
    camera_cycle_s: OutputPort


def add_camera_module(
    builder: DiagramBuilder, scene_graph: SceneGraph, X_WC, *, period_s: float = 0.020, offset_s: float = 0.0,
    latency_s: float = 0.0, report: ObstacleReport = OBSTACLE_REPORT, **chain_arguments,
) -> CameraModulePorts:
    """The camera module inside one diagram: add_camera_chain (chain_arguments are its other
    arguments) and its held boundary, an ObstacleHold that pulls the chain once per camera tick
    (period_s, offset_s) and shows each frame latency_s after it was taken."""
    chain = add_camera_chain(builder, scene_graph, X_WC, period_s=period_s, offset_s=offset_s, report=report,
                             **chain_arguments)
    hold = builder.AddSystem(ObstacleHold(period_s=period_s, offset_s=offset_s, latency_s=latency_s, report=report))
    builder.Connect(chain.frame_obstacle_W, hold.GetInputPort("frame_obstacle_W"))
    return CameraModulePorts(chain, hold, hold.GetOutputPort("obstacle_W"), hold.GetOutputPort("camera_cycle_s"))


class CameraScene:
    """The camera module's own diagram (build_camera_scene): a plant and SceneGraph with the
    scenario's arm, room and objects, the renderer and the camera chain. frame(t, q) poses the
    arm at q and the moving objects at t, and takes the frame. One frame is taken on
    construction: the renderer's first is slow (VTK sets up its pipeline)."""

    def __init__(self, diagram: Diagram, plant, arm, chain: CameraChain):
        self.diagram, self._plant, self._arm = diagram, plant, arm
        self._context = diagram.CreateDefaultContext()
        self._plant_context = plant.GetMyMutableContextFromRoot(self._context)
        self._report = chain.frame_obstacle_W
        self._report_context = chain.obstacle_extractor.GetMyContextFromRoot(self._context)
        self.frame(0.0, plant.GetPositions(self._plant_context, arm))

    def frame(self, t: float, q) -> CameraFrame:
        """The frame at time t with the joints at q (7,)."""
        start = time.perf_counter()
        self._context.SetTime(t)
        self._plant.SetPositions(self._plant_context, self._arm, np.asarray(q, dtype=float))
        obstacle_W = self._report.Eval(self._report_context).copy()
        return CameraFrame(obstacle_W, time.perf_counter() - start)


def build_camera_scene(scenario: Scenario) -> CameraScene:
    """The camera module's own diagram: add_world's scene, a renderer and the camera chain
    reading the plant's joint positions, its frames corrupted as the scenario's faults say
    (fault_plan)."""
    builder = DiagramBuilder()
    world = add_world(builder, scenario)
    joints = builder.AddSystem(Demultiplexer([7, 7]))
    builder.Connect(world.plant.get_state_output_port(world.arm), joints.get_input_port())
    add_renderer(world.scene_graph)
    rates = scenario.rates
    chain = add_camera_chain(
        builder, world.scene_graph, look_at(scenario.camera.position_m, scenario.camera.look_at_m),
        params=scenario.perception_params(),
        sr4000=Sr4000Params() if scenario.perception.sr4000_errors else Sr4000Params.ideal(),
        period_s=rates.camera_period_s, offset_s=rates.camera_offset_s, seed=scenario.seed,
        q_source=joints.get_output_port(0), faults=fault_plan(scenario))
    diagram = builder.Build()
    diagram.set_name("camera_scene")
    return CameraScene(diagram, world.plant, world.arm, chain)


def fault_plan(scenario: Scenario) -> FaultPlan | None:
    """The scenario's camera faults on its camera ticks, or None where it injects none."""
    rates = scenario.rates
    plan = FaultPlan(scenario.faults, scenario.seed, rates.camera_period_s, rates.camera_offset_s)
    return plan if plan.active else None


class InProcessFrames:
    """A FrameSource computing each frame here, when it is collected."""

    def __init__(self, scene: CameraScene):
        self.scene = scene

    def submit(self, t: float, q) -> None:
        """Nothing to start: the frame is computed by result()."""

    def result(self, t: float, q) -> CameraFrame:
        return self.scene.frame(t, q)

    def peak_memory_mb(self) -> float:
        """0: the frames' memory is this process's."""
        return 0.0

    def close(self) -> None:
        """Nothing to stop."""
