"""The camera module's systems: each alone against its pure function (context, FixValue, Eval),
the TofCamera on a scene rendered by Drake's VTK renderer, bad frames, deterministic noise, and
the two-rate rule: one render per camera tick, and a latency L that delays the obstacle by L."""

import math

import numpy as np
import pytest
from pydrake.geometry import SceneGraph
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, LogVectorOutput
from pydrake.systems.sensors import ImageDepth32F

import drake_srs.systems.camera as camera_module
from drake_srs.kinematics import PA10, capsules_in_world, elbow_position
from drake_srs.perception import (
    CameraIntrinsics,
    CubeWorldParams,
    JumpEdgeParams,
    ObstacleParams,
    SelfFilterParams,
    Sr4000Params,
    apply_sr4000_errors,
    arm_mask,
    build_cube_world,
    capsule_clearance,
    depth_to_points,
    jump_edge_filter,
    nearest_obstacle,
    transform_points,
)
from drake_srs.perception.frames import inverse_pose
from drake_srs.perception.scenes import look_at, render_depth
from drake_srs.station import add_pa10, add_room
from drake_srs.systems.camera import (
    OBSTACLE_FRAME_TIME,
    OBSTACLE_VALID,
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


def test_obstacle_extractor_holds_the_nearest_obstacle_from_its_tick_on():
    free = free_frame_cubes()
    extractor = ObstacleExtractor(X_WC, params=ObstacleParams(search_distance_m=0.8), period_s=T_C, offset_s=0.005)
    simulator = Simulator(extractor, context_with(extractor, free_cubes=free, q=Q))
    context = simulator.get_context()
    before = extractor.GetOutputPort("obstacle_W").Eval(context)
    assert before[OBSTACLE_VALID] == 0 and np.isnan(before[OBSTACLE_FRAME_TIME]) and np.isnan(before[:3]).all()
    assert extractor.GetOutputPort("obstacle_distance").Eval(context)[0] == math.inf
    assert np.isnan(extractor.GetOutputPort("camera_cycle_s").Eval(context)[0])

    simulator.AdvanceTo(0.006)  # the tick at 5 ms has run
    expected = nearest_obstacle(free, X_WC, Q, params=ObstacleParams(search_distance_m=0.8))
    assert expected.found
    obstacle = extractor.GetOutputPort("obstacle_W").Eval(context)
    np.testing.assert_allclose(obstacle, [*expected.p_WO, 1.0, 0.005])
    assert extractor.GetOutputPort("obstacle_distance").Eval(context)[0] == pytest.approx(expected.distance_m)
    assert 0 < extractor.GetOutputPort("camera_cycle_s").Eval(context)[0] < 0.5


def test_extractor_shows_the_newest_frame_older_than_the_latency_before_and_after_an_update():
    latency_s = 2 * T_C
    free = free_frame_cubes()
    extractor = ObstacleExtractor(X_WC, period_s=T_C, latency_s=latency_s)
    simulator = Simulator(extractor, context_with(extractor, free_cubes=free, q=Q))
    context = simulator.get_context()
    for tick in range(1, 8):
        simulator.AdvanceTo(tick * T_C)  # before this instant's update ...
        seen_before = extractor.GetOutputPort("obstacle_W").Eval(context)[OBSTACLE_FRAME_TIME]
        simulator.AdvancePendingEvents()  # ... and after it: the same frame
        seen_after = extractor.GetOutputPort("obstacle_W").Eval(context)[OBSTACLE_FRAME_TIME]
        expected = (tick - 3) * T_C if tick >= 3 else np.nan  # the newest t_k with t_k + L < t
        np.testing.assert_allclose([seen_before, seen_after], [expected, expected])


def test_only_the_extractor_holds_state_and_its_outputs_do_not_feed_through():
    stateless = [Sr4000Emulator(), TofCamera(X_WC), JumpEdgeFilter(), CubeWorldBuilder(), SelfFilter(X_WC)]
    for system in stateless:
        context = system.CreateDefaultContext()
        assert context.num_total_states() == 0, system.get_name()
        assert system.GetUniquePeriodicDiscreteUpdateAttribute() is None, system.get_name()
    extractor = ObstacleExtractor(X_WC, period_s=T_C, offset_s=0.003)
    attribute = extractor.GetUniquePeriodicDiscreteUpdateAttribute()
    assert (attribute.period_sec(), attribute.offset_sec()) == (T_C, 0.003)
    for i in range(extractor.num_input_ports()):
        for j in range(extractor.num_output_ports()):
            assert not extractor.HasDirectFeedthrough(i, j)
    with pytest.raises(ValueError, match="latency"):
        ObstacleExtractor(X_WC, latency_s=-0.01)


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
    ideal = evaluate(ports.camera.GetOutputPort("depth_image_ideal"), ports.camera, simulator).data[:, :, 0]
    p_CB = transform_points(inverse_pose(X_WC), BALL[0])
    u = round(CAMERA.fx * p_CB[0] / p_CB[2] + CAMERA.cx)
    v = round(CAMERA.fy * p_CB[1] / p_CB[2] + CAMERA.cy)
    assert ideal[v, u] == pytest.approx(p_CB[2] - BALL[1], abs=0.01)  # the sphere's front, at its pixel
    measured = evaluate(ports.camera.GetOutputPort("depth_image"), ports.camera, simulator).data[:, :, 0]
    assert measured.shape == CAMERA.shape and np.isfinite(measured).mean() > 0.9  # the room fills the view


def test_extractor_finds_the_sphere_within_a_cube_with_the_arm_removed(station_after_two_ticks):
    simulator, ports = station_after_two_ticks
    obstacle = evaluate(ports.obstacle_W, ports.obstacle_extractor, simulator)
    assert obstacle[OBSTACLE_VALID] == 1.0 and obstacle[OBSTACLE_FRAME_TIME] == pytest.approx(T_C)
    assert np.linalg.norm(obstacle[:3] - BALL[0]) < BALL[1] + CubeWorldParams().cube_size_m
    distance = evaluate(ports.obstacle_distance, ports.obstacle_extractor, simulator)[0]
    assert distance == pytest.approx(np.linalg.norm(obstacle[:3] - ELBOW))
    capsules = capsules_in_world(PA10, Q)
    points = evaluate(ports.camera.GetOutputPort("points_C"), ports.camera, simulator)
    jump_edge_keep = evaluate(ports.jump_edge_filter.GetOutputPort("keep_mask"), ports.jump_edge_filter, simulator)
    cubes = build_cube_world(points, jump_edge_keep)  # what the module would count without the self filter
    free = evaluate(ports.cube_world_builder.GetOutputPort("cubes"), ports.cube_world_builder, simulator)
    on_arm = [capsule_clearance(transform_points(X_WC, c.centroids), *capsules) < 0.03 for c in (cubes, free)]
    assert on_arm[0].sum() >= 10 and on_arm[1].sum() == 0  # the arm was seen, and removed
    assert 0 < evaluate(ports.camera_cycle_s, ports.obstacle_extractor, simulator)[0] < 0.5


def processing_diagram(ideal_frame):
    """Sr4000Emulator -> JumpEdgeFilter -> SelfFilter -> CubeWorldBuilder -> ObstacleExtractor
    on a fixed ideal frame, in a Simulator."""
    builder = DiagramBuilder()
    emulator = builder.AddSystem(Sr4000Emulator(frame_period_s=T_C))
    jump_edge = builder.AddSystem(JumpEdgeFilter())
    cube_world = builder.AddSystem(CubeWorldBuilder())
    self_filter = builder.AddSystem(SelfFilter(X_WC))
    extractor = builder.AddSystem(ObstacleExtractor(X_WC, period_s=T_C))
    q = builder.AddSystem(ConstantVectorSource(Q))
    for source, destination, name in [
        (emulator, jump_edge, "points_C"), (emulator, jump_edge, "amplitude_image"),
        (emulator, self_filter, "points_C"), (jump_edge, self_filter, "keep_mask"),
        (emulator, cube_world, "points_C"), (self_filter, cube_world, "keep_mask"),
    ]:
        builder.Connect(source.GetOutputPort(name), destination.GetInputPort(name))
    builder.Connect(cube_world.GetOutputPort("cubes"), extractor.GetInputPort("free_cubes"))
    for system in (self_filter, extractor):
        builder.Connect(q.get_output_port(), system.GetInputPort("q"))
    builder.ExportInput(emulator.GetInputPort("depth_image_ideal"), "depth_image_ideal")
    builder.ExportOutput(extractor.GetOutputPort("obstacle_W"), "obstacle_W")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    diagram.GetInputPort("depth_image_ideal").FixValue(simulator.get_mutable_context(), image(ideal_frame))
    return simulator, diagram


BAD_FRAMES = {
    "all_nan": np.full(CAMERA.shape, np.nan, np.float32),
    "all_zero": np.zeros(CAMERA.shape, np.float32),
    "all_too_far": np.full(CAMERA.shape, np.inf, np.float32),
    "saturated_at_max_range": np.full(CAMERA.shape, 10.0, np.float32),
    "beyond_the_unambiguous_range": np.full(CAMERA.shape, 14.0, np.float32),
}


@pytest.mark.parametrize("name", BAD_FRAMES)
def test_bad_frames_give_no_obstacle_inside_a_simulation(name):
    simulator, diagram = processing_diagram(BAD_FRAMES[name])
    simulator.AdvanceTo(0.05)
    obstacle = diagram.GetOutputPort("obstacle_W").Eval(simulator.get_context())
    assert obstacle[OBSTACLE_VALID] == 0.0 and obstacle[OBSTACLE_FRAME_TIME] == pytest.approx(2 * T_C)


def test_a_good_frame_through_the_same_diagram_gives_the_sphere():
    simulator, diagram = processing_diagram(ideal_depth())
    simulator.AdvanceTo(0.03)
    obstacle = diagram.GetOutputPort("obstacle_W").Eval(simulator.get_context())
    assert obstacle[OBSTACLE_VALID] == 1.0
    assert np.linalg.norm(obstacle[:3] - BALL[0]) < BALL[1] + CubeWorldParams().cube_size_m


def test_a_frame_of_the_wrong_shape_stops_the_simulation_with_a_clear_error():
    simulator, _ = processing_diagram(np.ones((80, 100), np.float32))
    with pytest.raises(ValueError, match=r"shape \(height, width\) = \(144, 176\)"):
        simulator.AdvanceTo(0.01)


def test_an_empty_scene_gives_no_obstacle():
    builder = DiagramBuilder()
    scene_graph = builder.AddSystem(SceneGraph())
    add_renderer(scene_graph)
    q = builder.AddSystem(ConstantVectorSource(Q))
    ports = add_camera_module(builder, scene_graph, X_WC, period_s=T_C, q_source=q.get_output_port())
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(0.05)
    context = ports.obstacle_extractor.GetMyContextFromRoot(simulator.get_context())
    assert ports.obstacle_W.Eval(context)[OBSTACLE_VALID] == 0.0
    ideal = ports.camera.GetOutputPort("depth_image_ideal").Eval(ports.camera.GetMyContextFromRoot(simulator.get_context()))
    assert np.isinf(ideal.data).all()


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
    """(frames rendered, robot-rate log of obstacle_W) over DURATION_S, counting the error
    model's calls: the emulator is the one reader of the render."""
    renders = []

    def counted(*args, **kwargs):
        renders.append(1)
        return apply_sr4000_errors(*args, **kwargs)

    monkeypatch.setattr(camera_module, "apply_sr4000_errors", counted)
    simulator, _, log = build_station(PASSING_BALL, latency_s=latency_s)
    simulator.AdvanceTo(DURATION_S)
    samples = log.FindLog(simulator.get_context())
    return len(renders), samples.sample_times(), samples.data().T


def test_renders_once_per_camera_tick_and_latency_delays_by_exactly_l(monkeypatch):
    latency_s = 3 * T_C
    renders, times, without = run_with_latency(0.0, monkeypatch)
    renders_late, times_late, late = run_with_latency(latency_s, monkeypatch)
    ticks = np.arange(0.0, DURATION_S - 1e-9, T_C)  # the ticks in [0, 0.2): 0.2's update would come next
    assert len(times) >= 200  # the reader ran every millisecond
    assert renders == renders_late == len(ticks) == 10

    for t, obstacle in zip(times, without):  # the frame of t_k is seen just after t_k
        seen = ticks[ticks < t - 1e-9]
        expected_time = seen[-1] if len(seen) else np.nan
        np.testing.assert_equal(obstacle[OBSTACLE_FRAME_TIME], expected_time)
    found = without[np.isfinite(without[:, OBSTACLE_FRAME_TIME])]
    assert (found[:, OBSTACLE_VALID] == 1.0).all()
    assert np.ptp(found[:, 1]) > 0.05  # the obstacle moved from frame to frame

    by_millisecond = {round(t * 1000): obstacle for t, obstacle in zip(times, without)}
    compared = 0
    for t, obstacle in zip(times_late, late):
        if t <= latency_s + 1e-9:
            assert obstacle[OBSTACLE_VALID] == 0.0 and np.isnan(obstacle[OBSTACLE_FRAME_TIME])
        else:
            np.testing.assert_array_equal(obstacle, by_millisecond[round((t - latency_s) * 1000)])
            compared += 1
    assert compared >= 130
