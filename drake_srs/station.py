"""The PA-10 plant and its scene, loaded from models/ by package:// URIs.

Like Drake's examples/hardware_sim and the `manipulation` course's station.py, this module only
adds models to a MultibodyPlant (and its SceneGraph); diagram.py builds the simulation around it.

The joint servos are not the plant's PD-controlled actuators but drake_srs.systems.servo: the
same implicit PD law, split so that the plant's step stays unconstrained (see that module).
"""

from __future__ import annotations

from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex

from drake_srs.models import PA10_URL, PACKAGE_XML

PACKAGE_NAME = "drake_srs"
ROOM_URL = "package://drake_srs/scene/room.sdf"

BASE_FRAME = "base_link"
FLANGE_FRAME = "flange"
ELBOW_FRAME = "E1_link"
"""Its origin is the elbow centre."""
WRIST_FRAME = "W1_link"
"""Its origin is the wrist centre."""
JOINT_NAMES = ("S1", "S2", "S3", "E1", "E2", "W1", "W2")
LINK_BODIES = ("base_link", "S1_link", "S2_link", "S3_link", "E1_link", "E2_link", "W1_link", "W2_link")
"""The PA-10's bodies in the order of drake_srs.kinematics.LINK_NAMES (base, then link k moved
by joint k)."""


def add_package_paths(parser: Parser) -> None:
    """Registers the drake_srs package (models/package.xml) so package://drake_srs/ URIs resolve.
    Calling it again on the same parser is harmless."""
    package_map = parser.package_map()
    if not package_map.Contains(PACKAGE_NAME):
        package_map.AddPackageXml(filename=str(PACKAGE_XML))


def add_pa10(plant: MultibodyPlant, parser: Parser | None = None) -> ModelInstanceIndex:
    """Adds the PA-10 with its base_link welded to the world at the origin (W is the robot base).

    After plant.Finalize() the arm has 7 positions and 7 actuators (the URDF transmissions, with
    the joints' effort limits), ready for PD gains (see the module docstring)."""
    if parser is None:
        parser = Parser(plant)
    add_package_paths(parser)
    (model,) = parser.AddModelsFromUrl(PA10_URL)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(BASE_FRAME, model))
    return model


def add_room(plant: MultibodyPlant, parser: Parser | None = None) -> ModelInstanceIndex:
    """Adds the static room (floor at z = 0, four walls 3 m away, a table 1.6 m in front of the
    base), with visual and proximity geometry; see models/scene/room.sdf."""
    if parser is None:
        parser = Parser(plant)
    add_package_paths(parser)
    (model,) = parser.AddModelsFromUrl(ROOM_URL)
    return model


def make_pa10_plant(time_step: float = 0.0) -> tuple[MultibodyPlant, ModelInstanceIndex]:
    """A finalized MultibodyPlant holding only the PA-10, without geometry: for kinematics and
    for Drake's numerical IK."""
    plant = MultibodyPlant(time_step)
    model = add_pa10(plant)
    plant.Finalize()
    return plant, model
