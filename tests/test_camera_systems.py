"""The camera module's systems: each alone against its pure function (context, FixValue, Eval),
the TofCamera on a scene rendered by Drake's VTK renderer, bad and blank frames (no valid
return: rejected, not free space), deterministic noise, the held boundary (ObstacleHold) alone,
and the two-rate rule: one render per camera tick, and a latency L that delays the obstacle by
exactly L."""

import math

import numpy as np
import pytest
from pydrake.geometry import SceneGraph
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, LogVectorOutput
from pydrake.systems.sensors import ImageDepth32F

import drake_srs.systems.tof_camera as tof_camera
from drake_srs.camera_scene import add_camera_module
from drake_srs.faults import FaultPlan, FrameFaults
from drake_srs.kinematics import PA10, capsules_in_world, elbow_position
from drake_srs.perception import (
    CameraIntrinsics,
    ConservativeParams,
    CubeWorldParams,
    JumpEdgeParams,
    ObstacleParams,
    SelfFilterParams,
    Sr4000Params,
    apply_sr4000_errors,
    arm_mask,
    build_cube_world,
    capsule_clearance,
    conservative_obstacles,
    depth_to_points,
    jump_edge_filter,
    nearest_obstacle,
    transform_points,
)
from drake_srs.perception.frames import inverse_pose
from drake_srs.perception.scenes import look_at, render_depth
from drake_srs.scenario import Faults
from drake_srs.signals import OBSTACLE_REPORT
from drake_srs.station import add_pa10, add_room
from drake_srs.systems import (
    CubeWorldBuilder,
    JumpEdgeFilter,
    ObstacleExtractor,
    ObstacleHold,
    ObstacleMotion,
    SelfFilter,
    Sr4000Emulator,
    TofCamera,
    add_renderer,
)

CAMERA = CameraIntrinsics()
T_C = 0.020
Q = np.array([0.3, 0.6, 0.0, 1.2, 0.0, 0.5, 0.0])
ELBOW = elbow_position(PA10, Q)
X_WC = look_at([1.8, -1.0, 1.4], [0.3, 0.0, 0.7])
"""The scenario's default camera: the arm and the space beside its elbow are in view."""
BALL = (ELBOW + [0.0, -0.3, 0.05], 0.08)


def ideal_depth(spheres=(BALL,)):
    """A numpy-rendered ideal frame: floor, back wall, the arm at Q and the spheres."""
    planes = [([0, 0, 0], [0, 0, 1]), ([-3.0, 0, 0], [1, 0, 0])]
    return render_depth(CAMERA, X_WC, planes=planes, spheres=list(spheres), capsules=capsules_in_world(PA10, Q))


def image(depth):
    """An ImageDepth32F holding an (H, W) array."""
    height, width = depth.shape
    result = ImageDepth32F(width, height)
    result.mutable_data[:, :, 0] = depth
    return result


def context_with(system, time_s=0.0, **inputs):
    context = system.CreateDefaultContext()
    context.SetTime(time_s)
    for name, value in inputs.items():
        system.GetInputPort(name).FixValue(context, value)
    return context


def emulated(seed=0, time_s=0.0, depth=None):
    """(depth_image, amplitude_image, points_C) of an Sr4000Emulator on an ideal frame."""
    emulator = Sr4000Emulator(seed=seed, frame_period_s=T_C)
    context = context_with(emulator, time_s, depth_image_ideal=image(ideal_depth() if depth is None else depth))
    return tuple(emulator.GetOutputPort(name).Eval(context) for name in ("depth_image", "amplitude_image", "points_C"))


# ---- each system alone ------------------------------------------------------------------------


def test_emulator_applies_the_sr4000_model_seeded_by_seed_and_frame_index():
    depth = ideal_depth()
    depth_image, amplitude_image, points = emulated(seed=7, time_s=3 * T_C + 0.004, depth=depth)
    expected_depth, expected_amplitude = apply_sr4000_errors(depth, CAMERA, Sr4000Params(), np.random.default_rng([7, 3]))
    np.testing.assert_array_equal(depth_image.data[:, :, 0], expected_depth)
    np.testing.assert_array_equal(amplitude_image.data[:, :, 0], expected_amplitude)
    np.testing.assert_array_equal(points, depth_to_points(expected_depth, CAMERA))
    assert points.shape == (144, 176, 3)


