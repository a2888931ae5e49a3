"""The PA-10 model file and the numpy kinematics describe the same arm.

drake_srs.kinematics.PA10 is parsed from models/pa10/pa10.urdf by hand; these tests load the same
file into Drake's MultibodyPlant and check that both agree on kinematics, limits, collision
geometry and masses.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.geometry import Capsule, SceneGraph, Sphere
from pydrake.multibody.parsing import PackageMap, Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_srs.kinematics import (
    LINK_NAMES,
    PA10,
    elbow_position,
    forward_kinematics,
    link_poses,
    wrist_position,
)
from drake_srs.models import MODELS_DIR, PA10_URDF, PA10_URL, PACKAGE_XML
from drake_srs.station import (
    ELBOW_FRAME,
    FLANGE_FRAME,
    JOINT_NAMES,
    LINK_BODIES,
    ROOM_URL,
    WRIST_FRAME,
    add_package_paths,
    add_pa10,
    make_pa10_plant,
)

TOLERANCE = 1e-9

LINK_MASSES_KG = {  # shared/reference/pa10.md, the MHI-supplied OpenHRP model
    "base_link": 3.04, "S1_link": 9.78, "S2_link": 8.41, "S3_link": 3.52,
    "E1_link": 4.31, "E2_link": 3.45, "W1_link": 1.46, "W2_link": 0.24,
}

PLANT, MODEL = make_pa10_plant()
CONTEXT = PLANT.CreateDefaultContext()

joint_positions = st.tuples(
    *(st.floats(lo, hi, allow_nan=False) for lo, hi in zip(PA10.q_lower, PA10.q_upper))
).map(np.array)


def drake_pose_in_world(frame_name: str, q: np.ndarray) -> np.ndarray:
    PLANT.SetPositions(CONTEXT, MODEL, q)
    frame = PLANT.GetFrameByName(frame_name, MODEL)
    return frame.CalcPoseInWorld(CONTEXT).GetAsMatrix4()


def assert_same_pose(X_numpy: np.ndarray, X_drake: np.ndarray, what: str) -> None:
    np.testing.assert_allclose(X_numpy[:3, :3], X_drake[:3, :3], atol=TOLERANCE, err_msg=f"{what} rotation")
    np.testing.assert_allclose(X_numpy[:3, 3], X_drake[:3, 3], atol=TOLERANCE, err_msg=f"{what} translation")


@pytest.fixture(scope="module")
def plant_with_geometry():
    plant = MultibodyPlant(time_step=0.0)
    scene_graph = SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    model = add_pa10(plant, Parser(plant, scene_graph))
    plant.Finalize()
    return plant, model, scene_graph.model_inspector()


@settings(max_examples=150, deadline=None)
@given(q=joint_positions)
def test_flange_pose_matches_drake(q):
    assert_same_pose(forward_kinematics(PA10, q), drake_pose_in_world(FLANGE_FRAME, q), "X_WE")


@settings(max_examples=150, deadline=None)
@given(q=joint_positions)
def test_elbow_and_wrist_centres_match_drake(q):
    np.testing.assert_allclose(elbow_position(PA10, q), drake_pose_in_world(ELBOW_FRAME, q)[:3, 3], atol=TOLERANCE)
    np.testing.assert_allclose(wrist_position(PA10, q), drake_pose_in_world(WRIST_FRAME, q)[:3, 3], atol=TOLERANCE)


@settings(max_examples=150, deadline=None)
@given(q=joint_positions)
def test_every_link_pose_matches_drake(q):
    X_numpy = link_poses(PA10, q)
    PLANT.SetPositions(CONTEXT, MODEL, q)
    for k, body_name in enumerate(LINK_BODIES):
        X_drake = PLANT.EvalBodyPoseInWorld(CONTEXT, PLANT.GetBodyByName(body_name, MODEL)).GetAsMatrix4()
        assert_same_pose(X_numpy[k], X_drake, body_name)
    assert_same_pose(X_numpy[8], drake_pose_in_world(FLANGE_FRAME, q), FLANGE_FRAME)


def test_link_bodies_follow_kinematics_link_order():
    assert len(LINK_BODIES) == len(LINK_NAMES)
    assert all(body == f"{link}_link" for body, link in zip(LINK_BODIES, LINK_NAMES))


def test_joint_names_and_order_agree():
    joints = [PLANT.get_joint(i) for i in PLANT.GetJointIndices(MODEL) if PLANT.get_joint(i).num_positions() > 0]
    assert tuple(j.name() for j in joints) == PA10.joint_names == JOINT_NAMES
    assert [j.position_start() for j in joints] == list(range(7))
    assert [j.velocity_start() for j in joints] == list(range(7))


def test_position_and_velocity_limits_agree():
    np.testing.assert_array_equal(PLANT.GetPositionLowerLimits(), PA10.lower)
    np.testing.assert_array_equal(PLANT.GetPositionUpperLimits(), PA10.upper)
    np.testing.assert_array_equal(PLANT.GetVelocityUpperLimits(), PA10.v_max)
    np.testing.assert_array_equal(PLANT.GetVelocityLowerLimits(), -np.array(PA10.v_max))


def test_actuators_carry_the_effort_limits():
    actuators = [PLANT.get_joint_actuator(i) for i in PLANT.GetJointActuatorIndices(MODEL)]
    effort_by_joint = {a.joint().name(): a.effort_limit() for a in actuators}
    assert effort_by_joint == dict(zip(PA10.joint_names, PA10.effort_max))
    assert tuple(PA10.effort_max) == (200, 200, 80, 80, 15, 15, 10)  # pa10.md, PA10_Training cfg_arm.h


def test_plant_has_seven_positions_and_actuators():
    assert PLANT.num_positions() == PLANT.num_velocities() == 7
    assert PLANT.num_actuators() == 7
    assert PLANT.num_actuated_dofs() == 7


def test_collision_geometry_matches_kinematics_capsules(plant_with_geometry):
    plant, model, inspector = plant_with_geometry
    for k, body_name in enumerate(LINK_BODIES):
        expected = [c for c in PA10.capsules if c.link == k]
        geometry_ids = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(body_name, model))
        assert len(geometry_ids) == len(expected), body_name
        for geometry_id, capsule in zip(geometry_ids, expected):
            shape = inspector.GetShape(geometry_id)
            X_BG = inspector.GetPoseInFrame(geometry_id)
            p_a, p_b = np.array(capsule.p_a), np.array(capsule.p_b)
            assert shape.radius() == pytest.approx(capsule.radius, abs=TOLERANCE), body_name
            if isinstance(shape, Sphere):
                np.testing.assert_allclose(p_a, p_b, atol=TOLERANCE, err_msg=body_name)
                np.testing.assert_allclose(X_BG.translation(), p_a, atol=TOLERANCE, err_msg=body_name)
            else:
                assert isinstance(shape, Capsule), f"{body_name}: {type(shape).__name__}"
                half = np.array([0.0, 0.0, shape.length() / 2])
                ends = np.array([X_BG.multiply(-half), X_BG.multiply(half)])
                if ends[0, 2] > ends[1, 2]:
                    ends = ends[::-1]
                np.testing.assert_allclose(ends, sorted([p_a, p_b], key=lambda p: p[2]), atol=TOLERANCE, err_msg=body_name)


def test_link_masses_are_the_reference_values():
    for body_name, mass in LINK_MASSES_KG.items():
        assert PLANT.GetBodyByName(body_name, MODEL).default_mass() == pytest.approx(mass, rel=1e-12)


def test_package_uris_resolve():
    package_map = PackageMap.MakeEmpty()
    package_map.AddPackageXml(str(PACKAGE_XML))
    assert package_map.ResolveUrl(PA10_URL) == str(PA10_URDF)
    assert package_map.GetPath("drake_srs") == str(MODELS_DIR)

    parser = Parser(MultibodyPlant(time_step=0.0))
    add_package_paths(parser)
    add_package_paths(parser)  # a second registration is harmless
    assert parser.package_map().ResolveUrl(PA10_URL) == str(PA10_URDF)
    assert parser.package_map().ResolveUrl(ROOM_URL) == str(MODELS_DIR / "scene" / "room.sdf")
