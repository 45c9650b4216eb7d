"""C3D ingestion: markers, analog channels, force plates and events of one capture, in SI units.

Decisions, from what the reference files (``shared/data/c3d``) showed:

* MotionDB decodes C3D itself with numpy rather than through ezc3d. ezc3d 1.7.2 cannot read
  MIPS (SGI) files, rejects a float ``ANALOG:OFFSET``, refuses three vendor files that load
  here (even with ``ignore_bad_formatting``), segfaults with that flag on a corrupt parameter
  section (which would kill the pipeline process), takes ``|OFFSET|`` for unsigned analog data
  whose offsets above 32767 are stored as negative int16 (the unsigned reading matches the
  baseline of the raw samples; ``|OFFSET|`` is off by up to 744 counts), and puts the type-3
  (Kistler) centre of pressure ~19 cm from the foot standing on the plate (1.5 cm here).
  Its type-2 and type-4 plate results equal ours to 1e-9. Where it reads a file,
  ezc3d returns markers in the file's units and analog channels already scaled as
  (raw − OFFSET)·SCALE·GEN_SCALE, and the tests use it as an independent cross-check. A
  decoder in Python can only raise, so no subprocess isolation is needed: every malformed file
  becomes an :class:`~motiondb.errors.InputError` naming the file and the problem. Cheap checks
  (size, header key, parameter block pointer, processor type, record bounds, data length) run
  before any array is decoded.
* Hostile files (fuzzed by ``tests/fuzzing.py``: a short run in the tests, ``python -m bench
  fuzz_c3d`` for 10,000 mutants): every count is checked against the bytes it needs before
  anything is allocated (frames × frame size, parameter dimensions, strings of no width, which
  the section bounds). Counts, rates and scales may be stored as floats, so they must be finite
  (counts whole, rates in (0, :data:`MAX_RATE_HZ`], scales non-zero): an unusable POINT or
  ANALOG layout is an error, an unusable FORCE_PLATFORM or EVENT group is skipped with a
  warning, as are more plates than the analog channels can serve (6 each). Infinite
  coordinates are missing samples, infinite or NaN-scaled analog samples NaN. Labels keep the
  characters read (a warning lists those with control characters); messages and warnings show
  them escaped (:func:`printable`).
* Processor types Intel (84), DEC (85, VAX F floats decoded exactly from their bit fields) and
  MIPS (86, big-endian) are supported.
* Writer quirks accepted with a warning: parameter blocks under-declared (the section is taken
  to end where the data starts), byte-swapped or description-less record offsets, a parameter
  whose dimensions overrun its record (dropped), ``POINT:DATA_START``/``SCALE``/``RATE`` missing
  or stale (the header wins), the analog channel count stored in header word 3.
* Time: ``times[i] = (first_frame − 1 + i) / rate_hz``, seconds since the start of the capture,
  the time base of ``EVENT:TIMES``; analog sample ``j`` is at ``times[0] + j / analog.rate_hz``.
* Markers are in metres (POINT:UNITS mm, cm or m; absent means mm, with a warning). A sample is
  missing (NaN) when its residual word is negative, a coordinate is NaN or infinite, or
  x = y = z = 0 exactly (the convention of some writers). Points that ``POINT:ANGLES``, ``FORCES``,
  ``MOMENTS``, ``POWERS``, ``SCALARS`` or ``REACTIONS`` declare are model outputs, not markers:
  they are listed in ``model_outputs`` and left out of ``markers``.
* Analog channels are (raw − OFFSET)·SCALE·GEN_SCALE in the file's units; with
  ``ANALOG:FORMAT = UNSIGNED``, integer samples and integer offsets are read unsigned.
* Force plates (types 2, 3 and 4) are in the lab frame. Plate axes come from the corners (x from
  corner 2 to 1, y from corner 4 to 1, z = x × y, pointing into the plate); the force is the
  channel force rotated to the lab (as OpenSim, BTK and ezc3d do); moments are about the centre
  of the working surface; the centre of pressure lies on the surface. The sensor origin lies
  below the surface: ``ORIGIN`` is used with the sign that puts it there (both signs occur).
  No ``FORCE_PLATFORM:ZERO`` baseline is subtracted (as OpenSim).
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from motiondb.errors import InputError

BLOCK = 512
INTEL, DEC, MIPS = 84, 85, 86
LENGTH_UNITS_M = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
COP_MIN_FORCE_N = 50.0
"""Below this normal force the centre of pressure is undefined (NaN): well above the unloaded
readings of real plates whose baseline is not zeroed (up to ~30 N in walking2.c3d)."""
MODEL_OUTPUT_GROUPS = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS")
MAX_RATE_HZ = 1e6
"""Highest frame rate accepted, far above any motion capture system: a higher one is a corrupt
value (random bits read as a float are often ~1e38)."""

# --------------------------------------------------------------------------- public types


@dataclass(frozen=True)
class Event:
    """A C3D event: label, context (e.g. ``Left``) and time in seconds since capture start."""

    label: str
    context: str
    time_s: float


@dataclass(frozen=True, eq=False)
class AnalogData:
    """Analog channels, scaled, in the file's units; ``data`` is (n_samples, n_channels)."""

    labels: tuple[str, ...]
    units: tuple[str, ...]
    rate_hz: float
    data: np.ndarray

    @property
    def n_samples(self) -> int:
        """Number of samples per channel."""
        return int(self.data.shape[0])


@dataclass(frozen=True, eq=False)
class ForcePlate:
    """One force plate in the lab frame, per analog sample.

    ``forces`` (N), ``moments`` (N·m, about the centre of the working surface), ``cop`` (m) and
    ``free_moment`` (N·m, about the centre of pressure, along the plate normal) are
    (n_samples, 3); ``cop`` and ``free_moment`` are NaN where the normal force is below
    :data:`COP_MIN_FORCE_N`. ``corners`` (4, 3) and
    ``centre`` (3,) are in metres; ``channels`` are 0-based indices of its analog channels.
    """

    number: int
    plate_type: int
    channels: tuple[int, ...]
    corners: np.ndarray
    centre: np.ndarray
    forces: np.ndarray
    moments: np.ndarray
    cop: np.ndarray
    free_moment: np.ndarray