def test_emulator_noise_is_deterministic_per_seed_and_frame():
    first = emulated(seed=3, time_s=0.04)[0].data
    np.testing.assert_array_equal(emulated(seed=3, time_s=0.04)[0].data, first)  # a new system and context
    np.testing.assert_array_equal(emulated(seed=3, time_s=0.041)[0].data, first)  # the same tick
    valid = np.isfinite(first)
    assert valid.mean() > 0.9
    emulator = Sr4000Emulator(seed=3, frame_period_s=T_C)
    context = context_with(emulator, 0.04, depth_image_ideal=image(ideal_depth()))
    np.testing.assert_array_equal(emulator.GetOutputPort("depth_image").Eval(context).data, first)
    context.SetTime(0.06)  # the next tick, in the same context: the cached frame is not reused
    next_frame = emulator.GetOutputPort("depth_image").Eval(context).data
    for other in (emulated(seed=4, time_s=0.04)[0].data, next_frame):
        difference = np.abs(other - first)[valid & np.isfinite(other)]
        assert np.median(difference) > 1e-4  # mm-level noise, not rounding


def test_emulator_turns_drake_too_far_and_too_close_pixels_into_nan():
    depth = ideal_depth()
    depth[:40] = np.inf  # too far, as Drake renders it
    depth[-40:] = 0.0  # too close
    depth_image, amplitude_image, points = emulated(depth=depth)
    for rows in (slice(0, 40), slice(-40, None)):
        assert np.isnan(depth_image.data[rows]).all() and np.isnan(points[rows]).all()
        assert (amplitude_image.data[rows] == 0).all()
    assert np.isfinite(depth_image.data[60:100]).mean() > 0.9


def test_emulator_refuses_a_frame_of_the_wrong_shape():
    emulator = Sr4000Emulator()
    context = context_with(emulator, depth_image_ideal=image(np.ones((80, 100), np.float32)))
    with pytest.raises(ValueError, match="shape"):
        emulator.GetOutputPort("depth_image").Eval(context)


@pytest.mark.parametrize("with_amplitude", [True, False])
def test_jump_edge_filter_system_equals_the_function(with_amplitude):
    depth_image, amplitude_image, points = emulated()
    system = JumpEdgeFilter(JumpEdgeParams(min_amplitude=300.0))
    inputs = {"points_C": points, **({"amplitude_image": amplitude_image} if with_amplitude else {})}
    keep = system.GetOutputPort("keep_mask").Eval(context_with(system, **inputs))
    amplitude = amplitude_image.data[:, :, 0] if with_amplitude else None
    np.testing.assert_array_equal(keep, jump_edge_filter(points, JumpEdgeParams(min_amplitude=300.0), amplitude))
    assert keep.shape == (144, 176) and 0.3 < keep.mean() < 1.0


def test_cube_world_builder_equals_the_function():
    _, amplitude_image, points = emulated()
    keep = jump_edge_filter(points, JumpEdgeParams(), amplitude_image.data[:, :, 0])
    params = CubeWorldParams(cube_size_m=0.05, min_points=10)
    system = CubeWorldBuilder(params)
    cubes = system.GetOutputPort("cubes").Eval(context_with(system, points_C=points, keep_mask=keep))
    expected = build_cube_world(points, keep, params)
    assert len(cubes) == len(expected) > 50
    np.testing.assert_array_equal(cubes.indices, expected.indices)
    np.testing.assert_array_equal(cubes.counts, expected.counts)


def frame_masks():
    """(points, jump-edge keep mask) of the emulated frame."""
    _, amplitude_image, points = emulated()
    return points, jump_edge_filter(points, JumpEdgeParams(), amplitude_image.data[:, :, 0])


def free_frame_cubes():
    """The cube-world of the emulated frame without the arm."""
    points, keep = frame_masks()
    return build_cube_world(points, keep & ~arm_mask(points, X_WC, Q))


def test_self_filter_system_equals_the_function():
    points, keep = frame_masks()
    params = SelfFilterParams(margin_m=0.04)
    system = SelfFilter(X_WC, intrinsics=CAMERA, params=params)
    kept = system.GetOutputPort("keep_mask").Eval(context_with(system, points_C=points, keep_mask=keep, q=Q))
    on_arm = arm_mask(points, X_WC, Q, intrinsics=CAMERA, params=params)
    assert (keep & on_arm).sum() > 100  # the arm is in view
    np.testing.assert_array_equal(kept, keep & ~on_arm)


