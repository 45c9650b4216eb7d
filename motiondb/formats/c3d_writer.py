"""C3D writer: markers, analog channels, type-2 force plates, events and subjects, in SI units.

The file is built and encoded by ezc3d (the standard C3D library, pinned in requirements.lock):
this module validates the inputs, turns them into C3D quantities and fills an ``ezc3d.c3d``
object — header, parameters, points with their residuals, analog samples — which ezc3d writes.
ezc3d puts no time stamp, host or path in the file, so identical inputs give byte-identical
files for one ezc3d version. It adds two groups of its own: ``EZC3D`` (its version and contact
address, so the bytes change with ezc3d upgrades) and ``ROTATION`` (none used). :func:`write_c3d`
writes atomically; :func:`c3d_bytes` returns the same bytes without touching the target folder.

File layout (ezc3d's): Intel processor, float storage (POINT:SCALE −1), header in block 1,
parameter section from block 2, data right after it; ezc3d starts its (empty) rotation section
on a new block, so the file is padded to whole 512-byte blocks.

* Markers are stored in ``units`` (POINT:UNITS, ``mm`` by default). A marker with any NaN
  coordinate is missing: its residual is set to −1, which ezc3d writes as (0, 0, 0, −1) and
  readers return as NaN (ezc3d left alone would store the NaNs with residual 0, a valid sample
  to readers that look at the residual only); present markers have residual 0. ezc3d continues
  more than 255 markers in ``LABELS2``/``DESCRIPTIONS2`` and so on.
* Analog samples are floats with SCALE 1, OFFSET 0 and GEN_SCALE 1, so a stored value is the
  physical value in its ANALOG:UNITS (ezc3d writes OFFSET itself, always zeros). ANALOG:RATE is
  an integer multiple of POINT:RATE. Force-plate channels come first (``Fx1 Fy1 Fz1 Mx1 My1
  Mz1``, ``Fx2`` …), then the caller's.
* Force plates are written as FORCE_PLATFORM type 2 (six channels Fx Fy Fz Mx My Mz), the way
  Vicon/AMTI files store them and ezc3d, BTK, OpenSim and :mod:`motiondb.formats.c3d` read them:

  - plate axes from the corners: x = c1 − c2, y = c1 − c4 (made orthogonal to x), z = x × y
    (see :func:`plate_axes`); real plates list the corners clockwise seen from above, which
    makes z point down into the plate. The centre of the working surface is the corners' mean.
  - Fx Fy Fz is the ground reaction force on the subject in plate axes, ``Rᵀ·f``. This is the
    de-facto convention of real files (walking2.c3d, Vicon Nexus: Fz < 0 under load on a z-down
    plate), and readers rotate the channels back to the lab: they return the GRF itself, +z up
    for a standing subject. (The force *on the plate* is −GRF; it is not what the channels hold.)
  - ORIGIN is the vector from the sensor origin to the centre of the working surface, in plate
    axes, in POINT units. Readers negate it when its z is positive (both signs occur in real
    files); the writer applies the same rule, so either sign round-trips.
  - Mx My Mz is the moment of that wrench about the sensor origin, in N·(POINT unit):
    ``M_o = M_c − F × ORIGIN`` with ``M_c = p × F + τ·n`` about the surface centre, ``p`` the
    centre of pressure on the surface and ``τ`` the free moment about the upward plate normal.
    A reader then finds CoP = centre + R·(−My_c/Fz, Mx_c/Fz, 0) and Tz = τ.
* EVENT holds USED, LABELS, CONTEXTS (``Left``/``Right``/``General``), DESCRIPTIONS, SUBJECTS,
  TIMES (2 × n: minutes 0, seconds since the start of the capture — the time base in which frame
  ``first_frame`` is at ``(first_frame − 1) / rate_hz``), ICON_IDS and GENERIC_FLAGS, as Vicon.
* SUBJECTS (USED, NAMES, LABEL_PREFIXES ``"Name:"``, USES_PREFIXES 1, IS_STATIC 0) is written
  when ``subject_names`` are given. Labels are written exactly as given: a subject's markers
  carry its ``"Name:"`` prefix, other markers (e.g. objects) none.
* Parameters are handed to ezc3d as parameter dicts rather than through ``c3d.add_parameter``,
  which stores integer lists as FLOAT, rejects integer arrays and types an empty list FLOAT.
  ezc3d does not check the C3D size limits, so the writer does: a parameter record's strings
  must fit its int16 offset, and the parameter section 255 blocks.
"""

