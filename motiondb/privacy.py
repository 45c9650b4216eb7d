"""The privacy gate: one scan that every public output passes before it is written.

What must never be published:

* a subject's **private values**: every value under ``private:`` in ``subjects/<id>.yaml``
  (text, numbers, dates as written, at any depth), found whatever the letter case (Unicode
  case folding after NFKC normalisation, so ``MÜLLER`` matches ``Müller``) and also in the
  spellings outputs give them: JSON ``\\u`` escapes, HTML entities, digits-only phone numbers.
  Text shorter than :data:`MIN_TEXT_LENGTH` and numbers with fewer than :data:`MIN_DIGITS`
  digits are not searched: they would match everywhere (keep them out of public fields);
* the bytes of a **withheld file**: a raw file that is not ``public`` (``protected``,
  ``internal``) and every recorded video (only anonymised versions are published), found by
  SHA-256 whatever the file is called.

:class:`Gate` checks text, files, Parquet tables (every text and integer column, the column
names and metadata; a finding names the table, column, row and its key) and DuckDB databases
(every table and view). The workflow's ``privacy`` rule runs it on the tables and every file
they list before the index and the site are built; the site checks each file before writing
it; the release checks each archive member. A finding stops that output with a
:class:`PrivacyError` naming where the value was found and whose value it is, never the value.
"""

from __future__ import annotations

import hashlib
import io
import json
import re
import unicodedata
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, AnyStr

import markupsafe
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from motiondb.db.tables import TABLES
from motiondb.errors import InputError, MotionDBError
from motiondb.files import sha256, write_atomic
from motiondb.raw.documents import read_yaml

MIN_TEXT_LENGTH = 3
MIN_DIGITS = 5
MAX_NEEDLE = 200  # longer private texts are searched by their first 200 characters
_CHUNK = 1 << 20
TEXT_SUFFIXES = frozenset({".html", ".js", ".json", ".css", ".csv", ".txt", ".md", ".yaml", ".yml",
                           ".xml", ".urdf", ".osim", ".sql", ".cff", ".svg", ".trc", ".mot", ".sto",
                           ""})
_PHONE = re.compile(r"^[+()\d\s./-]+$")


@dataclass(frozen=True)
class PrivateValue:
    """One private value: whose, which field, and the spellings searched for (normalised)."""

    subject: str
    field: str
    needles: tuple[str, ...]
    byte_needles: tuple[bytes, ...]
    number: int | None = None


@dataclass(frozen=True)
class Finding:
    """Where a private value or a withheld file's bytes were found."""

    where: str
    subject: str | None
    what: str

    def __str__(self) -> str:
        return f"{self.where}: {self.what}; not publishable"


class PrivacyError(MotionDBError):
    """Private values or withheld files found in an output; ``findings`` lists them all."""

    def __init__(self, findings: Sequence[Finding]) -> None:
        self.findings = tuple(findings)
        listing = "\n".join(f"  {f}" for f in self.findings[:50])
        more = f"\n  ... and {len(self.findings) - 50} more" if len(self.findings) > 50 else ""
        super().__init__(f"privacy gate: {len(self.findings)} finding(s):\n{listing}{more}")


def fold(text: str) -> str:
    """Text as it is compared: NFKC-normalised, case-folded."""
    return unicodedata.normalize("NFKC", text).casefold()


def _spellings(text: str) -> tuple[set[str], set[bytes]]:
    """How a private text may appear in an output: in text, as written, JSON-escaped,
    HTML-escaped (as the site's templates escape) and digits only (phone numbers), compared
    after :func:`fold`; in the bytes of binary files (C3D parameters, video metadata) in UTF-8
    and Latin-1, as written and in lower, upper and title case, compared ASCII-case-blind."""
    forms = {text, json.dumps(text)[1:-1], str(markupsafe.escape(text))}
    digits = re.sub(r"\D", "", text)
    if _PHONE.match(text) and len(digits) >= MIN_DIGITS:
        forms.add(digits)
    cases = {text, text.lower(), text.upper(), text.title()} | ({digits} & forms)
    raw = {case.encode(encoding, "ignore").lower()[:MAX_NEEDLE] for case in cases
           for encoding in ("utf-8", "latin-1")}
    folded = {fold(f)[:MAX_NEEDLE] for f in forms}
    return ({f for f in folded if len(f.strip()) >= MIN_TEXT_LENGTH},
            {r for r in raw if len(r.strip()) >= MIN_TEXT_LENGTH})