def header(report):
    """The frame time and count of a report (or of reports as columns)."""
    return OBSTACLE_REPORT.header(report)


def test_obstacle_extractor_reports_the_nearest_obstacle_of_the_frame_taken_now():
    free = free_frame_cubes()
    params = ObstacleParams(search_distance_m=0.8)
    extractor = ObstacleExtractor(X_WC, params=params)
    context = context_with(extractor, 0.037, free_cubes=free, q=Q)
    expected = nearest_obstacle(free, X_WC, Q, params=params)
    assert expected.found
    report = extractor.GetOutputPort("obstacle_W").Eval(context)
    np.testing.assert_array_equal(report, OBSTACLE_REPORT.of(0.037, [expected.p_WO], [expected.distance_m]))
    assert header(report).frame_time == 0.037 and header(report).count == 1
    nearest = OBSTACLE_REPORT.point(report, 0)
    np.testing.assert_array_equal([nearest.x, nearest.y, nearest.z], expected.p_WO)
    assert nearest.distance == pytest.approx(np.linalg.norm(expected.p_WO - ELBOW))
    context.SetTime(0.5)  # a later frame in the same context: the report is of the new time
    assert header(extractor.GetOutputPort("obstacle_W").Eval(context)).frame_time == 0.5


def test_the_conservative_extractor_reports_the_balls_of_the_octants_the_builder_counts():
    points, keep = frame_masks()
    keep &= ~arm_mask(points, X_WC, Q)
    builder = CubeWorldBuilder(octants=True)
    cubes = builder.GetOutputPort("cubes").Eval(context_with(builder, points_C=points, keep_mask=keep))
    assert cubes.octants is not None and len(cubes) > 0
    params = ConservativeParams(max_points=8)
    extractor = ObstacleExtractor(X_WC, conservative=params)
    report = extractor.GetOutputPort("obstacle_W").Eval(context_with(extractor, 0.02, free_cubes=cubes, q=Q))
    expected = conservative_obstacles(cubes, X_WC, Q, params=params)
    assert 0 < len(expected.p_W) <= 8
    np.testing.assert_array_equal(report, OBSTACLE_REPORT.of(
        0.02, expected.p_W, expected.clearance, expected.radius, expected.objects, expected.centroids_W))
    without = build_cube_world(points, keep)
    with pytest.raises(ValueError, match="octants"):  # the paper's cube-world is not enough
        extractor.GetOutputPort("obstacle_W").Eval(context_with(extractor, 0.02, free_cubes=without, q=Q))


def test_obstacle_extractor_reports_a_frame_with_no_point_beyond_the_search_distance():
    free = free_frame_cubes()
    nearest_m = nearest_obstacle(free, X_WC, Q, params=ObstacleParams(search_distance_m=0.8)).distance_m
    extractor = ObstacleExtractor(X_WC, params=ObstacleParams(search_distance_m=0.5 * nearest_m))
    report = extractor.GetOutputPort("obstacle_W").Eval(context_with(extractor, 0.04, free_cubes=free, q=Q))
    assert header(report).frame_time == 0.04 and header(report).count == 0  # a frame was taken, nothing in it
    np.testing.assert_array_equal(report, OBSTACLE_REPORT.of(0.04, np.zeros((0, 3)), []))
    assert np.isnan(report[OBSTACLE_REPORT.position_slice(0)]).all()
    assert OBSTACLE_REPORT.point(report, 0).distance == math.inf


class FrameClock(LeafSystem):
    """A stand-in for the camera chain: the report of the frame taken at t has one point
    (t, 2t, 0) at distance t, so the whole report tells which frame it is."""

    def __init__(self):
        super().__init__()
        self.DeclareVectorOutputPort("obstacle_W", OBSTACLE_REPORT.size, self._calc, {self.time_ticket()})

    def _calc(self, context, output):
        t = context.get_time()
        output.SetFromVector(OBSTACLE_REPORT.of(t, [[t, 2 * t, 0.0]], [t]))


