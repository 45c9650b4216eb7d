"""MMM model export: a (scaled or calibrated) body model with its markers as Simox robot XML, the
format of the MMM reference model that MMMTools distributes.

``<Robot Type RootNode>`` holds one ``<RobotNode>`` per rotational joint, named as MMM names its
joints (``BPx_joint``, as in MotionDB's MMM motion files), and one per segment, named after the
segment; ``<Child>`` elements link them. A segment's first node (its first joint's, or its own
when it has no joint) carries the segment's placement in its parent segment's frame
(``<Transform>``, a ``Matrix4x4`` in mm); a joint node holds a ``<Joint type='revolute'>`` with
its ``<axis>`` and ``<limits units='radian'>``. The segment's own node follows its last joint, so
its frame is the segment frame of :mod:`motiondb.body.model`: it holds the segment's ``<Physics>``
(mass in kg, centre of mass in mm, inertia about the centre of mass in kg·m², the units of the
MMMTools file) and each of its markers as a ``<Sensor type='position' name='MARKER_<label>'>``
with its position (mm). The root segment's node is the robot's root: the root pose is not part of
the model (a motion's ``RootPosition`` and ``RootRotation`` place it). Each joint set of the model
is a ``<RobotNodeSet>``. Lengths are the exact millimetres of the model's metres
(:func:`~motiondb.formats.mmm.format_mm`), other numbers the shortest decimal that reads back as
the same float64; output is deterministic.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

import numpy as np

from motiondb.body.model import BodyModel, Joint, Marker, MarkerSet, Segment
from motiondb.formats.mmm import JOINT_SUFFIX, format_mm, format_number

MARKER_PREFIX = "MARKER_"
"""The prefix of a marker's sensor name (``MARKER_C7``), as in the MMMTools model."""


def _node_names(segment: Segment) -> list[str]:
    """The robot nodes of a segment from its parent's frame on: one per joint, then its own."""
    return [f"{j.name}{JOINT_SUFFIX}" for j in segment.joints] + [segment.name]


def _transform(node: ET.Element, translation_m: Sequence[float], rotation: np.ndarray) -> None:
    matrix = ET.SubElement(ET.SubElement(node, "Transform"), "Matrix4x4", units="mm")
    for i in range(3):
        cells = {f"c{k + 1}": format_number(rotation[i, k]) for k in range(3)}
        ET.SubElement(matrix, f"row{i + 1}", **cells, c4=format_mm(translation_m[i]))
    ET.SubElement(matrix, "row4", c1="0", c2="0", c3="0", c4="1")


def _joint(node: ET.Element, joint: Joint) -> None:
    element = ET.SubElement(node, "Joint", type="revolute")
    x, y, z = (format_number(a) for a in joint.axis)
    ET.SubElement(element, "axis", x=x, y=y, z=z)
    ET.SubElement(element, "limits", lo=format_number(joint.lower), hi=format_number(joint.upper),
                  units="radian")


def _physics(node: ET.Element, segment: Segment) -> None:
    physics = ET.SubElement(node, "Physics")
    ET.SubElement(physics, "Mass", unit="kg", value=format_number(segment.mass))
    x, y, z = (format_mm(v) for v in segment.com)
    ET.SubElement(physics, "CoM", location="Custom", x=x, y=y, z=z)
    inertia = ET.SubElement(physics, "InertiaMatrix")
    for i, moment in enumerate(segment.principal_inertia()):
        cells = {f"c{k + 1}": format_number(moment if k == i else 0.0) for k in range(3)}
        ET.SubElement(inertia, f"row{i + 1}", **cells)


def to_simox(body: BodyModel, markers: MarkerSet | None = None) -> str:
    """Simox robot XML (MMM model) text of ``body`` with the markers of ``markers`` as sensors."""
    robot = ET.Element("Robot", Type=body.name, RootNode=_node_names(body.segments[0])[0])
    carried: dict[str, list[Marker]] = {}
    for marker in markers.markers if markers else ():
        carried.setdefault(marker.segment, []).append(marker)
    own: dict[str, ET.Element] = {}  # segment -> its own node, where its children attach
    for segment in body.segments:
        names = _node_names(segment)
        nodes = [ET.SubElement(robot, "RobotNode", name=name) for name in names]
        if segment.parent is not None:
            ET.SubElement(own[segment.parent], "Child", name=names[0])
        _transform(nodes[0], segment.origin, np.array(segment.rotation))
        for node, joint, child in zip(nodes, segment.joints, names[1:], strict=False):
            _joint(node, joint)
            ET.SubElement(node, "Child", name=child)
        own[segment.name] = nodes[-1]
        if segment.mass > 0:
            _physics(nodes[-1], segment)
        for marker in carried.get(segment.name, ()):
            sensor = ET.SubElement(nodes[-1], "Sensor", type="position",
                                   name=f"{MARKER_PREFIX}{marker.name}")
            _transform(sensor, body.marker_offset(marker), np.eye(3))
    root = robot.get("RootNode")
    for name, joints in body.joint_sets.items():
        node_set = ET.SubElement(robot, "RobotNodeSet", name=name, kinematicRoot=root)
        for joint in joints:
            ET.SubElement(node_set, "Node", name=f"{joint}{JOINT_SUFFIX}")
    ET.indent(robot)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(robot, "unicode") + "\n"
