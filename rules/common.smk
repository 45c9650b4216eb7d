# Helpers shared by the rules: paths derived from the configuration and the motion list.
import os

import sys

import yaml

from motiondb.stage import STAGES
from motiondb.workflow import disk_hint, hold_results, run_summary, share_workdir


wildcard_constraints:
    motion=r"[a-z0-9](?:[a-z0-9_-]{0,62}[a-z0-9])?",


def results(*parts):
    """Path of a workflow output below the configured results folder."""
    return os.path.join(config["results"], *parts)


SAMPLE = not config["raw"]
RAW = results("sample") if SAMPLE else config["raw"]


def raw(*parts):
    """Path inside the raw dataset."""
    return os.path.join(RAW, *parts)


def motion_ids():
    """Ids of the motions of the raw dataset (after the sample exists, for the sample)."""
    if SAMPLE:
        checkpoints.sample_dataset.get()
    return sorted(glob_wildcards(raw("motions", "{motion}", "motion.yaml")).motion)


def _motion_spec(motion):
    """A motion's metadata as written, or None when unreadable (ingestion reports why)."""
    try:
        with open(raw("motions", motion, "motion.yaml")) as handle:
            spec = yaml.safe_load(handle)
    except (OSError, yaml.YAMLError):
        return None
    return spec if isinstance(spec, dict) else None


def _entity_files(spec):
    try:
        subjects = [raw("subjects", f"{s['id']}.yaml") for s in spec.get("subjects", [])]
        objects = [raw("objects", f"{o['id']}.yaml") for o in spec.get("objects", [])]
    except (KeyError, TypeError):
        return []
    return [f for f in subjects + objects if os.path.exists(f)]


def motion_inputs(wildcards):
    """Raw files one motion's ingestion reads: its metadata, its files, the subjects and
    objects it names (when the metadata is readable)."""
    inputs = {"spec": raw("motions", wildcards.motion, "motion.yaml"), "dataset": raw("dataset.yaml")}
    spec = _motion_spec(wildcards.motion)
    if spec is None:
        return inputs
    try:
        files = [raw("motions", wildcards.motion, f["path"]) for f in spec.get("files", [])]
    except (KeyError, TypeError):
        files = []
    inputs["files"] = [f for f in files if os.path.exists(f)] + _entity_files(spec)
    return inputs


def subject_and_object_files(wildcards):
    """Subject and object files one motion's reconstruction reads (sizes, object markers)."""
    spec = _motion_spec(wildcards.motion)
    return [] if spec is None else _entity_files(spec)


def video_inputs(wildcards):
    """A motion's raw videos and their manual blur override files (those that exist)."""
    spec = _motion_spec(wildcards.motion) or {}
    try:
        paths = [raw("motions", wildcards.motion, f["path"])
                 for f in spec.get("files", []) if f.get("kind") == "video"]
    except (KeyError, TypeError, AttributeError):
        paths = []
    overrides = [os.path.splitext(p)[0] + ".blur.yaml" for p in paths]
    return [p for p in paths + overrides if os.path.exists(p)]


INGESTED = (
    "markers", "analog", "force_plates", "force_sensors", "imu", "sensor_frames", "events"
)
RECONSTRUCTED = (
    "root_poses", "joint_angles", "fit_frames", "fit_summary", "object_poses",
    "subject_calibration",
)
ANALYSED = ("com", "angular_momentum", "contacts", "support_poses")
VIDEO = ("videos",)
PER_MOTION = INGESTED + RECONSTRUCTED + ANALYSED + VIDEO
TABLES = (
    "institutions", "projects", "subjects", "anthropometrics", "objects", "object_markers",
    "motions", "motion_stages", "motion_subjects", "motion_objects", "motion_tags", "files",
    *PER_MOTION, "fit_quality",
)


def motion_summaries(wildcards):
    """Every motion's ingestion summary."""
    return [results("motions", m, "ingest.json") for m in motion_ids()]


def motion_statuses(wildcards):
    """Every motion's status files of the stages after ingestion (<stage>.json), stage by
    stage (ingestion's status is in its summary)."""
    return [results("motions", m, f"{stage}.json") for stage in STAGES[1:] for m in motion_ids()]


def motion_tables(wildcards):
    """Every motion's per-motion tables, table by table (all motions of a table together)."""
    return [results("motions", m, f"{name}.parquet") for name in PER_MOTION for m in motion_ids()]


def metadata_files(wildcards):
    """The raw dataset's description, subject and object files (after the sample exists)."""
    motion_ids()
    found = glob_wildcards(raw("{folder}", "{name}.yaml"))
    return [raw("dataset.yaml")] + sorted(
        raw(folder, f"{name}.yaml")
        for folder, name in zip(found.folder, found.name)
        if folder in ("subjects", "objects")
    )


def all_outputs(wildcards):
    """Every final output of the workflow."""
    return [
        results("model", "mmm_report.json"),
        results("model", "mmm.urdf"),
        results("model", "mmm.osim"),
        *[results("tables", f"{name}.parquet") for name in TABLES],
        results("reports", "run.json"),
        results("index", "motiondb.duckdb"),
        *[results("motions", m, "motion.xml") for m in motion_ids()],
        results("site", "index.html"),
        *[results("motions", m, "video") for m in motion_ids()],
    ]


# Locks (motiondb.workflow): this process shares the checkout's lock while it lives; Snakemake
# lock files of runs that were killed are removed; a run that executes jobs holds the results
# folder, so that a second checkout cannot write into it at the same time.
WORKDIR_LOCK, STALE_LOCKS = share_workdir()
if STALE_LOCKS:
    print(f"MotionDB: removed {len(STALE_LOCKS)} Snakemake lock file(s) of a run that was "
          "killed (no other run of this checkout is alive)", file=sys.stderr)
RESULTS_LOCK = []


def start_run(log):
    """Before the first job: hold the results folder."""
    RESULTS_LOCK.append(hold_results(results(), os.getcwd()))


def finish_run(log):
    """After the last job: the summary; exit status 1 when a motion failed (the other
    outputs are complete)."""
    text, failed = run_summary(results("reports", "run.json"))
    if text:
        print(text, file=sys.stderr)
    if failed:
        sys.exit(1)


def report_error(log):
    """When a job failed (not a motion's recorded failure: a bug, a kill, the disk)."""
    hint = disk_hint(results())
    print("MotionDB: a job failed; the error is above and in the job's log below "
          f"{results('logs')}" + (f"; {hint}" if hint else ""), file=sys.stderr)