class UpdateReader(LeafSystem):
    """Reads obstacle_W's frame time in a discrete update of its own (period_s, offset_s), as the
    robot module does, into its state."""

    def __init__(self, period_s, offset_s):
        super().__init__()
        self._port = self.DeclareVectorInputPort("obstacle_W", OBSTACLE_REPORT.size)
        self._seen = self.DeclareDiscreteState(np.array([np.nan]))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, offset_s, self._read)

    def seen(self, context):
        return context.get_discrete_state(self._seen).value()[0]

    def _read(self, context, discrete_state):
        discrete_state.get_mutable_value(self._seen)[0] = header(self._port.Eval(context)).frame_time
        return EventStatus.Succeeded()


def test_obstacle_hold_shows_nothing_before_its_tick_then_holds_the_frame():
    hold = ObstacleHold(period_s=T_C, offset_s=0.005)
    frame = OBSTACLE_REPORT.of(0.005, [[0.3, -0.2, 0.7]], [0.4])
    context = context_with(hold, frame_obstacle_W=frame)
    np.testing.assert_array_equal(hold.GetOutputPort("obstacle_W").Eval(context), OBSTACLE_REPORT.empty())
    assert np.isnan(hold.GetOutputPort("camera_cycle_s").Eval(context)[0])
    simulator = Simulator(hold, context)
    simulator.AdvanceTo(0.005)  # at the tick, before its update: still nothing
    assert math.isnan(header(hold.GetOutputPort("obstacle_W").Eval(context)).frame_time)
    simulator.AdvancePendingEvents()  # ... and from its update on, the frame
    np.testing.assert_array_equal(hold.GetOutputPort("obstacle_W").Eval(context), frame)
    simulator.AdvanceTo(0.005 + T_C - 1e-6)  # held until the next tick
    np.testing.assert_array_equal(hold.GetOutputPort("obstacle_W").Eval(context), frame)
    assert 0 <= hold.GetOutputPort("camera_cycle_s").Eval(context)[0] < 0.5


