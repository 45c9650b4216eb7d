"""The static website: Jinja2 templates from ``site/`` rendered from the published tables and the
index built from them (its tree, each motion's fit error, the example queries' results).

:func:`build_site` writes a self-contained folder (pages, per-motion player data as JavaScript
files that assign globals, the search index, the vendored three.js, copies of every public file)
that works from ``file://`` and from any static file server, and sends no request elsewhere.
Every user-provided string is escaped by Jinja2's autoescaping. The build is incremental: each
file's key is a digest of what it is made from, and a file whose key did not change since the
last build (:mod:`motiondb.web.state`, kept beside the site folder) is neither made nor
written; a file made again is rewritten only when its bytes change, and files no longer
produced are removed. Rebuilding after one motion changed makes that motion's page, the list
pages that show it and the search index only, and the result is always a cold build's.
"""

from __future__ import annotations

import filecmp
import itertools
import logging
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from stat import S_ISREG
from typing import Any, TypeVar

import duckdb
import jinja2
import numpy as np
from markupsafe import Markup, escape

from motiondb.body.model import DEFAULT_MODEL
from motiondb.db.index import connect, fit_errors, index_tree
from motiondb.db.query import QueryError
from motiondb.db.search import motion_ids
from motiondb.errors import InputError, MotionDBError
from motiondb.files import write_atomic
from motiondb.jobs.batches import MotionRun, stamp
from motiondb.jsdata import as_script
from motiondb.layout import RAW_PREFIX, SITE_STAGES, TABLES, Layout
from motiondb.manifest import read_manifest_files
from motiondb.privacy import Gate, PrivacyError, require_clean
from motiondb.resources import PROJECT_ROOT, SITE_DIR
from motiondb.taxonomy import Tree
from motiondb.web.columns import categories, read_columns
from motiondb.web.examples import SQL_EXAMPLES, SqlExample, read_tables, run_sql_examples
from motiondb.web.plots import Series, line_chart
from motiondb.web.records import (
    Catalog,
    dataset_info,
    describe,
    load_catalog,
    motion_records,
    read_table,
    search_entry,
    search_index,
    tag_counts,
)
from motiondb.web.state import (
    STATE_FORMAT,
    Entry,
    State,
    digest,
    files_digest,
    listing,
    names,
    open_state,
)

log = logging.getLogger(__name__)

THREE_JS = PROJECT_ROOT / "site" / "node_modules" / "three" / "build" / "three.min.js"
PAGE_SIZE = 100  # motions per list page (motion list, tag, subject and object pages)
SHOWN_ROWS = 20  # rows of an example query's result, motions of a tag query shown
T = TypeVar("T")
LEG_JOINTS = ("LHx", "RHx", "LKx", "RKx", "LAx", "RAx")
ARM_JOINTS = ("LSx", "RSx", "LEx", "REx")


