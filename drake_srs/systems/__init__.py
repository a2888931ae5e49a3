"""Drake systems: thin adapters of the numpy modules, one file per job — the emulated ToF camera
(tof_camera), the camera module's processing stages (perception_stages) and its held boundary
(camera_boundary), the robot module and its camera watchdog (robot), the whole-arm law's
planner and controller (whole_arm), the joint servo (servo),
the scene's objects (world: the moving obstacles and the static boxes) and the ground-truth
monitor (monitor)."""

from drake_srs.systems.camera_boundary import CameraModule, ObstacleHold
from drake_srs.systems.perception_stages import CubeWorldBuilder, JumpEdgeFilter, ObstacleExtractor, SelfFilter
from drake_srs.systems.robot import AnalyticIk, ArmAngleController, FrameWatchdog, TrajectoryGenerator
from drake_srs.systems.tof_camera import DEFAULT_RENDERER, Sr4000Emulator, TofCamera, add_renderer
from drake_srs.systems.tracker import ObstacleTracker
from drake_srs.systems.whole_arm import ArmAnglePlanner, TaskRateArbiter, WholeArmController
from drake_srs.systems.world import ObstacleMotion