@pytest.mark.parametrize("latency_s", [0.0, 0.005, 2 * T_C])
def test_obstacle_hold_delays_each_frame_by_exactly_the_latency(latency_s):
    """The frame of t_k shows from the update at t_k + L on (an Eval after it sees it); a discrete
    update at that same instant, like the robot module's, still reads the frame before."""
    builder = DiagramBuilder()
    clock = builder.AddSystem(FrameClock())
    hold = builder.AddSystem(ObstacleHold(period_s=T_C, latency_s=latency_s))
    periods = round(latency_s / T_C)
    whole = math.isclose(periods * T_C, latency_s)
    reader = builder.AddSystem(UpdateReader(T_C, 0.0 if whole else latency_s))  # at every show instant
    builder.Connect(clock.get_output_port(), hold.GetInputPort("frame_obstacle_W"))
    builder.Connect(hold.GetOutputPort("obstacle_W"), reader.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.Initialize()  # at 0, the updates of 0 pending
    hold_context = hold.GetMyContextFromRoot(simulator.get_context())
    reader_context = reader.GetMyContextFromRoot(simulator.get_context())
    shown = hold.GetOutputPort("obstacle_W")
    for k in range(6):
        t_k = k * T_C
        instant = (k + periods) * T_C if whole else latency_s + k * T_C  # the event's own time
        if instant > simulator.get_context().get_time():
            simulator.AdvanceTo(instant)  # ends at the instant, its updates pending
        before = header(shown.Eval(hold_context)).frame_time
        simulator.AdvancePendingEvents()
        previous = (k - 1) * T_C if k else np.nan
        np.testing.assert_allclose([before, reader.seen(reader_context)], [previous, previous], rtol=0, atol=1e-12)
        report = shown.Eval(hold_context)
        np.testing.assert_allclose(report, OBSTACLE_REPORT.of(t_k, [[t_k, 2 * t_k, 0.0]], [t_k]), rtol=0, atol=1e-12)


def test_only_the_hold_has_state_and_its_outputs_do_not_feed_through():
    stateless = [Sr4000Emulator(), TofCamera(X_WC), JumpEdgeFilter(), CubeWorldBuilder(), SelfFilter(X_WC),
                 ObstacleExtractor(X_WC)]
    for system in stateless:
        context = system.CreateDefaultContext()
        assert context.num_total_states() == 0, system.get_name()
        assert system.GetUniquePeriodicDiscreteUpdateAttribute() is None, system.get_name()
    extractor = stateless[-1]
    assert all(extractor.HasDirectFeedthrough(i, 0) for i in range(extractor.num_input_ports()))
    hold = ObstacleHold(period_s=T_C, offset_s=0.003, latency_s=2 * T_C)
    attribute = hold.GetUniquePeriodicDiscreteUpdateAttribute()  # the show is the tick's own update
    assert (attribute.period_sec(), attribute.offset_sec()) == (T_C, 0.003)
    assert [hold.get_output_port(j).get_name() for j in range(hold.num_output_ports())] == [
        "obstacle_W", "camera_cycle_s"]
    for j in range(hold.num_output_ports()):
        assert not hold.HasDirectFeedthrough(0, j)
    assert hold.CreateDefaultContext().num_continuous_states() == 0
    with pytest.raises(ValueError, match="period_s"):
        ObstacleHold(period_s=0.0)
    with pytest.raises(ValueError, match="latency_s"):
        ObstacleHold(latency_s=-0.01)


# ---- the camera module in a diagram ------------------------------------------------------------


def build_station(obstacle_path=((0.0, BALL[0]),), latency_s=0.0):
    """The PA-10 (held at Q, no gravity) in the room, a sphere moving through obstacle_path
    ((time, centre) pairs), the VTK renderer and the camera module; returns (simulator,
    camera module ports, obstacle_W logged at the robot rate of 1 ms)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=1e-3)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    add_room(plant)
    arm = add_pa10(plant)
    plant.Finalize()
    times, centres = zip(*obstacle_path)
    obstacle = builder.AddSystem(ObstacleMotion(scene_graph, times, centres, BALL[1]))
    builder.Connect(obstacle.get_output_port(0), scene_graph.get_source_pose_port(obstacle.source_id))
    add_renderer(scene_graph)
    positions = builder.AddSystem(Demultiplexer([7, 7]))
    builder.Connect(plant.get_state_output_port(arm), positions.get_input_port())
    ports = add_camera_module(
        builder, scene_graph, X_WC, period_s=T_C, latency_s=latency_s, q_source=positions.get_output_port(0)
    )
    log = LogVectorOutput(ports.obstacle_W, builder, publish_period=1e-3)
    simulator = Simulator(builder.Build())
    plant.SetPositions(plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()), arm, Q)
    simulator.Initialize()
    return simulator, ports, log


def evaluate(port, system, simulator):
    return port.Eval(system.GetMyContextFromRoot(simulator.get_context()))


@pytest.fixture(scope="module")
def station_after_two_ticks():
    simulator, ports, _ = build_station()
    simulator.AdvanceTo(0.03)
    return simulator, ports


def test_tof_camera_renders_the_sphere_where_it_is(station_after_two_ticks):
    simulator, ports = station_after_two_ticks
    camera = ports.chain.camera
    ideal = evaluate(camera.GetOutputPort("depth_image_ideal"), camera, simulator).data[:, :, 0]
    p_CB = transform_points(inverse_pose(X_WC), BALL[0])
    u = round(CAMERA.fx * p_CB[0] / p_CB[2] + CAMERA.cx)
    v = round(CAMERA.fy * p_CB[1] / p_CB[2] + CAMERA.cy)
    assert ideal[v, u] == pytest.approx(p_CB[2] - BALL[1], abs=0.01)  # the sphere's front, at its pixel
    measured = evaluate(camera.GetOutputPort("depth_image"), camera, simulator).data[:, :, 0]
    assert measured.shape == CAMERA.shape and np.isfinite(measured).mean() > 0.9  # the room fills the view


def test_the_module_finds_the_sphere_within_a_cube_with_the_arm_removed(station_after_two_ticks):
    simulator, ports = station_after_two_ticks
    chain = ports.chain
    obstacle = evaluate(ports.obstacle_W, ports.hold, simulator)
    assert header(obstacle).count == 1 and header(obstacle).frame_time == pytest.approx(T_C)  # the tick at 20 ms
    p_WO = obstacle[OBSTACLE_REPORT.position_slice(0)]
    assert np.linalg.norm(p_WO - BALL[0]) < BALL[1] + CubeWorldParams().cube_size_m
    assert OBSTACLE_REPORT.point(obstacle, 0).distance == pytest.approx(np.linalg.norm(p_WO - ELBOW))
    # the chain itself is stateless: what it reports now is the frame of now
    assert header(evaluate(chain.frame_obstacle_W, chain.obstacle_extractor, simulator)).frame_time == 0.03
    capsules = capsules_in_world(PA10, Q)
    points = evaluate(chain.camera.GetOutputPort("points_C"), chain.camera, simulator)
    jump_edge_keep = evaluate(chain.jump_edge_filter.GetOutputPort("keep_mask"), chain.jump_edge_filter, simulator)
    cubes = build_cube_world(points, jump_edge_keep)  # what the module would count without the self filter
    free = evaluate(chain.cube_world_builder.GetOutputPort("cubes"), chain.cube_world_builder, simulator)
    on_arm = [capsule_clearance(transform_points(X_WC, c.centroids), *capsules) < 0.03 for c in (cubes, free)]
    assert on_arm[0].sum() >= 10 and on_arm[1].sum() == 0  # the arm was seen, and removed
    assert 0 < evaluate(ports.camera_cycle_s, ports.hold, simulator)[0] < 0.5


def processing_diagram(ideal_frame, faults=None):
    """Sr4000Emulator (with the fault plan `faults`) -> JumpEdgeFilter -> SelfFilter ->
    CubeWorldBuilder -> ObstacleExtractor (told the camera's frame_valid) -> ObstacleHold on a
    fixed ideal frame, in a Simulator."""
    builder = DiagramBuilder()
    emulator = builder.AddSystem(Sr4000Emulator(frame_period_s=T_C, faults=faults))
    jump_edge = builder.AddSystem(JumpEdgeFilter())
    cube_world = builder.AddSystem(CubeWorldBuilder())
    self_filter = builder.AddSystem(SelfFilter(X_WC))
    extractor = builder.AddSystem(ObstacleExtractor(X_WC))
    hold = builder.AddSystem(ObstacleHold(period_s=T_C))
    q = builder.AddSystem(ConstantVectorSource(Q))
    for source, destination, name in [
        (emulator, jump_edge, "points_C"), (emulator, jump_edge, "amplitude_image"),
        (emulator, self_filter, "points_C"), (jump_edge, self_filter, "keep_mask"),
        (emulator, cube_world, "points_C"), (self_filter, cube_world, "keep_mask"),
        (emulator, extractor, "frame_valid"),
    ]:
        builder.Connect(source.GetOutputPort(name), destination.GetInputPort(name))
    builder.Connect(cube_world.GetOutputPort("cubes"), extractor.GetInputPort("free_cubes"))
    builder.Connect(extractor.GetOutputPort("obstacle_W"), hold.GetInputPort("frame_obstacle_W"))
    for system in (self_filter, extractor):
        builder.Connect(q.get_output_port(), system.GetInputPort("q"))
    builder.ExportInput(emulator.GetInputPort("depth_image_ideal"), "depth_image_ideal")
    builder.ExportOutput(hold.GetOutputPort("obstacle_W"), "obstacle_W")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    diagram.GetInputPort("depth_image_ideal").FixValue(simulator.get_mutable_context(), image(ideal_frame))
    return simulator, diagram


BLANK_FRAMES = {
    "all_nan": np.full(CAMERA.shape, np.nan, np.float32),
    "all_zero": np.zeros(CAMERA.shape, np.float32),
    "all_too_far": np.full(CAMERA.shape, np.inf, np.float32),
    "beyond_the_unambiguous_range": np.full(CAMERA.shape, 14.0, np.float32),  # wraps to 4 m, too faint
}
"""Ideal frames whose emulated frame has no valid return."""


@pytest.mark.parametrize("name", BLANK_FRAMES)
def test_a_frame_with_no_valid_return_is_rejected_not_free_space(name):
    simulator, diagram = processing_diagram(BLANK_FRAMES[name])
    simulator.AdvanceTo(0.05)
    obstacle = diagram.GetOutputPort("obstacle_W").Eval(simulator.get_context())
    np.testing.assert_array_equal(obstacle, OBSTACLE_REPORT.empty())  # no frame shown, not "nothing seen" at 0.04


def test_a_frame_at_the_unambiguous_range_wraps_to_a_frame_with_no_obstacle():
    simulator, diagram = processing_diagram(np.full(CAMERA.shape, 10.0, np.float32))
    simulator.AdvanceTo(0.05)
    obstacle = diagram.GetOutputPort("obstacle_W").Eval(simulator.get_context())
    assert header(obstacle).count == 0 and header(obstacle).frame_time == pytest.approx(2 * T_C)


class CorruptFrom:
    """A fault plan whose frames from start_s on are corrupted by `corruption`."""

    def __init__(self, corruption, start_s):
        self.corruption, self.start_s = corruption, start_s

    def at(self, t):
        return FrameFaults(corruption=self.corruption if t >= self.start_s - 1e-9 else "")


@pytest.mark.parametrize("corruption", ["nan", "zeros", "saturated"])
def test_a_blank_frame_leaves_the_last_frame_shown_with_its_obstacle(corruption):
    """The sphere is seen in the frames of 0 and 20 ms; from 40 ms on the camera delivers blank
    frames: the hold keeps the 20 ms frame, sphere and all (the boundary's missing frame)."""
    simulator, diagram = processing_diagram(ideal_depth(), faults=CorruptFrom(corruption, 2 * T_C))
    simulator.AdvanceTo(0.03)
    seen = diagram.GetOutputPort("obstacle_W").Eval(simulator.get_context()).copy()
    assert header(seen).count == 1 and header(seen).frame_time == pytest.approx(T_C)
    simulator.AdvanceTo(0.07)
    np.testing.assert_array_equal(diagram.GetOutputPort("obstacle_W").Eval(simulator.get_context()), seen)


@pytest.mark.parametrize("corruption", ["nan", "zeros", "saturated"])
def test_the_emulator_marks_a_delivered_frame_with_no_valid_return_invalid(corruption):
    emulator = Sr4000Emulator(frame_period_s=T_C, faults=FaultPlan(
        Faults(corrupt_probability=1.0, corruption=corruption), seed=0, period_s=T_C))
    context = context_with(emulator, 0.04, depth_image_ideal=image(ideal_depth()))
    assert emulator.GetOutputPort("frame_valid").Eval(context)[0] == 0.0
    assert np.isnan(emulator.GetOutputPort("depth_image").Eval(context).data).all()
    assert np.isnan(emulator.GetOutputPort("points_C").Eval(context)).all()


def test_a_frame_with_a_few_valid_pixels_is_a_frame():
    depth = np.full(CAMERA.shape, np.inf, np.float32)
    depth[70:73, 85:88] = 1.5  # nine pixels of a near surface
    emulator = Sr4000Emulator(frame_period_s=T_C)
    context = context_with(emulator, 0.04, depth_image_ideal=image(depth))
    assert emulator.GetOutputPort("frame_valid").Eval(context)[0] == 1.0
    assert 0 < np.isfinite(emulator.GetOutputPort("depth_image").Eval(context).data).sum() <= 9
    simulator, diagram = processing_diagram(depth)
    simulator.AdvanceTo(0.05)
    obstacle = diagram.GetOutputPort("obstacle_W").Eval(simulator.get_context())
    assert header(obstacle).frame_time == pytest.approx(2 * T_C)  # processed (too sparse to be an obstacle)


def test_a_good_frame_through_the_same_diagram_gives_the_sphere():
    simulator, diagram = processing_diagram(ideal_depth())
    simulator.AdvanceTo(0.03)
    obstacle = diagram.GetOutputPort("obstacle_W").Eval(simulator.get_context())
    assert header(obstacle).count == 1
    p_WO = obstacle[OBSTACLE_REPORT.position_slice(0)]
    assert np.linalg.norm(p_WO - BALL[0]) < BALL[1] + CubeWorldParams().cube_size_m


def test_a_frame_of_the_wrong_shape_stops_the_simulation_with_a_clear_error():
    simulator, _ = processing_diagram(np.ones((80, 100), np.float32))
    with pytest.raises(ValueError, match=r"shape \(height, width\) = \(144, 176\)"):
        simulator.AdvanceTo(0.01)


def camera_module_in(add_scene):
    """The camera module at X_WC on a SceneGraph that add_scene(builder, scene_graph) fills,
    run for 50 ms: (its shown obstacle_W, its camera's ideal depth)."""
    builder = DiagramBuilder()
    scene_graph = add_scene(builder)
    add_renderer(scene_graph)
    q = builder.AddSystem(ConstantVectorSource(Q))
    ports = add_camera_module(builder, scene_graph, X_WC, period_s=T_C, q_source=q.get_output_port())
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(0.05)
    camera = ports.chain.camera
    return (evaluate(ports.obstacle_W, ports.hold, simulator),
            evaluate(camera.GetOutputPort("depth_image_ideal"), camera, simulator).data)


def room_only(builder):
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=1e-3)
    add_room(plant)
    plant.Finalize()
    return scene_graph


def test_the_room_without_an_obstacle_gives_no_obstacle():
    obstacle, ideal = camera_module_in(room_only)
    assert header(obstacle).count == 0 and header(obstacle).frame_time == pytest.approx(2 * T_C)
    assert np.isfinite(ideal).mean() > 0.9


def test_an_empty_view_is_no_frame():
    obstacle, ideal = camera_module_in(lambda builder: builder.AddSystem(SceneGraph()))
    assert np.isinf(ideal).all()  # nothing returns light: a covered or blinded camera, not free space
    np.testing.assert_array_equal(obstacle, OBSTACLE_REPORT.empty())


def test_the_module_refuses_a_missing_renderer():
    builder = DiagramBuilder()
    scene_graph = builder.AddSystem(SceneGraph())
    with pytest.raises(ValueError, match="add_renderer"):
        add_camera_module(builder, scene_graph, X_WC)


# ---- the two rates -----------------------------------------------------------------------------

DURATION_S = 0.2
PASSING_BALL = ((0.0, ELBOW + [0.1, -0.35, 0.1]), (DURATION_S, ELBOW + [-0.1, -0.25, -0.05]))
"""A sphere passing beside the elbow, so that every frame's obstacle is different."""


def run_with_latency(latency_s, monkeypatch):
    """(frames rendered, robot-rate log of obstacle_W: a row per sample) over DURATION_S,
    counting the error model's calls: the emulator is the one reader of the render."""
    renders = []

    def counted(*args, **kwargs):
        renders.append(1)
        return apply_sr4000_errors(*args, **kwargs)

    monkeypatch.setattr(tof_camera, "apply_sr4000_errors", counted)
    simulator, _, log = build_station(PASSING_BALL, latency_s=latency_s)
    simulator.AdvanceTo(DURATION_S)
    samples = log.FindLog(simulator.get_context())
    return len(renders), samples.sample_times(), samples.data().T


def test_renders_once_per_camera_tick_and_latency_delays_by_exactly_l(monkeypatch):
    """The log publishes at the end of each 1 ms step, before the discrete updates of that
    instant: at t it shows the newest frame t_k with t_k + L < t (the update at t_k + L comes
    right after the publish; ObstacleHold's own test shows it from that update on)."""
    latency_s = 3 * T_C
    renders, times, without = run_with_latency(0.0, monkeypatch)
    renders_late, times_late, late = run_with_latency(latency_s, monkeypatch)
    ticks = np.arange(0.0, DURATION_S - 1e-9, T_C)  # the ticks in [0, 0.2): 0.2's update would come next
    assert len(times) >= 200  # the reader ran every millisecond
    assert renders == renders_late == len(ticks) == 10

    frame_times = header(without.T).frame_time
    for t, frame_time in zip(times, frame_times):  # the frame of t_k is logged from just after t_k
        seen = ticks[ticks < t - 1e-9]
        np.testing.assert_equal(frame_time, seen[-1] if len(seen) else np.nan)
    found = without[np.isfinite(frame_times)]
    assert (header(found.T).count == 1).all()
    assert np.ptp(OBSTACLE_REPORT.point(found.T, 0).y) > 0.05  # the obstacle moved from frame to frame

    by_millisecond = {round(t * 1000): obstacle for t, obstacle in zip(times, without)}
    compared = 0
    for t, obstacle in zip(times_late, late):
        if t <= latency_s + 1e-9:
            np.testing.assert_array_equal(obstacle, OBSTACLE_REPORT.empty())
        else:
            np.testing.assert_array_equal(obstacle, by_millisecond[round((t - latency_s) * 1000)])
            compared += 1
    assert compared >= 130