def _leaves(value: Any, where: str) -> Iterator[tuple[str, Any]]:
    if isinstance(value, Mapping):
        for key, item in value.items():
            yield from _leaves(item, f"{where}.{key}")
    elif isinstance(value, list | tuple):
        for i, item in enumerate(value):
            yield from _leaves(item, f"{where}[{i}]")
    else:
        yield where, value


def private_values_of(subject: str, private: Any) -> list[PrivateValue]:
    """The searchable private values of one subject's ``private`` block."""
    found = []
    for where, value in _leaves(private, "private"):
        if isinstance(value, bool) or value is None:
            continue
        number = None
        if isinstance(value, int | float):
            text = str(int(value)) if float(value).is_integer() else repr(value)
            if len(re.sub(r"\D", "", text)) < MIN_DIGITS:
                continue
            number = int(value) if float(value).is_integer() else None
        else:
            text = str(value).strip()
        needles, byte_needles = _spellings(text)
        if needles:
            found.append(PrivateValue(subject, where, tuple(sorted(needles)),
                                      tuple(sorted(byte_needles)), number))
    return found


def private_values(subjects: str | Path) -> list[PrivateValue]:
    """Every subject's private values, read from the raw dataset's subject files (``subjects``:
    its ``subjects/`` folder) as written: also from files that fail validation or are not read
    for their name (``S01.yaml``, ``s01.yml``): their private blocks are still private. Files
    whose links leave the folder are not read. (The one place private values exist; every
    public output is checked against them, wherever it is written.)"""
    found = []
    folder = Path(subjects)
    candidates = sorted(folder.glob("*")) if folder.is_dir() else []
    for path in (p for p in candidates if p.suffix.lower() in (".yaml", ".yml")
                 and p.is_file() and p.resolve().is_relative_to(folder.resolve())):
        try:
            doc = read_yaml(path)
        except InputError:
            continue  # unreadable as YAML: it cannot have been copied into outputs either
        if isinstance(doc, Mapping) and "private" in doc:
            found += private_values_of(path.stem, doc["private"])
    return found


