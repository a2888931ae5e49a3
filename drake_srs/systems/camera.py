"""The camera module as Drake systems: TofCamera -> JumpEdgeFilter -> SelfFilter ->
CubeWorldBuilder -> ObstacleExtractor. Thin adapters of drake_srs.perception: ports and one event
here, the math there.

One held boundary per camera tick T_c (DESIGN.md, "How the two rates must work in Drake"):
only the ObstacleExtractor has state and an event. Every stage before it is an output-port
computation (cached), pulled once when the extractor's periodic update fires, so the scene is
rendered once per T_c however often the robot module reads `obstacle_W`, which depends on the
extractor's state and the time only (no direct feedthrough from the camera chain).

Latency: the extractor keeps the last floor(L / T_c) + 2 results with their frame times, and
`obstacle_W` shows the newest frame taken at t_k with t_k + L < t. The strict inequality makes
a reader at t_k + L (a discrete update at that instant, which sees the context as it was
before the instant) and a reader after it agree, so the delay is exactly L against L = 0, where
a frame reaches the robot module's update one robot step after it was taken (Drake's ordinary
semantics of simultaneous discrete updates).

CameraModule is the same boundary for the paper's diagram, pipelined by one camera cycle: it
holds what its frame source (drake_srs.camera_worker: this chain on the camera's own copy of
the scene, in a worker process or here) computed for (t_k, q_k), and shows it after
t_k + T_c + L.

Ports carry: images as ImageDepth32F (H x W, metres; NaN where invalid), organised points as an
AbstractValue of an (H, W, 3) float32 array in C, masks as (H, W) bool arrays, cube-worlds as
perception.CubeWorld, joint positions q as 7-vectors.
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    ClippingRange,
    DepthRange,
    DepthRenderCamera,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import (
    Diagram,
    DiagramBuilder,
    EventStatus,
    InputPort,
    LeafSystem,
    OutputPort,
    ValueProducer,
)
from pydrake.systems.sensors import CameraInfo, ImageDepth32F, RgbdSensor

from drake_srs.kinematics import PA10, SrsArm
from drake_srs.perception import (
    CameraIntrinsics,
    CubeWorld,
    CubeWorldParams,
    JumpEdgeParams,
    ObstacleParams,
    PerceptionParams,
    SelfFilterParams,
    Sr4000Params,
    apply_sr4000_errors,
    arm_mask,
    as_pose,
    build_cube_world,
    depth_to_points,
    jump_edge_filter,
    nearest_obstacle,
)
from drake_srs.systems.robot import OBSTACLE_SIZE

DEFAULT_RENDERER = "vtk"
OBSTACLE_VALID = 3
"""Index of the valid flag in obstacle_W = [x, y, z, valid, frame_time]."""
OBSTACLE_FRAME_TIME = 4
"""Index of the frame time (s) in obstacle_W; NaN before the first visible frame."""
_NO_FRAME = np.array([np.nan, np.nan, np.nan, np.nan, 0.0, np.inf])
"""A held frame is [frame_time, x, y, z, valid, distance]; this one (NaN time) is none."""
_OBSTACLE_W_FROM_FRAME = [1, 2, 3, 4, 0]
_SAME_INSTANT_S = 1e-9
"""Times closer than this are the same instant (event times are sums of float periods)."""


def add_renderer(scene_graph: SceneGraph, name: str = DEFAULT_RENDERER, params: RenderEngineVtkParams | None = None) -> str:
    """Adds a RenderEngineVtk named `name` to `scene_graph` (headless; EGL on Linux) unless one of
    that name exists, and returns the name. Geometry with the perception role registered before
    or after is rendered by it."""
    if not scene_graph.HasRenderer(name):
        scene_graph.AddRenderer(name, MakeRenderEngineVtk(params or RenderEngineVtkParams()))
    return name


def _pose_matrix(X_WC) -> np.ndarray:
    """X_WC (RigidTransform or 4x4) as a validated 4x4 array."""
    return as_pose(X_WC.GetAsMatrix4() if isinstance(X_WC, RigidTransform) else X_WC)


def _image_value(intrinsics: CameraIntrinsics) -> AbstractValue:
    return AbstractValue.Make(ImageDepth32F(intrinsics.width, intrinsics.height))


def _object_value(example) -> AbstractValue:
    """An AbstractValue holding any Python object (numpy arrays, CubeWorld)."""
    value = AbstractValue.Make(object())
    value.set_value(example)
    return value


class Sr4000Emulator(LeafSystem):
    """The SR4000 error model (perception.apply_sr4000_errors) on an ideal depth frame; no state.

    intrinsics: the camera's pinhole intrinsics (the image size the ports carry).
    sr4000: the error model's parameters. reflectivity: scalar or (H, W) in [0, 1], the
    surfaces' reflectivity for the amplitude.
    seed, frame_period_s, frame_offset_s: noise comes from np.random.default_rng([seed, k]) with
    the frame index k = round((t - frame_offset_s) / frame_period_s) (0 before the first tick),
    so that the same scenario and seed give the same frames, independent of how often the
    outputs are evaluated. Give the camera tick T_c and its phase.
    Input: depth_image_ideal (ImageDepth32F; Drake's depth: inf too far, 0 too close, both
    taken as no return). Outputs: depth_image (ImageDepth32F, NaN where invalid),
    amplitude_image (ImageDepth32F, SR4000 amplitude units), points_C ((H, W, 3) float32 in C,
    NaN where invalid).
    """

    def __init__(
        self, intrinsics: CameraIntrinsics = CameraIntrinsics(), sr4000: Sr4000Params = Sr4000Params(), *,
        seed: int = 0, frame_period_s: float = 0.020, frame_offset_s: float = 0.0, reflectivity=1.0,
    ):
        super().__init__()
        self.set_name("sr4000_emulator")
        if not (int(seed) == seed >= 0):
            raise ValueError(f"Sr4000Emulator.seed must be an integer >= 0, got {seed}")
        if not frame_period_s > 0:
            raise ValueError(f"Sr4000Emulator.frame_period_s must be > 0, got {frame_period_s}")
        self._intrinsics, self._sr4000, self._reflectivity = intrinsics, sr4000, reflectivity
        self._seed, self._period, self._offset = int(seed), float(frame_period_s), float(frame_offset_s)
        self._ideal_port = self.DeclareAbstractInputPort("depth_image_ideal", _image_value(intrinsics))
        self._measurement = self.DeclareCacheEntry(
            "measurement (depth, amplitude)",
            ValueProducer(allocate=lambda: _object_value(None), calc=self._calc_measurement),
            {self.time_ticket(), self.input_port_ticket(self._ideal_port.get_index())},
        )
        measured = {self._measurement.ticket()}
        self.DeclareAbstractOutputPort("depth_image", lambda: _image_value(intrinsics), self._calc_depth, measured)
        self.DeclareAbstractOutputPort(
            "amplitude_image", lambda: _image_value(intrinsics), self._calc_amplitude, measured)
        self.DeclareAbstractOutputPort(
            "points_C", lambda: _object_value(np.full(intrinsics.shape + (3,), np.nan, np.float32)),
            self._calc_points, measured)

    def frame_index(self, t: float) -> int:
        """The index of the camera tick at time t (0 before the first)."""
        return max(0, round((t - self._offset) / self._period))

    def _calc_measurement(self, context, value):
        ideal = self._ideal_port.Eval(context).data[:, :, 0]
        rng = np.random.default_rng([self._seed, self.frame_index(context.get_time())])
        value.set_value(apply_sr4000_errors(ideal, self._intrinsics, self._sr4000, rng, self._reflectivity))

    def _calc_depth(self, context, value):
        value.get_mutable_value().mutable_data[:, :, 0] = self._measurement.Eval(context)[0]

    def _calc_amplitude(self, context, value):
        value.get_mutable_value().mutable_data[:, :, 0] = self._measurement.Eval(context)[1]

    def _calc_points(self, context, value):
        value.set_value(depth_to_points(self._measurement.Eval(context)[0], self._intrinsics))


class TofCamera(Diagram):
    """The emulated SR4000: a Drake RgbdSensor (depth only, rendered by the SceneGraph renderer
    `renderer_name`) followed by the Sr4000Emulator; no state.

    X_WC: the camera pose in W (RigidTransform or 4x4), Drake's camera convention (+z optical
    axis, +x right, +y down), attached to the world frame. intrinsics: image size and fov_y
    (default the SR4000's 176 x 144, 34.6 deg). depth_range_m: (near, far) of both the clipping
    and the depth range: nearer renders 0, farther or nothing renders inf (no return).
    sr4000, seed, frame_period_s, frame_offset_s, reflectivity: see Sr4000Emulator.
    Input: query_object (SceneGraph's query output). Outputs: depth_image, amplitude_image,
    points_C (see Sr4000Emulator) and depth_image_ideal (the rendered ground truth).
    Attributes `sensor` and `emulator` are the two subsystems.
    """

    def __init__(
        self, X_WC, *, intrinsics: CameraIntrinsics = CameraIntrinsics(), sr4000: Sr4000Params = Sr4000Params(),
        seed: int = 0, frame_period_s: float = 0.020, frame_offset_s: float = 0.0, reflectivity=1.0,
        renderer_name: str = DEFAULT_RENDERER, depth_range_m: tuple[float, float] = (0.1, 10.0),
    ):
        super().__init__()
        near, far = depth_range_m
        core = RenderCameraCore(
            renderer_name,
            CameraInfo(intrinsics.width, intrinsics.height, intrinsics.fov_y),
            ClippingRange(near, far),
            RigidTransform(),
        )
        builder = DiagramBuilder()
        sensor = builder.AddNamedSystem(
            "rgbd_sensor",
            RgbdSensor(SceneGraph.world_frame_id(), RigidTransform(_pose_matrix(X_WC)),
                       DepthRenderCamera(core, DepthRange(near, far))),
        )
        emulator = builder.AddSystem(Sr4000Emulator(
            intrinsics, sr4000, seed=seed, frame_period_s=frame_period_s, frame_offset_s=frame_offset_s,
            reflectivity=reflectivity,
        ))
        builder.Connect(sensor.depth_image_32F_output_port(), emulator.GetInputPort("depth_image_ideal"))
        builder.ExportInput(sensor.query_object_input_port(), "query_object")
        for name in ("depth_image", "amplitude_image", "points_C"):
            builder.ExportOutput(emulator.GetOutputPort(name), name)
        builder.ExportOutput(sensor.depth_image_32F_output_port(), "depth_image_ideal")
        builder.BuildInto(self)
        self.set_name("tof_camera")
        self.sensor, self.emulator = sensor, emulator


class JumpEdgeFilter(LeafSystem):
    """The jump-edge, sparse-point and amplitude filter (perception.jump_edge_filter); no state.

    params: JumpEdgeParams. Inputs: points_C ((H, W, 3) in C), amplitude_image (ImageDepth32F,
    optional: unconnected, no amplitude gate). Output: keep_mask ((H, W) bool, True = kept).
    """

    def __init__(self, params: JumpEdgeParams = JumpEdgeParams()):
        super().__init__()
        self.set_name("jump_edge_filter")
        self._params = params
        self._points_port = self.DeclareAbstractInputPort("points_C", _object_value(np.empty((0, 0, 3))))
        self._amplitude_port = self.DeclareAbstractInputPort("amplitude_image", AbstractValue.Make(ImageDepth32F()))
        self.DeclareAbstractOutputPort(
            "keep_mask", lambda: _object_value(np.empty((0, 0), bool)), self._calc_keep,
            {self.all_input_ports_ticket()})

    def _calc_keep(self, context, value):
        amplitude = self._amplitude_port.Eval(context).data[:, :, 0] if self._amplitude_port.HasValue(context) else None
        value.set_value(jump_edge_filter(self._points_port.Eval(context), self._params, amplitude))


class SelfFilter(LeafSystem):
    """Drops the arm's own pixels at the joint positions q from the keep mask
    (perception.arm_mask), before the cube-world; no state.

    X_WC: the camera pose in W (RigidTransform or 4x4). arm: the S-R-S arm whose capsules are
    removed. intrinsics: the camera's, to project each capsule's box into the image.
    params: SelfFilterParams. Inputs: points_C ((H, W, 3) in C), keep_mask ((H, W) bool, the
    jump-edge filter's), q (7,) rad. Output: keep_mask ((H, W) bool: kept and not the arm).
    """

    def __init__(
        self, X_WC, *, arm: SrsArm = PA10, intrinsics: CameraIntrinsics = CameraIntrinsics(),
        params: SelfFilterParams = SelfFilterParams(),
    ):
        super().__init__()
        self.set_name("self_filter")
        self._X_WC, self._arm, self._intrinsics, self._params = _pose_matrix(X_WC), arm, intrinsics, params
        self._points_port = self.DeclareAbstractInputPort("points_C", _object_value(np.empty((0, 0, 3))))
        self._keep_port = self.DeclareAbstractInputPort("keep_mask", _object_value(np.empty((0, 0), bool)))
        self._q_port = self.DeclareVectorInputPort("q", 7)
        self.DeclareAbstractOutputPort(
            "keep_mask", lambda: _object_value(np.empty((0, 0), bool)), self._calc_keep,
            {self.all_input_ports_ticket()})

    def _calc_keep(self, context, value):
        on_arm = arm_mask(self._points_port.Eval(context), self._X_WC, self._q_port.Eval(context), arm=self._arm,
                          intrinsics=self._intrinsics, params=self._params)
        value.set_value(self._keep_port.Eval(context) & ~on_arm)


class CubeWorldBuilder(LeafSystem):
    """The cube-world of the kept points (perception.build_cube_world); no state.

    params: CubeWorldParams. Inputs: points_C ((H, W, 3) in C), keep_mask ((H, W) bool; in the
    module, the self filter's: the arm is already out). Output: cubes (CubeWorld in C).
    """

    def __init__(self, params: CubeWorldParams = CubeWorldParams()):
        super().__init__()
        self.set_name("cube_world_builder")
        self._params = params
        self._points_port = self.DeclareAbstractInputPort("points_C", _object_value(np.empty((0, 0, 3))))
        self._keep_port = self.DeclareAbstractInputPort("keep_mask", _object_value(np.empty((0, 0), bool)))
        self.DeclareAbstractOutputPort(
            "cubes", lambda: _object_value(CubeWorld.empty(params.cube_size_m)), self._calc_cubes,
            {self.all_input_ports_ticket()})

    def _calc_cubes(self, context, value):
        value.set_value(build_cube_world(self._points_port.Eval(context), self._keep_port.Eval(context), self._params))


class ObstacleExtractor(LeafSystem):
    """The camera module's held boundary: once per camera tick, the free cube nearest the elbow
    (perception.nearest_obstacle), held with its frame time and shown after the latency.

    X_WC: the camera pose in W (RigidTransform or 4x4). arm: the S-R-S arm (its elbow).
    params: ObstacleParams (the search distance). period_s, offset_s: the camera tick T_c (s)
    and the time of the first frame. latency_s: L >= 0, the extra delay from a frame to its
    result on obstacle_W (the paper's camera PC); see the module docstring.
    Inputs: free_cubes (CubeWorld in C, already without the arm), q (7,) rad; both read only
    in the periodic update, which pulls the whole camera chain (render, error model, filters)
    once.
    Outputs (from the state and the time, no direct feedthrough):
      obstacle_W (5,) [x, y, z, valid, frame_time]: the nearest obstacle in W of the newest frame
        taken at t_k with t_k + L < t; valid = 1.0 when one was found within the search
        distance, else 0.0 with x, y, z NaN; frame_time = t_k, NaN before the first such frame.
      obstacle_distance (1,): its distance (m) from the elbow centre, inf when none.
      camera_cycle_s (1,): wall-clock seconds the last update took (everything of the chain it
        had to compute: render + error model + stages), NaN before the first: a measurement,
        not simulated time, so it is not reproducible.
    Discrete state: frames (N x 6, newest first: [frame_time (NaN = empty), x, y, z, valid,
    distance], N = floor(L / T_c) + 2, enough for the frame shown at any t) and
    camera_cycle_s (1,).
    """

    def __init__(
        self, X_WC, *, arm: SrsArm = PA10, params: ObstacleParams = ObstacleParams(),
        period_s: float = 0.020, offset_s: float = 0.0, latency_s: float = 0.0,
    ):
        super().__init__()
        self.set_name("obstacle_extractor")
        _check_rates("ObstacleExtractor", period_s, latency_s)
        self._X_WC, self._arm, self._params = _pose_matrix(X_WC), arm, params
        self._latency = float(latency_s)
        self._cubes_port = self.DeclareAbstractInputPort("free_cubes", _object_value(CubeWorld.empty(0.1)))
        self._q_port = self.DeclareVectorInputPort("q", 7)
        self._frames = self.DeclareDiscreteState(np.tile(_NO_FRAME, _frame_slots(latency_s, period_s)))
        self._cycle = self.DeclareDiscreteState(np.array([np.nan]))
        shown = {self.time_ticket(), self.discrete_state_ticket(self._frames)}
        self.DeclareVectorOutputPort("obstacle_W", OBSTACLE_SIZE, self._calc_obstacle, shown)
        self.DeclareVectorOutputPort("obstacle_distance", 1, self._calc_distance, shown)
        self.DeclareStateOutputPort("camera_cycle_s", self._cycle)
        self.DeclarePeriodicDiscreteUpdateEvent(float(period_s), float(offset_s), self._take_frame)

    def measure(self, context) -> tuple[list[float], float]:
        """The frame at the context's time: ([frame_time, x, y, z, valid, distance], the wall-clock
        seconds it took). It pulls the whole camera chain (render, error model, filters)."""
        start = time.perf_counter()
        cubes = self._cubes_port.Eval(context)
        obstacle = nearest_obstacle(cubes, self._X_WC, self._q_port.Eval(context), arm=self._arm, params=self._params)
        elapsed = time.perf_counter() - start
        return [context.get_time(), *obstacle.p_WO, float(obstacle.found), obstacle.distance_m], elapsed

    def _calc_obstacle(self, context, output):
        output.SetFromVector(_visible_frame(context, self._frames, self._latency)[_OBSTACLE_W_FROM_FRAME])

    def _calc_distance(self, context, output):
        output.SetAtIndex(0, _visible_frame(context, self._frames, self._latency)[5])

    def _take_frame(self, context, discrete_state):
        newest, elapsed = self.measure(context)
        discrete_state.set_value(self._frames, _pushed(context.get_discrete_state(self._frames).value(), newest))
        discrete_state.get_mutable_vector(self._cycle).SetAtIndex(0, elapsed)
        return EventStatus.Succeeded()


def _check_rates(system: str, period_s: float, latency_s: float) -> None:
    """The camera tick and latency of a camera-module boundary, or a ValueError naming them."""
    if not period_s > 0:
        raise ValueError(f"{system}.period_s must be > 0, got {period_s}")
    if not latency_s >= 0:
        raise ValueError(f"{system}.latency_s must be >= 0, got {latency_s}")


def _frame_slots(latency_s: float, period_s: float) -> int:
    """Held frames enough for the one shown at any time: floor(delay / T_c) + 2."""
    return math.floor(latency_s / period_s + 1e-6) + 2


def _visible_frame(context, frames_index, delay_s: float) -> np.ndarray:
    """The newest held frame [frame_time, x, y, z, valid, distance] with frame_time + delay < t,
    or _NO_FRAME."""
    frames = context.get_discrete_state(frames_index).value()
    return _newest_visible(frames, context.get_time(), delay_s, _SAME_INSTANT_S)


def _newest_visible(frames: np.ndarray, now: float, delay_s: float, margin_s: float) -> np.ndarray:
    """The newest of the flat held frames with now - (frame_time + delay) > margin, or _NO_FRAME."""
    size = len(_NO_FRAME)
    for start in range(0, len(frames), size):  # newest first; empty slots (NaN time) compare False
        if now - (frames[start] + delay_s) > margin_s:
            return frames[start : start + size]
    return _NO_FRAME


def _pushed(frames: np.ndarray, newest) -> np.ndarray:
    """The flat held frames with `newest` first and the oldest dropped."""
    return np.concatenate([newest, frames[: -len(_NO_FRAME)]])


class CameraModule(LeafSystem):
    """The camera module as one held boundary, pipelined like a camera module on its own
    computer: the frame taken at t_k (with the joint positions q_k of that instant) is processed
    during its cycle, collected at t_{k+1} and shown on obstacle_W for t > t_k + T_c + L.

    frames: what computes a frame (drake_srs.camera_worker's InProcessFrames or WorkerFrames:
    the camera chain on the module's own copy of the scene), with submit(t, q) to start the
    frame at (t, q) and result(t, q) -> ([frame_time, x, y, z, valid, distance], wall seconds).
    A frame is a function of (t, q) alone, so where it is computed does not change the outputs.
    period_s, offset_s: the camera tick T_c (s) and the time of the first frame.
    latency_s: L >= 0, transport delay on top of the cycle (the paper's slow camera PC).
    Input: q (7,) rad, read at each tick. Outputs: obstacle_W, obstacle_distance and
    camera_cycle_s, as ObstacleExtractor's (camera_cycle_s: the wall seconds of the newest
    collected frame, wherever it ran), all three state: the robot module reads obstacle_W at
    every tick, and a state output costs no Python call.
    Discrete state: frames (as ObstacleExtractor's), pending (8,) [t_k (NaN: none), q_k] the
    frame in process, camera_cycle_s (1,), obstacle_W (5,) and obstacle_distance (1,) as shown.
    Events: the tick (every T_c from offset_s) and, unless L is a whole number of periods (then
    the tick does it), the showing of each frame at t_k + T_c + L. An update at that instant
    takes effect after it, so a reader at the instant itself sees the frame before.
    """

    def __init__(self, frames, *, period_s: float = 0.020, offset_s: float = 0.0, latency_s: float = 0.0):
        super().__init__()
        self.set_name("camera_module")
        _check_rates("CameraModule", period_s, latency_s)
        period, offset = float(period_s), float(offset_s)
        self.frame_source, self._delay = frames, period + float(latency_s)
        self._show_at_tick = abs(latency_s / period - round(latency_s / period)) < 1e-9
        self._q_port = self.DeclareVectorInputPort("q", 7)
        self._frames = self.DeclareDiscreteState(np.tile(_NO_FRAME, _frame_slots(latency_s, period_s)))
        self._pending = self.DeclareDiscreteState(np.full(8, np.nan))
        self._cycle = self.DeclareDiscreteState(np.array([np.nan]))
        self._obstacle = self.DeclareDiscreteState(_NO_FRAME[_OBSTACLE_W_FROM_FRAME])
        self._distance = self.DeclareDiscreteState(_NO_FRAME[5:])
        self.DeclareStateOutputPort("obstacle_W", self._obstacle)
        self.DeclareStateOutputPort("obstacle_distance", self._distance)
        self.DeclareStateOutputPort("camera_cycle_s", self._cycle)
        self.DeclarePeriodicDiscreteUpdateEvent(period, offset, self._tick)
        if not self._show_at_tick:
            self.DeclarePeriodicDiscreteUpdateEvent(period, offset + self._delay, self._show)

    def _tick(self, context, discrete_state):
        frames = context.get_discrete_state(self._frames).value()
        pending = context.get_discrete_state(self._pending).value()
        if not math.isnan(pending[0]):
            newest, elapsed = self.frame_source.result(float(pending[0]), pending[1:])
            frames = _pushed(frames, newest)
            discrete_state.set_value(self._frames, frames)
            discrete_state.get_mutable_vector(self._cycle).SetAtIndex(0, elapsed)
        if self._show_at_tick:
            self._set_shown(discrete_state, frames, context.get_time())
        q = self._q_port.Eval(context)
        self.frame_source.submit(context.get_time(), q)
        discrete_state.set_value(self._pending, np.concatenate([[context.get_time()], q]))
        return EventStatus.Succeeded()

    def _show(self, context, discrete_state):
        self._set_shown(discrete_state, context.get_discrete_state(self._frames).value(), context.get_time())
        return EventStatus.Succeeded()

    def _set_shown(self, discrete_state, frames, now) -> None:
        frame = _newest_visible(frames, now, self._delay, -_SAME_INSTANT_S)  # shown from this instant on
        discrete_state.set_value(self._obstacle, frame[_OBSTACLE_W_FROM_FRAME])
        discrete_state.set_value(self._distance, frame[5:])


class CameraModulePorts(NamedTuple):
    """What add_camera_module added: its systems, the two q inputs to connect (the self filter's
    and the extractor's; already connected when q_source was given) and its outputs."""

    camera: TofCamera
    jump_edge_filter: JumpEdgeFilter
    cube_world_builder: CubeWorldBuilder
    self_filter: SelfFilter
    obstacle_extractor: ObstacleExtractor
    q_inputs: tuple[InputPort, InputPort]
    obstacle_W: OutputPort
    obstacle_distance: OutputPort
    camera_cycle_s: OutputPort


def add_camera_module(
    builder: DiagramBuilder, scene_graph: SceneGraph, X_WC, *, params: PerceptionParams = PerceptionParams(),
    sr4000: Sr4000Params = Sr4000Params(), period_s: float = 0.020, offset_s: float = 0.0, latency_s: float = 0.0,
    seed: int = 0, arm: SrsArm = PA10, renderer_name: str = DEFAULT_RENDERER, reflectivity=1.0,
    q_source: OutputPort | None = None,
) -> CameraModulePorts:
    """Adds the camera module (TofCamera at X_WC -> JumpEdgeFilter -> SelfFilter ->
    CubeWorldBuilder -> ObstacleExtractor), connects SceneGraph's query output to the camera and,
    when given, q_source (a (7,) output: the arm's joint positions) to both q inputs.
    The renderer `renderer_name` must already be in scene_graph (add_renderer). Arguments are
    those of the systems: the camera's intrinsics and the stages' parameters come from params,
    the noise from (seed, frame index), the tick from period_s / offset_s."""
    if not scene_graph.HasRenderer(renderer_name):
        raise ValueError(
            f"SceneGraph has no renderer named {renderer_name!r}; call add_renderer(scene_graph, {renderer_name!r}) first"
        )
    camera = builder.AddSystem(TofCamera(
        X_WC, intrinsics=params.intrinsics, sr4000=sr4000, seed=seed, frame_period_s=period_s,
        frame_offset_s=offset_s, reflectivity=reflectivity, renderer_name=renderer_name,
    ))
    jump_edge = builder.AddSystem(JumpEdgeFilter(params.jump_edge))
    cube_world = builder.AddSystem(CubeWorldBuilder(params.cube_world))
    self_filter = builder.AddSystem(
        SelfFilter(X_WC, arm=arm, intrinsics=params.intrinsics, params=params.self_filter))
    extractor = builder.AddSystem(ObstacleExtractor(
        X_WC, arm=arm, params=params.obstacle, period_s=period_s, offset_s=offset_s, latency_s=latency_s,
    ))
    builder.Connect(scene_graph.get_query_output_port(), camera.GetInputPort("query_object"))
    builder.Connect(camera.GetOutputPort("points_C"), jump_edge.GetInputPort("points_C"))
    builder.Connect(camera.GetOutputPort("amplitude_image"), jump_edge.GetInputPort("amplitude_image"))
    builder.Connect(camera.GetOutputPort("points_C"), self_filter.GetInputPort("points_C"))
    builder.Connect(jump_edge.GetOutputPort("keep_mask"), self_filter.GetInputPort("keep_mask"))
    builder.Connect(camera.GetOutputPort("points_C"), cube_world.GetInputPort("points_C"))
    builder.Connect(self_filter.GetOutputPort("keep_mask"), cube_world.GetInputPort("keep_mask"))
    builder.Connect(cube_world.GetOutputPort("cubes"), extractor.GetInputPort("free_cubes"))
    q_inputs = (self_filter.GetInputPort("q"), extractor.GetInputPort("q"))
    if q_source is not None:
        for q_input in q_inputs:
            builder.Connect(q_source, q_input)
    return CameraModulePorts(
        camera, jump_edge, cube_world, self_filter, extractor, q_inputs,
        extractor.GetOutputPort("obstacle_W"), extractor.GetOutputPort("obstacle_distance"),
        extractor.GetOutputPort("camera_cycle_s"),
    )