@dataclass
class SiteWriter:
    """Writes files below ``root`` only when their bytes change, and records them in
    ``state`` (this build's view of the state database).

    Every file passes the privacy ``gate`` first: a finding raises
    :class:`~motiondb.privacy.PrivacyError` and the file is not written. :meth:`kept` keeps a
    file whose key is the one the last build recorded, when it is still as that build left it;
    ``skipped`` counts the files kept so."""

    root: Path
    state: State
    gate: Gate = field(default_factory=Gate)
    written: list[str] = field(default_factory=list)
    unchanged: list[str] = field(default_factory=list)
    skipped: int = 0

    def __post_init__(self) -> None:
        self.gate_identity = self.gate.identity()
        self._since_group: set[str] = set()  # recorded with a key since the last group
        self._prefix = f"{self.root}{os.sep}"

    def _as_left(self, relative: str, entry: Entry) -> bool:
        try:
            stat = os.lstat(self._prefix + relative)
        except OSError:
            return False
        return (stat.st_size, stat.st_mtime_ns) == (entry.size, entry.mtime_ns)

    def kept(self, key: str, relative: str, *companions: str) -> bool:
        """Whether ``relative`` was made from ``key`` by the last build and is as it left it,
        and so are those of ``companions`` that build made from ``key``: then all of them are
        kept (neither made nor written) and True is returned."""
        before = self.state.entries((relative, *companions))
        made = [r for r in (relative, *companions)
                if (e := before.get(r)) is not None and e.key == key]
        if not made or made[0] != relative or not all(self._as_left(r, before[r])
                                                      for r in made):
            return False
        self.state.keep(made)
        self._since_group.update(made)
        self.skipped += len(made)
        return True

    def kept_group(self, name: str, key: str) -> bool:
        """Whether the files the last build recorded as group ``name`` made from ``key``
        (:meth:`record_group`) are all as it left them: then they are kept (neither made nor
        written) and True is returned. Checks no file's own key, so a group's key must cover
        everything its files are made from."""
        known = self.state.memo(name)
        if known is None or known[0] != key:
            return False
        members = self.state.group(name)
        if set(members) != set(known[1]) or not all(self._as_left(r, e)
                                                    for r, e in members.items()):
            return False
        self.state.keep_memo(name)
        self.skipped += len(members)
        return True

    def record_group(self, name: str, key: str, names: Sequence[str]) -> None:
        """Record those of ``names`` that were recorded with their keys since the last group
        as group ``name`` made from ``key`` (none when the first, the group's main file, was
        not)."""
        members = sorted({r for r in names if r in self._since_group})
        if names and names[0] in self._since_group:
            self.state.set_group(name, members)
            self.state.set_memo(name, key, members)
        self._since_group.clear()

    def keep_memo(self, name: str) -> None:
        """Keep the value the last build derived under ``name`` (of a group kept whole)."""
        self.state.keep_memo(name)

    def remember(self, name: str, key: str, derive: Callable[[], T]) -> T:
        """``derive()`` (a JSON value), or the value the last build derived under ``name``
        from inputs with the same ``key``."""
        known = self.state.memo(name)
        if known is not None and known[0] == key:
            self.state.keep_memo(name)
            return known[1]
        value = derive()
        self.state.set_memo(name, key, value)
        return value

    def _record(self, relative: str, target: Path, key: str | None) -> None:
        stat = target.stat()
        self.state.record(relative, Entry(key, stat.st_size, stat.st_mtime_ns))
        if key is not None:
            self._since_group.add(relative)

    def write(self, relative: str, content: str | bytes, key: str | None = None) -> None:
        """Write ``content`` to ``root/relative`` unless the file already holds exactly it;
        record it as made from ``key`` (none: made again by the next build)."""
        data = content.encode() if isinstance(content, str) else content
        require_clean(self.gate.check_bytes(f"site/{relative}", data))
        target = self.root / relative
        if _size(target) == len(data) and target.read_bytes() == data:
            self.unchanged.append(relative)
        else:
            write_atomic(target, data)
            self.written.append(relative)
        self._record(relative, target, key)

    def copy(self, relative: str, source: Path) -> str:
        """Copy ``source`` to ``root/relative`` unless an identical copy is already there (kept
        without reading either while the source's size and modification time are as when the
        copy was made and checked); the copy's key."""
        stat = source.stat()
        key = digest("copy", self.gate_identity, relative, str(source), stat.st_size,
                     stat.st_mtime_ns)
        if self.kept(key, relative):
            return key
        require_clean(self.gate.check_file(f"site/{relative}", source))
        target = self.root / relative
        if _size(target) is not None and filecmp.cmp(source, target, shallow=False):
            self.unchanged.append(relative)
        else:
            target.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.")
            os.close(fd)
            try:
                shutil.copyfile(source, tmp)
                os.chmod(tmp, 0o644)
                os.replace(tmp, target)
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                raise
            self.written.append(relative)
        self._record(relative, target, key)
        return key

    def prune(self) -> list[str]:
        """Delete the files below ``root`` that this build neither made nor kept (and the
        folders that leaves empty); their names."""
        removed = self.state.stale(names(self.root))
        folders = set()
        for relative in removed:
            (self.root / relative).unlink(missing_ok=True)
            folders.update(Path(relative).parents)
        for folder in sorted(folders, key=lambda f: len(f.parts), reverse=True):
            path = self.root / folder
            if folder.parts and path.is_dir() and not any(path.iterdir()):
                path.rmdir()
        return removed


def _size(path: Path) -> int | None:
    """The size of a regular file (None when there is none: missing, a folder or a link)."""
    try:
        stat = os.lstat(path)
    except OSError:
        return None
    return stat.st_size if S_ISREG(stat.st_mode) else None


_DICT_ATTRIBUTES = frozenset(dir(dict))


class _Environment(jinja2.Environment):
    """Jinja2's environment, but ``d.name`` of a plain dict without such an attribute is its
    item at once: Jinja2's result, without an AttributeError raised for every record field."""

    def getattr(self, obj: Any, attribute: str) -> Any:
        """``obj.attribute`` in a template."""
        if type(obj) is dict and attribute not in _DICT_ATTRIBUTES:
            try:
                return obj[attribute]
            except KeyError:
                pass
        return super().getattr(obj, attribute)


class PageLinks:
    """The template global ``page_links``: the links of page ``number`` of a list of ``pages``
    pages (``stem.html``, ``stem.2.html``, ...; the current page's number bold), each link
    followed by a space. A list's links are made once per folder depth (``root``)."""

    def __init__(self) -> None:
        self._links: dict[tuple[str, int, str], list[str]] = {}

    def __call__(self, stem: str, number: int, pages: int, root: str) -> Markup:
        """The links as seen from page ``number``."""
        links = self._links.get((stem, pages, root))
        if links is None:
            names = [f"{stem}.html", *(f"{stem}.{p}.html" for p in range(2, pages + 1))]
            links = self._links[stem, pages, root] = [
                f'<a href="{escape(root + name)}">{p}</a> ' for p, name in enumerate(names, 1)]
        return Markup("".join([*links[:number - 1], f"<b>{number}</b> ", *links[number:]]))


def environment(templates: Path = SITE_DIR / "templates") -> jinja2.Environment:
    """The Jinja2 environment: autoescaping on, undefined variables are errors."""
    env = _Environment(
        loader=jinja2.FileSystemLoader(str(templates)),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        auto_reload=False,  # a build reads each template once (checking them costs stats)
    )
    env.filters["mm"] = lambda v, digits=2: "—" if v is None else f"{v * 1000:.{digits}f}"
    env.filters["num"] = lambda v, digits=2: "—" if v is None else f"{v:.{digits}f}"
    env.filters["bytes"] = human_bytes
    env.globals["page_links"] = PageLinks()
    return env


