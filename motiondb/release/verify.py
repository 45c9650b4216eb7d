"""Checking a release: archive checksums, per-archive manifests, table schemas; safe extraction.

``verify_path`` takes a release folder (with ``SHA256SUMS`` and ``release.json``, see
:mod:`motiondb.release.archive`), one archive, or an unpacked release tree. Archives are unpacked
into a temporary folder by :func:`safe_extract`, which checks every member before writing anything
and refuses absolute paths, ``..`` components, duplicate names, links whose target leaves the tree,
hard links to anything but an earlier regular file, and device files, FIFOs and other specials.
"""

from __future__ import annotations

import json
import os
import posixpath
import shutil
import tarfile
import tempfile
import zlib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

import pyarrow as pa
import pyarrow.parquet as pq

from motiondb.db.tables import TABLES
from motiondb.errors import InputError
from motiondb.files import sha256

_SPECIAL = {
    tarfile.CHRTYPE: "character device",
    tarfile.BLKTYPE: "block device",
    tarfile.FIFOTYPE: "FIFO",
    tarfile.CONTTYPE: "contiguous file",
}


@dataclass
class Report:
    """What a verification checked and every problem it found (empty: verified)."""

    checked: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when no problem was found."""
        return not self.problems

    def extend(self, other: Report) -> None:
        """Add another report's findings."""
        self.checked += other.checked
        self.problems += other.problems
        self.warnings += other.warnings


def member_problem(member: tarfile.TarInfo, regular: set[str], seen: set[str]) -> str | None:
    """Why a tar member may not be unpacked, or None. ``regular`` and ``seen`` are the
    normalised names of the earlier regular files and of all earlier members."""
    name = member.name
    if not name or name.startswith(("/", "\\")) or (len(name) > 1 and name[1] == ":"):
        return "absolute path refused"
    parts = PurePosixPath(name.replace("\\", "/")).parts
    if ".." in parts:
        return "'..' in the path refused"
    normal = posixpath.normpath(name)
    if normal in (".", ""):
        return "empty path refused"
    if normal in seen:
        return "appears twice"
    if member.issym():
        target = member.linkname
        if not target or target.startswith("/"):
            return f"symbolic link to absolute path {target!r} refused"
        resolved = posixpath.normpath(posixpath.join(posixpath.dirname(normal), target))
        if resolved == ".." or resolved.startswith("../"):
            return f"symbolic link to {target!r} points outside the archive"
    elif member.islnk():
        target = posixpath.normpath(member.linkname) if member.linkname else ""
        if member.linkname.startswith("/") or ".." in PurePosixPath(member.linkname).parts:
            return f"hard link to {member.linkname!r} points outside the archive"
        if target not in regular:
            return f"hard link to {member.linkname!r}, which is no earlier regular file"
    elif member.type in _SPECIAL:
        return f"{_SPECIAL[member.type]} refused"
    elif not (member.isreg() or member.isdir()):
        return f"member type {member.type!r} refused"
    return None


def _inside(path: Path, root: Path) -> bool:
    return os.path.realpath(path) == str(root) or os.path.realpath(path).startswith(
        str(root) + os.sep
    )


def _open_tar(archive: Path) -> tarfile.TarFile:
    try:
        return tarfile.open(archive, "r:*")
    except (OSError, tarfile.TarError) as exc:
        raise InputError(archive, f"not a readable tar archive: {exc}") from exc


def safe_extract(archive: str | Path, dest: str | Path) -> list[str]:
    """Unpack a tar archive into ``dest``; returns the regular files' names (normalised).

    Every member is checked first (nothing is written if one is refused); existing files are
    never overwritten; modes are reduced to 0644/0755.
    """
    archive, dest = Path(archive), Path(dest)
    with _open_tar(archive) as tar:
        try:
            members = tar.getmembers()
        except (OSError, tarfile.TarError, EOFError, zlib.error) as exc:
            raise InputError(archive, f"damaged tar archive: {exc}") from exc
        regular: set[str] = set()
        seen: set[str] = set()
        for member in members:
            problem = member_problem(member, regular, seen)
            if problem:
                raise InputError(archive, f"member {member.name!r}: {problem}; nothing unpacked")
            normal = posixpath.normpath(member.name)
            seen.add(normal)
            if member.isreg():
                regular.add(normal)
        dest.mkdir(parents=True, exist_ok=True)
        root = Path(os.path.realpath(dest))
        for member in members:
            try:
                _unpack(tar, member, root, archive)
            except OSError as exc:
                raise InputError(archive, f"member {member.name!r}: cannot unpack: {exc}") from exc
    return sorted(regular)


