"""Drake LeafSystems: thin adapters of the numpy modules, one file per module."""

from drake_srs.systems.robot import AnalyticIk, ArmAngleController, TrajectoryGenerator
from drake_srs.systems.camera import (
    CameraModule,
    CubeWorldBuilder,
    JumpEdgeFilter,
    ObstacleExtractor,
    SelfFilter,
    Sr4000Emulator,
    TofCamera,
    add_camera_module,
    add_renderer,
)
from drake_srs.systems.world import ObstacleMotion