from __future__ import annotations

import math
import operator
import os
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import ezc3d
import numpy as np
import numpy.typing as npt

from motiondb.errors import InputError
from motiondb.files import _UMASK

UNITS_PER_M = {"mm": 1000.0, "cm": 100.0, "m": 1.0}
"""Supported POINT:UNITS and how many of them make a metre."""
EVENT_CONTEXTS = ("Left", "Right", "General")
COP_MIN_FORCE_N = 20.0
"""Below this normal force the centre of pressure is undefined and may be NaN (as in the reader)."""
COP_TOLERANCE_M = 0.05
"""How far off the working surface (it is projected onto it) or outside its outline a loaded CoP
may be; larger distances mean wrong units or a misplaced plate."""
CORNER_TOLERANCE_M = 1e-3
"""How far the corners may be from a parallelogram (c1 + c3 = c2 + c4)."""
MAX_FRAMES = 65535
MAX_ITEMS = 255
"""Longest array dimension a C3D parameter can hold (one byte)."""
MAX_RECORD_TEXT = 32767 - 134
"""Bytes of strings one parameter record can hold: its int16 offset also spans the type, the
dimensions and a description of up to 127 bytes."""
MAX_PARAMETER_BLOCKS = 255
"""Length of the parameter section in 512-byte blocks (a one-byte count in its first block)."""
PLATE_CHANNELS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
EVENT_ICONS = {"Foot Strike": 1, "Foot Off": 2}
EVENT_DESCRIPTIONS = {
    "Foot Strike": "The instant the heel strikes the ground",
    "Foot Off": "The instant the toe leaves the ground",
}


# --------------------------------------------------------------------------- public types


def _frozen(values: npt.ArrayLike) -> np.ndarray:
    array = np.array(values, dtype=np.float64)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class AnalogChannel:
    """One analog channel: ``data`` (n_analog,) in SI ``unit``; ``description`` is optional."""

    label: str
    unit: str
    data: np.ndarray
    description: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "data", _frozen(self.data))


@dataclass(frozen=True, eq=False)
class ForcePlate:
    """A force plate and the ground reaction the subject receives from it, per analog sample.

    ``corners`` (4, 3) m in the lab, in C3D order (see :func:`plate_axes`); ``origin`` (3,) m is
    FORCE_PLATFORM:ORIGIN: sensor origin → centre of the working surface, in plate axes (its
    sign is normalised as readers do). ``force_n`` (n, 3) N is the GRF on the subject in the lab
    (+z up when standing), ``cop_m`` (n, 3) m the centre of pressure in the lab (projected onto
    the working surface; NaN allowed where the normal force is below :data:`COP_MIN_FORCE_N`) and
    ``tz_nm`` (n,) N·m the free moment about the upward plate normal (vertical for a level plate).
    """

    corners: np.ndarray
    origin: np.ndarray
    force_n: np.ndarray
    cop_m: np.ndarray
    tz_nm: np.ndarray

    def __post_init__(self) -> None:
        for name in ("corners", "origin", "force_n", "cop_m", "tz_nm"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))


class EventLike(Protocol):
    """What the writer needs of an event (e.g. :class:`motiondb.formats.c3d.Event`)."""

    @property
    def label(self) -> str: ...

    @property
    def context(self) -> str: ...

    @property
    def time_s(self) -> float: ...


EventInput = EventLike | tuple[str, str, float]
"""An event object or a ``(label, context, time_s)`` tuple; time in seconds since capture start."""


# --------------------------------------------------------------------------- force plates


class _Invalid(Exception):
    """A problem with the inputs; :func:`_naming` turns it into an InputError naming the file."""

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(problem)
        self.field = field
        self.problem = problem


def plate_axes(corners: npt.ArrayLike) -> np.ndarray:
    """Plate axes in the lab as the columns of a rotation matrix (plate → lab), from CORNERS.

    x = c1 − c2, y = c1 − c4 made orthogonal to x, z = x × y — the rule of ezc3d, BTK and the
    project's reader. Corners listed clockwise seen from above make z point down (standard).
    """
    c = np.asarray(corners, dtype=np.float64)
    x = c[0] - c[1]
    z = np.cross(x, c[0] - c[3])
    y = np.cross(z, x)
    lengths = [np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) for v in (x, y, z)]
    return np.column_stack([x / lengths[0], y / lengths[1], z / lengths[2]])