def _unpack(tar: tarfile.TarFile, member: tarfile.TarInfo, root: Path, archive: Path) -> None:
    normal = posixpath.normpath(member.name)
    target = root / normal
    target.parent.mkdir(parents=True, exist_ok=True)
    if not _inside(target.parent, root):
        raise InputError(archive, f"member {member.name!r}: would be written outside the folder")
    if member.isdir():
        target.mkdir(exist_ok=True)
        return
    if os.path.lexists(target):
        raise InputError(target, "exists already; not overwritten")
    if member.issym():
        os.symlink(member.linkname, target)
        if not _inside(target, root):
            target.unlink()
            raise InputError(archive, f"member {member.name!r}: link resolves outside the folder")
        return
    source = tar.extractfile(member.linkname if member.islnk() else member)
    mode = 0o755 if member.mode & 0o111 else 0o644
    fd = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, mode)
    with os.fdopen(fd, "wb") as handle, source:
        shutil.copyfileobj(source, handle, 1 << 20)


def _load_json(path: Path, report: Report) -> dict | None:
    try:
        document = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        report.problems.append(f"{path}: unreadable JSON: {exc}")
        return None
    if not isinstance(document, dict):
        report.problems.append(f"{path}: expected a JSON object")
        return None
    return document


def _check_file(path: Path, size: object, digest: object, what: str, report: Report) -> None:
    if not path.is_file():
        report.problems.append(f"{path}: listed in {what} but missing")
    elif path.stat().st_size != size:
        report.problems.append(f"{path}: {path.stat().st_size} bytes, {what} says {size}")
    elif sha256(path) != digest:
        report.problems.append(f"{path}: SHA-256 differs from {what}")


def _files_under(root: Path) -> set[str]:
    return {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()}


def check_manifests(root: Path, report: Report, *, strict: bool) -> None:
    """Check every file each ``manifests/*.json`` lists; files no manifest lists are problems
    when ``strict`` (a single archive) and warnings otherwise (a user's folder)."""
    listed: set[str] = set()
    manifests = sorted((root / "manifests").glob("*.json"))
    if not manifests:
        report.problems.append(f"{root}: no manifests/*.json")
        return
    for path in manifests:
        document = _load_json(path, report)
        if document is None:
            continue
        files = document.get("files")
        if not isinstance(files, list):
            report.problems.append(f"{path}: 'files' is not a list")
            continue
        listed.add(path.relative_to(root).as_posix())
        for entry in files:
            try:
                relative = entry["path"]
                _check_file(root / relative, entry["bytes"], entry["sha256"], path.name, report)
            except (KeyError, TypeError):
                report.problems.append(f"{path}: entry without path, bytes and sha256: {entry}")
                continue
            listed.add(relative)
        report.checked.append(f"{path.name}: {len(files)} files")
    unlisted = sorted(_files_under(root) - listed)
    for relative in unlisted:
        message = f"{root / relative}: in no manifest"
        (report.problems if strict else report.warnings).append(message)


def check_tables(root: Path, report: Report) -> None:
    """Check every ``tables/*.parquet`` and part ``tables/*/*.parquet`` against its schema in
    motiondb.db.tables."""
    paths = sorted([*(root / "tables").glob("*.parquet"), *(root / "tables").glob("*/*.parquet")])
    for path in paths:
        table = TABLES.get(path.stem if path.parent.name == "tables" else path.parent.name)
        if table is None:
            report.problems.append(f"{path}: not a MotionDB table")
            continue
        try:
            schema = pq.read_schema(path)
        except (OSError, pa.ArrowInvalid) as exc:
            report.problems.append(f"{path}: not a readable Parquet file: {exc}")
            continue
        if not schema.equals(table.schema, check_metadata=False):
            expected = ", ".join(f"{f.name}: {f.type}" for f in table.schema)
            report.problems.append(f"{path}: schema differs from the {table.name} table "
                                   f"({expected})")
    if paths:
        report.checked.append(f"{len(paths)} table schemas")


def check_descriptors(root: Path, report: Report) -> None:
    """Check datapackage.json and croissant.json, when present, against the files they list."""
    package = root / "datapackage.json"
    if package.exists() and (document := _load_json(package, report)) is not None:
        for resource in document.get("resources", []):
            listed = resource.get("path", "")
            paths = [root / p for p in (listed if isinstance(listed, list) else [listed])]
            if isinstance(listed, list):  # multipart: sizes add up, checksums are the manifests'
                missing = [p for p in paths if not p.is_file()]
                report.problems += [f"{p}: listed in {package.name} but missing" for p in missing]
                total = sum(p.stat().st_size for p in paths if p.is_file())
                if not missing and total != resource.get("bytes"):
                    report.problems.append(f"{resource.get('name')}: parts hold {total} bytes, "
                                           f"{package.name} says {resource.get('bytes')}")
            else:
                digest = str(resource.get("hash", "")).removeprefix("sha256:")
                _check_file(paths[0], resource.get("bytes"), digest, package.name, report)
            names = [f.get("name") for f in resource.get("schema", {}).get("fields", [])]
            for path in paths:
                if path.is_file() and path.suffix == ".parquet" and (
                        names != pq.read_schema(path).names):
                    report.problems.append(f"{path}: columns differ from {package.name}")
        report.checked.append(f"{package.name}: {len(document.get('resources', []))} resources")
    croissant = root / "croissant.json"
    if croissant.exists() and (document := _load_json(croissant, report)) is not None:
        files = [d for d in document.get("distribution", []) if d.get("@type") == "cr:FileObject"]
        for item in files:
            path = root / item.get("contentUrl", "")
            size = str(item.get("contentSize", "")).removesuffix(" B")
            if not size.isdigit():
                report.problems.append(f"{croissant}: {path.name}: contentSize is not '<n> B'")
                continue
            _check_file(path, int(size), item.get("sha256"), croissant.name, report)
        report.checked.append(f"{croissant.name}: {len(files)} files")