@dataclass(frozen=True, eq=False)
class C3DRecording:
    """What ingestion reads from one C3D file; time is the first axis of every array.

    ``markers`` is (n_frames, n_markers, 3) in metres, NaN where missing. ``labels`` are the
    normalised marker labels, ``prefixes`` the subject prefix each carried (``""`` for none);
    labels are unique per prefix. ``point_units`` is the length unit the file stored.
    """

    path: str
    rate_hz: float
    first_frame: int
    markers: np.ndarray
    labels: tuple[str, ...]
    prefixes: tuple[str, ...]
    point_units: str
    analog: AnalogData
    force_plates: tuple[ForcePlate, ...] = ()
    events: tuple[Event, ...] = ()
    model_outputs: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()

    @property
    def n_frames(self) -> int:
        """Number of marker frames."""
        return int(self.markers.shape[0])

    @property
    def times(self) -> np.ndarray:
        """Time of each marker frame, seconds since the start of the capture."""
        return (self.first_frame - 1 + np.arange(self.n_frames)) / self.rate_hz

    @property
    def duration_s(self) -> float:
        """Time the frames cover: ``n_frames / rate_hz``."""
        return self.n_frames / self.rate_hz

    @property
    def analog_times(self) -> np.ndarray:
        """Time of each analog sample, seconds since the start of the capture."""
        start = (self.first_frame - 1) / self.rate_hz
        return start + np.arange(self.analog.n_samples) / self.analog.rate_hz


@dataclass(frozen=True)
class MarkerSetMatch:
    """Best marker set for some labels: matched, unknown (not in the set), missing (not seen)."""

    name: str | None
    matched: tuple[str, ...]
    unknown: tuple[str, ...]
    missing: tuple[str, ...]


# --------------------------------------------------------------------------- binary layer


@dataclass(frozen=True)
class _Header:
    parameter_block: int
    n_points: int
    analog_words: int
    first_frame: int
    last_frame: int
    scale: float
    data_start: int
    analog_ratio: int
    rate_hz: float


@dataclass(frozen=True)
class _Param:
    kind: int
    values: np.ndarray | tuple[str, ...]


Params = dict[str, dict[str, _Param]]


class _CorruptError(Exception):
    """A parameter record does not fit its section (the caller raises InputError)."""


def _signed_byte(value: int) -> int:
    return value - 256 if value > 127 else value


def printable(text: str) -> str:
    """``text`` with control and other non-printable characters escaped (``\\x1b``): how labels
    read from a file appear in messages and in text output."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def _whole(value: float | None) -> int | None:
    """``value`` as an int when it is a finite whole number, else None."""
    if value is None or not math.isfinite(value) or value != round(value):
        return None
    return int(value)


def _shown(value: float | None) -> str:
    """A parameter value for a message: ``missing`` when absent."""
    return "missing" if value is None else f"{value:g}"


def _int16_dtype(processor: int) -> str:
    return ">i2" if processor == MIPS else "<i2"


def _decode_floats(raw: bytes, processor: int) -> np.ndarray:
    """Decode 4-byte reals of the given processor type to float64."""
    if processor in (INTEL, MIPS):
        with np.errstate(invalid="ignore"):  # signalling NaNs stay NaN
            return np.frombuffer(raw, "<f4" if processor == INTEL else ">f4").astype(np.float64)
    # DEC (VAX F): the first 16-bit word holds sign, exponent (bias 128) and the high fraction
    # bits; the value is 0.1fff… (binary) × 2^(exponent − 128), and exponent 0 means zero.
    words = np.frombuffer(raw, "<u2").reshape(-1, 2).astype(np.uint32)
    bits = (words[:, 0] << 16) | words[:, 1]
    exponent = ((bits >> 23) & 0xFF).astype(np.int64)
    value = np.ldexp(0.5 + (bits & 0x7FFFFF) / 2.0**24, exponent - 128)
    value[exponent == 0] = 0.0
    return np.where(bits >> 31 == 1, -value, value)


def _check_file(data: bytes, path: str) -> int:
    """Cheap structural checks; returns the processor type."""
    if not data:
        raise InputError(path, "empty file (0 bytes)")
    if len(data) < BLOCK:
        raise InputError(path, f"too short for a C3D header: {len(data)} bytes, expected ≥ 512")
    if data[1] != 0x50:
        raise InputError(path, f"not a C3D file: header byte 2 is 0x{data[1]:02x}, expected 0x50")
    start = (data[0] - 1) * BLOCK
    if data[0] < 2 or start + 4 > len(data):
        raise InputError(
            path,
            f"no parameter section: the header points to block {data[0]}, the file has "
            f"{math.ceil(len(data) / BLOCK)} blocks",
        )
    processor = data[start + 3]
    if processor not in (INTEL, DEC, MIPS):
        raise InputError(
            path,
            f"no valid parameter section: processor type {processor} "
            "(expected 84 Intel, 85 DEC or 86 MIPS)",
        )
    return processor


def _read_header(data: bytes, processor: int) -> _Header:
    words = np.frombuffer(data[:24], ">u2" if processor == MIPS else "<u2").astype(int)
    scale, rate = _decode_floats(data[12:16] + data[20:24], processor)
    return _Header(
        parameter_block=data[0],
        n_points=int(words[1]),
        analog_words=int(words[2]),
        first_frame=int(words[3]),
        last_frame=int(words[4]),
        scale=float(scale),
        data_start=int(words[8]),
        analog_ratio=int(words[9]),
        rate_hz=float(rate),
    )


def _decode_param(kind: int, dims: tuple[int, ...], raw: bytes, processor: int) -> _Param:
    if kind == -1:
        text = raw.decode("latin-1")
        width = dims[0] if len(dims) > 1 else len(text)
        if width == 0:
            return _Param(kind, ("",) * math.prod(dims[1:]))
        words = [text[i : i + width] for i in range(0, len(text), width)] or [""]
        return _Param(kind, tuple(word.rstrip(" \x00") for word in words))
    if kind == 1:
        values = np.frombuffer(raw, np.int8).astype(np.float64)
    elif kind == 2:
        values = np.frombuffer(raw, _int16_dtype(processor)).astype(np.float64)
    else:
        values = _decode_floats(raw, processor)
    return _Param(kind, values)


def _param_record(data: bytes, body: int, end: int, processor: int) -> tuple[_Param, int]:
    """Decode a parameter's type, dimensions and data; returns it and where its data ends."""
    if body + 2 > end:
        raise _CorruptError(f"its record at byte {body} runs past the section end ({end})")
    kind = _signed_byte(data[body])
    if kind not in (-1, 1, 2, 4):
        raise _CorruptError(f"unknown data type {kind} at byte {body}")
    n_dims = data[body + 1]
    dims = tuple(data[body + 2 : body + 2 + n_dims])
    first = body + 2 + n_dims
    size = abs(kind) * math.prod(dims)
    if first + size > end:
        raise _CorruptError(
            f"its data ({size} bytes at byte {first}) runs past the section end ({end})"
        )
    if kind == -1 and len(dims) > 1 and dims[0] == 0 and math.prod(dims[1:]) > end - first:
        # Strings of width 0 take no bytes: their count is bounded by the section instead.
        raise _CorruptError(
            f"its dimensions {list(dims)} declare {math.prod(dims[1:])} empty strings, more "
            f"than the {end - first} bytes left in the section"
        )
    return _decode_param(kind, dims, data[first : first + size], processor), first + size