def human_bytes(count: int | None) -> str:
    """A byte count in B, kB, MB or GB (powers of 1000)."""
    if count is None:
        return "—"
    value = float(count)
    for unit in ("B", "kB", "MB", "GB"):
        if value < 1000 or unit == "GB":
            return f"{value:.0f} {unit}" if unit == "B" else f"{value:.1f} {unit}"
        value /= 1000
    return f"{value:.1f} GB"


def _groups(values: np.ndarray) -> tuple[np.ndarray, dict[str, int]]:
    """Each row's group number and the number of each group by its text."""
    distinct, codes = categories(values)
    return codes, {str(v): k for k, v in enumerate(distinct)}


def _by_time(columns: Mapping[str, np.ndarray], group: str | None) -> dict[str, dict]:
    """Split columns by a group column (or one group ''), each sorted by time."""
    if group is None:
        codes, numbers = np.zeros(len(columns["time_s"]), dtype=np.int64), {"": 0}
    else:
        codes, numbers = _groups(columns[group])
    out = {}
    for key in sorted(numbers):
        rows = codes == numbers[key]
        order = np.argsort(columns["time_s"][rows], kind="stable")
        out[key] = {k: v[rows][order] for k, v in columns.items()}
    return out


def _long_chart(
    columns: Mapping[str, np.ndarray], name_col: str, value_col: str, names: Sequence[str],
    factor: float, title: str, y_label: str,
) -> str | None:
    """Chart of a long table (one row per time and name) for the selected names."""
    series, x = [], None
    codes, numbers = _groups(columns[name_col])
    for name in names:
        if name not in numbers:
            continue
        rows = codes == numbers[name]
        order = np.argsort(columns["time_s"][rows], kind="stable")
        x = columns["time_s"][rows][order]
        series.append(Series(name, columns[value_col][rows][order] * factor))
    if not series:
        return None
    return line_chart(x, series, title=title, x_label="time (s)", y_label=y_label)


def motion_charts(motion_dir: Path) -> list[str]:
    """SVG charts of one motion's per-motion tables (those that exist and have rows)."""
    charts: list[str | None] = []
    fit = read_columns(motion_dir / "fit_frames.parquet")
    if fit is not None and len(fit["time_s"]):
        for subject, rows in _by_time(fit, "subject_id").items():
            charts.append(line_chart(
                rows["time_s"],
                [Series("mean", rows["mean_error_m"] * 1000),
                 Series("max", rows["max_error_m"] * 1000)],
                title=f"Marker error per frame — {subject}", x_label="time (s)",
                y_label="error (mm)"))
    angles = read_columns(motion_dir / "joint_angles.parquet")
    if angles is not None and len(angles["time_s"]):
        for subject, rows in _by_time(angles, "subject_id").items():
            for joints, part in ((LEG_JOINTS, "legs"), (ARM_JOINTS, "arms")):
                charts.append(_long_chart(rows, "joint", "angle_rad", joints, 180 / np.pi,
                                          f"Joint angles, {part} — {subject}", "angle (°)"))
    root = read_columns(motion_dir / "root_poses.parquet")
    if root is not None and len(root["time_s"]):
        for subject, rows in _by_time(root, "subject_id").items():
            charts.append(line_chart(
                rows["time_s"], [Series(a, rows[f"{a}_m"]) for a in "xyz"],
                title=f"Root (pelvis) position — {subject}", x_label="time (s)",
                y_label="position (m)"))
    plates = read_columns(motion_dir / "force_plates.parquet")
    if plates is not None and len(plates["time_s"]):
        names = sorted(set(plates["plate"].tolist()))
        plates = {**plates, "plate": plates["plate"].astype(str)}
        charts.append(_long_chart(plates, "plate", "fz_n", [str(p) for p in names], 1.0,
                                  "Vertical ground reaction force per plate", "Fz (N)"))
    sensors = read_columns(motion_dir / "force_sensors.parquet")
    if sensors is not None and len(sensors["time_s"]):
        for sensor, rows in _by_time(sensors, "sensor").items():
            charts.append(line_chart(
                rows["time_s"], [Series(a, rows[f"f{a}_n"]) for a in "xyz"],
                title=f"External force sensor — {sensor}", x_label="time (s)",
                y_label="force (N)"))
    imu = read_columns(motion_dir / "imu.parquet")
    if imu is not None and len(imu["time_s"]):
        for sensor, rows in _by_time(imu, "sensor").items():
            charts.append(line_chart(
                rows["time_s"], [Series(a, rows[f"acc_{a}_mps2"]) for a in "xyz"],
                title=f"IMU specific force — {sensor}", x_label="time (s)",
                y_label="specific force (m/s²)"))
            charts.append(line_chart(
                rows["time_s"], [Series(a, rows[f"gyr_{a}_radps"]) for a in "xyz"],
                title=f"IMU angular velocity — {sensor}", x_label="time (s)",
                y_label="angular velocity (rad/s)"))
    charts.extend(_analysis_charts(motion_dir))
    return [c for c in charts if c]