def verify_tree(root: str | Path, *, strict: bool = False) -> Report:
    """Verify an unpacked release tree (the ``<stem>/`` folder)."""
    root = Path(root)
    report = Report()
    check_manifests(root, report, strict=strict)
    check_tables(root, report)
    check_descriptors(root, report)
    return report


def read_sums(path: Path) -> dict[str, str]:
    """File name → SHA-256 of a ``SHA256SUMS`` file; raises InputError on a malformed line."""
    sums = {}
    for number, line in enumerate(path.read_text().splitlines(), 1):
        digest, sep, name = line.partition("  ")
        if not sep or len(digest) != 64 or not name or "/" in name:
            raise InputError(path, f"line {number}: expected '<sha256>  <file name>'")
        sums[name] = digest
    return sums


def verify_archive(archive: str | Path, expected_sha256: str | None = None) -> Report:
    """Verify one archive: its checksum (when known), safe unpacking, its manifest (which must
    list exactly its other files), table schemas and descriptors."""
    archive = Path(archive)
    report = Report()
    if expected_sha256 is not None and sha256(archive) != expected_sha256:
        report.problems.append(f"{archive}: SHA-256 differs from SHA256SUMS")
        return report
    with tempfile.TemporaryDirectory(prefix="motiondb-verify-") as tmp:
        try:
            safe_extract(archive, tmp)
        except InputError as exc:
            report.problems.append(str(exc))
            return report
        tops = sorted(Path(tmp).iterdir())
        if len(tops) != 1 or not tops[0].is_dir():
            report.problems.append(f"{archive}: expected one top-level folder, found "
                                   f"{[t.name for t in tops]}")
            return report
        tree = verify_tree(tops[0], strict=True)
        for path in sorted((tops[0] / "manifests").glob("*.json")):
            document = _load_json(path, Report()) or {}
            if document.get("archive") != archive.name:
                tree.problems.append(f"{archive}: manifest {path.name} names archive "
                                     f"{document.get('archive')!r}")
        report.extend(_relabel(tree, Path(tmp), archive))
    report.checked.insert(0, f"{archive.name}: unpacked safely")
    return report


def _relabel(report: Report, tmp: Path, archive: Path) -> Report:
    """Name problems by archive member instead of temporary path."""
    prefix = str(tmp) + os.sep

    def fix(lines: Iterable[str]) -> list[str]:
        return [line.replace(prefix, f"{archive.name}:") for line in lines]

    return Report(fix(report.checked), fix(report.problems), fix(report.warnings))


def verify_release(folder: str | Path) -> Report:
    """Verify a release folder: SHA256SUMS, release.json and every archive."""
    folder = Path(folder)
    report = Report()
    sums = read_sums(folder / "SHA256SUMS")
    index = _load_json(folder / "release.json", report) or {}
    archives: Mapping[str, dict] = {a.get("file"): a for a in index.get("archives", [])}
    if set(archives) != set(sums):
        report.problems.append(f"{folder}: release.json lists {sorted(archives)}, SHA256SUMS "
                               f"{sorted(sums)}")
    roots = set()
    for name, digest in sorted(sums.items()):
        path = folder / name
        entry = archives.get(name, {})
        if not path.is_file():
            report.problems.append(f"{path}: listed in SHA256SUMS but missing")
            continue
        if entry and (entry.get("bytes"), entry.get("sha256")) != (path.stat().st_size, digest):
            report.problems.append(f"{path}: size or SHA-256 differs from release.json")
        report.extend(verify_archive(path, digest))
        with _open_tar(path) as tar:
            first = tar.next()
            roots.add(first.name.split("/", 1)[0] if first else None)
    if index.get("root") and roots - {index["root"]}:
        report.problems.append(f"{folder}: archives unpack into {sorted(map(str, roots))}, "
                               f"release.json says {index['root']!r}")
    report.checked.insert(0, f"SHA256SUMS: {len(sums)} archives")
    return report


def verify_path(path: str | Path) -> Report:
    """Verify a release folder, a single archive or an unpacked release tree."""
    path = Path(path)
    if path.is_dir() and (path / "SHA256SUMS").is_file():
        return verify_release(path)
    if path.is_dir():
        return verify_tree(path)
    if path.is_file():
        sums_file = path.parent / "SHA256SUMS"
        expected = read_sums(sums_file).get(path.name) if sums_file.is_file() else None
        return verify_archive(path, expected)
    raise InputError(path, "no such archive or folder")