@dataclass
class Gate:
    """The privacy scan: private values and the digests of withheld files."""

    values: Sequence[PrivateValue] = ()
    withheld: Mapping[str, str] = field(default_factory=dict)  # sha256 -> what the file is

    def __post_init__(self) -> None:
        self._owners: dict[str, list[PrivateValue]] = {}
        self._byte_owners: dict[bytes, list[PrivateValue]] = {}
        for value in self.values:
            for needle in value.needles:
                self._owners.setdefault(needle, []).append(value)
            for raw in value.byte_needles:
                self._byte_owners.setdefault(raw, []).append(value)
        self._pattern = _trie_pattern(list(self._owners)) if self._owners else None
        self._byte_pattern = (_trie_pattern(list(self._byte_owners))
                              if self._byte_owners else None)
        self._numbers = {v.number: v for v in self.values if v.number is not None}
        self._longest = max((*map(len, self._owners), *map(len, self._byte_owners)), default=1)

    def identity(self) -> str:
        """A digest of what the gate looks for: equal for gates that find the same things (a
        build that kept a file checked by another gate must check it again)."""
        values = sorted(repr((v.subject, v.field, v.needles, v.byte_needles, v.number))
                        for v in self.values)
        text = repr((values, sorted(self.withheld.items())))
        return hashlib.sha256(text.encode()).hexdigest()

    # --- text ---------------------------------------------------------------------------

    def text_hits(self, text: str) -> list[PrivateValue]:
        """The private values found in ``text`` (each once)."""
        if self._pattern is None:
            return []
        found = {id(v): v for match in self._pattern.finditer(fold(text))
                 for v in self._owners[match.group()]}
        return list(found.values())

    def _findings(self, where: str, hits: Iterable[PrivateValue]) -> list[Finding]:
        return [Finding(where, v.subject, f"contains subject {v.subject}'s {v.field}")
                for v in hits]

    def check_text(self, where: str, text: str) -> list[Finding]:
        """Findings in a text that is about to be published."""
        return self._findings(where, self.text_hits(text))

    # --- files --------------------------------------------------------------------------

    def check_bytes(self, where: str, data: bytes) -> list[Finding]:
        """Findings in the bytes of a file that is about to be published."""
        return self.check_stream(where, io.BytesIO(data))

    def check_stream(self, where: str, handle: io.BufferedIOBase,
                     scan_text: bool = True) -> list[Finding]:
        """Findings in a stream: withheld bytes (SHA-256) and private values in its text, read
        as UTF-8 when ``where`` names a text file (by suffix), else byte by byte as Latin-1
        (the text of C3D parameters; UTF-8 text in binary files is found in the letter cases
        of :func:`_spellings`)."""
        return self._scan_stream(where, handle, scan_text)[0]

    def _scan_stream(self, where: str, handle: io.BufferedIOBase,
                     scan_text: bool) -> tuple[list[Finding], str]:
        """:meth:`check_stream`'s findings and the stream's SHA-256."""
        digest = hashlib.sha256()
        hits: dict[int, PrivateValue] = {}
        tail = b""
        overlap = 4 * self._longest
        text = Path(where.split(":")[0]).suffix.lower() in TEXT_SUFFIXES
        for block in iter(lambda: handle.read(_CHUNK), b""):
            digest.update(block)
            window = tail + block
            if not scan_text:
                found = []
            elif text:
                found = self.text_hits(window.decode("utf-8", "replace"))
            elif self._byte_pattern is not None:
                found = [v for match in self._byte_pattern.finditer(window.lower())
                         for v in self._byte_owners[match.group()]]
            else:
                found = []
            hits.update((id(v), v) for v in found)
            tail = window[-overlap:]
        findings = self._findings(where, hits.values())
        withheld = self.withheld.get(digest.hexdigest())
        if withheld:
            findings.append(Finding(where, None, f"is a copy of {withheld}"))
        return findings, digest.hexdigest()

    def check_file(self, where: str, path: str | Path) -> list[Finding]:
        """Findings in a file: Parquet tables and DuckDB databases by their contents (and
        their digest), any other file by its bytes."""
        return self.inspect_file(where, path)[0]

    def inspect_file(self, where: str, path: str | Path) -> tuple[list[Finding], str]:
        """:meth:`check_file`'s findings and the file's SHA-256 (read once for both)."""
        path = Path(path)
        structured = path.suffix in (".parquet", ".duckdb")  # their text is read as values
        with open(path, "rb") as handle:
            findings, digest = self._scan_stream(where, handle, scan_text=not structured)
        if path.suffix == ".parquet":  # row group by row group: memory of one group
            parquet = pq.ParquetFile(path)
            findings += self.check_table(where, parquet.schema_arrow.empty_table())
            for group in range(parquet.num_row_groups):
                findings += self.check_table(where, parquet.read_row_group(group), names=False)
        elif path.suffix == ".duckdb":
            findings += self.check_duckdb(where, path)
        return findings, digest

    # --- tables -------------------------------------------------------------------------

    def check_table(self, where: str, table: pa.Table, name: str | None = None,
                    names: bool = True) -> list[Finding]:
        """Findings in a table's column names and metadata (unless ``names`` is false), text
        columns and integer columns; each names the column, the row and, for the tables of
        :mod:`motiondb.db.tables`, its key."""
        name = name or (table.schema.metadata or {}).get(b"table", b"").decode() or None
        findings = self.check_text(f"{where}: column names and metadata", " ".join(
            [*table.column_names, *(f"{k!r}{v!r}" for k, v in
                                    (table.schema.metadata or {}).items())])) if names else []
        for column in table.column_names:
            values = table[column]
            kind = values.type
            if pa.types.is_dictionary(kind):
                values, kind = values.cast(kind.value_type), kind.value_type
            if pa.types.is_string(kind) or pa.types.is_large_string(kind):
                distinct = [t or "" for t in pc.unique(values).to_pylist()]
                if not self.text_hits("\0".join(distinct)):  # one scan; each value's hits are
                    continue  # the joined text's (NUL composes with nothing)
                for text in distinct:
                    for hit in self.text_hits(text):
                        row = pc.index(values, text).as_py()
                        findings.append(Finding(_cell(where, table, name, column, row),
                                                hit.subject, f"contains subject "
                                                f"{hit.subject}'s {hit.field}"))
            elif pa.types.is_integer(kind) and self._numbers:
                for number, hit in self._numbers.items():
                    row = pc.index(values, pa.scalar(number, kind)).as_py() if _fits(
                        number, kind) else -1
                    if row >= 0:
                        findings.append(Finding(_cell(where, table, name, column, row),
                                                hit.subject, f"holds subject {hit.subject}'s "
                                                f"{hit.field}"))
        return findings

    def check_duckdb(self, where: str, path: str | Path) -> list[Finding]:
        """Findings in every table of a DuckDB database (opened read-only); views are not
        read: they show Parquet files, which are checked themselves."""
        import duckdb  # only the index needs it; per-motion jobs do not pay its import

        findings = []
        with duckdb.connect(str(path), read_only=True) as con:
            names = [r[0] for r in con.execute(
                "SELECT table_name FROM information_schema.tables WHERE table_schema = 'main' "
                "AND table_type = 'BASE TABLE' ORDER BY table_name").fetchall()]
            for table_name in names:
                table = con.sql(f'SELECT * FROM "{table_name}"').to_arrow_table()
                findings += self.check_table(f"{where}: {table_name}", table, table_name)
        return findings


