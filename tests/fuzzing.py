"""C3D fuzzing: deterministic mutants of C3D files, each read by a worker process under a time
and a memory limit, and the outcome classified.

Shared by ``tests/test_c3d_fuzz.py`` (short runs and the regression recipes of
``tests/data/fuzz/``) and ``bench/fuzz_c3d.py`` (a long run). A mutant is a source file and a list
of operations (JSON objects, see :func:`apply_ops`) drawn by :func:`mutation` from a seeded
generator. Operations on the parameter section name their record (``POINT:LABELS``) instead of a
byte offset, so that a recipe survives a change of the file's layout (the project's own writer
changes its output with ezc3d upgrades).

A pool of worker processes (this file run as a script) reads many mutants each; a mutant that
hangs or kills its worker costs only that worker, which is replaced. Outcomes (:data:`OUTCOMES`):

- ``ok``: loaded, the recording is consistent and its ``inspect --json`` summary is strict JSON;
- ``rejected``: an InputError, one printable line starting with the file's name;
- ``unclear``: an InputError that does not start with the file's name or is not one printable line;
- ``bad_result``: loaded, but inconsistent (shapes, non-finite rates or times, NaN in the JSON);
- ``crash``: any other exception, recorded with the innermost ``motiondb`` frame as its site;
- ``memory``: a MemoryError under the address-space limit (``RLIMIT_AS``);
- ``hang``: no answer within the time limit (the worker is killed);
- ``died``: the worker process ended (a signal, say) while reading the mutant.
"""

from __future__ import annotations

import json
import math
import os
import random
import resource
import select
import struct
import sys
import time
import traceback
from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

if __package__:  # imported as tests.fuzzing (the benchmarks)
    from .fuzz_pool import Worker, run_pool
else:  # imported as fuzzing (the tests) or run as the worker script: tests/ is on sys.path
    from fuzz_pool import Worker, run_pool

BLOCK = 512
INTEL, DEC, MIPS = 84, 85, 86
OUTCOMES = ("ok", "rejected", "unclear", "bad_result", "crash", "memory", "hang", "died")
FAILURES = OUTCOMES[2:]
"""Outcomes that are bugs of the reader."""
TIMEOUT_S = 10.0
MEMORY_MB = 3072
"""Address-space limit of a worker; importing numpy, pandas and pyarrow takes about 1.1 GB."""
READER = "motiondb.formats.c3d:parse_c3d"
"""The function fuzzed, ``module:name``, called as ``parse(data, path)``."""

Op = dict[str, Any]

# --------------------------------------------------------------------------- operations


def _signed(byte: int) -> int:
    return byte - 256 if byte > 127 else byte


def _section_start(data: bytes) -> int | None:
    """Offset of the parameter section, when the header points inside the file."""
    start = (data[0] - 1) * BLOCK if data else -1
    return start if start >= 0 and start + 4 <= len(data) else None


def _processor(data: bytes) -> int:
    start = _section_start(data)
    processor = data[start + 3] if start is not None else INTEL
    return processor if processor in (INTEL, DEC, MIPS) else INTEL


def _float_bytes(value: float | str, processor: int) -> bytes:
    """A 4-byte real as the processor stores it (DEC: VAX F, 4× the IEEE value, words swapped)."""
    number = float(value)
    scaled = number * 4.0 if processor == DEC else number
    if math.isfinite(scaled) and abs(scaled) > 3.4028234663852886e38:
        scaled = math.copysign(math.inf, scaled)
    if processor == MIPS:
        return struct.pack(">f", scaled)
    raw = struct.pack("<f", scaled)
    return raw[2:] + raw[:2] if processor == DEC else raw


def _int16_format(processor: int) -> str:
    return ">h" if processor == MIPS else "<h"


@dataclass(frozen=True)
class Record:
    """A group (``key`` ``"POINT"``) or parameter (``"POINT:USED"``) record of a parameter section.

    ``offset_at`` is where its int16 offset to the next record lies; a parameter's type byte
    follows it, then the dimension count, the dimensions and the data at ``data_at``.
    """

    key: str
    at: int
    offset_at: int
    kind: int | None = None
    dims: tuple[int, ...] = ()
    data_at: int = 0

    @property
    def elements(self) -> int:
        """Number of data elements (bytes of text for a character parameter)."""
        return math.prod(self.dims) if self.dims else 1


