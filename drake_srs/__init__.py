"""drake_srs: online collision avoidance for a 7-DOF S-R-S arm watched by a ToF camera."""

__version__ = "0.1.0"