def _trie_pattern(needles: Sequence[AnyStr]) -> re.Pattern[AnyStr]:
    """One regular expression matching any of the needles (text or bytes), shaped as their
    prefix tree, so that a text is scanned once whatever the number of needles."""
    binary = isinstance(needles[0], bytes)
    trie: dict = {}
    for needle in needles:
        node = trie
        for unit in (needle[i : i + 1] for i in range(len(needle))):
            node = node.setdefault(unit, {})
        node[None] = {}

    def expression(node: dict) -> str:
        ends = None in node
        branches = [re.escape(unit.decode("latin-1") if binary else unit) + expression(child)
                    for unit, child in sorted((k, v) for k, v in node.items() if k is not None)]
        if not branches:
            return ""
        body = branches[0] if len(branches) == 1 and not ends else f"(?:{'|'.join(branches)})"
        return body + ("?" if ends else "")

    pattern = expression(trie)
    return re.compile(pattern.encode("latin-1") if binary else pattern)


def _fits(number: int, kind: pa.DataType) -> bool:
    bits = kind.bit_width
    low, high = (0, 2**bits - 1) if pa.types.is_unsigned_integer(kind) else (
        -(2 ** (bits - 1)), 2 ** (bits - 1) - 1)
    return low <= number <= high


def _cell(where: str, table: pa.Table, name: str | None, column: str, row: int) -> str:
    """``<where>: column <c>, row <i> (<key>=<value>, ...)``."""
    key = TABLES[name].primary_key if name in TABLES else ()
    values = [f"{k}={table[k][row].as_py()}" for k in key if k in table.column_names
              and k != column]
    return f"{where}: column {column}, row {row}" + (f" ({', '.join(values)})" if values else "")


def require_clean(findings: Sequence[Finding]) -> None:
    """Raise :class:`PrivacyError` when there are findings."""
    if findings:
        raise PrivacyError(findings)


# --- the dataset's tables -------------------------------------------------------------------

MOTION_METADATA = ("motions", "motion_stages", "motion_subjects", "motion_objects", "motion_tags",
                   "files", "videos")