def scan_records(data: bytes) -> list[Record]:
    """The records reachable from the section start by their offsets (leniently: stops at the
    first record that does not fit)."""
    start = _section_start(data)
    if start is None:
        return []
    int16 = _int16_format(_processor(data))
    found: list[tuple[int, int, str, int]] = []
    pos = start + 4
    while pos + 4 <= len(data):
        name_len, group_id = abs(_signed(data[pos])), _signed(data[pos + 1])
        offset_at = pos + 2 + name_len
        if name_len == 0 or group_id == 0 or offset_at + 2 > len(data):
            break
        name = data[pos + 2 : offset_at].decode("latin-1").strip().upper()
        found.append((pos, group_id, name, offset_at))
        offset = struct.unpack_from(int16, data, offset_at)[0]
        if offset <= 0:
            break
        pos = offset_at + offset
    groups: dict[int, str] = {}
    for _, group_id, name, _ in found:
        if group_id < 0:
            groups.setdefault(-group_id, name)  # the first definition: stable under mutation
    records = []
    for pos, group_id, name, offset_at in found:
        if group_id < 0:
            records.append(Record(name, pos, offset_at))
            continue
        key = f"{groups.get(group_id, str(group_id))}:{name}"
        head = offset_at + 2
        if head + 2 > len(data):
            records.append(Record(key, pos, offset_at))
            continue
        dims = tuple(data[head + 2 : head + 2 + data[head + 1]])
        records.append(Record(key, pos, offset_at, _signed(data[head]), dims, head + 2 + len(dims)))
    return records


def _whole(value: Any, bits: int) -> int:
    """``value`` as a two's-complement integer of ``bits`` bits (non-finite values give 0)."""
    number = float(value)
    return (int(number) if math.isfinite(number) else 0) % (1 << bits)


def _element(value: Any, kind: int | None, processor: int) -> bytes:
    """One data element of a parameter of type ``kind`` (a byte when the type is unknown)."""
    if kind == 4:
        return _float_bytes(value, processor)
    if kind == 2:
        return struct.pack(">H" if processor == MIPS else "<H", _whole(value, 16))
    return bytes([_whole(value, 8)])


def _record_bytes(data: bytes, op: Op) -> tuple[int, bytes] | None:
    """Where and what an ``op: record`` writes, or None when the record is not in the file."""
    record = next((r for r in scan_records(data) if r.key == op["record"]), None)
    if record is None:
        return None
    field, index, value = op["field"], op.get("index", 0), op["value"]
    processor = _processor(data)
    if field in ("name_len", "group_id", "kind"):
        at = {"name_len": record.at, "group_id": record.at + 1, "kind": record.offset_at + 2}
        return at[field], struct.pack("b", value)
    if field == "name_char":
        return record.at + 2 + index, bytes([value])
    if field == "offset":
        return record.offset_at, struct.pack(_int16_format(processor), value)
    if field == "n_dims":
        return record.offset_at + 3, bytes([value])
    if field == "dim":
        return record.offset_at + 4 + index, bytes([value])
    if record.kind is None:
        return None
    size = 1 if record.kind not in (1, 2, 4) else record.kind
    return record.data_at + index * size, _element(value, record.kind, processor)


def _data_offset(data: bytes) -> int:
    """Offset of the data section the header declares (0 for a file without a header)."""
    if len(data) < 18:
        return 0
    order = ">H" if _processor(data) == MIPS else "<H"
    return max(struct.unpack_from(order, data, 16)[0] - 1, 0) * BLOCK


def _as_floats(data: bytes, op: Op) -> bytes:
    """``field: float``: an integer parameter stored as floats (its values kept, element
    ``index`` set to ``value``), as some writers store counts. The record grows, its offset
    with it, and as many bytes before the data section (the parameter section's padding) are
    dropped, so that nothing else moves."""
    record = next((r for r in scan_records(data) if r.key == op["record"]), None)
    if record is None or record.kind not in (1, 2) or not 0 <= op["index"] < record.elements:
        return data
    processor, size = _processor(data), record.kind
    end = record.data_at + size * record.elements
    if end > len(data):
        return data
    form = "b" if size == 1 else _int16_format(processor)
    values: list[float | str] = [struct.unpack_from(form, data, at)[0]
                                 for at in range(record.data_at, end, size)]
    values[op["index"]] = op["value"]
    encoded = b"".join(_float_bytes(v, processor) for v in values)
    growth = len(encoded) - (end - record.data_at)
    offset = struct.unpack_from(_int16_format(processor), data, record.offset_at)[0]
    out = bytearray(data)
    if offset != 0:
        out[record.offset_at : record.offset_at + 2] = struct.pack(
            _int16_format(processor), max(min(offset + growth, 32767), -32768))
    out[record.offset_at + 2] = 4
    out[record.data_at : end] = encoded
    data_start = _data_offset(data)
    if data_start >= end:
        del out[data_start : data_start + growth]
    return bytes(out)


def _position(data: bytes, op: Op, key: str) -> int:
    """``op[key]`` from ``op["base"]``: the file, the parameter or data section, or the end."""
    base = op.get("base", "file")
    if base == "parameters":
        origin = _section_start(data) or 0
    elif base == "data":
        origin = _data_offset(data)
    else:
        origin = len(data) if base == "end" else 0
    return min(max(origin + op[key], 0), len(data))


