"""The camera module's processing stages as Drake systems, each an output-port computation with
no state: JumpEdgeFilter -> SelfFilter -> CubeWorldBuilder -> ObstacleExtractor. Thin adapters
of drake_srs.perception. Pulled once per frame by the module's held boundary
(drake_srs.systems.camera_boundary), so a frame is processed once however often the robot
module reads the boundary."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F

from drake_srs.kinematics import PA10, SrsArm
from drake_srs.perception import (
    CameraIntrinsics,
    ConservativeParams,
    CubeWorld,
    CubeWorldParams,
    JumpEdgeParams,
    ObstacleParams,
    SelfFilterParams,
    arm_mask,
    build_cube_world,
    conservative_obstacles,
    jump_edge_filter,
    nearest_obstacle,
)
from drake_srs.signals import OBSTACLE_REPORT, ObstacleReport
from drake_srs.systems.values import object_value, pose_matrix


class JumpEdgeFilter(LeafSystem):
    """The jump-edge, sparse-point and amplitude filter (perception.jump_edge_filter); no state.

    params: JumpEdgeParams. Inputs: points_C ((H, W, 3) in C), amplitude_image (ImageDepth32F,
    optional: unconnected, no amplitude gate). Output: keep_mask ((H, W) bool, True = kept).
    """

    def __init__(self, params: JumpEdgeParams = JumpEdgeParams()):
        super().__init__()
        self.set_name("jump_edge_filter")
        self._params = params
        self._points_port = self.DeclareAbstractInputPort("points_C", object_value(np.empty((0, 0, 3))))
        self._amplitude_port = self.DeclareAbstractInputPort("amplitude_image", AbstractValue.Make(ImageDepth32F()))
        self.DeclareAbstractOutputPort(
            "keep_mask", lambda: object_value(np.empty((0, 0), bool)), self._calc_keep,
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
        self._X_WC, self._arm, self._intrinsics, self._params = pose_matrix(X_WC), arm, intrinsics, params
        self._points_port = self.DeclareAbstractInputPort("points_C", object_value(np.empty((0, 0, 3))))
        self._keep_port = self.DeclareAbstractInputPort("keep_mask", object_value(np.empty((0, 0), bool)))
        self._q_port = self.DeclareVectorInputPort("q", 7)
        self.DeclareAbstractOutputPort(
            "keep_mask", lambda: object_value(np.empty((0, 0), bool)), self._calc_keep,
            {self.all_input_ports_ticket()})

    def _calc_keep(self, context, value):
        on_arm = arm_mask(self._points_port.Eval(context), self._X_WC, self._q_port.Eval(context), arm=self._arm,
                          intrinsics=self._intrinsics, params=self._params)
        value.set_value(self._keep_port.Eval(context) & ~on_arm)


class CubeWorldBuilder(LeafSystem):
    """The cube-world of the kept points (perception.build_cube_world); no state.

    params: CubeWorldParams. octants: whether the cubes say which of their octants hold a
    point (the conservative extraction's input). Inputs: points_C ((H, W, 3) in C), keep_mask ((H, W) bool; in the
    module, the self filter's: the arm is already out). Output: cubes (CubeWorld in C).
    """

    def __init__(self, params: CubeWorldParams = CubeWorldParams(), *, octants: bool = False):
        super().__init__()
        self.set_name("cube_world_builder")
        self._params, self._octants = params, octants
        self._points_port = self.DeclareAbstractInputPort("points_C", object_value(np.empty((0, 0, 3))))
        self._keep_port = self.DeclareAbstractInputPort("keep_mask", object_value(np.empty((0, 0), bool)))
        self.DeclareAbstractOutputPort(
            "cubes", lambda: object_value(CubeWorld.empty(params.cube_size_m, octants)), self._calc_cubes,
            {self.all_input_ports_ticket()})

    def _calc_cubes(self, context, value):
        value.set_value(build_cube_world(self._points_port.Eval(context), self._keep_port.Eval(context), self._params,
                                         octants=self._octants))


class ObstacleExtractor(LeafSystem):
    """The obstacle points of the frame in W; no state. Two methods:
    the paper's (conservative None): the free cube nearest the elbow
    (perception.nearest_obstacle), one point; the conservative one (conservative a
    perception.ConservativeParams): balls of the seen space and the space behind it, the
    nearest to every link (perception.conservative_obstacles), with the tracked obstacles'
    centroids.

    X_WC: the camera pose in W (RigidTransform or 4x4). arm: the S-R-S arm. params:
    ObstacleParams (the paper's search). report: the layout of obstacle_W.
    Inputs: free_cubes (CubeWorld in C, already without the arm; for the conservative method,
    with its octants: CubeWorldBuilder(octants=True)), q (7,) rad, frame_valid (1,) (optional,
    the camera's: 0.0 for a frame rejected as bad; unconnected: every frame is good).
    Output: obstacle_W (report.size): the frame taken now (frame_time = the context's time)
    with its points (count 0 when none within the search distance); for a rejected frame the
    report of no frame (frame_time NaN, report.empty()), which the camera module's boundary
    treats as a missing frame.
    """

    def __init__(
        self, X_WC, *, arm: SrsArm = PA10, params: ObstacleParams = ObstacleParams(),
        conservative: ConservativeParams | None = None, report: ObstacleReport = OBSTACLE_REPORT,
    ):
        super().__init__()
        self.set_name("obstacle_extractor")
        self._X_WC, self._arm, self._params, self._report = pose_matrix(X_WC), arm, params, report
        self._conservative = conservative
        self._cubes_port = self.DeclareAbstractInputPort("free_cubes", object_value(CubeWorld.empty(0.1)))
        self._q_port = self.DeclareVectorInputPort("q", 7)
        self._valid_port = self.DeclareVectorInputPort("frame_valid", 1)
        self.DeclareVectorOutputPort(
            "obstacle_W", report.size, self._calc_obstacle, {self.time_ticket(), self.all_input_ports_ticket()})

    def _calc_obstacle(self, context, output):
        if self._valid_port.HasValue(context) and self._valid_port.Eval(context)[0] < 0.5:
            output.SetFromVector(self._report.empty())
            return
        cubes, q = self._cubes_port.Eval(context), self._q_port.Eval(context)
        if self._conservative is not None:
            seen = conservative_obstacles(cubes, self._X_WC, q, arm=self._arm, params=self._conservative)
            output.SetFromVector(self._report.of(
                context.get_time(), seen.p_W, seen.clearance, seen.radius, seen.objects, seen.centroids_W))
            return
        obstacle = nearest_obstacle(cubes, self._X_WC, q, arm=self._arm, params=self._params)
        points, distances = ([obstacle.p_WO], [obstacle.distance_m]) if obstacle.found else (np.zeros((0, 3)), [])
        output.SetFromVector(self._report.of(context.get_time(), points, distances))
