"""Release archives of the dataset: planned from the workflow's results, written reproducibly.

A release is a folder (``<results>/release/``) of gzip-compressed tar archives plus indexes.
This layout is a stable interface (the website's downloads page loads ``release.js`` from
``../release/`` when it is opened); change it only together with ``RELEASE_FORMAT``::

    <stem>-metadata.tar.gz   README.md, LICENSE, CITATION.cff, datapackage.json, croissant.json,
                             views.sql, taxonomy/, tables/<table>.parquet, manifests/metadata.json
    <stem>-data-<NN>.tar.gz  whole motions, in motion-id order: motions/<id>/motion.xml (MMM XML),
                             motions/<id>/video/<name>.mp4 (anonymised videos, where made; they
                             replace the public raw videos), raw/motions/<id>/<file> (public raw
                             files, at the ``path`` of the files table), manifests/data-<NN>.json
    SHA256SUMS               "<sha256>  <archive file>" per archive, by file name (sha256sum -c)
    release.json             {"format": 1, "name", "slug", "version", "date" (YYYY-MM-DD),
                              "license" (SPDX), "root", "part_max_mb",
                              "archives": [{"file", "kind" ("metadata" | "data"),
                                            "part" (null | 1, 2, ...), "bytes", "sha256",
                                            "files" (count, manifest included),
                                            "content_bytes" (sum of file sizes),
                                            "motions" (ids; [] for metadata)}]}
    release.js               window.MOTIONDB_RELEASE = release.json plus "sha256sums" (the
                             SHA256SUMS text): a script, so that the website shows the release
                             also when opened from file:// (where pages cannot fetch JSON)

``<stem>`` is ``<slug of the dataset name>-<version>``; every archive unpacks into ``<stem>/``, so
archives unpacked into one place form one tree. A manifest is ``{"format": 1, "archive": file,
"files": [{"path", "bytes", "sha256"}]}`` with paths relative to ``<stem>/``, covering every
other file of its archive. ``part_max_mb`` (10^6 bytes) bounds each data archive's size: parts
are packed by an upper bound of the tar and gzip size, a motion is split over parts only when it
alone exceeds the cap, and a single file above the cap is an error. The metadata archive is not
capped.

Reproducible: entries sorted by path, mtime the release date (00:00 UTC), uid/gid 0 with empty
owner names, mode 0644, PAX format, gzip level 6 with mtime 0 and no file name. The release date
is ``release.date`` from the configuration or else the latest motion date (never the clock).
Only files marked public reach an archive, and before writing, every file (string columns of
Parquet files, the bytes of all others) is checked not to contain any subject's ``private``
value; a hit stops the release with an error naming the file, the subject and the field.
"""

from __future__ import annotations

import calendar
import gzip
import hashlib
import io
import os
import re
import tarfile
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import yaml

from motiondb import release_docs as docs
from motiondb.catalog import sha256
from motiondb.dataset import load_dataset_info
from motiondb.errors import InputError
from motiondb.io import write_atomic
from motiondb.paths import TAXONOMY_DIR
from motiondb.site_index import as_script
from motiondb.tables import TABLES

RELEASE_FORMAT = 1
RELEASE_SCRIPT_GLOBAL = "MOTIONDB_RELEASE"  # the variable release.js sets (site/static/release.js)
MB = 1_000_000
DEFAULT_PART_MAX_MB = 2000.0  # as config/config.yaml release.part_max_mb
GZIP_LEVEL = 6
FILE_MODE = 0o644
_BLOCK = 512
_HEADER_ALLOWANCE = 3 * _BLOCK  # tar header plus a PAX header for long or non-ASCII names
_RECORD = 20 * _BLOCK
_DATE = re.compile(r"^\d{4}-\d{2}-\d{2}$")
_MIN_PRIVATE_LENGTH = 3


@dataclass(frozen=True)
class Member:
    """One file of an archive: its path below the archive root and where its bytes come from."""

    path: str
    bytes: int
    sha256: str
    source: Path | None = None
    data: bytes | None = None

    def open(self) -> io.BufferedIOBase:
        """A binary reader of the member's bytes."""
        return io.BytesIO(self.data) if self.source is None else open(self.source, "rb")


@dataclass(frozen=True)
class Archive:
    """One planned archive: file name, kind, part number and members (manifest included)."""

    file: str
    kind: str
    part: int | None
    members: tuple[Member, ...]
    motions: tuple[str, ...]