def _analysis_charts(motion_dir: Path) -> list[str | None]:
    """Charts of the analysis tables: centre of mass, angular momentum, contact timeline."""
    charts: list[str | None] = []
    com = read_columns(motion_dir / "com.parquet")
    if com is not None and len(com["time_s"]):
        for subject, rows in _by_time(com, "subject_id").items():
            charts.append(line_chart(
                rows["time_s"], [*(Series(a, rows[f"{a}_m"]) for a in "xyz"),
                                 Series("support margin", rows["support_margin_m"])],
                title=f"Centre of mass — {subject}", x_label="time (s)", y_label="(m)"))
            charts.append(line_chart(
                rows["time_s"], [Series(a, rows[f"v{a}_mps"]) for a in "xyz"],
                title=f"Centre of mass velocity — {subject}", x_label="time (s)",
                y_label="velocity (m/s)"))
    momentum = read_columns(motion_dir / "angular_momentum.parquet")
    if momentum is not None and len(momentum["time_s"]):
        for subject, rows in _by_time(momentum, "subject_id").items():
            charts.append(line_chart(
                rows["time_s"], [Series(a, rows[f"l{a}_kgm2ps"]) for a in "xyz"],
                title=f"Whole-body angular momentum about the CoM — {subject}",
                x_label="time (s)", y_label="(kg·m²/s)"))
    contacts = read_columns(motion_dir / "contacts.parquet")
    if contacts is not None and len(contacts["time_s"]):
        for subject, rows in _by_time(contacts, "subject_id").items():
            segments = sorted(set(rows["segment"].tolist()))
            timeline = {**rows, "in_contact": rows["in_contact"].astype(float)
                        + 1.5 * np.array([segments.index(g) for g in rows["segment"]])}
            charts.append(_long_chart(timeline, "segment", "in_contact", segments, 1.0,
                                      f"Contacts (step up = in contact) — {subject}",
                                      "segment"))
    charts.extend(_dynamics_charts(motion_dir))
    return charts


def _dynamics_charts(motion_dir: Path) -> list[str | None]:
    """Charts of the inverse dynamics of the subjects with frames whose external forces are
    all measured: leg joint torques, and the root residuals on those frames."""
    charts: list[str | None] = []
    residuals = read_columns(motion_dir / "root_residuals.parquet")
    torques = read_columns(motion_dir / "joint_torques.parquet")
    if residuals is None or torques is None or not len(residuals["time_s"]):
        return charts
    measured = set(residuals["subject_id"][residuals["is_measured"].astype(bool)].tolist())
    for subject, rows in _by_time(torques, "subject_id").items():
        if subject in measured:
            charts.append(_long_chart(rows, "joint", "torque_nm", LEG_JOINTS, 1.0,
                                      f"Joint torques, legs — {subject}", "torque (N·m)"))
    for subject, rows in _by_time(residuals, "subject_id").items():
        if subject in measured:
            keep = np.where(rows["is_measured"].astype(bool), 1.0, np.nan)
            moment = np.sqrt(sum(rows[f"m{a}_nm"] ** 2 for a in "xyz"))
            charts.append(line_chart(
                rows["time_s"], [*(Series(f"F{a} (N)", rows[f"f{a}_n"] * keep) for a in "xyz"),
                                 Series("|M| (N·m)", moment * keep)],
                title=f"Root residuals on the measured frames — {subject}",
                x_label="time (s)", y_label="force (N), moment (N·m)"))
    return charts