def _write(buffer: bytearray, at: int, content: bytes) -> None:
    """Overwrite bytes from ``at``; what would lie past the end is dropped."""
    content = content[: max(len(buffer) - at, 0)]
    buffer[at : at + len(content)] = content


def _header_word(buffer: bytearray, op: Op) -> None:
    order = ">H" if _processor(buffer) == MIPS else "<H"
    _write(buffer, 2 * (op["word"] - 1), struct.pack(order, op["value"]))


def _apply(buffer: bytearray, op: Op) -> bytearray:
    kind = op["op"]
    if kind == "header_word":
        _header_word(buffer, op)
    elif kind == "header_float":
        _write(buffer, 2 * (op["word"] - 1), _float_bytes(op["value"], _processor(buffer)))
    elif kind == "section":
        start = _section_start(buffer)
        if start is not None:
            _write(buffer, start + op["byte"], bytes([op["value"]]))
    elif kind == "record" and op["field"] == "float":
        buffer = bytearray(_as_floats(bytes(buffer), op))
    elif kind == "record":
        found = _record_bytes(bytes(buffer), op)
        if found is not None:
            _write(buffer, *found)
    elif kind == "write":
        _write(buffer, _position(buffer, op, "at"), bytes.fromhex(op["hex"]))
    elif kind == "copy":
        source = _position(buffer, op, "from")
        _write(buffer, _position(buffer, op, "to"), bytes(buffer[source : source + op["size"]]))
    elif kind == "insert":
        at = _position(buffer, op, "at")
        buffer[at:at] = bytes.fromhex(op["hex"])
    elif kind == "delete":
        at = _position(buffer, op, "at")
        del buffer[at : at + op["size"]]
    elif kind == "truncate":
        del buffer[_position(buffer, op, "size") :]
    else:
        raise ValueError(f"unknown mutation operation {kind!r}")
    return buffer


def apply_ops(data: bytes, ops: Iterable[Op]) -> bytes:
    """The mutant: ``ops`` applied in order to a copy of ``data``.

    Operations (``op`` key; ``value`` floats may be ``"nan"``, ``"inf"``, ``"-inf"``):

    - ``header_word``: uint16 ``value`` at 1-based header ``word`` (the file's byte order);
    - ``header_float``: a real at ``word`` 7 (scale) or 11 (frame rate);
    - ``section``: ``value`` at ``byte`` 0–3 of the parameter section (3: processor type);
    - ``record``: a field of the first record named ``record`` (``"POINT"``, ``"POINT:USED"``):
      ``name_len``, ``group_id``, ``name_char`` (``index``), ``offset``, ``kind``, ``n_dims``,
      ``dim`` (``index``) or ``data`` (element ``index``, encoded as the record's type says),
      or ``float`` (an integer parameter stored as floats, see :func:`_as_floats`); nothing
      happens when the file has no such record;
    - ``write`` (``at``, ``hex``), ``copy`` (``from``, ``to``, ``size``), ``insert`` (``at``,
      ``hex``), ``delete`` (``at``, ``size``), ``truncate`` (``size``): raw bytes, offsets relative
      to ``base`` (``file``, the default; ``parameters``; ``data``; ``end``), clamped to the file.
    """
    buffer = bytearray(data)
    for op in ops:
        buffer = _apply(buffer, op)
    return bytes(buffer)


# --------------------------------------------------------------------------- mutation generator

U16 = (0, 1, 2, 3, 4, 127, 128, 255, 256, 511, 16383, 32766, 32767, 32768, 32769, 65534, 65535)
I16 = (0, 1, -1, 2, -2, 6, 127, 128, 255, 256, 1000, 10000, 32767, -32768)
I8 = (0, 1, -1, 2, 6, 64, 127, -128)
FLOATS: tuple[float | str, ...] = (
    "nan", "inf", "-inf", 0.0, -0.0, -1.0, 1.0, 0.5, 2.5, 1e-45, 1e-38, -1e-3, 65535.0,
    65536.0, 1e9, 3.4e38, -3.4e38,
)
CHARS = (0x00, 0x01, 0x07, 0x08, 0x09, 0x0A, 0x0D, 0x1B, 0x7F, 0x80, 0xA0, 0xFF, 0x3A, 0x20)
TARGETS = frozenset(
    f"{group}:{name}"
    for group, names in {
        "POINT": "USED FRAMES RATE SCALE DATA_START UNITS LABELS LABELS2 DESCRIPTIONS ANGLES "
        "FORCES",
        "ANALOG": "USED RATE SCALE GEN_SCALE OFFSET LABELS UNITS FORMAT",
        "FORCE_PLATFORM": "USED TYPE CHANNEL CORNERS ORIGIN CAL_MATRIX ZERO",
        "EVENT": "USED TIMES LABELS CONTEXTS",
        "SUBJECTS": "USED NAMES LABEL_PREFIXES",
    }.items()
    for name in names.split()
)
"""Parameters the reader uses: most record mutations aim at them."""


