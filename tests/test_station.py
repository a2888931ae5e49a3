"""The station's scene: the PA-10 standing in the room, as the simulation will load it."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.geometry import Box, Role
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_srs.kinematics import PA10
from drake_srs.station import BASE_FRAME, add_pa10, add_room

ROOM_PARTS = ("floor", "wall_front", "wall_back", "wall_left", "wall_right",
              "table_top", "table_leg_1", "table_leg_2", "table_leg_3", "table_leg_4")


class Station:
    """The arm and the room in one discrete plant with a SceneGraph, built into a diagram."""

    def __init__(self):
        builder = DiagramBuilder()
        self.plant, self.scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.001)
        self.room = add_room(self.plant)
        self.arm = add_pa10(self.plant)
        self.plant.Finalize()
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self.inspector = self.scene_graph.model_inspector()

    def geometries(self, model, role):
        """GeometryId -> name (without the model scope) of a model's geometries with a role."""
        return {
            geometry_id: self.inspector.GetName(geometry_id).split("::")[-1]
            for body_index in self.plant.GetBodyIndices(model)
            for geometry_id in self.inspector.GetGeometries(self.plant.GetBodyFrameIdOrThrow(body_index), role)
        }

    def arm_room_distances(self, q, room_part_names=ROOM_PARTS):
        """Signed distances at arm configuration q between every arm link and the named room parts
        whose collisions are not filtered."""
        self.plant.SetPositions(self.plant_context, self.arm, q)
        query_object = self.plant.get_geometry_query_input_port().Eval(self.plant_context)
        arm = self.geometries(self.arm, Role.kProximity)
        room = {g for g, name in self.geometries(self.room, Role.kProximity).items() if name in room_part_names}
        return [
            pair.distance
            for pair in query_object.ComputeSignedDistancePairwiseClosestPoints(max_distance=np.inf)
            if (pair.id_A in arm and pair.id_B in room) or (pair.id_B in arm and pair.id_A in room)
        ]


STATION = Station()
"""One station for the module, built once; every test sets the arm positions it needs."""


@pytest.mark.parametrize("role", [Role.kProximity, Role.kIllustration, Role.kPerception])
def test_room_has_every_part_in_every_role(role):
    assert sorted(STATION.geometries(STATION.room, role).values()) == sorted(ROOM_PARTS)


def test_room_renders_with_plain_colours():
    for geometry_id in STATION.geometries(STATION.room, Role.kPerception):
        diffuse = STATION.inspector.GetPerceptionProperties(geometry_id).GetProperty("phong", "diffuse")
        assert diffuse.a() == 1.0


def test_floor_top_is_the_base_plane():
    (floor,) = [g for g, name in STATION.geometries(STATION.room, Role.kProximity).items() if name == "floor"]
    box = STATION.inspector.GetShape(floor)
    assert isinstance(box, Box)
    X_WG = STATION.plant.EvalBodyPoseInWorld(
        STATION.plant_context, STATION.plant.GetBodyFromFrameId(STATION.inspector.GetFrameId(floor))
    ) @ STATION.inspector.GetPoseInFrame(floor)
    assert X_WG.translation()[2] + box.height() / 2 == pytest.approx(0.0, abs=1e-12)
    X_WB = STATION.plant.GetFrameByName(BASE_FRAME, STATION.arm).CalcPoseInWorld(STATION.plant_context)
    np.testing.assert_array_equal(X_WB.GetAsMatrix4(), np.eye(4))


def test_base_on_the_floor_is_collision_filtered():
    (floor,) = [g for g, name in STATION.geometries(STATION.room, Role.kProximity).items() if name == "floor"]
    base = STATION.plant.GetBodyByName(BASE_FRAME, STATION.arm)
    for base_geometry in STATION.plant.GetCollisionGeometriesForBody(base):
        assert STATION.inspector.CollisionFiltered(base_geometry, floor)


def test_arm_up_does_not_touch_the_room():
    distances = STATION.arm_room_distances(np.zeros(7))
    assert len(distances) == 7 * len(ROOM_PARTS)  # every arm link but the base, against every part
    assert min(distances) > 0.05


@settings(max_examples=50, deadline=None)
@given(q=st.tuples(*(st.floats(lo, hi) for lo, hi in zip(PA10.q_lower, PA10.q_upper))).map(np.array))
def test_walls_and_table_are_out_of_reach(q):
    assert min(STATION.arm_room_distances(q, [p for p in ROOM_PARTS if p != "floor"])) > 0.1


def test_scene_takes_discrete_steps():
    """Contact between the arm and the room is well posed for the discrete (SAP) plant."""
    simulator = Simulator(STATION.diagram, STATION.diagram.CreateDefaultContext())
    simulator.AdvanceTo(0.01)
    plant_context = STATION.plant.GetMyContextFromRoot(simulator.get_context())
    assert np.all(np.isfinite(STATION.plant.GetPositions(plant_context, STATION.arm)))
