"""OpenSim 4 data files of a motion: markers (.trc), coordinates (.mot) and ground reactions
(.mot with an ExternalLoads .xml), for the model of :func:`motiondb.formats.osim.to_osim`.

Pure functions, arrays in and text out. Positions and forces are in MotionDB's lab frame as
the tables store them (MMM's: z up, floor z = 0, x and y the capture's horizontal axes); no
axis is swapped, since the exported model has gravity along −z. Times are seconds since the
start of the capture (the tables' ``time_s``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence

import numpy as np

from motiondb.body.model import ROOT_JOINTS

LAB_FRAME = "MotionDB lab frame: z up, floor z = 0, origin and x, y axes the capture's"
"""The axes of every exported file, as the .trc header states them."""
_TRANSLATIONS = frozenset(ROOT_JOINTS[:3])


def _number(value: float) -> str:
    return f"{value:.10g}"


def to_trc(time_s: np.ndarray, marker_names: Sequence[str], positions_m: np.ndarray,
           rate_hz: float, name: str = "markers.trc") -> str:
    """OpenSim .trc text of marker trajectories ``positions_m`` (n, len(marker_names), 3; m,
    lab frame; NaN where a marker is missing) at times ``time_s`` (n,; s).

    Coordinates are written in millimetres (``Units mm``), missing markers as three empty
    fields, and every data row ends with a tab as OpenSim writes them (its reader drops a row's
    trailing empty field, which would lose a missing last marker). The first line names the
    lab frame's axes after the file name (:data:`LAB_FRAME`); Frame# counts from 1.
    """
    n, m = len(time_s), len(marker_names)
    if np.shape(positions_m) != (n, m, 3):
        raise ValueError(f"positions_m: expected shape {(n, m, 3)}, found {np.shape(positions_m)}")
    rate = _number(rate_hz)
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{name}\t{LAB_FRAME}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
        "OrigDataStartFrame\tOrigNumFrames",
        f"{rate}\t{rate}\t{n}\t{m}\tmm\t{rate}\t1\t{n}",
        "Frame#\tTime\t" + "\t\t\t".join(marker_names),
        "\t\t" + "\t".join(f"{axis}{i + 1}" for i in range(m) for axis in "XYZ"),
        "",
    ]
    millimetres = np.asarray(positions_m, dtype=float) * 1e3
    for k in range(n):
        fields = [str(k + 1), _number(time_s[k])]
        for point in millimetres[k]:
            fields += [f"{v:.6f}" for v in point] if np.isfinite(point).all() else ["", "", ""]
        lines.append("\t".join(fields) + "\t")
    return "\n".join(lines) + "\n"


def to_mot(time_s: np.ndarray, columns: Mapping[str, np.ndarray], in_degrees: bool,
           name: str = "coordinates") -> str:
    """OpenSim Storage text (version 1, a ``time`` column in s, then ``columns`` in their
    order); ``in_degrees`` is the header's ``inDegrees`` (OpenSim then reads rotational
    coordinates in degrees, translations in m). Values must be finite: OpenSim's Storage does
    not read NaN, so leave out rows instead (its tools interpolate in time)."""
    values = np.column_stack([np.asarray(time_s, dtype=float),
                              *(np.asarray(c, dtype=float) for c in columns.values())])
    if not np.isfinite(values).all():
        raise ValueError(f"{name}: OpenSim's Storage cannot read NaN; leave out those rows")
    lines = [name, "version=1", f"nRows={len(values)}", f"nColumns={values.shape[1]}",
             f"inDegrees={'yes' if in_degrees else 'no'}", "endheader",
             "\t".join(["time", *columns])]
    lines += ["\t".join(_number(v) for v in row) for row in values]
    return "\n".join(lines) + "\n"


def coordinate_columns(coordinate_names: Sequence[str], q: np.ndarray) -> dict[str, np.ndarray]:
    """The columns of a coordinates .mot (``inDegrees=yes``) from configurations ``q`` (n,
    len(coordinate_names); m and rad, :mod:`motiondb.body.kinematics` order): the coordinates
    of :func:`~motiondb.formats.osim.to_osim`'s model by name, root translations in m, the
    root's rotations and the joint angles in degrees."""
    return {name: q[:, i] if name in _TRANSLATIONS else np.degrees(q[:, i])
            for i, name in enumerate(coordinate_names)}


def grf_mot(time_s: np.ndarray, loads: Mapping[str, Sequence[np.ndarray]],
            name: str = "ground_reactions") -> str:
    """The data file of an ExternalLoads (:func:`external_loads_xml`): for each load (name →
    force (n, 3; N), point of application (n, 3; m) and torque about that point (n, 3; N·m),
    lab frame; e.g. a force plate's centre of pressure and free moment) the columns
    ``<name>_vx, _vy, _vz`` (force), ``<name>_px, _py, _pz`` (point) and ``<name>_tx, _ty,
    _tz`` (torque); frames without load must carry zeros (OpenSim reads no NaN)."""
    columns: dict[str, np.ndarray] = {}
    for load, triple in loads.items():
        for prefix, value in zip("vpt", triple, strict=True):
            columns.update({f"{load}_{prefix}{a}": value[:, i] for i, a in enumerate("xyz")})
    return to_mot(time_s, columns, in_degrees=False, name=name)


def external_loads_xml(bodies: Mapping[str, str], data_file: str,
                       name: str = "ground_reactions") -> str:
    """OpenSim ExternalLoads text: one ExternalForce per load of :func:`grf_mot` (name → the
    body, a segment of the exported model, it is applied to), force and point expressed in
    ground, with the identifiers of :func:`grf_mot`'s columns; ``data_file``: the .mot's
    path (OpenSim reads a relative one from the ExternalLoads file's folder)."""
    document = ET.Element("OpenSimDocument", Version="40000")
    loads = ET.SubElement(document, "ExternalLoads", name=name)
    objects = ET.SubElement(loads, "objects")
    for load, body in bodies.items():
        force = ET.SubElement(objects, "ExternalForce", name=load)
        for tag, text in (("applied_to_body", body), ("force_expressed_in_body", "ground"),
                          ("point_expressed_in_body", "ground"),
                          ("force_identifier", f"{load}_v"), ("point_identifier", f"{load}_p"),
                          ("torque_identifier", f"{load}_t"), ("data_source_name", name)):
            ET.SubElement(force, tag).text = text
    ET.SubElement(loads, "groups")
    ET.SubElement(loads, "datafile").text = data_file
    ET.indent(document)
    return '<?xml version="1.0" encoding="UTF-8" ?>\n' + ET.tostring(document, "unicode") + "\n"
