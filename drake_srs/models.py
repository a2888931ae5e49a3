"""Where the model files live, for both pure-numpy code (file paths) and Drake (package:// URIs).

This module must not import pydrake: drake_srs.kinematics reads the PA-10 from the URDF.
"""

from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
PACKAGE_XML = MODELS_DIR / "package.xml"
PA10_URDF = MODELS_DIR / "pa10" / "pa10.urdf"
PA10_URL = "package://drake_srs/pa10/pa10.urdf"
ROOM_SDF = MODELS_DIR / "scene" / "room.sdf"