def _looks_like_record(data: bytes, at: int, end: int) -> bool:
    """Whether ``at`` starts a record (or the terminating zero), judged by its name bytes."""
    if at + 2 > end:
        return False
    name_len = abs(_signed_byte(data[at]))
    name = data[at + 2 : at + 2 + name_len]
    return name_len == 0 or (
        len(name) == name_len and all(c < 128 and (chr(c).isalnum() or c == 0x5F) for c in name)
    )


def _description_end(data: bytes, at: int, end: int) -> int:
    if at + 1 > end or at + 1 + data[at] > end:
        raise _CorruptError(f"description at byte {at} runs past the section end ({end})")
    return at + 1 + data[at]


def _parse_records(
    data: bytes, start: int, end: int, processor: int, warnings: list[str]
) -> Params:
    """Walk the parameter records between ``start`` and ``end``; raises _CorruptError.

    A record's offset to the next record is trusted when it lands after the record's data (some
    writers omit the description). An offset landing inside the data, on something that looks
    like a record, means the dimensions are wrong: that parameter is dropped. Any other offset
    (one writer byte-swaps some) is replaced by the record's own length. Both cases warn.
    """
    int16 = _int16_dtype(processor)
    group_names: dict[int, str] = {}
    entries: list[tuple[int, str, _Param]] = []
    pos = start + 4
    while pos + 2 <= end:
        name_len = abs(_signed_byte(data[pos]))
        group_id = _signed_byte(data[pos + 1])
        if name_len == 0 or group_id == 0:
            break
        offset_at = pos + 2 + name_len
        if offset_at + 2 > end:
            raise _CorruptError(f"record at byte {pos} runs past the section end ({end})")
        name = printable(data[pos + 2 : offset_at].decode("latin-1").strip().upper())
        offset = int(np.frombuffer(data[offset_at : offset_at + 2], int16)[0])
        param = None
        if group_id < 0:
            group_names[-group_id] = name
            data_end = offset_at + 2
        else:
            try:
                param, data_end = _param_record(data, offset_at + 2, end, processor)
            except _CorruptError as exc:
                where = f"{group_names.get(group_id, f'group {group_id}')}:{name}"
                raise _CorruptError(f"parameter {where}: {exc}") from None
        following = offset_at + offset
        if offset != 0 and not data_end <= following <= end:
            if pos < following < data_end and _looks_like_record(data, following, end):
                where = f"{group_names.get(group_id, f'group {group_id}')}:{name}"
                warnings.append(f"parameter {where}: its dimensions overrun its record; ignored")
                param = None
            else:
                warnings.append(f"parameter record {name}: bad offset {offset}; its length used")
                following = _description_end(data, data_end, end)
        if param is not None:
            entries.append((group_id, name, param))
        if offset == 0:
            break
        pos = following
    params: Params = {name: {} for name in group_names.values()}
    for group_id, name, param in entries:
        if group_id in group_names:
            params[group_names[group_id]].setdefault(name, param)
    return params


def _read_parameters(
    data: bytes, header: _Header, processor: int, path: str, warnings: list[str]
) -> Params:
    start = (header.parameter_block - 1) * BLOCK
    n_blocks = data[start + 2]
    if n_blocks == 0:
        raise InputError(path, "no parameters: the parameter section declares 0 blocks")
    # The section ends where the data starts (some writers under-declare its block count).
    if header.data_start > header.parameter_block:
        end = min((header.data_start - 1) * BLOCK, len(data))
    else:
        end = min(start + n_blocks * BLOCK, len(data))
    try:
        params = _parse_records(data, start, end, processor, warnings)
    except _CorruptError as exc:
        raise InputError(path, f"corrupt parameter section: {exc}") from None
    if not params:
        raise InputError(path, "no parameters: the parameter section holds no group")
    return params


# --------------------------------------------------------------------------- parameter access


def _get(params: Params, group: str, name: str) -> _Param | None:
    return params.get(group, {}).get(name)


