"""The emulated SR4000 as Drake systems: a RenderEngineVtk depth render (RgbdSensor) followed by
the SR4000 error model (perception.apply_sr4000_errors). Thin adapters: the math is in
drake_srs.perception."""

from __future__ import annotations

import numpy as np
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
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem, ValueProducer
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from drake_srs.faults import FaultPlan, corrupt_depth, no_valid_return
from drake_srs.perception import CameraIntrinsics, Sr4000Params, apply_sr4000_errors, depth_to_points
from drake_srs.systems.values import image_value, object_value, pose_matrix

DEFAULT_RENDERER = "vtk"


def add_renderer(scene_graph: SceneGraph, name: str = DEFAULT_RENDERER, params: RenderEngineVtkParams | None = None) -> str:
    """Adds a RenderEngineVtk named `name` to `scene_graph` (headless; EGL on Linux) unless one of
    that name exists, and returns the name. Geometry with the perception role registered before
    or after is rendered by it."""
    if not scene_graph.HasRenderer(name):
        scene_graph.AddRenderer(name, MakeRenderEngineVtk(params or RenderEngineVtkParams()))
    return name


class Sr4000Emulator(LeafSystem):
    """The SR4000 error model (perception.apply_sr4000_errors) on an ideal depth frame; no state.

    intrinsics: the camera's pinhole intrinsics (the image size the ports carry).
    sr4000: the error model's parameters. reflectivity: scalar or (H, W) in [0, 1], the
    surfaces' reflectivity for the amplitude.
    seed, frame_period_s, frame_offset_s: noise comes from np.random.default_rng([seed, k]) with
    the frame index k = round((t - frame_offset_s) / frame_period_s) (0 before the first tick),
    so that the same scenario and seed give the same frames, independent of how often the
    outputs are evaluated. Give the camera tick T_c and its phase.
    faults: a drake_srs.faults.FaultPlan whose corrupted frames (by their time) have their
    measured depth image corrupted (faults.corrupt_depth, full scale: the unambiguous range),
    as a faulty camera would deliver it; None: none. A delivered image of the wrong shape, or
    one with no valid return (faults.no_valid_return: every pixel NaN, 0 or at the full scale,
    however it came about), is rejected here, at the module's intake: the frame is marked
    invalid (frame_valid 0) and its outputs carry no valid pixel — a blank frame is not
    evidence of free space.
    Input: depth_image_ideal (ImageDepth32F; Drake's depth: inf too far, 0 too close, both
    taken as no return). Outputs: depth_image (ImageDepth32F, NaN where invalid),
    amplitude_image (ImageDepth32F, SR4000 amplitude units), points_C ((H, W, 3) float32 in C,
    NaN where invalid), frame_valid (1,) 1.0, or 0.0 for a rejected frame.
    """

    def __init__(
        self, intrinsics: CameraIntrinsics = CameraIntrinsics(), sr4000: Sr4000Params = Sr4000Params(), *,
        seed: int = 0, frame_period_s: float = 0.020, frame_offset_s: float = 0.0, reflectivity=1.0,
        faults: FaultPlan | None = None,
    ):
        super().__init__()
        self.set_name("sr4000_emulator")
        self._faults = faults
        if not (int(seed) == seed >= 0):
            raise ValueError(f"Sr4000Emulator.seed must be an integer >= 0, got {seed}")
        if not frame_period_s > 0:
            raise ValueError(f"Sr4000Emulator.frame_period_s must be > 0, got {frame_period_s}")
        self._intrinsics, self._sr4000, self._reflectivity = intrinsics, sr4000, reflectivity
        self._seed, self._period, self._offset = int(seed), float(frame_period_s), float(frame_offset_s)
        self._ideal_port = self.DeclareAbstractInputPort("depth_image_ideal", image_value(intrinsics))
        self._measurement = self.DeclareCacheEntry(
            "measurement (depth, amplitude)",
            ValueProducer(allocate=lambda: object_value(None), calc=self._calc_measurement),
            {self.time_ticket(), self.input_port_ticket(self._ideal_port.get_index())},
        )
        measured = {self._measurement.ticket()}
        self.DeclareAbstractOutputPort("depth_image", lambda: image_value(intrinsics), self._calc_depth, measured)
        self.DeclareAbstractOutputPort(
            "amplitude_image", lambda: image_value(intrinsics), self._calc_amplitude, measured)
        self.DeclareAbstractOutputPort(
            "points_C", lambda: object_value(np.full(intrinsics.shape + (3,), np.nan, np.float32)),
            self._calc_points, measured)
        self.DeclareVectorOutputPort("frame_valid", 1, self._calc_valid, measured)

    def frame_index(self, t: float) -> int:
        """The index of the camera tick at time t (0 before the first)."""
        return max(0, round((t - self._offset) / self._period))

    def _calc_measurement(self, context, value):
        ideal = self._ideal_port.Eval(context).data[:, :, 0]
        rng = np.random.default_rng([self._seed, self.frame_index(context.get_time())])
        depth, amplitude = apply_sr4000_errors(ideal, self._intrinsics, self._sr4000, rng, self._reflectivity)
        full_scale_m = self._sr4000.unambiguous_range_m
        corruption = "" if self._faults is None else self._faults.at(context.get_time()).corruption
        if corruption:
            depth = corrupt_depth(depth, corruption, full_scale_m)
        if depth.shape != self._intrinsics.shape or no_valid_return(depth, full_scale_m):  # bad: none of it is used
            value.set_value((np.full(self._intrinsics.shape, np.nan, depth.dtype), np.zeros_like(amplitude), False))
        else:
            value.set_value((depth, amplitude, True))

    def _calc_valid(self, context, output):
        output.SetAtIndex(0, float(self._measurement.Eval(context)[2]))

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
    sr4000, seed, frame_period_s, frame_offset_s, reflectivity, faults: see Sr4000Emulator.
    Input: query_object (SceneGraph's query output). Outputs: depth_image, amplitude_image,
    points_C, frame_valid (see Sr4000Emulator) and depth_image_ideal (the rendered ground truth).
    Attributes `sensor` and `emulator` are the two subsystems.
    """

    def __init__(
        self, X_WC, *, intrinsics: CameraIntrinsics = CameraIntrinsics(), sr4000: Sr4000Params = Sr4000Params(),
        seed: int = 0, frame_period_s: float = 0.020, frame_offset_s: float = 0.0, reflectivity=1.0,
        renderer_name: str = DEFAULT_RENDERER, depth_range_m: tuple[float, float] = (0.1, 10.0),
        faults: FaultPlan | None = None,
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
            RgbdSensor(SceneGraph.world_frame_id(), RigidTransform(pose_matrix(X_WC)),
                       DepthRenderCamera(core, DepthRange(near, far))),
        )
        emulator = builder.AddSystem(Sr4000Emulator(
            intrinsics, sr4000, seed=seed, frame_period_s=frame_period_s, frame_offset_s=frame_offset_s,
            reflectivity=reflectivity, faults=faults,
        ))
        builder.Connect(sensor.depth_image_32F_output_port(), emulator.GetInputPort("depth_image_ideal"))
        builder.ExportInput(sensor.query_object_input_port(), "query_object")
        for name in ("depth_image", "amplitude_image", "points_C", "frame_valid"):
            builder.ExportOutput(emulator.GetOutputPort(name), name)
        builder.ExportOutput(sensor.depth_image_32F_output_port(), "depth_image_ideal")
        builder.BuildInto(self)
        self.set_name("tof_camera")
        self.sensor, self.emulator = sensor, emulator
