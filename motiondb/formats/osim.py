"""OpenSim (.osim, format 40000) export of a (scaled) body model with its markers.

One OpenSim body per segment and one CustomJoint per segment whose SpatialTransform holds the
segment's rotational DoF in MMM order (successive, body-fixed axes); the root is a CustomJoint
to ground with yaw, pitch, roll and x, y, z translations, so coordinates carry the names of
:data:`motiondb.body.model.ROOT_JOINTS` and of the MMM joints. Gravity is
:data:`motiondb.body.model.GRAVITY` along −z (MMM's frame, z up), as in MotionDB's dynamics.
OpenSim needs positive masses on bodies with mobilities: massless MMM segments (phalanges, eyes,
midfoot, toes) get a token mass of 1 µg, which leaves whole-body figures unchanged.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
from scipy.spatial.transform import Rotation

from motiondb.body.model import GRAVITY, ROOT_JOINTS, BodyModel, MarkerSet

_TOKEN_MASS_KG = 1e-9
_TOKEN_INERTIA = 1e-12
_BASIS = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def _num(values: object) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def _text(parent: ET.Element, tag: str, text: str, **attrs: str) -> ET.Element:
    element = ET.SubElement(parent, tag, **attrs)
    element.text = text
    return element


def _free_axes(used: list[tuple[float, ...]]) -> list[tuple[float, ...]]:
    """Complete the used rotation axes with basis axes to three independent ones."""
    axes = list(used)
    for candidate in _BASIS:
        if len(axes) == 3:
            break
        if np.linalg.matrix_rank(np.array([*axes, candidate])) == len(axes) + 1:
            axes.append(candidate)
    return axes


def _transform_axis(
    spatial: ET.Element, name: str, axis: tuple[float, ...], coordinate: str | None
) -> None:
    element = ET.SubElement(spatial, "TransformAxis", name=name)
    _text(element, "coordinates", coordinate or "")
    _text(element, "axis", _num(axis))
    if coordinate:
        function = ET.SubElement(element, "LinearFunction", name="function")
        _text(function, "coefficients", "1 0")
    else:
        function = ET.SubElement(element, "Constant", name="function")
        _text(function, "value", "0")


def _offset_frame(
    frames: ET.Element, name: str, parent: str, translation: object, rotation: np.ndarray
) -> None:
    frame = ET.SubElement(frames, "PhysicalOffsetFrame", name=name)
    _text(frame, "socket_parent", parent)
    _text(frame, "translation", _num(translation))
    _text(frame, "orientation", _num(Rotation.from_matrix(rotation).as_euler("XYZ")))


def _custom_joint(
    joints: ET.Element,
    name: str,
    parent: str,
    child: str,
    origin: object,
    rotation: np.ndarray,
    coordinates: list[tuple[str, tuple, float, float]],
    translations: list[str | None],
) -> None:
    joint = ET.SubElement(joints, "CustomJoint", name=name)
    _text(joint, "socket_parent_frame", f"{name}_parent")
    _text(joint, "socket_child_frame", f"{name}_child")
    coords = ET.SubElement(joint, "coordinates")
    for coordinate, _, lower, upper in coordinates:
        element = ET.SubElement(coords, "Coordinate", name=coordinate)
        _text(element, "default_value", "0")
        _text(element, "range", _num((lower, upper)))
        _text(element, "clamped", "true")
        _text(element, "locked", "false")
    frames = ET.SubElement(joint, "frames")
    _offset_frame(frames, f"{name}_parent", parent, origin, rotation)
    _offset_frame(frames, f"{name}_child", child, (0, 0, 0), np.eye(3))
    spatial = ET.SubElement(joint, "SpatialTransform")
    used = [tuple(axis) for _, axis, _, _ in coordinates if axis is not None]
    rotations = [c[0] for c in coordinates if c[1] is not None]
    for i, axis in enumerate(_free_axes(used)):
        _transform_axis(
            spatial, f"rotation{i + 1}", axis, rotations[i] if i < len(rotations) else None
        )
    for i, axis in enumerate(_BASIS):
        _transform_axis(spatial, f"translation{i + 1}", axis, translations[i])


def to_osim(body: BodyModel, markers: MarkerSet | None = None) -> str:
    """OpenSim model text of ``body`` (metres, kilograms) with the markers of ``markers``."""
    document = ET.Element("OpenSimDocument", Version="40000")
    model = ET.SubElement(document, "Model", name=body.name)
    _text(model, "gravity", _num((0.0, 0.0, -GRAVITY)))
    _text(model, "length_units", "meters")
    _text(model, "force_units", "N")
    ET.SubElement(model, "Ground", name="ground")
    bodies = ET.SubElement(ET.SubElement(model, "BodySet", name="bodyset"), "objects")
    joints = ET.SubElement(ET.SubElement(model, "JointSet", name="jointset"), "objects")

    for segment in body.segments:
        element = ET.SubElement(bodies, "Body", name=segment.name)
        massless = segment.mass <= 0
        inertia = (_TOKEN_INERTIA,) * 3 if massless else segment.principal_inertia()
        _text(element, "mass", repr(_TOKEN_MASS_KG if massless else segment.mass))
        _text(element, "mass_center", _num(segment.com))
        _text(element, "inertia", _num((*inertia, 0, 0, 0)))
        if segment.parent is None:
            bound = 2 * np.pi
            rotation_axes = ((0, 0, 1), (0, 1, 0), (1, 0, 0))
            coordinates = [
                (n, a, -bound, bound) for n, a in zip(ROOT_JOINTS[3:], rotation_axes, strict=True)
            ]
            coordinates += [(n, None, -100.0, 100.0) for n in ROOT_JOINTS[:3]]
            _custom_joint(
                joints,
                "root",
                "/ground",
                f"/bodyset/{segment.name}",
                (0, 0, 0),
                np.eye(3),
                coordinates,
                list(ROOT_JOINTS[:3]),
            )
            continue
        coordinates = [(j.name, j.axis, j.lower, j.upper) for j in segment.joints]
        _custom_joint(
            joints,
            segment.name,
            f"/bodyset/{segment.parent}",
            f"/bodyset/{segment.name}",
            segment.origin,
            np.array(segment.rotation),
            coordinates,
            [None, None, None],
        )

    marker_set = ET.SubElement(ET.SubElement(model, "MarkerSet", name="markerset"), "objects")
    for marker in markers.markers if markers else ():
        element = ET.SubElement(marker_set, "Marker", name=marker.name)
        _text(element, "socket_parent_frame", f"/bodyset/{marker.segment}")
        _text(element, "location", _num(body.marker_offset(marker)))
        _text(element, "fixed", "false")
    ET.indent(document)
    return '<?xml version="1.0" encoding="UTF-8" ?>\n' + ET.tostring(document, "unicode") + "\n"