def _continued(params: Params, group: str, name: str) -> list[_Param]:
    """A parameter and its continuations (``LABELS``, ``LABELS2``, ``LABELS3``, …)."""
    found: list[_Param] = []
    group_params = params.get(group, {})
    while (key := name if not found else f"{name}{len(found) + 1}") in group_params:
        found.append(group_params[key])
    return found


def _strings(params: Params, group: str, name: str) -> tuple[str, ...]:
    """A character parameter with its continuations; empty if absent or not text."""
    return tuple(
        text
        for param in _continued(params, group, name)
        if isinstance(param.values, tuple)
        for text in param.values
    )


def _numbers(params: Params, group: str, name: str) -> np.ndarray:
    """A numeric parameter with its continuations, flattened; empty if absent or not numeric."""
    parts = [p.values for p in _continued(params, group, name) if isinstance(p.values, np.ndarray)]
    return np.concatenate(parts) if parts else np.zeros(0)


def _scalar(params: Params, group: str, name: str, *, unsigned: bool = False) -> float | None:
    """First value of a numeric parameter; int16 read as unsigned when asked."""
    param = _get(params, group, name)
    if param is None or not isinstance(param.values, np.ndarray) or param.values.size == 0:
        return None
    value = float(param.values[0])
    return value + 65536 if unsigned and param.kind == 2 and value < 0 else value


# --------------------------------------------------------------------------- data layout


@dataclass(frozen=True)
class _Layout:
    n_points: int
    n_channels: int
    ratio: int
    n_frames: int
    first_frame: int
    is_float: bool
    scale: float
    data_offset: int

    @property
    def frame_words(self) -> int:
        return 4 * self.n_points + self.n_channels * self.ratio

    @property
    def data_bytes(self) -> int:
        return self.n_frames * self.frame_words * (4 if self.is_float else 2)


def _layout(header: _Header, params: Params, path: str, warnings: list[str]) -> _Layout:
    if "POINT" not in params:
        raise InputError(path, "missing POINT group in the parameter section")
    scale = _point_scale(header, params, path, warnings)
    declared_start = _scalar(params, "POINT", "DATA_START", unsigned=True)
    if declared_start is not None and declared_start != header.data_start:
        warnings.append(
            f"POINT:DATA_START ({declared_start:g}) differs from the header "
            f"({header.data_start}); the header is used"
        )
    if header.data_start <= header.parameter_block:
        raise InputError(
            path, f"the header puts the data at block {header.data_start}, before the parameters"
        )
    used = _scalar(params, "POINT", "USED", unsigned=True)
    if used is not None and used != header.n_points:
        warnings.append(
            f"POINT:USED ({used:g}) differs from the header ({header.n_points} points); "
            "the header is used"
        )
    n_frames = header.last_frame - header.first_frame + 1
    if n_frames <= 0:
        raise InputError(
            path, f"no frames: first frame {header.first_frame}, last frame {header.last_frame}"
        )
    n_channels, ratio = _analog_layout(header, params, warnings)
    return _Layout(
        n_points=header.n_points,
        n_channels=n_channels,
        ratio=ratio,
        n_frames=n_frames,
        first_frame=header.first_frame,
        is_float=scale < 0,
        scale=abs(scale),
        data_offset=(header.data_start - 1) * BLOCK,
    )


def _point_scale(header: _Header, params: Params, path: str, warnings: list[str]) -> float:
    """POINT:SCALE (negative: float storage), else the header's; finite and non-zero."""
    scale = _scalar(params, "POINT", "SCALE")
    if scale is None or not math.isfinite(scale) or scale == 0:
        warnings.append(
            f"POINT:SCALE {'missing' if scale is None else f'invalid ({scale:g})'}; the header's "
            "scale factor is used"
        )
        scale = header.scale
    elif (scale < 0) != (header.scale < 0):
        warnings.append(
            f"POINT:SCALE ({scale:g}) and the header ({header.scale:g}) disagree on integer or "
            "float storage; POINT:SCALE is used"
        )
    if not math.isfinite(scale) or scale == 0:
        raise InputError(path, f"invalid scale factor {scale:g}", field="POINT:SCALE")
    return scale


def _valid_rate(rate: float | None) -> bool:
    return rate is not None and math.isfinite(rate) and 0 < rate <= MAX_RATE_HZ


def _rate_ratio(params: Params) -> int | None:
    """ANALOG:RATE / POINT:RATE when both are valid rates and it is a whole number."""
    analog = _scalar(params, "ANALOG", "RATE")
    point = _scalar(params, "POINT", "RATE")
    if not _valid_rate(analog) or not _valid_rate(point):
        return None
    ratio = analog / point
    return round(ratio) if abs(ratio - round(ratio)) < 1e-3 else None


def _analog_layout(header: _Header, params: Params, warnings: list[str]) -> tuple[int, int]:
    """Analog channels and samples per marker frame, from the header checked against ANALOG."""
    if header.analog_words == 0:
        return 0, 1
    declared = _scalar(params, "ANALOG", "USED", unsigned=True)
    used = max(_whole(declared) or 0, 0)
    if (
        used == header.analog_words
        and header.analog_ratio > 1
        and _rate_ratio(params) == header.analog_ratio
    ):
        warnings.append(
            f"header word 3 holds the analog channel count ({used}), not channels × samples per "
            f"frame; {header.analog_ratio} samples per frame used, as ANALOG:RATE says"
        )
        return used, header.analog_ratio
    if used and header.analog_words % used == 0:
        return used, header.analog_words // used
    ratio = header.analog_ratio if header.analog_ratio > 0 else 1
    if header.analog_words % ratio:
        ratio = 1
    channels = header.analog_words // ratio
    warnings.append(
        f"ANALOG:USED ({_shown(declared)}) does not fit the header; {channels} channels used"
    )
    return channels, ratio