@dataclass(frozen=True)
class Release:
    """A planned release: what goes into which archive, and the facts of release.json."""

    name: str
    slug: str
    version: str
    date: str
    license: str
    root: str
    part_max_mb: float
    archives: tuple[Archive, ...]


def file_member(path: str, source: Path) -> Member:
    """A member read from a file."""
    return Member(path, source.stat().st_size, sha256(source), source=source)


def bytes_member(path: str, data: bytes | str) -> Member:
    """A member with generated content."""
    data = data.encode() if isinstance(data, str) else data
    return Member(path, len(data), hashlib.sha256(data).hexdigest(), data=data)


def archive_bound(sizes: Iterable[int]) -> int:
    """Upper bound of the gzip-compressed size of a tar archive of files of these sizes."""
    tar = sum(_HEADER_ALLOWANCE + -(-size // _BLOCK) * _BLOCK for size in sizes) + 2 * _BLOCK
    tar = -(-tar // _RECORD) * _RECORD
    return tar + (tar >> 12) + (tar >> 14) + 64  # deflate's worst-case expansion, header


def _manifest_allowance(paths: Iterable[str]) -> int:
    """Upper bound of a manifest's size for members with these paths."""
    return 256 + sum(len(p.encode()) + 160 for p in paths)


def pack_parts(
    groups: Sequence[tuple[str, Sequence[Member]]], cap_bytes: int
) -> list[list[tuple[str, Member]]]:
    """Pack (motion, members) groups into parts whose archives stay within ``cap_bytes``.

    Groups stay whole and in order; a group that alone exceeds the cap is split by member.
    Raises InputError for a single file larger than the cap.
    """
    parts: list[list[tuple[str, Member]]] = []
    current: list[tuple[str, Member]] = []

    def fits(items: Sequence[tuple[str, Member]]) -> bool:
        members = [m for _, m in items]
        manifest = _manifest_allowance(m.path for m in members)
        return archive_bound([*(m.bytes for m in members), manifest]) <= cap_bytes

    for motion, members in groups:
        items = [(motion, m) for m in members]
        if fits(current + items):
            current += items
            continue
        if current:
            parts.append(current)
            current = []
        if fits(items):
            current = items
            continue
        for item in items:
            if not fits([item]):
                where = item[1].source or item[1].path
                raise InputError(
                    where,
                    f"{item[1].bytes / MB:.1f} MB: larger than the release part size cap "
                    f"(release.part_max_mb = {cap_bytes / MB:g}); raise the cap",
                )
            if not fits([*current, item]):
                parts.append(current)
                current = []
            current.append(item)
    if current:
        parts.append(current)
    return parts


def manifest(archive_file: str, members: Sequence[Member]) -> bytes:
    """The manifest of an archive's members (path, bytes, SHA-256), by path."""
    files = [
        {"path": m.path, "bytes": m.bytes, "sha256": m.sha256}
        for m in sorted(members, key=lambda m: m.path)
    ]
    document = {"format": RELEASE_FORMAT, "archive": archive_file, "files": files}
    return docs.to_json(document).encode()


def _with_manifest(
    file: str, label: str, part: int | None, members: Sequence[Member], motions: Sequence[str]
) -> Archive:
    """An archive of the members plus its manifest ``manifests/<label>.json``."""
    listed = bytes_member(f"manifests/{label}.json", manifest(file, members))
    kind = "metadata" if part is None else "data"
    ordered = tuple(sorted([*members, listed], key=lambda m: m.path))
    return Archive(file, kind, part, ordered, tuple(motions))


def release_date(motions: pa.Table, configured: str | None = None) -> str:
    """The release date: the configured one, else the latest motion date (YYYY-MM-DD)."""
    if configured:
        if not _DATE.match(configured):
            raise InputError(None, f"{configured!r}: expected YYYY-MM-DD", field="release.date")
        return configured
    dates = [d for d in motions.column("date").to_pylist() if d and _DATE.match(d)]
    if not dates:
        raise InputError(None, "no motion has a date; set release.date", field="release.date")
    return max(dates)


def _check_table(name: str, path: Path) -> None:
    try:
        schema = pq.read_schema(path)
    except (OSError, pa.ArrowInvalid) as exc:
        raise InputError(path, f"not a readable Parquet file: {exc}") from exc
    if not schema.equals(TABLES[name].schema, check_metadata=False):
        raise InputError(path, f"schema differs from motiondb.tables.TABLES[{name!r}]")


def table_members(results: Path) -> list[tuple[docs.PublishedTable, Member]]:
    """The Parquet tables of the results, in name order (only tables motiondb.tables defines)."""
    found = []
    for name in sorted(TABLES):
        path = results / "tables" / f"{name}.parquet"
        if not path.exists():
            continue
        _check_table(name, path)
        member = file_member(f"tables/{name}.parquet", path)
        rows = pq.read_metadata(path).num_rows
        found.append((docs.PublishedTable(name, member.path, rows, member.bytes, member.sha256),
                      member))
    if not found:
        raise InputError(results / "tables", "no dataset tables found")
    return found


def _read_table(results: Path, name: str) -> pa.Table:
    path = results / "tables" / f"{name}.parquet"
    if not path.exists():
        raise InputError(path, "missing: run the workflow first")
    _check_table(name, path)
    return pq.read_table(path)


def _public_raw(row: Mapping, raw: Path) -> Member:
    source = raw / row["path"].removeprefix("raw/")
    if not source.is_file():
        raise InputError(source, "listed in the files table but missing")
    member = file_member(row["path"], source)
    if (member.bytes, member.sha256) != (row["bytes"], row["sha256"]):
        raise InputError(source, "changed since the files table was built; rerun the workflow")
    return member


def motion_groups(results: Path, raw: Path) -> list[tuple[str, list[Member]]]:
    """Per motion ingested ok, in id order: its MMM XML and its public raw files.

    Raw files come from the files table (their sizes and checksums must still match it). When
    the motion has a ``video/`` folder (rules/video.smk, motiondb.webvideo), its raw videos are
    never shipped: for each public raw video ``<path>``, the anonymised ``video/<name>.mp4``
    (``<name>``: ``<path>`` without suffix, '/' as '_') is, where it was made.
    """
    motions = _read_table(results, "motions")
    files = _read_table(results, "files").to_pylist()
    ok = sorted(m for m, s in zip(motions["motion_id"].to_pylist(),
                                  motions["status"].to_pylist(), strict=True) if s == "ok")
    groups = []
    for motion in ok:
        folder = results / "motions" / motion
        xml = folder / "motion.xml"
        if not xml.exists():
            raise InputError(xml, "missing: the motion was ingested but not reconstructed")
        members = [file_member(f"motions/{motion}/motion.xml", xml)]
        anonymised = (folder / "video").is_dir()
        rows = sorted((r for r in files if r["motion_id"] == motion
                       and r["path"].startswith("raw/") and r["visibility"] == "public"),
                      key=lambda r: r["path"])
        for row in rows:
            if not (anonymised and row["kind"] == "video"):
                members.append(_public_raw(row, raw))
                continue
            relative = row["path"].removeprefix(f"raw/motions/{motion}/")
            name = str(Path(relative).with_suffix("")).replace("/", "_")
            video = folder / "video" / f"{name}.mp4"
            if video.is_file():
                members.append(file_member(f"motions/{motion}/video/{video.name}", video))
        groups.append((motion, sorted(members, key=lambda m: m.path)))
    return groups


def taxonomy_members(folder: Path = TAXONOMY_DIR) -> list[Member]:
    """The motion description tree and its documentation."""
    return [file_member(f"taxonomy/{p.name}", p) for p in sorted(folder.iterdir()) if p.is_file()]


def plan_release(
    results: str | Path,
    raw: str | Path,
    *,
    part_max_mb: float,
    date: str | None = None,
    taxonomy: Path = TAXONOMY_DIR,
) -> Release:
    """Plan a release from a workflow results folder and its raw dataset (nothing is written)."""
    results, raw = Path(results), Path(raw)
    info = load_dataset_info(raw)
    day = release_date(_read_table(results, "motions"), date)
    stem = f"{docs.slug(info.name)}-{info.version}"
    tables = table_members(results)
    parts = pack_parts(motion_groups(results, raw), int(part_max_mb * MB))
    width = max(2, len(str(len(parts))))
    labels = [f"data-{i + 1:0{width}d}" for i in range(len(parts))]
    data_files = [f"{stem}-{label}.tar.gz" for label in labels]
    summaries = [
        docs.ArchiveSummary(file, len(part) + 1, tuple(dict.fromkeys(m for m, _ in part)))
        for file, part in zip(data_files, parts, strict=True)
    ]
    published = [t for t, _ in tables]
    generated = {
        "README.md": None,
        "LICENSE": docs.license_text(info, day),
        "CITATION.cff": docs.citation_cff(info, day),
        "datapackage.json": docs.to_json(docs.datapackage(info, day, published)),
        "croissant.json": docs.to_json(docs.croissant(info, day, published)),
        "views.sql": docs.views_sql(info, published),
    }
    metadata_file = f"{stem}-metadata.tar.gz"
    fixed = [m for _, m in tables] + taxonomy_members(taxonomy)
    count = len(fixed) + len(generated) + 1
    generated["README.md"] = docs.readme(
        info, day, stem, published, docs.ArchiveSummary(metadata_file, count), summaries
    )
    metadata = fixed + [bytes_member(path, text) for path, text in generated.items()]
    archives = [_with_manifest(metadata_file, "metadata", None, metadata, ())]
    archives += [
        _with_manifest(file, label, i + 1, [m for _, m in part], summary.motions)
        for i, (file, label, part, summary) in enumerate(
            zip(data_files, labels, parts, summaries, strict=True)
        )
    ]
    return Release(info.name, docs.slug(info.name), info.version, day, info.license, stem,
                   part_max_mb, tuple(archives))


def private_values(raw: str | Path) -> list[tuple[str, str, str]]:
    """(subject, field, value) of every text value under the subjects' ``private`` fields."""
    found = []
    for path in sorted((Path(raw) / "subjects").glob("*.yaml")):
        try:
            private = (yaml.safe_load(path.read_text()) or {}).get("private") or {}
        except (OSError, yaml.YAMLError, AttributeError) as exc:
            raise InputError(path, f"unreadable subject file: {exc}") from exc
        stack: list[tuple[str, object]] = [("private", private)]
        while stack:
            where, value = stack.pop()
            if isinstance(value, Mapping):
                stack += [(f"{where}.{k}", v) for k, v in value.items()]
            elif isinstance(value, list):
                stack += [(f"{where}[{i}]", v) for i, v in enumerate(value)]
            elif isinstance(value, str) and len(value.strip()) >= _MIN_PRIVATE_LENGTH:
                found.append((path.stem, where, value.strip()))
    return sorted(found)


def _parquet_strings(handle: io.BufferedIOBase) -> Iterable[str]:
    parquet = pq.ParquetFile(handle)
    schema = parquet.schema_arrow
    text = [f.name for f in schema if pa.types.is_string(f.type)
            or pa.types.is_large_string(f.type)]
    if text:
        table = parquet.read(columns=text)
        for column in table.itercolumns():
            yield from (v for v in pc.unique(column).to_pylist() if v)
    for key, value in (schema.metadata or {}).items():
        yield key.decode(errors="replace")
        yield value.decode(errors="replace")


def _contains(handle: io.BufferedIOBase, needles: Sequence[bytes]) -> int | None:
    """Index of the first needle found in the stream (ASCII case-insensitive), or None."""
    overlap = max(len(n) for n in needles) - 1
    tail = b""
    for block in iter(lambda: handle.read(1 << 20), b""):
        window = tail + block.lower()
        for i, needle in enumerate(needles):
            if needle in window:
                return i
        tail = window[-overlap:] if overlap else b""
    return None


def find_private(member: Member, values: Sequence[tuple[str, str, str]]) -> tuple[str, str] | None:
    """(subject, field) of a private value the member contains, or None.

    Parquet files are searched in their text columns and metadata, others in their bytes.
    """
    if not values:
        return None
    needles = [v.lower().encode() for _, _, v in values]
    with member.open() as handle:
        hit = _contains(handle, needles)
        if hit is None and member.path.endswith(".parquet"):
            handle.seek(0)
            text = "\n".join(_parquet_strings(handle)).encode()
            hit = _contains(io.BytesIO(text), needles)
    return None if hit is None else values[hit][:2]


def check_private(release: Release, raw: str | Path) -> None:
    """Raise InputError when any archived file contains a subject's private value."""
    values = private_values(raw)
    for archive in release.archives:
        for member in archive.members:
            hit = find_private(member, values)
            if hit:
                raise InputError(member.source or member.path,
                                 f"contains subject {hit[0]}'s {hit[1]}; not publishable")


class _HashingReader(io.RawIOBase):
    """Reads a member's bytes while hashing them, to catch files changed after planning."""

    def __init__(self, handle: io.BufferedIOBase) -> None:
        self.handle, self.digest, self.count = handle, hashlib.sha256(), 0

    def readable(self) -> bool:
        return True

    def readinto(self, buffer) -> int:
        chunk = self.handle.read(len(buffer))
        buffer[: len(chunk)] = chunk
        self.digest.update(chunk)
        self.count += len(chunk)
        return len(chunk)


def write_archive(path: Path, root: str, members: Sequence[Member], mtime: int) -> None:
    """Write a reproducible .tar.gz of the members below ``root/`` (via a temporary file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with (
            os.fdopen(fd, "wb") as sink,
            gzip.GzipFile(filename="", mode="wb", fileobj=sink, mtime=0,
                          compresslevel=GZIP_LEVEL) as compressed,
            tarfile.open(fileobj=compressed, mode="w", format=tarfile.PAX_FORMAT) as tar,
        ):
            for member in sorted(members, key=lambda m: m.path):
                info = tarfile.TarInfo(f"{root}/{member.path}")
                info.size, info.mtime, info.mode = member.bytes, mtime, FILE_MODE
                info.uid = info.gid = 0
                info.uname = info.gname = ""
                with member.open() as handle:
                    reader = _HashingReader(handle)
                    tar.addfile(info, reader)
                if (reader.count, reader.digest.hexdigest()) != (member.bytes, member.sha256):
                    raise InputError(member.source or member.path,
                                     "changed while the release was being written")
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _epoch(day: str) -> int:
    return calendar.timegm((int(day[:4]), int(day[5:7]), int(day[8:10]), 0, 0, 0))


def release_index(release: Release, written: Mapping[str, tuple[int, str]]) -> dict:
    """The release.json document, given each archive's (bytes, sha256)."""
    return {
        "format": RELEASE_FORMAT,
        "name": release.name,
        "slug": release.slug,
        "version": release.version,
        "date": release.date,
        "license": release.license,
        "root": release.root,
        "part_max_mb": release.part_max_mb,
        "archives": [
            {
                "file": a.file,
                "kind": a.kind,
                "part": a.part,
                "bytes": written[a.file][0],
                "sha256": written[a.file][1],
                "files": len(a.members),
                "content_bytes": sum(m.bytes for m in a.members),
                "motions": list(a.motions),
            }
            for a in release.archives
        ],
    }


def sha256sums(written: Mapping[str, tuple[int, str]]) -> str:
    """SHA256SUMS text (``sha256sum -c`` format), by file name."""
    return "".join(f"{digest}  {file}\n" for file, (_, digest) in sorted(written.items()))


def write_release(
    release: Release, out: str | Path, progress: Callable[[str], None] = lambda _: None
) -> dict:
    """Write the archives, SHA256SUMS, release.js and release.json into ``out``; returns
    release.json.

    Each file appears atomically; release.json is written last, and archives of an earlier
    release in ``out`` that this one does not contain are removed.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    mtime = _epoch(release.date)
    written = {}
    for archive in release.archives:
        path = out / archive.file
        write_archive(path, release.root, archive.members, mtime)
        written[archive.file] = (path.stat().st_size, sha256(path))
        progress(f"{archive.file}: {len(archive.members)} files, {written[archive.file][0]} bytes")
    for stale in sorted(out.glob("*.tar.gz")):
        if stale.name not in written:
            stale.unlink()
    sums = sha256sums(written)
    write_atomic(out / "SHA256SUMS", sums)
    index = release_index(release, written)
    script = as_script(RELEASE_SCRIPT_GLOBAL, {**index, "sha256sums": sums})
    write_atomic(out / "release.js", script)
    write_atomic(out / "release.json", docs.to_json(index))
    return index


def build_release(
    results: str | Path,
    raw: str | Path,
    out: str | Path,
    *,
    part_max_mb: float,
    date: str | None = None,
    progress: Callable[[str], None] = lambda _: None,
) -> dict:
    """Plan, check for private values, and write a release; returns release.json."""
    release = plan_release(results, raw, part_max_mb=part_max_mb, date=date)
    check_private(release, raw)
    return write_release(release, out, progress)

