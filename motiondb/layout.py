"""The results layout: every path below the results folder, the per-motion tables with the
stage that writes each, and the public names of local files.

Imported by the Snakefile (``rules/common.smk``) and by the code, so that a path is written
once. A results folder holds::

    sample/                          the bundled sample's raw dataset (when no raw is configured)
    motions/<id>/manifest.json       ingestion's manifest (motiondb.manifest), also its status
    motions/<id>/<stage>.json        the status of each later stage (motiondb.stage)
    motions/<id>/<table>.parquet     the motion's per-motion tables (PER_MOTION_TABLES)
    motions/<id>/static_markers.parquet  its subjects' static trial markers (ingestion; internal)
    motions/<id>/motion.xml          the MMM motion (reconstruction)
    motions/<id>/video/              anonymised web videos, posters, thumbnails
    motions/<id>/<stage>.key         what the motion's stage last ran on (motiondb.jobs.batches)
    batches/<stage>/<batch>.json     a batch job's record: its motions' statuses and outputs
    batches/describe/<batch>.json    a batch's descriptions (tags, comment; motiondb.jobs.describe)
    batches/triggers/<stage>/<batch>.json  what planning saw of the raw files a batch job reads
    calibrations/<subject>/<session>.json  a subject's calibration of one capture session
    calibrations/<subject>/<session>.urdf, .osim, .xml  its calibrated model (URDF, OpenSim, MMM)
    calibrations/record.json         the calibrate job's record (each session's status, sources)
    calibrations/state.json, members.json  the last record and the manifests' subjects (local)
    tables/<table>.parquet           the dataset tables made from metadata (METADATA_TABLES, ...)
    tables/<table>/<batch>.parquet   the partitioned tables (PER_MOTION_TABLES), a file per batch
    reports/                         run.json, failures.csv, privacy.json
    index/motiondb.duckdb            the DuckDB index
    model/                           the reference model's report and exports
    site/                            the static website
    site.state.sqlite                the site build's state (what each file was made from)
    planning.state.json              what planning found each motion reads, and when
    reports/privacy.state.json       the table files the gate found clean, and under what
    reports/tables.state.json        the key each motion's rows of the dataset tables came from
    reports/tables.known/<table>.parquet  links to the tables those rows are in (local)
    reports/parts.known/               the same for the table parts, by batch (local)
    release/                         release archives (``snakemake release``)
    logs/, benchmarks/               one per job

Public names: a file below the raw dataset is ``raw/<path>``, a file below the results folder
``derived/<path>`` (tables, site, messages); local folders are never published.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path, PurePosixPath

STAGES = ("ingest", "reconstruct", "analysis", "video")
"""The per-motion stages, in the order their data flows."""
SITE_STAGES = ("ingest", "reconstruct", "analysis")
"""The per-motion stages whose results a motion's site page, player data and copies are made
from (its videos come with the published files' table)."""

DESCRIBE = "describe"
"""The motions' descriptions (tags, comment; motiondb.jobs.describe): a batch job beside the
stages, whose record only the dataset tables read."""

MOTION_STAGES = (STAGES[0], DESCRIBE, *STAGES[1:])
"""A motion's steps as the motion_stages table and the site list them."""

PER_MOTION_TABLES: dict[str, str] = {
    "markers": "ingest",
    "analog": "ingest",
    "force_plates": "ingest",
    "force_sensors": "ingest",
    "imu": "ingest",
    "sensor_frames": "ingest",
    "events": "ingest",
    "root_poses": "reconstruct",
    "joint_angles": "reconstruct",
    "fit_frames": "reconstruct",
    "fit_summary": "reconstruct",
    "object_poses": "reconstruct",
    "subject_calibration": "reconstruct",
    "com": "analysis",
    "joint_positions": "analysis",
    "angular_momentum": "analysis",
    "contacts": "analysis",
    "support_poses": "analysis",
    "joint_torques": "analysis",
    "root_residuals": "analysis",
    "dynamics_residuals": "analysis",
    "videos": "video",
}
"""Every per-motion table and the stage that writes it (schemas: motiondb.db.tables)."""

METADATA_TABLES = (
    "dataset", "institutions", "projects", "subjects", "anthropometrics", "objects",
    "object_markers",
    "motions", "motion_stages", "motion_subjects", "motion_objects", "motion_tags", "files",
)
"""The dataset tables made from the raw metadata and the motions' manifests and statuses."""

SUMMARY_TABLES = ("fit_quality", "calibrations", "calibration_values")
"""The dataset tables summarising per-motion tables and the subjects' session calibrations."""

TABLES = (*METADATA_TABLES, *PER_MOTION_TABLES, *SUMMARY_TABLES)
"""Every dataset table below ``tables/``, in the order the tables rule writes them."""

PARTITIONED = tuple(PER_MOTION_TABLES)
"""The dataset tables stored as one Parquet file per batch of motions (``tables/<name>/``),
read as one table by the index's views; every other table is one file."""

FILE_TABLES = (*METADATA_TABLES, *SUMMARY_TABLES)
"""The dataset tables stored as one file each (``tables/<name>.parquet``), in the order the
tables rule writes them."""

RAW_PREFIX = "raw"
"""Public name of the raw dataset folder."""
DERIVED_PREFIX = "derived"
"""Public name of the results folder."""


def stage_tables(stage: str) -> tuple[str, ...]:
    """The per-motion tables ``stage`` writes."""
    if stage not in STAGES:
        raise ValueError(f"unknown stage {stage!r}; expected one of {', '.join(STAGES)}")
    return tuple(name for name, owner in PER_MOTION_TABLES.items() if owner == stage)


def raw_path(relative: str | PurePosixPath) -> str:
    """Public name of a file below the raw dataset (``relative``: its path there)."""
    return f"{RAW_PREFIX}/{PurePosixPath(relative).as_posix()}"


def raw_motion_file(motion_id: str, path: str) -> str:
    """Public name of a motion's raw file (``path``: as its motion.yaml lists it)."""
    return raw_path(f"motions/{motion_id}/{path}")


def video_name(path: str) -> str:
    """Name of a raw video's web versions in its motion's ``video/`` folder (``path``: the
    video's path in its motion folder; ``<name>.mp4``, poster and thumbnails)."""
    return PurePosixPath(path).with_suffix("").as_posix().replace("/", "_")


@dataclass(frozen=True)
class Layout:
    """The paths of one results folder (``root``)."""

    root: Path

    def __init__(self, root: str | Path) -> None:
        object.__setattr__(self, "root", Path(root))

    # per motion
    def motion_dir(self, motion_id: str) -> Path:
        """A motion's folder of per-motion results."""
        return self.root / "motions" / motion_id

    def manifest(self, motion_id: str) -> Path:
        """A motion's manifest (written by ingestion; also its ingestion status)."""
        return self.motion_dir(motion_id) / "manifest.json"

    def status(self, motion_id: str, stage: str) -> Path:
        """The status file of a motion's stage (ingestion's is its manifest)."""
        if stage == STAGES[0]:
            return self.manifest(motion_id)
        return self.motion_dir(motion_id) / f"{stage}.json"

    def motion_table(self, motion_id: str, name: str) -> Path:
        """A motion's per-motion table."""
        return self.motion_dir(motion_id) / f"{name}.parquet"

    def motion_key(self, motion_id: str, stage: str) -> Path:
        """What a motion's stage last ran on (its fingerprint) and wrote (motiondb.jobs.batches)."""
        return self.motion_dir(motion_id) / f"{stage}.key"

    def static_markers(self, motion_id: str) -> Path:
        """The markers of a motion's subjects' static trials (ingestion; internal: no table
        of the dataset, never published)."""
        return self.motion_dir(motion_id) / "static_markers.parquet"

    def stage_outputs(self, motion_id: str, stage: str) -> list[Path]:
        """The files a motion's stage writes (for video: also what its folder holds)."""
        files = [self.status(motion_id, stage),
                 *(self.motion_table(motion_id, name) for name in stage_tables(stage))]
        if stage == STAGES[0] and self.static_markers(motion_id).is_file():
            files.append(self.static_markers(motion_id))
        if stage == "reconstruct":
            files.append(self.mmm(motion_id))
        if stage == "video" and self.videos(motion_id).is_dir():
            files += sorted(p for p in self.videos(motion_id).rglob("*") if p.is_file())
        return files

    def mmm(self, motion_id: str) -> Path:
        """A motion's MMM XML file."""
        return self.motion_dir(motion_id) / "motion.xml"

    def videos(self, motion_id: str) -> Path:
        """A motion's folder of web videos."""
        return self.motion_dir(motion_id) / "video"

    # dataset-wide
    @property
    def sample(self) -> Path:
        """The bundled sample's raw dataset."""
        return self.root / "sample"

    def batch_record(self, stage: str, batch: str) -> Path:
        """The record of a batch job of a per-motion stage (motiondb.jobs.batches)."""
        return self.root / "batches" / stage / f"{batch}.json"

    def batch_trigger(self, stage: str, batch: str) -> Path:
        """What planning saw of the raw files a batch job of ``stage`` reads: the job's input
        in their place (motiondb.jobs.batches.update_trigger)."""
        return self.root / "batches" / "triggers" / stage / f"{batch}.json"

    @property
    def calibrations(self) -> Path:
        """The subjects' session calibrations (motiondb.jobs.calibrate)."""
        return self.root / "calibrations"

    def calibration(self, subject_id: str, session: str, suffix: str = ".json") -> Path:
        """A subject's calibration of one session (``.json``) or its model (``.urdf``,
        ``.osim``, ``.xml``: MMM)."""
        return self.calibrations / subject_id / f"{session}{suffix}"

    @property
    def calibration_record(self) -> Path:
        """The calibrate job's record: each session's status, fingerprint and sources."""
        return self.calibrations / "record.json"

    def table(self, name: str) -> Path:
        """A dataset table's file, or for a partitioned table its folder of parts."""
        if name in PARTITIONED:
            return self.root / "tables" / name
        return self.root / "tables" / f"{name}.parquet"

    def table_part(self, name: str, batch: str) -> Path:
        """One batch's part of a partitioned table."""
        if name not in PARTITIONED:
            raise ValueError(f"table {name!r} is not partitioned")
        return self.table(name) / f"{batch}.parquet"

    def table_files(self, name: str) -> list[Path]:
        """The Parquet files of a dataset table as they are on disk (parts in name order)."""
        if name in PARTITIONED:
            return sorted(self.table(name).glob("*.parquet"))
        return [self.table(name)]

    def report(self, name: str) -> Path:
        """A report (``run.json``, ``failures.csv``, ``privacy.json``)."""
        return self.root / "reports" / name

    @property
    def index(self) -> Path:
        """The DuckDB index."""
        return self.root / "index" / "motiondb.duckdb"

    def model(self, name: str) -> Path:
        """A reference model export (``mmm_report.json``, ``mmm.urdf``, ``mmm.osim``,
        ``mmm.xml``)."""
        return self.root / "model" / name

    @property
    def site(self) -> Path:
        """The static website's folder."""
        return self.root / "site"

    @property
    def planning_state(self) -> Path:
        """What planning found each motion reads (motiondb.raw.planning.PlanCache)."""
        return self.root / "planning.state.json"

    @property
    def tables_state(self) -> Path:
        """The key each motion's rows of the dataset tables were made from (motiondb.db.catalog
        .motion_key; local)."""
        return self.report("tables.state.json")

    def known_part(self, name: str, batch: str) -> Path:
        """The part job's own link to a part it wrote last (as :meth:`known_table`)."""
        return self.root / "reports" / "parts.known" / name / f"{batch}.parquet"

    def known_parts_state(self, batch: str) -> Path:
        """The key each motion's rows of a batch's parts were made from (local)."""
        return self.root / "reports" / "parts.known" / f"{batch}.json"

    def known_table(self, name: str) -> Path:
        """The tables job's own link to a dataset table it wrote last (Snakemake removes a
        job's outputs before it runs; the next job reuses the rows from here)."""
        return self.root / "reports" / "tables.known" / f"{name}.parquet"

    @property
    def calibration_state(self) -> Path:
        """The calibrate job's last record (local: Snakemake removes a job's outputs first)."""
        return self.calibrations / "state.json"

    @property
    def calibration_members(self) -> Path:
        """The subjects and sessions the calibrate job read from each manifest, by its SHA-256
        (local: the manifests name local paths)."""
        return self.calibrations / "members.json"

    @property
    def privacy_state(self) -> Path:
        """The table files the privacy rule found clean (local: names local paths)."""
        return self.report("privacy.state.json")

    @property
    def release(self) -> Path:
        """The release folder."""
        return self.root / "release"

    def log(self, *parts: str) -> Path:
        """A job's log (``parts``: the rule, then the motion's log file name when per motion)."""
        return self.root.joinpath("logs", *parts)

    def benchmark(self, *parts: str) -> Path:
        """A job's Snakemake benchmark file."""
        return self.root.joinpath("benchmarks", *parts)

    # public names
    def public(self, path: str | Path) -> str:
        """Public name (``derived/...``) of a file below the results folder."""
        return f"{DERIVED_PREFIX}/{Path(path).relative_to(self.root).as_posix()}"

    def local(self, public: str) -> Path:
        """The file below the results folder that a ``derived/...`` name stands for."""
        head, _, rest = public.partition("/")
        if head != DERIVED_PREFIX or not rest:
            raise ValueError(f"not a {DERIVED_PREFIX}/ path: {public!r}")
        return self.root / rest