def _frames(data: bytes, layout: _Layout, processor: int, path: str) -> np.ndarray:
    """All frames as (n_frames, frame_words) float64, raw (unscaled)."""
    end = layout.data_offset + layout.data_bytes
    if end > len(data):
        frame_bytes = max(layout.data_bytes // layout.n_frames, 1)
        complete = max(len(data) - layout.data_offset, 0) // frame_bytes
        raise InputError(
            path,
            f"truncated: {layout.n_frames} frames need {end} bytes, the file has {len(data)} "
            f"({complete} complete frames)",
        )
    raw = data[layout.data_offset : end]
    if layout.is_float:
        values = _decode_floats(raw, processor)
    else:
        values = np.frombuffer(raw, _int16_dtype(processor)).astype(np.float64)
    return values.reshape(layout.n_frames, layout.frame_words)


def _point_rate(header: _Header, params: Params, path: str, warnings: list[str]) -> float:
    """POINT:RATE, else the header's rate; above 0 and at most :data:`MAX_RATE_HZ`."""
    rate = _scalar(params, "POINT", "RATE")
    if _valid_rate(rate):
        if abs(rate - header.rate_hz) > 1e-3 * rate:
            warnings.append(
                f"POINT:RATE ({rate:g} Hz) differs from the header ({header.rate_hz:g})"
            )
        return rate
    if not _valid_rate(header.rate_hz):
        raise InputError(
            path,
            f"invalid frame rate: {_shown(rate)} here, {header.rate_hz:g} Hz in the header "
            f"(expected above 0 and at most {MAX_RATE_HZ:g} Hz)",
            field="POINT:RATE",
        )
    warnings.append("POINT:RATE missing or invalid; the header's frame rate is used")
    return header.rate_hz


# --------------------------------------------------------------------------- markers


def split_label(label: str) -> tuple[str, str]:
    """``" Derrick:LASI "`` → ``("Derrick", "LASI")``; no prefix gives ``("", label)``."""
    prefix, _, name = label.strip().rpartition(":")
    return prefix.strip(), name.strip()


def unique_labels(
    labels: Sequence[str], prefixes: Sequence[str] | None = None
) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Suffix repeats within a prefix (``X``, ``X_2``, …); returns the labels and those repeated."""
    prefixes = [""] * len(labels) if prefixes is None else prefixes
    seen: set[tuple[str, str]] = set()
    tried: dict[tuple[str, str], int] = {}  # suffixes below this are taken: linear, not O(n²)
    out: list[str] = []
    repeated: list[str] = []
    for prefix, label in zip(prefixes, labels, strict=True):
        n = tried.get((prefix, label), 1)
        name = label if n == 1 else f"{label}_{n}"
        while (prefix, name) in seen:
            n += 1
            name = f"{label}_{n}"
        tried[(prefix, label)] = n + 1
        if n > 1:
            repeated.append(label)
        seen.add((prefix, name))
        out.append(name)
    return tuple(out), tuple(dict.fromkeys(repeated))


def _listed(texts: Iterable[str], limit: int = 100) -> str:
    """Texts for a message: escaped, comma-separated, the first ``limit`` of them."""
    shown = [printable(text) for text in texts]
    return ", ".join(shown[:limit]) + (f", … ({len(shown)} in all)" if len(shown) > limit else "")


def _warn_unprintable(what: str, texts: Iterable[str], warnings: list[str]) -> None:
    """Warn about texts holding control or other non-printable characters (they are kept)."""
    odd = [text for text in dict.fromkeys(texts) if not text.isprintable()]
    if odd:
        warnings.append(
            f"{len(odd)} {what} hold control or non-printable characters, kept as read "
            f"(shown escaped): {_listed(odd)}"
        )


def _named(
    texts: Sequence[str], count: int, stem: str, what: str, warnings: list[str]
) -> list[str]:
    """``count`` labels from ``texts``; missing or blank ones become ``<stem><number>``."""
    out = [text.strip() for text in texts[:count]]
    out += [""] * (count - len(out))
    blank = sum(1 for text in out if not text)
    if blank:
        warnings.append(f"{blank} of {count} {what} labels are blank; named {stem}<number>")
    return [text or f"{stem}{i + 1}" for i, text in enumerate(out)]


def _points(frames: np.ndarray, layout: _Layout) -> np.ndarray:
    """Point coordinates (n_frames, n_points, 3) in file units, NaN where missing."""
    block = frames[:, : 4 * layout.n_points].reshape(layout.n_frames, layout.n_points, 4)
    xyz = block[..., :3] if layout.is_float else block[..., :3] * layout.scale
    missing = (block[..., 3] < 0) | ~np.isfinite(xyz).all(axis=-1) | (xyz == 0).all(axis=-1)
    return np.where(missing[..., None], np.nan, xyz)


def _length_unit(params: Params, path: str, warnings: list[str]) -> tuple[float, str]:
    """Metres per POINT:UNITS unit, and the unit."""
    units = _strings(params, "POINT", "UNITS")
    unit = units[0].strip() if units else ""
    if not unit:
        warnings.append("POINT:UNITS missing; millimetres assumed")
        return LENGTH_UNITS_M["mm"], "mm"
    factor = LENGTH_UNITS_M.get(unit.lower())
    if factor is None:
        raise InputError(
            path, f"unknown length unit {unit!r} (expected mm, cm or m)", field="POINT:UNITS"
        )
    return factor, unit


@dataclass(frozen=True)
class _Markers:
    xyz: np.ndarray
    labels: tuple[str, ...]
    prefixes: tuple[str, ...]
    model_outputs: tuple[str, ...]


def _markers(
    frames: np.ndarray, layout: _Layout, params: Params, metres: float, warnings: list[str]
) -> _Markers:
    named = _named(_strings(params, "POINT", "LABELS"), layout.n_points, "P", "point", warnings)
    pairs = [split_label(text) for text in named]
    pairs = [(prefix, name or f"P{i + 1}") for i, (prefix, name) in enumerate(pairs)]
    outputs = {
        split_label(text)[1]
        for group in MODEL_OUTPUT_GROUPS
        for text in _strings(params, "POINT", group)
    }
    keep = [i for i, (_, name) in enumerate(pairs) if name not in outputs]
    prefixes = tuple(pairs[i][0] for i in keep)
    labels, repeated = unique_labels([pairs[i][1] for i in keep], prefixes)
    if repeated:
        warnings.append(f"duplicate marker labels suffixed _2, _3, …: {_listed(repeated)}")
    _warn_unprintable("marker labels", (f"{p}:{n}" if p else n for p, n in pairs), warnings)
    xyz = _points(frames, layout)[:, keep, :] * metres
    if xyz.size and np.isnan(xyz).all():
        warnings.append(
            "every marker sample is missing (negative residual, not finite or all zero)"
        )
    dropped = tuple(name for _, name in pairs if name in outputs)
    return _Markers(xyz, labels, prefixes, dropped)


# --------------------------------------------------------------------------- analog


def _padded(
    values: np.ndarray, n: int, default: float, what: str, warnings: list[str]
) -> np.ndarray:
    if values.size < n:
        warnings.append(f"{what} has {values.size} values for {n} channels; {default:g} assumed")
        values = np.concatenate([values, np.full(n - values.size, default)])
    return values[:n]


def _analog(
    frames: np.ndarray, layout: _Layout, params: Params, rate_hz: float, warnings: list[str]
) -> AnalogData:
    n = layout.n_channels
    raw = frames[:, 4 * layout.n_points :].reshape(layout.n_frames * layout.ratio, n)
    offset = _padded(_numbers(params, "ANALOG", "OFFSET"), n, 0.0, "ANALOG:OFFSET", warnings)
    if any(f.strip().upper() == "UNSIGNED" for f in _strings(params, "ANALOG", "FORMAT")):
        # Unsigned counts: integer samples and integer offsets above 32767 read as negative.
        if not layout.is_float:
            raw = np.where(raw < 0, raw + 65536, raw)
        offset_param = _get(params, "ANALOG", "OFFSET")
        if offset_param is not None and offset_param.kind == 2:
            offset = np.where(offset < 0, offset + 65536, offset)
    scale = _padded(_numbers(params, "ANALOG", "SCALE"), n, 1.0, "ANALOG:SCALE", warnings)
    gen_scale = _scalar(params, "ANALOG", "GEN_SCALE")
    factor = scale * (1.0 if gen_scale is None else gen_scale)
    names = _named(_strings(params, "ANALOG", "LABELS"), n, "analog", "analog", warnings)
    unique, repeated = unique_labels(["time_s", *names])  # time_s: analog_frame's time column
    if repeated:
        warnings.append(f"duplicate analog labels suffixed _2, _3, …: {_listed(repeated)}")
    invalid = ~(np.isfinite(offset) & np.isfinite(factor))
    if invalid.any():
        warnings.append(
            "ANALOG:OFFSET, SCALE or GEN_SCALE is not finite for channels "
            f"{_listed(np.array(unique[1:])[invalid])}; their samples are NaN"
        )
    with np.errstate(invalid="ignore"):  # inf · 0 and inf − inf: NaN, as the next line makes
        data = (raw - offset) * factor
    data = np.where(np.isfinite(data), data, np.nan)  # an infinite sample is no measurement
    units = [unit.strip() for unit in _strings(params, "ANALOG", "UNITS")[:n]]
    if len(units) < n:
        warnings.append(f"ANALOG:UNITS has {len(units)} entries for {n} channels")
        units += [""] * (n - len(units))
    _warn_unprintable("analog labels or units", [*unique[1:], *units], warnings)
    analog_rate = rate_hz * layout.ratio
    declared = _scalar(params, "ANALOG", "RATE")
    if n and declared and abs(declared - analog_rate) > 1e-3 * analog_rate:
        warnings.append(
            f"ANALOG:RATE ({declared:g} Hz) differs from the data layout ({analog_rate:g} Hz); "
            "the layout is used"
        )
    return AnalogData(unique[1:], tuple(units), analog_rate, data)


# --------------------------------------------------------------------------- force plates


@dataclass(frozen=True)
class _PlateSetup:
    number: int
    plate_type: int
    channels: tuple[int, ...]
    corners: np.ndarray
    origin: np.ndarray
    calibration: np.ndarray | None


def _per_plate(params: Params, name: str, shape: tuple[int, ...], used: int) -> np.ndarray | None:
    """FORCE_PLATFORM:<name> as (*shape, used), whatever dimensions it was stored with."""
    values = _numbers(params, "FORCE_PLATFORM", name)
    if values.size != math.prod(shape) * used:
        return None
    return values.reshape((*shape, used), order="F")


def _plate_count(params: Params, n_channels: int, warnings: list[str]) -> int:
    """FORCE_PLATFORM:USED when it is a count the analog channels can serve (6 or more each:
    plates sharing channels would multiply the memory per analog sample), else 0."""
    declared = _scalar(params, "FORCE_PLATFORM", "USED")
    if declared in (None, 0):
        return 0
    used = _whole(declared)
    if used is None or used < 0:
        warnings.append(f"FORCE_PLATFORM:USED ({_shown(declared)}) is not a count; no plates")
        return 0
    if 6 * used > n_channels:
        warnings.append(
            f"FORCE_PLATFORM:USED ({used}) plates need at least {6 * used} analog channels, the "
            f"file has {n_channels}; no plates"
        )
        return 0
    return used


def _plate_setups(
    params: Params, n_channels: int, metres: float, warnings: list[str]
) -> list[_PlateSetup]:
    used = _plate_count(params, n_channels, warnings)
    if used == 0:
        return []
    types = _numbers(params, "FORCE_PLATFORM", "TYPE")
    channel = _numbers(params, "FORCE_PLATFORM", "CHANNEL")
    corners = _per_plate(params, "CORNERS", (3, 4), used)
    origin = _per_plate(params, "ORIGIN", (3,), used)
    if types.size < used or channel.size % used or corners is None or origin is None:
        warnings.append("FORCE_PLATFORM: TYPE, CHANNEL, CORNERS or ORIGIN malformed; no plates")
        return []
    channel = channel.reshape(-1, used, order="F")
    calibration = _numbers(params, "FORCE_PLATFORM", "CAL_MATRIX")
    setups = []
    for i in range(used):
        number, plate_type = i + 1, _whole(float(types[i]))
        if plate_type not in (2, 3, 4):
            warnings.append(f"force plate {number}: type {types[i]:g} not supported; skipped")
            continue
        needed = 8 if plate_type == 3 else 6
        stored = tuple(_whole(float(c)) or 0 for c in channel[:needed, i])  # 1-based; 0: invalid
        if len(stored) < needed or not all(1 <= c <= n_channels for c in stored):
            shown = ", ".join(f"{c:g}" for c in channel[:, i])
            warnings.append(f"force plate {number}: analog channels ({shown}) invalid; skipped")
            continue
        if not (np.isfinite(corners[:, :, i]).all() and np.isfinite(origin[:, i]).all()):
            warnings.append(f"force plate {number}: CORNERS or ORIGIN not finite; skipped")
            continue
        matrix = None
        if plate_type == 4:
            if calibration.size >= 36 * (i + 1):
                matrix = calibration[36 * i : 36 * (i + 1)].reshape(6, 6, order="F")
            else:
                warnings.append(f"force plate {number}: type 4 without CAL_MATRIX; read as type 2")
            if matrix is not None and not np.isfinite(matrix).all():
                warnings.append(f"force plate {number}: CAL_MATRIX not finite; skipped")
                continue
        channels = tuple(c - 1 for c in stored)
        setups.append(
            _PlateSetup(
                number=number,
                plate_type=plate_type,
                channels=channels,
                corners=corners[:, :, i].T * metres,
                origin=origin[:, i] * metres,
                calibration=matrix,
            )
        )
    return setups


def _moment_unit(unit: str) -> float | None:
    """N·m per unit of a moment channel (``Nmm``, ``N.mm``, ``ntmm``, ``Nm``, …), or None."""
    key = "".join(c for c in unit.lower() if c.isalpha())
    for suffix, factor in (("mm", 1e-3), ("cm", 1e-2), ("m", 1.0)):
        if key.endswith(suffix) and key[: -len(suffix)] in ("n", "nt", "newton"):
            return factor
    return None


def _moment_scale(
    setup: _PlateSetup, analog: AnalogData, metres: float, warnings: list[str]
) -> float:
    """N·m per unit of a six-channel plate's moments: N·(POINT:UNITS) after a CAL_MATRIX, else
    from the moment channel's unit."""
    if setup.calibration is not None:
        return metres
    unit = analog.units[setup.channels[3]]
    scale = _moment_unit(unit)
    if scale is None:
        warnings.append(
            f"force plate {setup.number}: moment unit {unit!r} unknown; N·(POINT:UNITS) assumed"
        )
        return metres
    return scale


def _plate_axes(corners: np.ndarray) -> np.ndarray | None:
    """Rotation whose columns are the plate's x, y, z axes in the lab, or None if degenerate."""
    x = corners[0] - corners[1]
    z = np.cross(x, corners[0] - corners[3])
    norm_x, norm_z = np.linalg.norm(x), np.linalg.norm(z)
    if not np.isfinite([norm_x, norm_z]).all() or norm_x < 1e-9 or norm_z < 1e-9 * norm_x**2:
        return None
    x = x / np.linalg.norm(x)
    z = z / np.linalg.norm(z)
    return np.column_stack([x, np.cross(z, x), z])


def _kistler_wrench(signals: np.ndarray, origin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Type 3: force (N) and moment (N·m) about the sensor-plane centre from 8 channels.

    Sensors at (±a, ±b), numbered 1 (+a, +b), 2 (−a, +b), 3 (−a, −b), 4 (+a, −b); ``origin`` is
    (a, b, depth of the sensor plane) in metres, a and b being distances whatever their sign.
    """
    a, b = abs(origin[0]), abs(origin[1])
    fx12, fx34, fy14, fy23, fz1, fz2, fz3, fz4 = signals.T
    force = np.column_stack([fx12 + fx34, fy14 + fy23, fz1 + fz2 + fz3 + fz4])
    moment = np.column_stack(
        [
            b * (fz1 + fz2 - fz3 - fz4),
            a * (fz2 + fz3 - fz1 - fz4),
            b * (fx34 - fx12) + a * (fy14 - fy23),
        ]
    )
    return force, moment


def _sensor_offset(setup: _PlateSetup) -> np.ndarray:
    """Sensor origin relative to the surface centre (m, plate axes), below the surface (z ≥ 0)."""
    if setup.plate_type == 3:
        return np.array([0.0, 0.0, abs(setup.origin[2])])
    return setup.origin if setup.origin[2] >= 0 else -setup.origin


def _centre_of_pressure(
    force: np.ndarray, moment: np.ndarray, centre: np.ndarray, normal: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """CoP on the surface and free moment, from force and moment about the surface centre.

    With M = d × F + T·n and d ⟂ n: n × M = d (n·F), hence d = n × M / (n·F).
    """
    normal_force = force @ normal
    loaded = np.abs(normal_force) >= COP_MIN_FORCE_N
    arm = np.full_like(force, np.nan)
    arm[loaded] = np.cross(normal, moment[loaded]) / normal_force[loaded, None]
    free = ((moment - np.cross(arm, force)) @ normal)[:, None] * normal
    return centre + arm, free


def _force_plate(
    setup: _PlateSetup, analog: AnalogData, metres: float, warnings: list[str]
) -> ForcePlate | None:
    axes = _plate_axes(setup.corners)
    if axes is None:
        warnings.append(f"force plate {setup.number}: degenerate CORNERS; skipped")
        return None
    signals = analog.data[:, list(setup.channels)]
    if setup.plate_type == 3:
        force, moment = _kistler_wrench(signals, setup.origin)
    else:
        six = signals if setup.calibration is None else signals @ setup.calibration.T
        force, moment = six[:, :3], six[:, 3:] * _moment_scale(setup, analog, metres, warnings)
    forces = force @ axes.T
    moments = moment @ axes.T + np.cross(axes @ _sensor_offset(setup), forces)
    centre = setup.corners.mean(axis=0)
    cop, free = _centre_of_pressure(forces, moments, centre, axes[:, 2])
    return ForcePlate(
        number=setup.number,
        plate_type=setup.plate_type,
        channels=setup.channels,
        corners=_frozen(setup.corners),
        centre=_frozen(centre),
        forces=_frozen(forces),
        moments=_frozen(moments),
        cop=_frozen(cop),
        free_moment=_frozen(free),
    )


# --------------------------------------------------------------------------- events


def _events(params: Params, warnings: list[str]) -> tuple[Event, ...]:
    declared = _scalar(params, "EVENT", "USED")
    if declared in (None, 0):
        return ()
    used = _whole(declared)
    if used is None or used < 0:
        warnings.append(f"EVENT:USED ({_shown(declared)}) is not a count; events skipped")
        return ()
    # (minutes, seconds) pairs, stored (2, n) or flattened; one writer stores plain seconds.
    times = _numbers(params, "EVENT", "TIMES")
    if times.size >= 2 * used:
        seconds = 60.0 * times[0 : 2 * used : 2] + times[1 : 2 * used : 2]
    elif times.size == used:
        warnings.append("EVENT:TIMES holds one value per event; read as seconds")
        seconds = times
    else:
        warnings.append(f"EVENT:TIMES has fewer than EVENT:USED ({used}) times; events skipped")
        return ()
    labels = [*_strings(params, "EVENT", "LABELS"), *[""] * used]
    contexts = [*_strings(params, "EVENT", "CONTEXTS"), *[""] * used]
    events = [Event(labels[i].strip(), contexts[i].strip(), float(seconds[i])) for i in range(used)]
    timeless = [event for event in events if not math.isfinite(event.time_s)]
    if timeless:
        warnings.append(
            f"{len(timeless)} events without a finite time skipped: "
            + _listed(f"{e.context} {e.label}".strip() for e in timeless)
        )
    _warn_unprintable("event labels or contexts",
                      [text for e in events for text in (e.label, e.context)], warnings)
    timed = [event for event in events if math.isfinite(event.time_s)]
    return tuple(sorted(timed, key=lambda event: event.time_s))


# --------------------------------------------------------------------------- reading


def _frozen(array: np.ndarray) -> np.ndarray:
    array = np.ascontiguousarray(array, dtype=np.float64)
    array.setflags(write=False)
    return array


def parse_c3d(data: bytes, path: str = "<bytes>") -> C3DRecording:
    """Decode the bytes of a C3D file; ``path`` names it in errors. Raises InputError."""
    warnings: list[str] = []
    processor = _check_file(data, path)
    header = _read_header(data, processor)
    params = _read_parameters(data, header, processor, path, warnings)
    layout = _layout(header, params, path, warnings)
    rate = _point_rate(header, params, path, warnings)
    metres, units = _length_unit(params, path, warnings)
    frames = _frames(data, layout, processor, path)
    markers = _markers(frames, layout, params, metres, warnings)
    analog = _analog(frames, layout, params, rate, warnings)
    setups = _plate_setups(params, layout.n_channels, metres, warnings)
    plates = [_force_plate(setup, analog, metres, warnings) for setup in setups]
    events = _events(params, warnings)
    return C3DRecording(
        path=path,
        rate_hz=rate,
        first_frame=layout.first_frame,
        markers=_frozen(markers.xyz),
        labels=markers.labels,
        prefixes=markers.prefixes,
        point_units=units,
        analog=replace(analog, data=_frozen(analog.data)),
        force_plates=tuple(plate for plate in plates if plate is not None),
        events=events,
        model_outputs=markers.model_outputs,
        warnings=tuple(warnings),
    )


def read_c3d(path: str | Path) -> C3DRecording:
    """Read a C3D file: markers (m), analog channels, force plates, events. Raises InputError."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise InputError(path, f"cannot read the file: {exc.strerror or exc}") from None
    return parse_c3d(data, str(path))


# --------------------------------------------------------------------------- marker sets


def detect_marker_set(
    labels: Collection[str], marker_sets: Mapping[str, Collection[str]]
) -> MarkerSetMatch:
    """The marker set sharing most labels with ``labels`` (compared case-insensitively).

    Ties go to the set missing fewer labels, then to the first name; ``name`` is None when no
    set shares a label. ``matched`` and ``unknown`` keep the recording's spelling.
    """
    observed = {label.upper() for label in labels}
    best: tuple[int, int, str] | None = None
    for name, set_labels in marker_sets.items():
        expected = {label.upper() for label in set_labels}
        shared = len(expected & observed)
        key = (-shared, len(expected) - shared, name)
        if shared and (best is None or key < best):
            best = key
    if best is None:
        return MarkerSetMatch(None, (), tuple(labels), ())
    name = best[2]
    expected = {label.upper() for label in marker_sets[name]}
    return MarkerSetMatch(
        name=name,
        matched=tuple(label for label in labels if label.upper() in expected),
        unknown=tuple(label for label in labels if label.upper() not in expected),
        missing=tuple(label for label in marker_sets[name] if label.upper() not in observed),
    )
