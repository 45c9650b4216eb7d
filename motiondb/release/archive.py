"""Release archives of the dataset: planned from the workflow's results, written reproducibly.

A release is a folder (``<results>/release/``) of gzip-compressed tar archives plus indexes.
This layout is a stable interface (the website's downloads page loads ``release.js`` from
``../release/`` when it is opened); change it only together with ``RELEASE_FORMAT``::

    <stem>-metadata.tar.gz   README.md, LICENSE, CITATION.cff, datapackage.json, croissant.json,
                             views.sql, taxonomy/, tables/<table>.parquet and the parts
                             tables/<table>/<batch>.parquet, model/mmm.urdf (the
                             MMM model at 1 m, 1 kg, named by every motion.xml), objects/<id>.urdf
                             and their meshes, calibrations/<subject>/<session>.json, .urdf, .osim,
                             .xml (with ik.calibrate: each subject's calibration of a capture
                             session and its calibrated model as URDF, OpenSim and MMM; the
                             calibrations table's files, its ``derived/`` paths without
                             ``derived/``), manifests/metadata.json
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
is ``release.date`` from the configuration, else the day of ``SOURCE_DATE_EPOCH``, else the day
of the build (UTC): set one of the first two to rebuild a release byte for byte on another day.
Only files marked public reach an archive, and before writing, every member passes the privacy
gate (:mod:`motiondb.privacy`): a subject's private value or a withheld file's bytes stop the
release with an error naming the archive, the member (table, column, row) and the subject.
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
from datetime import UTC, datetime
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from motiondb.body.model import load_model, scale
from motiondb.db.tables import TABLES
from motiondb.errors import InputError
from motiondb.files import sha256, write_atomic
from motiondb.formats.urdf import object_urdf, to_urdf
from motiondb.jobs.calibrate import SUFFIXES, read_calibration_record
from motiondb.jsdata import as_script
from motiondb.layout import PARTITIONED, RAW_PREFIX, Layout, raw_path, video_name
from motiondb.privacy import Gate, load_gate, require_clean
from motiondb.raw.folder import SUBJECTS_DIR
from motiondb.raw.loader import load_dataset_info
from motiondb.raw.planning import published_source
from motiondb.recon.reconstruct import MODEL_FILE, OBJECT_FILE
from motiondb.release import docs
from motiondb.resources import TAXONOMY_DIR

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


def release_date(configured: str | None = None, environ: Mapping[str, str] = os.environ) -> str:
    """The release date (YYYY-MM-DD, UTC): the configured one, else the day of
    ``SOURCE_DATE_EPOCH`` (reproducible builds), else today: the day of publication."""
    if configured:
        if not _DATE.match(configured):
            raise InputError(None, f"{configured!r}: expected YYYY-MM-DD", field="release.date")
        return configured
    epoch = environ.get("SOURCE_DATE_EPOCH", "").strip()
    if epoch:
        if not epoch.isdigit():
            raise InputError(None, f"{epoch!r}: expected seconds since 1970",
                             field="SOURCE_DATE_EPOCH")
        return datetime.fromtimestamp(int(epoch), UTC).date().isoformat()
    return datetime.now(UTC).date().isoformat()


def _check_table(name: str, path: Path) -> None:
    try:
        schema = pq.read_schema(path)
    except (OSError, pa.ArrowInvalid) as exc:
        raise InputError(path, f"not a readable Parquet file: {exc}") from exc
    if not schema.equals(TABLES[name].schema, check_metadata=False):
        raise InputError(path, f"schema differs from motiondb.db.tables.TABLES[{name!r}]")


def table_members(results: Path) -> list[tuple[docs.PublishedTable, list[Member]]]:
    """The Parquet tables of the results, in name order (only tables motiondb.db.tables
    defines), each with its file or the files of its parts."""
    found = []
    layout = Layout(results)
    for name in sorted(TABLES):
        files = [p for p in layout.table_files(name) if p.exists()]
        if not files:
            continue
        members = []
        for path in files:
            _check_table(name, path)
            members.append(file_member(path.relative_to(results).as_posix(), path))
        rows = sum(pq.read_metadata(path).num_rows for path in files)
        size = sum(m.bytes for m in members)
        if name in PARTITIONED:
            published = docs.PublishedTable(name, f"tables/{name}/*.parquet", rows, size, None,
                                            tuple(m.path for m in members))
        else:
            published = docs.PublishedTable(name, members[0].path, rows, size, members[0].sha256)
        found.append((published, members))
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
    source = published_source(raw, row["path"].removeprefix(f"{RAW_PREFIX}/"))  # links followed
    member = file_member(row["path"], source)
    if (member.bytes, member.sha256) != (row["bytes"], row["sha256"]):
        raise InputError(source, "changed since the files table was built; rerun the workflow")
    return member


def motion_groups(results: Path, raw: Path) -> list[tuple[str, list[Member]]]:
    """Per motion processed ok, in id order: its MMM XML (when its capture data are public)
    and its public raw files.

    Raw files come from the files table (their sizes and checksums must still match it). When
    the motion has a ``video/`` folder (rules/video.smk, motiondb.media.publish), its raw videos are
    never shipped: for each public raw video ``<path>``, the anonymised ``video/<name>.mp4``
    (``<name>``: ``<path>`` without suffix, '/' as '_') is, where it was made.
    """
    motions = _read_table(results, "motions").to_pylist()
    files = _read_table(results, "files").to_pylist()
    groups = []
    for motion, public in sorted((m["motion_id"], m["data_visibility"] == "public")
                                 for m in motions if m["status"] == "ok"):
        xml, web = Layout(results).mmm(motion), Layout(results).videos(motion)
        if not xml.exists():
            raise InputError(xml, "missing: the motion was ingested but not reconstructed")
        members = [file_member(f"motions/{motion}/motion.xml", xml)] if public else []
        anonymised = web.is_dir()
        rows = sorted((r for r in files if r["motion_id"] == motion
                       and r["path"].startswith(f"{RAW_PREFIX}/")
                       and r["visibility"] == "public"),
                      key=lambda r: r["path"])
        for row in rows:
            if not (anonymised and row["kind"] == "video"):
                members.append(_public_raw(row, raw))
                continue
            listed = row["path"].removeprefix(raw_path(f"motions/{motion}") + "/")
            video = web / f"{video_name(listed)}.mp4"
            if video.is_file():
                members.append(file_member(f"motions/{motion}/video/{video.name}", video))
        groups.append((motion, sorted(members, key=lambda m: m.path)))
    return groups


def model_members(results: Path, raw: Path) -> list[Member]:
    """The models the MMM XML files name (:data:`motiondb.recon.reconstruct.MODEL_FILE`,
    :data:`~motiondb.recon.reconstruct.OBJECT_FILE`): the MMM reference model normalised to 1 m and
    1 kg as URDF, and per object a URDF with its markers and its mesh beside it."""
    members = [bytes_member(MODEL_FILE, to_urdf(scale(load_model(), 1.0, 1.0)))]
    markers: dict[str, list[tuple[str, tuple[float, float, float]]]] = {}
    for row in _read_table(results, "object_markers").to_pylist():
        markers.setdefault(row["object_id"], []).append(
            (row["marker"], (row["x_m"], row["y_m"], row["z_m"])))
    for row in sorted(_read_table(results, "objects").to_pylist(), key=lambda r: r["object_id"]):
        urdf = object_urdf(row["object_id"], row["mesh"], sorted(markers.get(row["object_id"], [])),
                           row["mass_kg"])
        path = OBJECT_FILE.format(object_id=row["object_id"])
        members.append(bytes_member(path, urdf))
        mesh = f"{Path(path).parent.as_posix()}/{row['mesh']}"
        if mesh not in {m.path for m in members}:
            members.append(file_member(mesh, published_source(raw, f"objects/{row['mesh']}")))
    return members


def calibration_members(results: Path) -> list[Member]:
    """The files of every session calibration the ``calibrations`` table lists as ok: its
    document and calibrated models (:data:`motiondb.jobs.calibrate.SUFFIXES`), at their path
    below the results; each must still be the file the calibrate job recorded."""
    layout = Layout(results)
    rows = [r for r in _read_table(results, "calibrations").to_pylist() if r["status"] == "ok"]
    recorded = read_calibration_record(layout.calibration_record) if rows else {}
    members = []
    for row in sorted(rows, key=lambda r: (r["subject_id"], r["session"])):
        run = recorded.get((row["subject_id"], row["session"]))
        for suffix in SUFFIXES:
            source = layout.calibration(row["subject_id"], row["session"], suffix)
            if not source.is_file():
                raise InputError(source, "missing: rerun the workflow")
            member = file_member(source.relative_to(results).as_posix(), source)
            if run is None or run.outputs.get(suffix) != member.sha256:
                raise InputError(source, "changed since the calibrate job wrote it; rerun the "
                                 "workflow")
            members.append(member)
    return members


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
    day = release_date(date)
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
    fixed = [m for _, members in tables for m in members]
    fixed += taxonomy_members(taxonomy) + model_members(results, raw)
    fixed += calibration_members(results)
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


def check_private(release: Release, gate: Gate) -> None:
    """Raise :class:`~motiondb.privacy.PrivacyError` listing every archive member that holds
    a subject's private value or the bytes of a withheld file (:mod:`motiondb.privacy`)."""
    findings = []
    for archive in release.archives:
        for member in archive.members:
            where = f"{archive.file}: {member.path}"
            if member.source is not None:
                findings += gate.check_file(where, member.source)
            else:
                findings += gate.check_bytes(where, member.data or b"")
    require_clean(findings)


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
    """Plan, pass through the privacy gate, and write a release; returns release.json.

    The gate knows the withheld files from the workflow's ``reports/privacy.json`` when the
    results have one."""
    release = plan_release(results, raw, part_max_mb=part_max_mb, date=date)
    report = Path(results) / "reports" / "privacy.json"
    check_private(release, load_gate(Path(raw) / SUBJECTS_DIR,
                                     report if report.is_file() else None))
    return write_release(release, out, progress)