# Arithmetic below is elementwise in a fixed order (no BLAS, no reductions of varying order), so
# the float32 samples, and hence the file bytes, are the same on every machine.


def _centre(corners: np.ndarray) -> np.ndarray:
    return (corners[0] + corners[1] + corners[2] + corners[3]) / 4.0


def _in_axes(vectors: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """Lab vectors (n, 3) in the axes' frame: ``vectors @ axes`` without BLAS."""
    return vectors[:, :1] * axes[0] + vectors[:, 1:2] * axes[1] + vectors[:, 2:] * axes[2]


def _check_corners(corners: np.ndarray, field: str) -> None:
    if corners.shape != (4, 3) or not np.isfinite(corners).all():
        raise _Invalid(field, f"must be a finite (4, 3) array in m, got shape {corners.shape}")
    x, y = corners[0] - corners[1], corners[0] - corners[3]
    if min(np.linalg.norm(x), np.linalg.norm(y)) < CORNER_TOLERANCE_M:
        raise _Invalid(field, "corners are degenerate: corner 1 coincides with corner 2 or 4")
    if np.linalg.norm(np.cross(x, y)) < 1e-6 * np.linalg.norm(x) * np.linalg.norm(y):
        raise _Invalid(field, "corners are collinear")
    skew = np.linalg.norm(corners[0] + corners[2] - corners[1] - corners[3])
    if skew > CORNER_TOLERANCE_M:
        raise _Invalid(
            field,
            f"corners are not a parallelogram (c1 + c3 − c2 − c4 is {skew * 1000:.1f} mm); "
            "readers would disagree on the plate centre",
        )
    if abs(plate_axes(corners)[2, 2]) < 1e-6:
        raise _Invalid(field, "the plate is vertical: no upward normal for the free moment")


def _check_plate(plate: ForcePlate, n_analog: int, field: str) -> None:
    _check_corners(plate.corners, f"{field}.corners")
    if plate.origin.shape != (3,) or not np.isfinite(plate.origin).all():
        raise _Invalid(f"{field}.origin", f"must be a finite (3,) vector in m: {plate.origin}")
    if plate.origin[2] == 0 and plate.origin[:2].any():
        raise _Invalid(
            f"{field}.origin",
            "z = 0 with a horizontal offset: readers disagree on its sign (give the sensor depth)",
        )
    shapes = {"force_n": (n_analog, 3), "cop_m": (n_analog, 3), "tz_nm": (n_analog,)}
    for name, shape in shapes.items():
        value = getattr(plate, name)
        if value.shape != shape:
            raise _Invalid(
                f"{field}.{name}", f"shape {value.shape}, expected {shape} (one per analog sample)"
            )
    for name in ("force_n", "tz_nm"):
        if not np.isfinite(getattr(plate, name)).all():
            raise _Invalid(f"{field}.{name}", "contains NaN or infinite values")
    axes = plate_axes(plate.corners)
    normal = _in_axes(plate.force_n, axes)[:, 2] * np.sign(axes[2, 2])
    loaded = np.abs(normal) >= COP_MIN_FORCE_N
    if loaded.any() and np.median(normal[loaded]) < 0:
        raise _Invalid(
            f"{field}.force_n",
            f"the normal force is mostly negative (median {np.median(normal[loaded]):.0f} N under "
            "load): expected the ground reaction on the subject (+z up when standing), not the "
            "force on the plate",
        )
    cop = plate.cop_m
    if np.isinf(cop).any() or np.isnan(cop[loaded]).any():
        raise _Invalid(
            f"{field}.cop_m", f"NaN or infinite where the normal force is ≥ {COP_MIN_FORCE_N:g} N"
        )
    centre = _centre(plate.corners)
    local = _in_axes(cop[loaded] - centre, axes)
    half = np.abs(_in_axes(plate.corners - centre, axes)).max(axis=0)
    off = np.abs(local[:, 2]).max(initial=0.0)
    if off > COP_TOLERANCE_M:
        raise _Invalid(
            f"{field}.cop_m",
            f"centre of pressure up to {off * 1000:.0f} mm off the working surface under load",
        )
    outside = (np.abs(local[:, :2]) - half[:2]).max(initial=0.0)
    if outside > COP_TOLERANCE_M:
        raise _Invalid(
            f"{field}.cop_m",
            f"centre of pressure up to {outside * 1000:.0f} mm outside the plate under load",
        )


def plate_channels(plate: ForcePlate, *, units: str = "mm") -> np.ndarray:
    """The six type-2 channels (n, 6): Fx Fy Fz in N and Mx My Mz in N·``units``, plate axes.

    Forces are the GRF in plate axes; moments are about the sensor origin. The inverse of what
    ezc3d's platform helper computes (see the module docstring). No validation: see
    :func:`write_c3d`.
    """
    axes = plate_axes(plate.corners)
    force = _in_axes(plate.force_n, axes)
    cop = np.nan_to_num(_in_axes(plate.cop_m - _centre(plate.corners), axes))
    cop[:, 2] = 0.0
    moment = np.cross(cop, force)
    moment[:, 2] += np.sign(axes[2, 2]) * plate.tz_nm
    origin = plate.origin if plate.origin[2] <= 0 else -plate.origin
    moment -= np.cross(force, origin)
    return np.hstack([force, moment * UNITS_PER_M[units]])


# --------------------------------------------------------------------------- validation


def _check_text(value: object, field: str, *, allow_empty: bool = False) -> str:
    if not isinstance(value, str):
        raise _Invalid(field, f"must be a string, got {type(value).__name__}")
    if not allow_empty and not value.strip():
        raise _Invalid(field, "is empty")
    if value != value.strip():
        raise _Invalid(field, f"{value!r} has leading or trailing spaces (readers strip them)")
    if any(not 32 <= ord(c) < 127 for c in value):
        raise _Invalid(field, f"{value!r} must be printable ASCII")
    if len(value) > MAX_ITEMS:
        raise _Invalid(field, f"is {len(value)} characters long, C3D allows {MAX_ITEMS}")
    return value


def _check_unique(values: Sequence[str], field: str) -> None:
    seen: set[str] = set()
    for value in values:
        if value in seen:
            raise _Invalid(field, f"label {value!r} occurs more than once")
        seen.add(value)


def _check_labels(labels: Sequence[str], subject_names: Sequence[str], n_markers: int) -> None:
    if len(labels) != n_markers:
        raise _Invalid("labels", f"{len(labels)} labels for {n_markers} markers in points_m")
    for i, label in enumerate(labels):
        _check_text(label, f"labels[{i}]")
    _check_unique(labels, "labels")
    for i, name in enumerate(subject_names):
        _check_text(name, f"subject_names[{i}]")
        if ":" in name:
            raise _Invalid(f"subject_names[{i}]", f"{name!r} contains ':'")
    _check_unique(subject_names, "subject_names")
    if len(subject_names) > MAX_ITEMS:
        raise _Invalid("subject_names", f"{len(subject_names)} subjects, at most {MAX_ITEMS}")
    known = set(subject_names)
    for i, label in enumerate(labels):
        prefix, colon, name = label.rpartition(":")
        if colon and (prefix not in known or not name):
            raise _Invalid(
                f"labels[{i}]",
                f"{label!r} carries subject prefix {prefix!r}, which is not in subject_names "
                f"{list(subject_names)}" if name else f"{label!r} has no marker name after ':'",
            )


def _analog_ratio(rate_hz: float, analog_rate_hz: float | None) -> int:
    if analog_rate_hz is None:
        return 1
    if not math.isfinite(analog_rate_hz) or analog_rate_hz <= 0:
        raise _Invalid("analog_rate_hz", f"must be a positive rate in Hz, got {analog_rate_hz}")
    ratio = round(analog_rate_hz / rate_hz)
    if ratio < 1 or abs(ratio * rate_hz - analog_rate_hz) > 1e-9 * analog_rate_hz:
        raise _Invalid(
            "analog_rate_hz",
            f"{analog_rate_hz:g} Hz is not an integer multiple of the point rate {rate_hz:g} Hz",
        )
    return ratio


def _event_fields(event: EventInput, i: int) -> tuple[str, str, float]:
    if isinstance(event, tuple):
        if len(event) != 3:
            raise _Invalid(f"events[{i}]", "must be (label, context, time_s)")
        label, context, time_s = event
    else:
        label, context, time_s = event.label, event.context, event.time_s
    _check_text(label, f"events[{i}].label")
    if context not in EVENT_CONTEXTS:
        raise _Invalid(f"events[{i}].context", f"{context!r}, expected one of {EVENT_CONTEXTS}")
    time_s = float(time_s)
    if not math.isfinite(time_s) or time_s < 0:
        raise _Invalid(f"events[{i}].time_s", f"{time_s} s, expected a finite time ≥ 0")
    return label, context, time_s


# --------------------------------------------------------------------------- assembly


@dataclass(frozen=True)
class _Channel:
    label: str
    unit: str
    description: str
    data: np.ndarray


def _channels(
    analogs: Sequence[AnalogChannel], plates: Sequence[ForcePlate], n_analog: int, units: str
) -> list[_Channel]:
    channels: list[_Channel] = []
    for p, plate in enumerate(plates):
        _check_plate(plate, n_analog, f"force_plates[{p}]")
        values = plate_channels(plate, units=units)
        for k, name in enumerate(PLATE_CHANNELS):
            unit = "N" if k < 3 else f"N{units}"
            kind = "ground reaction force" if k < 3 else "moment about the sensor origin"
            description = f"Force plate {p + 1} {name}: {kind} (on the subject, plate axes)"
            channels.append(_Channel(f"{name}{p + 1}", unit, description, values[:, k]))
    for i, channel in enumerate(analogs):
        field = f"analogs[{i}]"
        _check_text(channel.label, f"{field}.label")
        _check_text(channel.unit, f"{field}.unit", allow_empty=True)
        _check_text(channel.description, f"{field}.description", allow_empty=True)
        if channel.data.shape != (n_analog,):
            raise _Invalid(
                f"{field}.data", f"shape {channel.data.shape}, expected ({n_analog},) samples"
            )
        if not np.isfinite(channel.data).all():
            raise _Invalid(f"{field}.data", "contains NaN or infinite values")
        channels.append(_Channel(channel.label, channel.unit, channel.description, channel.data))
    _check_unique([c.label for c in channels], "analogs")
    if len(channels) > MAX_ITEMS:
        raise _Invalid("analogs", f"{len(channels)} analog channels, at most {MAX_ITEMS} supported")
    return channels


# --------------------------------------------------------------------------- ezc3d object


def _group(c3d: ezc3d.c3d, name: str, description: str) -> None:
    parameters = c3d["parameters"]
    parameters.create_group_if_needed(name)
    parameters[name]["__METADATA__"]["DESCRIPTION"] = description


def _set(c3d: ezc3d.c3d, group: str, name: str, value: object, description: str = "") -> None:
    """Set GROUP:NAME (the group must exist): CHAR for a string or a sequence of strings, else
    INT for integers (int16 in the file) and FLOAT for floats; a scalar becomes shape (1,).
    A record holds at most 255 strings (ezc3d splits longer POINT:LABELS into LABELS2 …)."""
    if isinstance(value, str) or (
        isinstance(value, list | tuple) and all(isinstance(v, str) for v in value)
    ):
        strings = [value] if isinstance(value, str) else list(value)
        width = max([0, *(len(v) for v in strings)])
        if min(len(strings), MAX_ITEMS) * width > MAX_RECORD_TEXT:
            raise _Invalid(
                f"{group}:{name}",
                f"{len(strings)} strings of up to {width} characters do not fit a C3D parameter "
                f"record ({MAX_RECORD_TEXT} bytes)",
            )
        kind, stored = ezc3d.ezc3d.CHAR, strings
    else:
        stored = np.atleast_1d(value)
        integer = np.issubdtype(stored.dtype, np.integer)
        kind = ezc3d.ezc3d.INT if integer else ezc3d.ezc3d.FLOAT
    c3d["parameters"][group][name] = {
        "type": kind,
        "description": description,
        "is_locked": False,
        "value": stored,
    }


def _parameters(
    c3d: ezc3d.c3d,
    *,
    rate_hz: float,
    ratio: int,
    labels: Sequence[str],
    units: str,
    channels: Sequence[_Channel],
    plates: Sequence[ForcePlate],
    events: Sequence[tuple[str, str, float]],
    subject_names: Sequence[str],
) -> None:
    """The parameters ezc3d does not derive from the data (it sets POINT/ANALOG USED, FRAMES,
    DATA_START, POINT:SCALE and DESCRIPTIONS, ANALOG:OFFSET and the label chunks itself)."""
    per_m = UNITS_PER_M[units]
    _group(c3d, "POINT", "3-D point parameters")
    _set(c3d, "POINT", "RATE", rate_hz, "Frame rate in Hz")
    _set(c3d, "POINT", "UNITS", units, "Length unit of the points")
    _set(c3d, "POINT", "LABELS", list(labels), "Point labels")
    _set(c3d, "POINT", "X_SCREEN", "+X", "Lab axis pointing right on screen")
    _set(c3d, "POINT", "Y_SCREEN", "+Z", "Lab axis pointing up on screen")

    _group(c3d, "ANALOG", "Analog data parameters")
    _set(c3d, "ANALOG", "RATE", rate_hz * ratio, "Analog sample rate in Hz")
    _set(c3d, "ANALOG", "GEN_SCALE", 1.0, "General scale factor")
    _set(c3d, "ANALOG", "SCALE", np.ones(len(channels)), "Scale per channel")
    _set(c3d, "ANALOG", "UNITS", [c.unit for c in channels], "Unit per channel")
    _set(c3d, "ANALOG", "LABELS", [c.label for c in channels], "Channel labels")
    _set(c3d, "ANALOG", "DESCRIPTIONS", [c.description for c in channels], "Descriptions")
    _set(c3d, "ANALOG", "FORMAT", "SIGNED", "Sample format")
    _set(c3d, "ANALOG", "BITS", 16, "Converter resolution")

    _group(c3d, "FORCE_PLATFORM", "Force platform parameters")
    _set(c3d, "FORCE_PLATFORM", "USED", len(plates), "Number of force plates")
    if plates:
        _set(c3d, "FORCE_PLATFORM", "TYPE", np.full(len(plates), 2), "Type 2: Fx Fy Fz Mx My Mz")
        _set(c3d, "FORCE_PLATFORM", "ZERO", np.array([1, 0]), "Baseline frames (none)")
        corners = np.stack([p.corners.T * per_m for p in plates], axis=-1)
        _set(c3d, "FORCE_PLATFORM", "CORNERS", corners, "Corners in the lab, POINT units")
        origins = np.stack([p.origin * per_m for p in plates], axis=-1)
        _set(c3d, "FORCE_PLATFORM", "ORIGIN", origins, "Sensor origin to surface centre")
        channel = np.arange(1, 6 * len(plates) + 1).reshape(len(plates), 6).T
        _set(c3d, "FORCE_PLATFORM", "CHANNEL", channel, "Analog channel of each component")

    if events:
        subject = subject_names[0] if len(subject_names) == 1 else ""
        _group(c3d, "EVENT", "Event parameters")
        _set(c3d, "EVENT", "USED", len(events), "Number of events")
        _set(c3d, "EVENT", "CONTEXTS", [c for _, c, _ in events], "Left, Right or General")
        _set(c3d, "EVENT", "LABELS", [lb for lb, _, _ in events], "Event labels")
        descriptions = [EVENT_DESCRIPTIONS.get(lb, "") for lb, _, _ in events]
        _set(c3d, "EVENT", "DESCRIPTIONS", descriptions, "Event descriptions")
        _set(c3d, "EVENT", "SUBJECTS", [subject] * len(events), "Subject of each event")
        times = np.array([[0.0] * len(events), [t for _, _, t in events]])
        _set(c3d, "EVENT", "TIMES", times, "Minutes, seconds")
        icons = np.array([EVENT_ICONS.get(lb, 0) for lb, _, _ in events])
        _set(c3d, "EVENT", "ICON_IDS", icons, "Event icons")
        _set(c3d, "EVENT", "GENERIC_FLAGS", np.zeros(len(events), dtype=int), "Event flags")
    if subject_names:
        _group(c3d, "SUBJECTS", "Subjects in the capture")
        _set(c3d, "SUBJECTS", "USED", len(subject_names), "Number of subjects")
        _set(c3d, "SUBJECTS", "NAMES", list(subject_names), "Subject names")
        prefixes = [f"{n}:" for n in subject_names]
        _set(c3d, "SUBJECTS", "LABEL_PREFIXES", prefixes, "Label prefixes")
        _set(c3d, "SUBJECTS", "USES_PREFIXES", 1, "Point labels carry the prefixes")
        _set(c3d, "SUBJECTS", "IS_STATIC", 0, "Not a static trial")
    _group(c3d, "MANUFACTURER", "Writer of this file")
    _set(c3d, "MANUFACTURER", "COMPANY", "MotionDB")
    _set(c3d, "MANUFACTURER", "SOFTWARE", "motiondb.c3d_writer")


def _build(
    *,
    rate_hz: float,
    labels: Sequence[str],
    points_m: npt.ArrayLike,
    analog_rate_hz: float | None,
    analogs: Sequence[AnalogChannel],
    force_plates: Sequence[ForcePlate],
    events: Sequence[EventInput],
    subject_names: Sequence[str],
    first_frame: int,
    units: str,
) -> ezc3d.c3d:
    """The validated inputs as an ezc3d object ready to write; raises :class:`_Invalid`."""
    try:
        rate_hz = float(rate_hz)
    except (TypeError, ValueError):
        raise _Invalid("rate_hz", f"must be a rate in Hz, got {rate_hz!r}") from None
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise _Invalid("rate_hz", f"must be a positive rate in Hz, got {rate_hz!r}")
    if units not in UNITS_PER_M:
        raise _Invalid("units", f"{units!r}, expected one of {sorted(UNITS_PER_M)}")
    try:
        points = np.asarray(points_m, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise _Invalid("points_m", f"not numeric: {exc}") from None
    if points.ndim != 3 or points.shape[2] != 3 or points.shape[0] == 0:
        raise _Invalid("points_m", f"shape {points.shape}, expected (n_frames ≥ 1, n_markers, 3)")
    if np.isinf(points).any():
        raise _Invalid("points_m", "contains infinite values (use NaN for missing markers)")
    n_frames, n_markers = points.shape[:2]
    try:
        first_frame = operator.index(first_frame)
    except TypeError:
        raise _Invalid("first_frame", f"must be an integer, got {first_frame!r}") from None
    if first_frame < 1:
        raise _Invalid("first_frame", f"must be ≥ 1, got {first_frame}")
    last_frame = first_frame + n_frames - 1
    if last_frame > MAX_FRAMES:
        raise _Invalid(
            "points_m", f"frames {first_frame}–{last_frame}: a C3D header holds up to {MAX_FRAMES}"
        )
    if n_markers > 32767:
        raise _Invalid("points_m", f"{n_markers} markers, at most 32767 supported")
    labels = list(labels)
    subject_names = list(subject_names)
    _check_labels(labels, subject_names, n_markers)
    ratio = _analog_ratio(rate_hz, analog_rate_hz)
    channels = _channels(list(analogs), list(force_plates), n_frames * ratio, units)
    if len(channels) * ratio > 65535:
        raise _Invalid("analog_rate_hz", "too many analog samples per frame for the C3D header")
    event_list = [_event_fields(event, i) for i, event in enumerate(events)]
    if len(event_list) > MAX_ITEMS:
        raise _Invalid("events", f"{len(event_list)} events, at most {MAX_ITEMS} supported")

    c3d = ezc3d.c3d()
    c3d["header"]["points"]["first_frame"] = first_frame - 1  # ezc3d counts frames from 0
    missing = np.isnan(points).any(axis=-1)  # (n_frames, n_markers)
    xyz = np.where(missing[..., None], np.nan, points * UNITS_PER_M[units])
    c3d["data"]["points"] = xyz.transpose(2, 1, 0)  # (3, n_markers, n_frames)
    c3d["data"]["meta_points"]["residuals"] = np.where(missing, -1.0, 0.0).T[None]
    samples = np.array([c.data for c in channels]).reshape(len(channels), n_frames * ratio)
    c3d["data"]["analogs"] = samples[None]  # (1, n_channels, n_analog)
    _parameters(
        c3d,
        rate_hz=rate_hz,
        ratio=ratio,
        labels=labels,
        units=units,
        channels=channels,
        plates=list(force_plates),
        events=event_list,
        subject_names=subject_names,
    )
    return c3d


def _write(c3d: ezc3d.c3d, target: Path) -> None:
    """Write ``c3d`` to ``target`` (a ``.c3d`` name: ezc3d appends the suffix to other names)
    and check the parameter section's length, which ezc3d stores in one byte unchecked."""
    c3d.write(str(target))
    with target.open("rb") as handle:
        handle.seek(16)  # header word 9: first block of the data, right after the parameters
        n_blocks = int.from_bytes(handle.read(2), "little") - 2
    if n_blocks > MAX_PARAMETER_BLOCKS:
        raise _Invalid(
            "parameters",
            f"parameter section needs {n_blocks} blocks, C3D allows {MAX_PARAMETER_BLOCKS}",
        )


@contextmanager
def _naming(path: str | Path | None) -> Iterator[None]:
    """Turn an :class:`_Invalid` into an :class:`~motiondb.errors.InputError` naming ``path``."""
    try:
        yield
    except _Invalid as exc:
        raise InputError(path, exc.problem, field=exc.field) from None


# --------------------------------------------------------------------------- public functions


def c3d_bytes(
    *,
    rate_hz: float,
    labels: Sequence[str],
    points_m: npt.ArrayLike,
    analog_rate_hz: float | None = None,
    analogs: Sequence[AnalogChannel] = (),
    force_plates: Sequence[ForcePlate] = (),
    events: Sequence[EventInput] = (),
    subject_names: Sequence[str] = (),
    first_frame: int = 1,
    units: str = "mm",
    path: str | Path | None = None,
) -> bytes:
    """The bytes :func:`write_c3d` writes for these inputs (see it for the arguments).

    ezc3d writes them to a private temporary folder, removed afterwards. ``path`` only names the
    file in errors. Raises :class:`~motiondb.errors.InputError`.
    """
    with _naming(path):
        c3d = _build(
            rate_hz=rate_hz,
            labels=labels,
            points_m=points_m,
            analog_rate_hz=analog_rate_hz,
            analogs=analogs,
            force_plates=force_plates,
            events=events,
            subject_names=subject_names,
            first_frame=first_frame,
            units=units,
        )
        with tempfile.TemporaryDirectory(prefix="motiondb-c3d-") as folder:
            target = Path(folder) / "recording.c3d"
            _write(c3d, target)
            return target.read_bytes()


def write_c3d(
    path: str | Path,
    *,
    rate_hz: float,
    labels: Sequence[str],
    points_m: npt.ArrayLike,
    analog_rate_hz: float | None = None,
    analogs: Sequence[AnalogChannel] = (),
    force_plates: Sequence[ForcePlate] = (),
    events: Sequence[EventInput] = (),
    subject_names: Sequence[str] = (),
    first_frame: int = 1,
    units: str = "mm",
) -> Path:
    """Write a C3D file with ezc3d, atomically (temporary file in the same folder, then
    ``os.replace``; the file gets the usual mode, 0666 less the umask, as :mod:`motiondb.files`).

    ``points_m`` (n_frames, n_markers, 3) m in the lab, NaN = missing; ``labels`` one per marker,
    subject markers prefixed ``"Name:"`` with ``Name`` in ``subject_names``. ``analog_rate_hz``
    (an integer multiple of ``rate_hz``; the point rate when None) is the rate of ``analogs``
    and ``force_plates`` samples, ``n_frames · ratio`` of each. ``events`` are objects with
    ``label``, ``context`` and ``time_s`` or ``(label, context, time_s)`` tuples, in seconds since
    the capture start. ``first_frame`` is the number of the first frame (1-based); ``units`` the
    stored length unit. Identical inputs give identical bytes. Returns the path written.
    Raises :class:`~motiondb.errors.InputError`; an existing file is then left as it was.
    """
    path = Path(path)
    with _naming(path):
        c3d = _build(
            rate_hz=rate_hz,
            labels=labels,
            points_m=points_m,
            analog_rate_hz=analog_rate_hz,
            analogs=analogs,
            force_plates=force_plates,
            events=events,
            subject_names=subject_names,
            first_frame=first_frame,
            units=units,
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".c3d")
    os.close(fd)
    temporary = Path(name)
    try:
        with _naming(path):
            _write(c3d, temporary)
        os.chmod(temporary, 0o666 & ~_UMASK)  # mkstemp creates 0600; give the usual file mode
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return path