@dataclass(frozen=True)
class Source:
    """A file to mutate: its name in recipes, its bytes and its parameter records."""

    name: str
    data: bytes
    records: tuple[Record, ...]

    @classmethod
    def of(cls, name: str, data: bytes) -> Source:
        """A source with its records scanned."""
        return cls(name, data, tuple(scan_records(data)))

    @property
    def data_start(self) -> int:
        """Offset of the data section the header declares (0 for a file without a header)."""
        return _data_offset(self.data)


def _u16(rng: random.Random, source: Source, word: int) -> int:
    order = ">H" if _processor(source.data) == MIPS else "<H"
    fits = len(source.data) >= 2 * word
    current = struct.unpack_from(order, source.data, 2 * (word - 1))[0] if fits else 0
    choices = (*U16, current + 1, current - 1, 2 * current, current // 2, rng.randrange(65536))
    return rng.choice(choices) % 65536


def _float(rng: random.Random) -> float | str:
    if rng.random() < 0.8:
        return rng.choice(FLOATS)
    return rng.choice((-1, 1)) * 10 ** rng.uniform(-45, 38)


def _value(rng: random.Random, kind: int | None) -> float | str | int:
    if kind == 4:
        return _float(rng)
    if kind == 2:
        return rng.choice((*I16, rng.randrange(-32768, 32768)))
    if kind == 1:
        return rng.choice(I8)
    return rng.choice((*CHARS, rng.randrange(256)))


def _record(
    rng: random.Random, source: Source, accept: Callable[[Record], bool] = lambda r: True
) -> Record | None:
    records = [r for r in source.records if accept(r)]
    targets = [r for r in records if r.key in TARGETS]
    pool = targets if targets and rng.random() < 0.75 else records
    return rng.choice(pool) if pool else None


def _is_parameter(record: Record) -> bool:
    return record.kind is not None


def _is_text(record: Record) -> bool:
    return record.kind == -1 and record.elements > 0


def _header_words(rng: random.Random, source: Source) -> list[Op]:
    """Header counts: points, analog words, first and last frame, gap, data start, ratio."""
    word = rng.choice((2, 3, 4, 5, 6, 9, 10))
    return [{"op": "header_word", "word": word, "value": _u16(rng, source, word)}]


def _absurd_counts(rng: random.Random, source: Source) -> list[Op]:
    """Several header counts at once near their maximum."""
    words = rng.sample((2, 3, 5, 10), rng.randint(2, 4))
    return [{"op": "header_word", "word": w, "value": rng.choice((32767, 65534, 65535))}
            for w in words]


def _header_floats(rng: random.Random, source: Source) -> list[Op]:
    return [{"op": "header_float", "word": rng.choice((7, 11)), "value": _float(rng)}]


def _header_bytes(rng: random.Random, source: Source) -> list[Op]:
    """The parameter block pointer or the C3D key."""
    value = rng.choice((0, 1, 2, 3, 0x50, 127, 255, rng.randrange(256)))
    return [{"op": "write", "at": rng.randrange(2), "hex": f"{value:02x}"}]


def _section_bytes(rng: random.Random, source: Source) -> list[Op]:
    """The parameter section's first four bytes: block pointer, key, block count, processor."""
    value = rng.choice((0, 1, 2, 3, 0x50, INTEL, DEC, MIPS, 127, 128, 255, rng.randrange(256)))
    return [{"op": "section", "byte": rng.randrange(4), "value": value}]


def _record_data(rng: random.Random, source: Source) -> list[Op]:
    """A value of a parameter: NaN, infinities, huge or negative counts, odd bytes."""
    record = _record(rng, source, _is_parameter)
    if record is None:
        return []
    index = rng.randrange(record.elements + 1) if record.elements else 0
    return [{"op": "record", "record": record.key, "field": "data", "index": index,
             "value": _value(rng, record.kind)}]


def _record_retype(rng: random.Random, source: Source) -> list[Op]:
    """A parameter stored with another type (a count as a float, say), and a value of it."""
    record = _record(rng, source, _is_parameter)
    if record is None:
        return []
    kind = rng.choice([k for k in (-1, 1, 2, 4, 3, 0, -2) if k != record.kind])
    ops = [{"op": "record", "record": record.key, "field": "kind", "value": kind}]
    if kind in (-1, 1, 2, 4):
        ops.append({"op": "record", "record": record.key, "field": "data", "index": 0,
                    "value": _value(rng, kind)})
    return ops


COUNTS = frozenset(
    f"{group}:{name}"
    for group, names in {
        "POINT": ("USED", "FRAMES", "RATE", "SCALE", "DATA_START"),
        "ANALOG": ("USED", "RATE", "GEN_SCALE", "SCALE", "OFFSET"),
        "FORCE_PLATFORM": ("USED", "TYPE", "CHANNEL"),
        "EVENT": ("USED", "TIMES"),
    }.items()
    for name in names
)
"""Counts, rates, scales and indices: stored as floats by some writers."""
ODD_NUMBERS: tuple[float | str, ...] = (
    "nan", "inf", "-inf", -1.0, -1e9, 0.5, 1e-45, 1e9, 3.4e38, 65536.0, 1e5
)


def _float_count(rng: random.Random, source: Source) -> list[Op]:
    """A count, rate or index stored as a float holding NaN, an infinity, a fraction or a huge
    or negative value."""
    record = _record(rng, source, lambda r: r.key in COUNTS and r.kind in (1, 2, 4))
    if record is None or not record.elements:
        return []
    field = "data" if record.kind == 4 else "float"
    return [{"op": "record", "record": record.key, "field": field,
             "index": rng.randrange(record.elements), "value": rng.choice(ODD_NUMBERS)}]


def _record_dims(rng: random.Random, source: Source) -> list[Op]:
    """The dimension count or one dimension (0 widths, 255, …)."""
    record = _record(rng, source, _is_parameter)
    if record is None:
        return []
    value = rng.choice((0, 1, 2, 3, 7, 127, 128, 255, rng.randrange(256)))
    if record.dims and rng.random() < 0.7:
        return [{"op": "record", "record": record.key, "field": "dim",
                 "index": rng.randrange(len(record.dims)), "value": value}]
    return [{"op": "record", "record": record.key, "field": "n_dims", "value": value}]


def _absurd_dims(rng: random.Random, source: Source) -> list[Op]:
    """Many dimensions, the first of them 0 (a text of no width) or large."""
    record = _record(rng, source, _is_parameter)
    if record is None:
        return []
    n_dims = rng.randint(2, 12)
    dims = [rng.choice((0, 0, 1, 255)), *(rng.choice((255, 128, rng.randrange(256)))
                                          for _ in range(n_dims - 1))]
    return [{"op": "record", "record": record.key, "field": "n_dims", "value": n_dims},
            *({"op": "record", "record": record.key, "field": "dim", "index": i, "value": d}
              for i, d in enumerate(dims))]


def _record_offset(rng: random.Random, source: Source) -> list[Op]:
    """A record's offset to the next record."""
    record = _record(rng, source)
    if record is None:
        return []
    return [{"op": "record", "record": record.key, "field": "offset",
             "value": rng.choice((*I16, rng.randrange(-32768, 32768)))}]


def _record_head(rng: random.Random, source: Source) -> list[Op]:
    """A record's name length, group id or a character of its name."""
    record = _record(rng, source)
    if record is None:
        return []
    field = rng.choice(("name_len", "group_id", "name_char"))
    if field == "name_char":
        return [{"op": "record", "record": record.key, "field": field, "index": 0,
                 "value": rng.choice(CHARS)}]
    return [{"op": "record", "record": record.key, "field": field, "value": rng.choice(I8)}]


def _label_chars(rng: random.Random, source: Source) -> list[Op]:
    """Control characters, non-ASCII bytes, colons and blanks in a text parameter."""
    record = _record(rng, source, _is_text)
    if record is None:
        return []
    return [{"op": "record", "record": record.key, "field": "data",
             "index": rng.randrange(record.elements), "value": rng.choice(CHARS)}
            for _ in range(rng.randint(1, 4))]


def _data_values(rng: random.Random, source: Source) -> list[Op]:
    """NaN, infinities and huge values in the data section (coordinates, residuals, analog)."""
    size = len(source.data) - source.data_start
    if size < 4:
        return []
    processor = _processor(source.data)
    return [{"op": "write", "base": "data", "at": 4 * rng.randrange(size // 4),
             "hex": _float_bytes(_float(rng), processor).hex()}
            for _ in range(rng.randint(1, 8))]


def _truncate(rng: random.Random, source: Source) -> list[Op]:
    size = len(source.data)
    choices = (rng.randrange(size + 1), rng.randrange(0, size + 1, BLOCK), size - 1,
               rng.randrange(min(size, 3 * BLOCK) + 1), source.data_start + rng.randrange(64))
    return [{"op": "truncate", "size": max(rng.choice(choices), 0)}]


def _byte_flips(rng: random.Random, source: Source) -> list[Op]:
    """Random bits flipped, mostly in the header and parameter section."""
    size = len(source.data)
    if not size:
        return []
    ops = []
    for _ in range(rng.randint(1, 16)):
        head = max(source.data_start, BLOCK)
        at = rng.randrange(min(head, size)) if rng.random() < 0.7 else rng.randrange(size)
        flipped = source.data[at] ^ (1 << rng.randrange(8))
        ops.append({"op": "write", "at": at, "hex": f"{flipped:02x}"})
    return ops


def _splice(rng: random.Random, source: Source) -> list[Op]:
    """A block (or a random range) copied over another one."""
    size = len(source.data)
    blocks = size // BLOCK
    if blocks >= 2 and rng.random() < 0.6:
        return [{"op": "copy", "from": BLOCK * rng.randrange(blocks),
                 "to": BLOCK * rng.randrange(blocks), "size": BLOCK}]
    if size < 2:
        return []
    return [{"op": "copy", "from": rng.randrange(size), "to": rng.randrange(size),
             "size": rng.randint(1, 1024)}]


def _shift(rng: random.Random, source: Source) -> list[Op]:
    """Bytes inserted into or deleted from the parameter section (every later offset moves)."""
    at = rng.randrange(4, 2 * BLOCK)
    if rng.random() < 0.5:
        return [{"op": "delete", "base": "parameters", "at": at, "size": rng.randint(1, 8)}]
    content = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
    return [{"op": "insert", "base": "parameters", "at": at, "hex": content.hex()}]


def _extend(rng: random.Random, source: Source) -> list[Op]:
    """Garbage after the last frame."""
    content = bytes(rng.randrange(256) for _ in range(rng.randint(1, 2048)))
    return [{"op": "insert", "base": "end", "at": 0, "hex": content.hex()}]


STRATEGIES: tuple[tuple[Callable[[random.Random, Source], list[Op]], int], ...] = (
    (_header_words, 10),
    (_absurd_counts, 3),
    (_header_floats, 6),
    (_header_bytes, 2),
    (_section_bytes, 3),
    (_record_data, 18),
    (_record_retype, 6),
    (_float_count, 10),
    (_record_dims, 8),
    (_absurd_dims, 4),
    (_record_offset, 5),
    (_record_head, 4),
    (_label_chars, 8),
    (_data_values, 5),
    (_truncate, 5),
    (_byte_flips, 6),
    (_splice, 3),
    (_shift, 2),
    (_extend, 1),
)
"""Mutation strategies and their weights."""


def mutation(rng: random.Random, source: Source) -> list[Op]:
    """One to three strategies' operations (never none)."""
    functions, weights = zip(*STRATEGIES, strict=True)
    ops: list[Op] = []
    for _ in range(rng.choice((1, 1, 1, 2, 2, 3))):
        while not (found := rng.choices(functions, weights)[0](rng, source)):
            pass
        ops += found
    return ops


@dataclass(frozen=True)
class Case:
    """One mutant: ``ops`` applied to the source named ``source``; ``id`` is its number in a run."""

    id: int
    source: str
    ops: tuple[Op, ...]

    @property
    def path(self) -> str:
        """The name the reader is given (and every rejection must start with)."""
        return f"{self.source}#{self.id}"


def campaign(sources: Sequence[Source], count: int, seed: int) -> list[Case]:
    """``count`` cases over ``sources`` in turn; case ``i`` depends only on ``seed`` and ``i``."""
    cases = []
    for i in range(count):
        source = sources[i % len(sources)]
        rng = random.Random(f"c3d-fuzz/{seed}/{i}")
        cases.append(Case(i, source.name, tuple(mutation(rng, source))))
    return cases


# --------------------------------------------------------------------------- sources


def shared_sources(root: Path) -> dict[str, Path]:
    """Every C3D file under ``root`` (``../shared/data/c3d``), by its path relative to it."""
    return {p.relative_to(root).as_posix(): p for p in sorted(root.rglob("*.c3d"))}


def writer_source() -> bytes:
    """A small C3D written by the project's writer: two prefixed subjects and an unprefixed
    marker, a gap, an EMG channel, a type-2 force plate, two events (Intel, float storage)."""
    import numpy as np

    from motiondb.formats.c3d_writer import AnalogChannel, ForcePlate, c3d_bytes

    n, ratio, rate = 12, 5, 100.0
    t = np.arange(n)[:, None] / rate
    offsets = np.array([[0.1, 0.2, 1.0], [0.3, 0.2, 1.0], [0.1, -0.5, 0.9], [0.3, -0.5, 0.9],
                        [1.0, 0.0, 0.8]])
    points = offsets[None] + np.stack([t, 0.5 * t, 0.0 * t], axis=-1)
    points[3:5, 1] = np.nan
    s = np.arange(n * ratio) / (n * ratio - 1)
    corners = np.array([[0.3, 0.2, 0.0], [-0.3, 0.2, 0.0], [-0.3, -0.2, 0.0], [0.3, -0.2, 0.0]])
    fz = 3200.0 * s * (1.0 - s)
    plate = ForcePlate(
        corners=corners,
        origin=np.array([0.001, -0.001, 0.04]),
        force_n=np.column_stack([0.1 * fz, -0.05 * fz, fz]),
        cop_m=np.column_stack([0.1 * s - 0.05, 0.02 * s, 0.0 * s]),
        tz_nm=2.0 * s * (1.0 - s),
    )
    return c3d_bytes(
        rate_hz=rate,
        labels=["Ann:LASI", "Ann:RASI", "Bob:LASI", "Bob:RASI", "cup1"],
        points_m=points,
        analog_rate_hz=rate * ratio,
        analogs=[AnalogChannel("EMG.TA", "V", 1e-3 * s)],
        force_plates=[plate],
        events=[("Foot Strike", "Left", 0.03), ("Foot Off", "Right", 0.07)],
        subject_names=["Ann", "Bob"],
    )


# --------------------------------------------------------------------------- reading one mutant


def _site(exc: BaseException) -> tuple[str, str]:
    """Innermost frame in the motiondb package (``c3d.py _rate_ratio``) and the line's text."""
    import motiondb

    package = str(Path(motiondb.__file__).parent)
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if f.filename.startswith(package)]
    frame = frames[-1] if frames else traceback.extract_tb(exc.__traceback__)[-1]
    name = Path(frame.filename).relative_to(package).as_posix() if frames else Path(
        frame.filename).name
    return f"{name} {frame.name}: {type(exc).__name__}", f"line {frame.lineno}: {frame.line}"


def _clean(text: str) -> bool:
    return text.isprintable()


def recording_problems(recording: Any) -> list[str]:
    """What is inconsistent in a loaded :class:`~motiondb.formats.c3d.C3DRecording` (empty when
    sane)."""
    import numpy as np

    n_frames, n_labels = recording.n_frames, len(recording.labels)
    analog = recording.analog
    n_samples = analog.data.shape[0]
    checks = {
        "rate_hz not finite and positive": math.isfinite(recording.rate_hz)
        and recording.rate_hz > 0,
        "no frames": n_frames > 0,
        "markers not (frames, labels, 3)": recording.markers.shape == (n_frames, n_labels, 3),
        "one prefix per label": len(recording.prefixes) == n_labels,
        "labels repeat within a prefix": len(set(zip(recording.prefixes, recording.labels,
                                                     strict=True))) == n_labels,
        "infinite marker coordinates": not np.isinf(recording.markers).any(),
        "marker samples partly missing": bool(
            (np.isnan(recording.markers).all(-1) == np.isnan(recording.markers).any(-1)).all()
        ),
        "frame times not finite": bool(np.isfinite(recording.times).all()),
        "analog rate not finite and positive": math.isfinite(analog.rate_hz)
        and analog.rate_hz > 0,
        "analog data not (samples, channels)": analog.data.ndim == 2
        and analog.data.shape[1] == len(analog.labels) == len(analog.units),
        "analog samples not a whole number per frame": not analog.labels
        or n_samples % n_frames == 0,
        "analog times not finite": bool(np.isfinite(recording.analog_times).all()),
        "force plate arrays not (samples, 3)": all(
            a.shape == (n_samples, 3)
            for p in recording.force_plates
            for a in (p.forces, p.moments, p.cop, p.free_moment)
        ),
        "force plate geometry not finite": all(
            np.isfinite(p.corners).all() and np.isfinite(p.centre).all()
            for p in recording.force_plates
        ),
        "event times not finite": all(math.isfinite(e.time_s) for e in recording.events),
        "warnings not printable": all(_clean(w) for w in recording.warnings),
    }
    return [problem for problem, ok in checks.items() if not ok]


def classify(
    parse: Callable[[bytes, str], Any],
    data: bytes,
    path: str,
    marker_sets: Mapping[str, tuple[str, ...]],
) -> dict[str, str]:
    """Read ``data`` as the file ``path`` with ``parse`` and render the ``inspect`` summary
    (JSON and text); returns ``outcome`` (of :data:`OUTCOMES`), ``site`` and ``message`` (the
    error, or the warnings of a loaded file joined by `` | ``)."""
    from motiondb.errors import InputError
    from motiondb.formats.c3d_summary import format_summary, inspect_summary

    try:
        recording = parse(data, path)
    except InputError as exc:
        message = str(exc)
        clear = message.startswith(f"{path}: ") and _clean(message)
        return {"outcome": "rejected" if clear else "unclear", "site": "", "message": message}
    except MemoryError as exc:
        site, line = _site(exc)
        return {"outcome": "memory", "site": site, "message": line}
    except Exception as exc:  # the point of fuzzing: any other exception is a finding
        site, line = _site(exc)
        return {"outcome": "crash", "site": site, "message": f"{line}; {exc}"}
    try:
        summary = inspect_summary(recording, marker_sets)
        text = format_summary(summary)
    except Exception as exc:
        site, line = _site(exc)
        return {"outcome": "crash", "site": site, "message": f"{line}; {exc}"}
    problems = recording_problems(recording)
    try:
        json.dumps(summary, allow_nan=False)
    except ValueError:
        problems.append("inspect --json is not strict JSON (NaN or Infinity)")
    if not all(_clean(line) for line in text.splitlines()):
        problems.append("inspect text holds control characters")
    if problems:
        return {"outcome": "bad_result", "site": problems[0], "message": "; ".join(problems)}
    return {"outcome": "ok", "site": "", "message": " | ".join(recording.warnings)}


def _worker() -> None:
    """Worker loop: the memory limit, the reader and the sources (name → path) on the first
    line, then one case per line; answers ``"ready"`` once, then one JSON object per case.

    The limit is set before anything but the standard library is imported."""
    setup = json.loads(sys.stdin.readline())
    limit = setup["memory_mb"] * 2**20
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    import importlib

    from motiondb.formats.c3d_summary import marker_set_labels

    module, name = setup["reader"].split(":")
    parse = getattr(importlib.import_module(module), name)
    sources = setup["sources"]
    marker_sets = marker_set_labels()
    cache: dict[str, bytes] = {}
    print('"ready"', flush=True)
    for line in sys.stdin:
        case = json.loads(line)
        if case["source"] not in cache:
            cache[case["source"]] = Path(sources[case["source"]]).read_bytes()
        try:
            mutant = apply_ops(cache[case["source"]], case["ops"])
        except Exception:  # a bug of the fuzzer itself, not of the reader
            print(json.dumps({"fuzzer_error": traceback.format_exc()}), flush=True)
            continue
        started = time.perf_counter()
        verdict = classify(parse, mutant, f"{case['source']}#{case['id']}", marker_sets)
        verdict["seconds"] = time.perf_counter() - started
        print(json.dumps(verdict), flush=True)


# --------------------------------------------------------------------------- worker pool


@dataclass(frozen=True)
class Result:
    """What reading one case gave; ``seconds`` is the read's wall-clock time."""

    case: Case
    outcome: str
    site: str = ""
    message: str = ""
    seconds: float = 0.0


class _Worker(Worker[Case, Result]):
    """A worker process reading mutants of ``sources`` with ``reader``."""

    def __init__(self, sources: Mapping[str, Path], memory_mb: int, reader: str) -> None:
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
        super().__init__([sys.executable, __file__, "worker"], env)
        setup = {"memory_mb": memory_mb, "reader": reader,
                 "sources": {k: str(v) for k, v in sources.items()}}
        self.stdin.write(json.dumps(setup) + "\n")
        self.stdin.flush()
        started = select.select([self.stdout], [], [], 300)[0]
        if not started or self.stdout.readline() != '"ready"\n':
            self.process.kill()
            raise RuntimeError(f"fuzz worker {self.process.pid} did not start")

    def request(self, case: Case) -> dict[str, Any]:
        return {"id": case.id, "source": case.source, "ops": list(case.ops)}

    def result(self, case: Case, answer: dict[str, Any]) -> Result:
        if "fuzzer_error" in answer:
            raise RuntimeError(f"fuzzer error on case {case}: {answer['fuzzer_error']}")
        return Result(case, answer["outcome"], answer["site"], answer["message"],
                      answer["seconds"])

    def lost(self, case: Case, outcome: str, detail: str) -> Result:
        return Result(case, outcome, detail)


def run_cases(
    cases: Iterable[Case],
    sources: Mapping[str, Path],
    *,
    workers: int = 2,
    timeout_s: float = TIMEOUT_S,
    memory_mb: int = MEMORY_MB,
    reader: str = READER,
) -> list[Result]:
    """Read every case with ``reader`` in a pool of ``workers`` processes, each limited to
    ``memory_mb`` of address space; results in case order.

    A case over ``timeout_s`` is a hang and one ending its process a death: the worker is killed
    and replaced, the other workers go on.
    """
    start = partial(_Worker, sources, memory_mb, reader)
    return run_pool(cases, start, workers=workers, timeout_s=timeout_s)


def tally(results: Iterable[Result]) -> dict[str, int]:
    """Number of results per outcome, every outcome listed."""
    counts = Counter(r.outcome for r in results)
    return {outcome: counts[outcome] for outcome in OUTCOMES}


def failure_sites(results: Iterable[Result]) -> dict[tuple[str, str], list[Result]]:
    """Failed results grouped by (outcome, site), most frequent first."""
    groups: dict[tuple[str, str], list[Result]] = {}
    for result in results:
        if result.outcome in FAILURES:
            groups.setdefault((result.outcome, result.site), []).append(result)
    return dict(sorted(groups.items(), key=lambda item: -len(item[1])))


if __name__ == "__main__" and sys.argv[1:] == ["worker"]:
    _worker()