"""Tables about motions; every other table with a ``motion_id`` holds frame data derived from
the motion's C3D file and inherits its visibility."""
FRAME_DATA = tuple(sorted(name for name, table in TABLES.items()
                          if "motion_id" in {c.name for c in table.columns}
                          and name not in MOTION_METADATA))


def visibility_findings(tables: Mapping[str, pa.Table], where: str = "tables",
                        labels: Mapping[str, str] | None = None) -> list[Finding]:
    """What the tables publish against the visibility of its sources: files and videos that
    are not public, frame data of motions whose capture data are not public, files whose
    bytes are withheld (see :func:`check_tables`). ``labels``: a table's file name below
    ``where`` when not ``<name>`` (a part: ``<name>/<batch>``)."""
    labels = labels or {}
    findings = []
    for name in ("files", "videos"):
        if name in tables:
            table = tables[name]
            for row in table.filter(pc.not_equal(table["visibility"], "public")).to_pylist():
                key = row.get("path") or row.get("video")
                findings.append(Finding(f"{where}/{labels.get(name, name)}.parquet: {key}",
                                        None, f"lists a {row['visibility']} file"))
    if "motions" in tables:
        motions = tables["motions"]
        hidden = set(motions.filter(pc.invert(pc.fill_null(pc.equal(
            motions["data_visibility"], "public"), False)))["motion_id"].to_pylist())
        for name in FRAME_DATA:
            if name in tables and hidden:
                shown = hidden & set(pc.unique(tables[name]["motion_id"]).to_pylist())
                findings += [Finding(f"{where}/{labels.get(name, name)}.parquet: motion_id={m}",
                                     None,
                                     "holds frame data of a motion whose capture data are not "
                                     "public") for m in sorted(shown)]
    return findings


def table_files(folder: str | Path, paths: Sequence[str | Path]) -> dict[str, list[Path]]:
    """Dataset table name -> its files, for table files below ``folder`` (``tables/``): a
    table's file ``<name>.parquet`` or the parts ``<name>/<batch>.parquet``."""
    found: dict[str, list[Path]] = {}
    for path in sorted(Path(p) for p in paths):
        relative = path.relative_to(folder)
        found.setdefault(relative.parts[0] if len(relative.parts) > 1 else path.stem,
                         []).append(path)
    return found


def _source_findings(gate: Gate, name: str, label: str, path: Path,
                     motions: Mapping[str, pa.Table], where: str) -> list[Finding]:
    """Findings of one table file against the visibility of its sources, and copies of
    withheld files it lists (``motions``: the motions table's visibility, when known)."""
    columns = pq.read_schema(path).names
    wanted = [c for c in ("motion_id", "path", "video", "kind", "visibility",
                          "data_visibility", "sha256") if c in columns]
    if name in FRAME_DATA and "motion_id" in columns:  # only its motions matter: row groups
        parquet, shown = pq.ParquetFile(path), set()
        for group in range(parquet.num_row_groups):
            ids = parquet.read_row_group(group, columns=["motion_id"])["motion_id"]
            shown.update(pc.unique(ids).to_pylist())
        table = pa.table({"motion_id": pa.array(sorted(shown), pa.string())})
    else:
        table = pq.read_table(path, columns=wanted)
    findings = visibility_findings({name: table, **motions}, where, {name: label})
    if name in ("files", "videos") and "sha256" in table.column_names and gate.withheld:
        copies = pc.is_in(table["sha256"], pa.array(sorted(gate.withheld), pa.string()))
        if "kind" in table.column_names:  # a video is listed, not shipped: only the
            copies = pc.and_(copies, pc.not_equal(table["kind"], "video"))  # anonymised one is
        for row in table.filter(pc.fill_null(copies, False)).to_pylist():
            listed = row.get("path") or row.get("video")
            findings.append(Finding(f"{where}/{label}.parquet: {listed}", None,
                                    f"publishes a copy of {gate.withheld[row['sha256']]}"))
    return findings


def _file_state(path: Path, context: str, digest: str | None = None) -> dict:
    """What a table file's check depends on: the file (size, modification time; its SHA-256
    when known) and the ``context`` (the gate and the motions' visibility)."""
    info = path.stat()
    return {"size": info.st_size, "mtime_ns": info.st_mtime_ns, "sha256": digest,
            "context": context}


