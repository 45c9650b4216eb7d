"""URDF export of a (scaled) body model and of rigid objects.

The root becomes three prismatic joints (x, y, z) and three revolute joints (yaw about z, pitch
about y, roll about x) from a massless ``world`` link, so that pinocchio's URDF parser yields the
same 104 coordinates in the same order as :func:`motiondb.body.kinematics.build`. Multi-DoF joints
are chains of revolute joints through massless links named ``<segment>__<joint>``; each segment is
the link after its last joint, and each marker a massless link on a fixed joint.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from motiondb.body.model import ROOT_JOINTS, BodyModel, MarkerSet

_ROOT_AXES = ((1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, 1), (0, 1, 0), (1, 0, 0))
_ROOT_LIMITS = (100.0, 100.0, 100.0, 2 * np.pi, 2 * np.pi, 2 * np.pi)


def _num(values: object) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def _link(
    robot: ET.Element,
    name: str,
    mass: float = 0.0,
    com: object = (0, 0, 0),
    inertia: tuple[float, float, float] = (0, 0, 0),
) -> None:
    link = ET.SubElement(robot, "link", name=name)
    if mass > 0:
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz=_num(com), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=repr(float(mass)))
        ET.SubElement(
            inertial,
            "inertia",
            ixx=repr(inertia[0]),
            ixy="0",
            ixz="0",
            iyy=repr(inertia[1]),
            iyz="0",
            izz=repr(inertia[2]),
        )


def _joint(
    robot: ET.Element,
    name: str,
    kind: str,
    parent: str,
    child: str,
    xyz: object = (0, 0, 0),
    rotation: np.ndarray | None = None,
    axis: object = None,
    limits: tuple[float, float] | None = None,
) -> None:
    joint = ET.SubElement(robot, "joint", name=name, type=kind)
    rpy = (0.0, 0.0, 0.0) if rotation is None else pin.rpy.matrixToRpy(rotation)
    ET.SubElement(joint, "origin", xyz=_num(xyz), rpy=_num(rpy))
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    if axis is not None:
        ET.SubElement(joint, "axis", xyz=_num(axis))
    if limits is not None:
        ET.SubElement(
            joint,
            "limit",
            lower=repr(limits[0]),
            upper=repr(limits[1]),
            effort="1000",
            velocity="100",
        )


def to_urdf(body: BodyModel, markers: MarkerSet | None = None) -> str:
    """URDF text of ``body`` (metres, kilograms) with the markers of ``markers`` as links."""
    robot = ET.Element("robot", name=body.name)
    _link(robot, "world")
    parent = "world"
    for name, axis, bound in zip(ROOT_JOINTS, _ROOT_AXES, _ROOT_LIMITS, strict=True):
        child = "pelvis" if name == ROOT_JOINTS[-1] else f"{name}_link"
        if child != "pelvis":
            _link(robot, child)
        kind = "prismatic" if name in ROOT_JOINTS[:3] else "revolute"
        _joint(robot, name, kind, parent, child, axis=axis, limits=(-bound, bound))
        parent = child

    for segment in body.segments:
        inertia = segment.principal_inertia()
        if segment.parent is None:
            _link(robot, segment.name, segment.mass, segment.com, inertia)
            continue
        parent = segment.parent
        xyz, rotation = segment.origin, np.array(segment.rotation)
        for i, joint in enumerate(segment.joints):
            last = i == len(segment.joints) - 1
            child = segment.name if last else f"{segment.name}__{joint.name}"
            if last:
                _link(robot, child, segment.mass, segment.com, inertia)
            else:
                _link(robot, child)
            _joint(
                robot,
                joint.name,
                "revolute",
                parent,
                child,
                xyz,
                rotation,
                joint.axis,
                (joint.lower, joint.upper),
            )
            parent, xyz, rotation = child, (0, 0, 0), None

    for marker in markers.markers if markers else ():
        _link(robot, f"marker_{marker.name}")
        _joint(
            robot,
            f"marker_{marker.name}_joint",
            "fixed",
            marker.segment,
            f"marker_{marker.name}",
            body.marker_offset(marker),
        )
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def object_urdf(
    object_id: str,
    mesh: str,
    markers: Sequence[tuple[str, tuple[float, float, float]]],
    mass_kg: float | None = None,
) -> str:
    """URDF text of a rigid object: one link ``object_id`` whose visual and collision geometry
    is ``mesh`` (a path relative to the URDF file), with its mass when known, and each marker
    (name, position in the object frame, m) a massless link on a fixed joint."""
    robot = ET.Element("robot", name=object_id)
    _link(robot, object_id, mass_kg or 0.0)
    link = robot.find("link")
    for element in ("visual", "collision"):
        geometry = ET.SubElement(ET.SubElement(link, element), "geometry")
        ET.SubElement(geometry, "mesh", filename=mesh)
    for name, position in markers:
        _link(robot, f"marker_{name}")
        _joint(robot, f"marker_{name}_joint", "fixed", object_id, f"marker_{name}", position)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"
