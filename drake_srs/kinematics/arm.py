"""S-R-S arm parameters, and the PA-10 read from its model file (the one source of truth)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drake_srs.models import PA10_URDF

JOINT_AXES = "zyzyzyz"
"""Joint axes in the zero pose (the arm straight up): S1 S2 S3 E1 E2 W1 W2."""

LINK_NAMES = ("base", "S1", "S2", "S3", "E1", "E2", "W1", "W2")
"""Index k of a link: 0 is the base, k = 1..7 the link moved by joint k."""


@dataclass(frozen=True)
class Capsule:
    """A link's collision capsule: the segment p_a-p_b in the frame of link `link`, swept by
    `radius` (a sphere when p_a == p_b)."""

    link: int
    p_a: tuple[float, float, float]
    p_b: tuple[float, float, float]
    radius: float


@dataclass(frozen=True)
class SrsArm:
    """A 7-DOF spherical-revolute-spherical arm.

    Lengths in metres: base to shoulder centre (d_bs), shoulder to elbow (d_se), elbow to wrist
    centre (d_ew), wrist centre to tool flange (d_wf). Joint limits in rad and rad/s and N·m,
    base to tip. Link frames (see LINK_NAMES) sit at the shoulder (links 1-3), the elbow (4-5)
    and the wrist centre (6-7), aligned with the base in the zero pose.
    """

    d_bs: float
    d_se: float
    d_ew: float
    d_wf: float
    q_lower: tuple[float, ...]
    q_upper: tuple[float, ...]
    v_max: tuple[float, ...] = (np.inf,) * 7
    effort_max: tuple[float, ...] = (np.inf,) * 7
    capsules: tuple[Capsule, ...] = ()
    joint_names: tuple[str, ...] = ("S1", "S2", "S3", "E1", "E2", "W1", "W2")
    lower: np.ndarray = field(init=False, repr=False, compare=False)
    upper: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        for name in ("d_bs", "d_se", "d_ew", "d_wf"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"SrsArm.{name} must be a finite length >= 0, got {value}")
        if self.d_se <= 0 or self.d_ew <= 0:
            raise ValueError("SrsArm.d_se and SrsArm.d_ew must be > 0")
        for name in ("q_lower", "q_upper", "v_max", "effort_max", "joint_names"):
            if len(getattr(self, name)) != 7:
                raise ValueError(f"SrsArm.{name} must have 7 entries, one per joint")
        lower = np.array(self.q_lower, dtype=float)
        upper = np.array(self.q_upper, dtype=float)
        if not np.all(lower < upper):
            raise ValueError(f"SrsArm joint limits need q_lower < q_upper, got {lower} and {upper}")
        lower.flags.writeable = False
        upper.flags.writeable = False
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        object.__setattr__(self, "_hash", hash(dataclasses.astuple(self)[:10]))

    def __hash__(self) -> int:
        """Computed once: the IK caches per arm, and hashing every field each call costs."""
        return self._hash

    @property
    def link_radii(self) -> tuple[float, ...]:
        """The largest collision radius of each of the 8 links (0 where a link has none)."""
        radii = [0.0] * len(LINK_NAMES)
        for capsule in self.capsules:
            radii[capsule.link] = max(radii[capsule.link], capsule.radius)
        return tuple(radii)

    @property
    def arm_link_radius(self) -> float:
        """The paper's d_r: the radius of the upper arm and forearm (links S3 and E2)."""
        radii = self.link_radii
        return max(radii[3], radii[5])

    @property
    def reach(self) -> float:
        """The largest shoulder-to-wrist distance, d_se + d_ew."""
        return self.d_se + self.d_ew

    @classmethod
    def from_urdf(cls, path: str | Path) -> "SrsArm":
        """Reads an S-R-S arm from a URDF laid out as models/pa10/pa10.urdf: seven revolute joints
        in a chain with axes z y z y z y z, joint frames aligned with the base, the shoulder,
        elbow and wrist joints each sharing an origin, and a fixed joint to the flange."""
        path = Path(path)
        root = ET.parse(path).getroot()
        joints = root.findall("joint")
        revolute = [j for j in joints if j.get("type") in ("revolute", "continuous")]
        fixed = [j for j in joints if j.get("type") == "fixed"]
        if len(revolute) != 7 or len(fixed) != 1:
            raise ValueError(f"{path}: expected 7 revolute joints and 1 fixed flange joint")
        chain = revolute + fixed
        offsets, lower, upper, v_max, effort = [], [], [], [], []
        for k, joint in enumerate(chain):
            name = joint.get("name")
            if k > 0 and joint.find("parent").get("link") != chain[k - 1].find("child").get("link"):
                raise ValueError(f"{path}: joint {name} does not follow {chain[k - 1].get('name')}")
            origin = joint.find("origin")
            xyz = _floats(origin.get("xyz", "0 0 0")) if origin is not None else [0.0] * 3
            rpy = _floats(origin.get("rpy", "0 0 0")) if origin is not None else [0.0] * 3
            if any(abs(v) > 1e-12 for v in (*xyz[:2], *rpy)):
                raise ValueError(f"{path}: joint {name} must be offset along z only, no rotation")
            offsets.append(xyz[2])
            if k == 7:
                break
            axis = _floats(joint.find("axis").get("xyz"))
            expected = np.eye(3)["xyz".index(JOINT_AXES[k])]
            if not np.allclose(axis, expected):
                raise ValueError(f"{path}: joint {name} axis {axis} should be {expected}")
            limit = joint.find("limit")
            lower.append(float(limit.get("lower")))
            upper.append(float(limit.get("upper")))
            v_max.append(float(limit.get("velocity", "inf")))
            effort.append(float(limit.get("effort", "inf")))
        for k, centre in ((1, "shoulder"), (2, "shoulder"), (4, "elbow"), (6, "wrist")):
            if offsets[k] != 0.0:
                raise ValueError(f"{path}: joint {chain[k].get('name')} must sit at the {centre} centre")
        links = [chain[0].find("parent").get("link")] + [j.find("child").get("link") for j in revolute]
        return cls(
            d_bs=offsets[0],
            d_se=offsets[3],
            d_ew=offsets[5],
            d_wf=offsets[7],
            q_lower=tuple(lower),
            q_upper=tuple(upper),
            v_max=tuple(v_max),
            effort_max=tuple(effort),
            capsules=tuple(_capsules(root, links, path)),
            joint_names=tuple(j.get("name") for j in revolute),
        )


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split()]


def _capsules(root: ET.Element, links: list[str], path: Path):
    by_name = {link.get("name"): link for link in root.findall("link")}
    for k, name in enumerate(links):
        for collision in by_name[name].findall("collision"):
            origin = collision.find("origin")
            xyz = np.array(_floats(origin.get("xyz", "0 0 0"))) if origin is not None else np.zeros(3)
            rpy = _floats(origin.get("rpy", "0 0 0")) if origin is not None else [0.0] * 3
            geometry = collision.find("geometry")[0]
            radius = float(geometry.get("radius"))
            if geometry.tag == "sphere":
                half = 0.0
            elif geometry.tag == "capsule":
                half = float(geometry.get("length")) / 2
            else:
                raise ValueError(f"{path}: link {name} collision must be a capsule or sphere, not {geometry.tag}")
            if any(abs(v) > 1e-12 for v in rpy):
                raise ValueError(f"{path}: link {name} capsule must be along the link's z axis")
            offset = np.array([0.0, 0.0, half])
            yield Capsule(k, tuple((xyz - offset).tolist()), tuple((xyz + offset).tolist()), radius)


PA10 = SrsArm.from_urdf(PA10_URDF)
"""The Mitsubishi PA10-7C, read from models/pa10/pa10.urdf."""