def paged(stem: str, items: Sequence[T]) -> Iterator[tuple[str, Sequence[T], int, int]]:
    """A list split into pages of PAGE_SIZE: (page path, items, number from 1, pages) for
    ``stem.html``, ``stem.2.html``, ... (ids never contain dots, so these cannot collide)."""
    pages = max(1, -(-len(items) // PAGE_SIZE))
    for number in range(1, pages + 1):
        relative = f"{stem}.html" if number == 1 else f"{stem}.{number}.html"
        yield relative, items[(number - 1) * PAGE_SIZE : number * PAGE_SIZE], number, pages


def frames_published(record: Mapping) -> bool:
    """Whether a motion's frame data (markers, reconstruction, analysis) may be shown: its
    capture data are public and its reconstruction succeeded."""
    reconstructed = any(s["stage"] == "reconstruct" and s["status"] == "ok"
                        for s in record["stages"])
    return record["data_visibility"] == "public" and reconstructed


def support_phases(motion_dir: Path) -> list[dict]:
    """Rows of the motion's support_poses table (empty when absent), by subject and phase."""
    path = motion_dir / "support_poses.parquet"
    if not path.exists():
        return []
    return sorted(read_table([path]), key=lambda r: (r["subject_id"], r["phase"]))


def _videos(record: Mapping) -> list[dict]:
    """A motion's published (anonymised) videos with their sync offsets."""
    return [
        {"src": f"files/{f['path']}", "sync_offset_s": f.get("sync_offset_s") or 0.0,
         "camera": f.get("camera") or ""}
        for f in record["files"] if f["kind"] == "video"
    ]


TAG_QUERY_EXAMPLES = (
    "walk AND slow",
    "run OR (walk AND NOT slow)",
    "locomotion/bipedal AND has:video",
    "manipulation AND object:cup",
    "walk AND height>=1.8",
    "sex:female AND duration:4..",
    "NOT motion/locomotion",
)


def tag_query_examples(con: duckdb.DuckDBPyConnection) -> list[dict]:
    """The example queries run on an open index connection by :mod:`motiondb.db.search` (the
    query language's own evaluator)."""
    tree = index_tree(con)
    out = []
    for text in TAG_QUERY_EXAMPLES:
        try:
            out.append({"query": text, "motions": motion_ids(con, text, tree), "error": None})
        except QueryError as exc:
            out.append({"query": text, "motions": [], "error": exc.short})
    return out


@dataclass(frozen=True)
class BuildReport:
    """What a build did: files written, made but left unchanged (same bytes), the number kept
    without being made (their keys had not changed) and removed; motions that failed."""

    written: tuple[str, ...]
    unchanged: tuple[str, ...]
    skipped: int
    removed: tuple[str, ...]
    failed: tuple[tuple[str, str], ...]


def state_path(out: Path) -> Path:
    """The build state of the site folder ``out``: a file beside it, so never published."""
    return out.with_name(f"{out.name}.state.sqlite")


def build_identity(templates: Path, gate: Gate, **values: object) -> str:
    """What every key starts from: MotionDB's code, the templates, the reference model (the
    player's skeleton), the privacy gate's identity and ``values`` (what any page may show)."""
    package = Path(__file__).resolve().parent.parent
    code = [p for p in package.rglob("*.py") if p.relative_to(package).parts[0] != "data"]
    return digest(STATE_FORMAT, files_digest(code, package),
                  files_digest([p for p in templates.rglob("*") if p.is_file()], templates),
                  files_digest([DEFAULT_MODEL], DEFAULT_MODEL.parent), gate.identity(), values)


def _sources(writer: SiteWriter, layout: Layout, motion_id: str,
             manifest: tuple[int, int] | None) -> dict[str, str]:
    """Where a motion's raw files are (public path -> local path), from its manifest; read
    again only when the manifest's size or modification time (``manifest``) changed."""

    def read() -> dict[str, str]:
        return {f.public_path(motion_id): f.source
                for f in read_manifest_files(layout.manifest(motion_id))}

    if manifest is None:
        return read()  # no manifest: reading it says why
    return writer.remember(f"sources/{motion_id}", digest(manifest), read)


def sql_results(writer: SiteWriter, layout: Layout, index: Path,
                identity: str) -> list[dict]:
    """The SQL examples' results (columns, the first SHOWN_ROWS rows, the number of rows or
    the error), each run again only when a table it reads changed (by its files' sizes and
    modification times): most read frame tables, which a tag edit does not touch."""
    out = []
    with connect(index) as con:
        for number, example in enumerate(SQL_EXAMPLES):
            names = sorted(read_tables(con, example.sql) & set(TABLES))
            key = digest(identity, example.sql, SHOWN_ROWS,
                         [[name, [stamp(p) for p in layout.table_files(name)]]
                          for name in names])

            def run(example: SqlExample = example) -> dict:
                (result,) = run_sql_examples(con, (example,))
                return {"columns": result["columns"], "rows": result["rows"][:SHOWN_ROWS],
                        "count": len(result["rows"]), "error": result["error"]}

            out.append({**writer.remember(f"sql/{number}", key, run), "example": example})
    return out


def one_down(fragment: str) -> Markup:
    """An HTML fragment of the top folder whose links all start with the root (``href="{{ root
    }}..."``), as it is one folder down: each link starts with ``../`` (``href="`` cannot be
    in escaped text, whose quotes are entities)."""
    return Markup(str(fragment).replace(' href="', ' href="../'))


class _Rendered(dict):
    """Markup by id (of a motion's list row, a tag's link), each rendered when first used;
    at most ``limit`` are held (the oldest are made again when used again)."""

    def __init__(self, render: Callable[[str], str], limit: int = 20_000) -> None:
        super().__init__()
        self.render, self.limit = render, limit

    def __missing__(self, key: str) -> str:
        return self.put(key, self.render(key))

    def put(self, key: str, markup: str) -> str:
        """Hold ``markup`` as the one of ``key``."""
        if len(self) >= self.limit:
            for old in list(itertools.islice(self, self.limit // 2)):
                del self[old]
        self[key] = markup
        return markup


def build_site(
    results_root: Path,
    out: Path,
    *,
    index: Path,
    gate: Gate,
    three_js: Path = THREE_JS,
    templates: Path = SITE_DIR / "templates",
    static: Path = SITE_DIR / "static",
    player: bool = True,
    tag_queries: bool = True,
    runs: Mapping[str, Mapping[str, MotionRun]] | None = None,
) -> BuildReport:
    """Build the website from ``results_root`` (tables, manifests and per-motion results) and
    the ``index`` built from its tables into ``out``. The index is read, never written; the
    motions' public raw files are copied from where their manifests say they are.

    Incremental: each file has a key, a digest of everything it is made from (the build
    identity of :func:`build_identity`; a motion page's record, per-motion result files by
    size and modification time, subjects and objects, copied sources; a list page's member
    motions and its own values); a file whose key and bytes are as the last build recorded
    (:func:`state_path`) is kept without being made, so the output is always that of a cold
    build. A motion whose page cannot be built is logged and listed in the report (and made
    again by the next build); the rest of the site is still built. ``player=False`` skips the
    3D player data and ``tag_queries=False`` the tag query examples (scale benchmarks). Every
    file made passes the privacy ``gate``; a finding stops the build.

    ``runs``: the batch records (stage -> motion id -> its run) of the stages whose results
    the motion pages read (:data:`motiondb.layout.SITE_STAGES`). With them a motion whose
    record and runs are unchanged is kept as a whole (its page, player data and copies),
    without looking at its result or raw files: at 10,000 motions those checks were most of a
    rebuild.
    """
    results_root, out = Path(results_root), Path(out)
    if not three_js.is_file():
        raise InputError(three_js, "three.js not found: run `npm ci --prefix site` (make setup)")
    catalog = load_catalog(results_root / "tables",
                           optional=("videos", "motion_stages", "calibrations"))
    with connect(index) as con:
        tree = index_tree(con)
        errors = fit_errors(con)
        tags = tag_query_examples(con) if tag_queries else []
    if set(errors) != set(catalog.arrow("motions").column("motion_id").to_pylist()):
        raise InputError(index, "the index holds other motions than the tables: rebuild it")
    out.parent.mkdir(parents=True, exist_ok=True)
    with open_state(state_path(out)) as state:
        site = _Site(results_root, out, index, gate, catalog, tree, errors, tags,
                     SiteWriter(out, state, gate), templates=templates, player=player)
        site.common(three_js, static)
        failed = site.motion_pages(runs)
        site.lists()
        removed = site.writer.prune()
    return BuildReport(tuple(site.writer.written), tuple(site.writer.unchanged),
                       site.writer.skipped, tuple(removed), tuple(failed))


class _Site:
    """One build of the site (:func:`build_site`): its inputs, what the motion pages found
    out about the motions (digests, list memberships, totals) and the writer."""

    def __init__(self, results_root: Path, out: Path, index: Path, gate: Gate,
                 catalog: Catalog, tree: Tree, errors: Mapping[str, float | None],
                 tags: list[dict], writer: SiteWriter, *, templates: Path,
                 player: bool) -> None:
        self.layout, self.index = Layout(results_root), index
        self.catalog, self.tree = catalog, tree
        self.tags, self.writer, self.player = tags, writer, player
        self.info = dataset_info(catalog)
        self.records = motion_records(catalog, tree, errors)
        self.counts = tag_counts(self.records, tree)
        self.env = environment(templates)
        self.identity = build_identity(templates, gate, dataset=self.info,
                                       tree=[repr(n) for n in tree.nodes], player=player,
                                       page_size=PAGE_SIZE)
        self.nodes = {n.id: {"id": n.id, "label": n.label, "path": tree.path(n.id),
                             "depth": tree.depth(n.id), "description": n.description}
                      for n in tree.nodes}
        self.counted = {k: {**node, "count": self.counts[k]} for k, node in self.nodes.items()}
        self.position = {n.id: k for k, n in enumerate(tree.nodes)}
        self.subjects = {s["subject_id"]: s for s in catalog.table("subjects")}
        self.objects = {o["object_id"]: o for o in catalog.table("objects")}
        # what the motion pages find out, for the list pages
        self.digests: dict[str, str] = {}
        self.search: list[dict] = []
        self.by_subject: dict[str, list[str]] = {k: [] for k in self.subjects}
        self.by_object: dict[str, list[str]] = {k: [] for k in self.objects}
        self.totals = {"motions": 0, "hours": 0.0, "subjects": len(self.subjects),
                       "objects": len(self.objects), "files": 0, "bytes": 0}
        macros = self.env.get_template("_macros.html").module
        # each tag's link and motion's list row rendered once (pages are 0 or 1 folder deep)
        link = _Rendered(lambda t: macros.tag_link(self.nodes[t], ""))
        self.links = {0: link, 1: _Rendered(lambda t: one_down(link[t]))}
        self.row = lambda record: macros.motion_row(record, link, "")
        top = _Rendered(lambda m: self.row(self.records.record(m)))
        self.rows = {0: top, 1: _Rendered(lambda m: one_down(top[m]))}
        self.todo: list[tuple[str, str, str, dict]] = []  # shared pages to make

    def page(self, relative: str, template: str, key: str | None, **context: object) -> None:
        """Render and write a page."""
        depth = relative.count("/")
        html = self.env.get_template(template).render(
            root="../" * depth, page=relative, dataset=self.info, rows=self.rows[depth],
            links=self.links[depth], **context)
        self.writer.write(relative, html, key)

    def shared(self, relative: str, template: str, **context: object) -> None:
        """A page keyed by its context (member ``motions``, ids, by their digests; their rows
        and the tag links are functions of the records and the identity), made by
        :meth:`make_shared` unless it is kept."""
        key = digest(self.identity, template, relative, {
            name: [self.digests[m] for m in value] if name == "motions" else value
            for name, value in context.items()})
        if not self.writer.kept(key, relative):
            self.todo.append((relative, template, key, context))

    def make_shared(self) -> None:
        """Make the shared pages not kept: the list rows of their motions first, from the
        records made in id order, CHUNK at a time (a row is rendered once per build)."""
        needed = sorted({m for *_, context in self.todo for m in context.get("motions", ())})
        top = self.rows[0]
        top.limit = max(top.limit, len(needed) + 1)
        for start in range(0, len(needed), self.records.CHUNK):
            for record in self.records.records(needed[start:start + self.records.CHUNK]):
                top.put(record["motion_id"], self.row(record))
        for relative, template, key, context in self.todo:
            if "motions" in context:
                context = {**context, "motions": [{"motion_id": m} for m in context["motions"]]}
            self.page(relative, template, key, **context)
        self.todo.clear()

    def common(self, three_js: Path, static: Path) -> None:
        """The vendored three.js and the static files."""
        self.writer.copy("vendor/three.min.js", three_js)
        for path in sorted(p for p in static.rglob("*") if p.is_file()):
            self.writer.copy(f"static/{path.relative_to(static).as_posix()}", path)

    def _found(self, record: Mapping) -> None:
        """Note what the list pages need of a motion's record."""
        motion_id = record["motion_id"]
        self.digests[motion_id] = digest(record)
        self.search.append(search_entry(record, self.position))
        for subject_id in set(record["subjects"]):
            self.by_subject.get(subject_id, []).append(motion_id)
        for object_id in set(record["objects"]):
            self.by_object.get(object_id, []).append(motion_id)
        self.totals["motions"] += 1
        self.totals["hours"] += (record["duration_s"] or 0.0) / 3600.0
        self.totals["files"] += len(record["files"])
        self.totals["bytes"] += sum(f["bytes"] or 0 for f in record["files"])

    def motion_pages(self, runs: Mapping[str, Mapping[str, MotionRun]] | None
                     ) -> list[tuple[str, str]]:
        """Every motion's page, player data and copies of its files; the motions whose page
        could not be built, with why."""
        writer, layout = self.writer, self.layout
        object_markers: dict[str, list] = {}
        for row in sorted(self.catalog.table("object_markers"),
                          key=lambda r: (r["object_id"], r["marker"])):
            object_markers.setdefault(row["object_id"], []).append(
                [row["x_m"], row["y_m"], row["z_m"]])
        sizes = {k: (s["height_m"], s["mass_kg"]) for k, s in self.subjects.items()}
        failed: list[tuple[str, str]] = []
        for record in self.records:
            self._found(record)
            motion_id = record["motion_id"]
            motion_dir = layout.motion_dir(motion_id)
            relative, script = f"motion/{motion_id}.html", f"data/motion/{motion_id}.js"
            # the player is given the sizes and markers of the motion's own subjects and objects
            own_sizes = {s: sizes[s] for s in record["subjects"] if s in sizes}
            own_markers = {o: object_markers[o] for o in record["objects"]
                           if o in object_markers}
            shown = {"subjects": [self.subjects.get(s, {"subject_id": s})
                                  for s in record["subjects"]],
                     "objects": [self.objects.get(o, {"object_id": o})
                                 for o in record["objects"]]}
            group = f"motion/{motion_id}"
            whole = None if runs is None else digest(
                self.identity, group, self.digests[motion_id], shown, own_sizes, own_markers,
                [(r := runs.get(stage, {}).get(motion_id)) and [r.status, r.fingerprint,
                                                                r.outputs]
                 for stage in SITE_STAGES])
            if whole is not None and writer.kept_group(group, whole):
                writer.keep_memo(f"sources/{motion_id}")
                continue
            try:
                inputs = listing(motion_dir)  # every result file the page and player may read
                sources = _sources(writer, layout, motion_id, inputs.get("manifest.json"))
                copies, copied = [], []
                for file in record["files"]:
                    if file["path"].startswith(f"{RAW_PREFIX}/"):  # where ingestion found it
                        source = Path(sources[file["path"]])
                    else:
                        source = layout.local(file["path"])
                    if source.is_file():
                        copied.append(f"files/{file['path']}")
                        copies.append(writer.copy(copied[-1], source))
                videos = [v for v in _videos(record) if v["src"] in copied]
                frames = frames_published(record)
                has_player = self.player and frames and self._player(
                    script, record, motion_dir, inputs, copies, own_sizes, own_markers, videos)
                key = digest(self.identity, "motion", self.digests[motion_id], inputs, copies,
                             shown, own_sizes, own_markers, has_player)
                if not writer.kept(key, relative):
                    self.page(relative, "motion.html", key, motion=record, **shown,
                              charts=motion_charts(motion_dir) if frames else [],
                              phases=support_phases(motion_dir) if frames else [],
                              videos=videos, has_player=has_player)
                if whole is not None:
                    writer.record_group(group, whole, [relative, script, *copied])
            except PrivacyError:
                raise  # never a page with a private value: the build stops
            except (MotionDBError, OSError, ValueError, KeyError) as exc:
                log.error("motion %s: page not built: %s", motion_id, exc)
                failed.append((motion_id, str(exc)))
                self.page(relative, "motion.html", None, motion=record,
                          subjects=[], objects=[], charts=[], phases=[], videos=[],
                          has_player=False, build_error=str(exc))
        return failed

    def _player(self, script: str, record: Mapping, motion_dir: Path,
                inputs: Mapping[str, tuple[int, int]], copies: Sequence[str],
                own_sizes: Mapping, own_markers: Mapping, videos: Sequence[dict]) -> bool:
        """Make (or keep) a motion's player data; whether it has any. Keyed by what the data
        are made from (not the record's tags or comment: their edit keeps the data)."""
        made_from = {k: record[k] for k in ("motion_id", "n_frames", "rate_hz")}
        key = digest(self.identity, "player", made_from, inputs, copies, own_sizes,
                     own_markers, videos)
        if self.writer.kept(key, script):
            return True
        # imported here: pinocchio and numba, for a motion's player data only
        from motiondb.web.player import player_payload

        payload = player_payload(motion_dir, made_from, own_sizes,
                                 {k: np.array(v) for k, v in own_markers.items()},
                                 [{**v, "src": f"../{v['src']}"} for v in videos])
        if payload is None:
            return False
        self.writer.write(script, as_script("MOTIONDB_MOTION", payload), key)
        return True

    def lists(self) -> None:
        """The search index and every page that lists motions, tags, subjects or objects."""
        writer, catalog, tree, counted = self.writer, self.catalog, self.tree, self.counted
        subjects, objects, ids = self.subjects, self.objects, self.records.ids
        index_key = digest(self.identity, "data/index.js", [self.digests[m] for m in ids],
                           *(catalog.table(t) for t in ("subjects", "objects", "institutions",
                                                        "projects")))
        if not writer.kept(index_key, "data/index.js"):
            writer.write("data/index.js", as_script(
                "MOTIONDB_INDEX", search_index(self.search, tree, catalog)), index_key)
        sql = sql_results(writer, self.layout, self.index, self.identity)
        for relative, members, number, pages in paged("motions", ids):
            self.shared(relative, "motions.html", motions=members, number=number, pages=pages,
                        subjects=sorted(subjects), objects=sorted(objects))
        by_tag: dict[str, list[str]] = {}
        for motion_id, node_ids in self.records.tags.items():
            for node_id in {a for t in node_ids for a in (t, *tree.ancestors(t))}:
                by_tag.setdefault(node_id, []).append(motion_id)
        for node_id, tagged in sorted(by_tag.items()):
            for relative, members, number, pages in paged(f"tag/{node_id}", tagged):
                self.shared(relative, "tag.html", node=counted[node_id], motions=members,
                            number=number, pages=pages,
                            ancestors=[counted[a] for a in reversed(tree.ancestors(node_id))],
                            children=[counted[c] for c in tree.children(node_id)])
        self.shared("tree.html", "tree.html", tree_nodes=[counted[n.id] for n in tree.nodes])
        calibrations: dict[str, list[dict]] = {}
        for row in sorted(catalog.table("calibrations"), key=lambda r: r["session"]):
            models = {}
            # derived/calibrations/<subject>/<session>.urdf, .osim, .xml
            for kind in ("model_urdf", "model_osim", "model_mmm"):
                if row[kind] and (source := self.layout.local(row[kind])).is_file():
                    writer.copy(f"files/{row[kind]}", source)
                    models[kind] = f"files/{row[kind]}"
            calibrations.setdefault(row["subject_id"], []).append({**row, "files": models})
        for subject_id, subject in sorted(subjects.items()):
            performed = self.by_subject[subject_id]
            for relative, members, number, pages in paged(f"subject/{subject_id}", performed):
                self.shared(relative, "subject.html", subject=subject, motions=members,
                            total=len(performed), number=number, pages=pages,
                            calibrations=calibrations.get(subject_id, []))
        for object_id, obj in sorted(objects.items()):
            used = self.by_object[object_id]
            for relative, members, number, pages in paged(f"object/{object_id}", used):
                self.shared(relative, "object.html", obj=obj, motions=members, total=len(used),
                            number=number, pages=pages)
        self.shared("subjects.html", "subjects.html",
                    subjects=[subjects[k] for k in sorted(subjects)],
                    counts={k: len(v) for k, v in self.by_subject.items()})
        self.shared("objects.html", "objects.html",
                    objects=[objects[k] for k in sorted(objects)],
                    counts={k: len(v) for k, v in self.by_object.items()})
        self.shared("queries.html", "queries.html", sql=sql, tags=self.tags, shown=SHOWN_ROWS)
        self.shared("downloads.html", "downloads.html")
        motion_nodes = ([counted[i] for i in tree.descendants("motion")]
                        if "motion" in tree else [])
        self.shared("index.html", "index.html", totals=self.totals,
                    stats={q: describe([s[q] for s in subjects.values()])
                           for q in ("age_years", "height_m", "mass_kg")},
                    motion_types=[n for n in motion_nodes if n["count"] and n["depth"] > 0],
                    fit_quality=sorted(catalog.table("fit_quality"),
                                       key=lambda r: r["category"]))
        self.make_shared()