def _read_state(state: Path | None) -> dict[str, dict]:
    """Resolved path -> state of the files an earlier check found clean (empty when there is
    no readable state: every file is checked)."""
    if state is None or not state.is_file():
        return {}
    try:
        document = json.loads(state.read_text(encoding="utf-8"))
        return document["clean"] if document.get("format") == 2 else {}
    except (ValueError, KeyError, TypeError, AttributeError):
        return {}


def _still_clean(path: Path, before: dict | None, now: dict) -> bool:
    """Whether a file found clean before is still: same context and size, and the same
    modification time or, when it was rewritten, the same bytes."""
    if before is None or before.get("context") != now["context"] or (
            before.get("size") != now["size"]):
        return False
    if before.get("mtime_ns") == now["mtime_ns"]:
        return True
    return before.get("sha256") is not None and before["sha256"] == sha256(path)


def check_tables(gate: Gate, paths: Mapping[str, Sequence[str | Path]],
                 where: str = "tables", state: Path | None = None) -> list[Finding]:
    """Every finding in the dataset's tables (``name -> its Parquet files``, one or the parts
    of a partitioned table; see :func:`table_files`): private values in any cell, rows that
    the visibility of their sources withholds, listed files whose bytes are withheld. Memory:
    a row group at a time, and the motions' visibility.

    With a ``state`` file, files found clean by an earlier check under the same gate and the
    same visibility of every motion are not checked again when they are unchanged: the same
    size and modification time, or (a file written again, e.g. a batch's part after a tag
    edit) the same SHA-256; the state is rewritten with the files found clean now. A rerun
    after one motion changed reads only what changed."""
    findings = []
    paths = {name: [files] if isinstance(files, (str, Path)) else files
             for name, files in paths.items()}
    motions = {}
    if "motions" in paths:
        motions = {"motions": pa.concat_tables(
            pq.read_table(p, columns=["motion_id", "data_visibility"])
            for p in paths["motions"])}
    sha = hashlib.sha256(gate.identity().encode())  # what every file's check depends on
    if motions:
        visible = motions["motions"].sort_by([("motion_id", "ascending"),
                                              ("data_visibility", "ascending")])
        for column in ("motion_id", "data_visibility"):
            sha.update(b"\1" + "\0".join(
                pc.fill_null(visible[column], "\1").to_pylist()).encode())
    context = sha.hexdigest()
    clean_before = _read_state(state)
    clean_now = {}
    for name, files in sorted(paths.items()):
        for path in files:
            path = Path(path)
            key, now = str(path.resolve()), _file_state(path, context)
            before = clean_before.get(key)
            if _still_clean(path, before, now):
                clean_now[key] = {**now, "sha256": before["sha256"]}
                continue
            label = name if len(files) == 1 and path.stem == name else f"{name}/{path.stem}"
            found, digest = gate.inspect_file(f"{where}/{label}.parquet", path)
            if name in (*MOTION_METADATA, *FRAME_DATA):
                found += _source_findings(gate, name, label, path, motions, where)
            if not found and state is not None:
                clean_now[key] = _file_state(path, context, digest)
            findings += found
    if state is not None:
        write_atomic(state, json.dumps({"format": 2, "clean": clean_now}, indent=0,
                                       sort_keys=True))
    return findings


def withheld_of(summary: Mapping) -> dict[str, str]:
    """``sha256 -> description`` of the files a stage summary or status marks as withheld."""
    return {entry["sha256"]: f"the withheld file {entry['path']}"
            for entry in summary.get("withheld", [])}


def load_gate(subjects: str | Path, report: str | Path | None = None) -> Gate:
    """The gate for a raw dataset: the private values of its subject files (``subjects``: its
    ``subjects/`` folder), and the withheld files recorded in the privacy report of the
    workflow (``reports/privacy.json``) when given."""
    withheld = {}
    if report is not None:
        withheld = json.loads(Path(report).read_text(encoding="utf-8"))["withheld"]
    return Gate(private_values(subjects), withheld)
