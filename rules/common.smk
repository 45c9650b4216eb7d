# Helpers shared by the rules: paths derived from the configuration and the motion list.
import os
import sys
from functools import cache

from motiondb.raw.loader import validate_dataset
from motiondb.raw.messages import problems_report
from motiondb.raw.planning import definition_files, motion_folders, planned_inputs
from motiondb.body.markersets import known_ids, problems as marker_set_problems
from motiondb.stage import STAGES
from motiondb.taxonomy import load_tree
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
    """Ids of the motions of the raw dataset (after the sample exists, for the sample). Folders
    that cannot be motions are not planned: they are reported with the dataset's problems."""
    if SAMPLE:
        checkpoints.sample_dataset.get()
    return list(_motion_folders().ids)


@cache
def _motion_folders():
    """The raw dataset's motion folders, listed once; its problems are printed once (a short
    list; not fatal: the motions concerned fail alone)."""
    problems = validate_dataset(
        RAW, resolve_tag=load_tree().resolve, marker_sets=known_ids(RAW)
    ) + [str(e) for e in marker_set_problems(RAW)]
    if problems:
        print(problems_report(RAW, problems), file=sys.stderr)
    return motion_folders(RAW)


@cache
def _motion_spec(motion):
    """The raw files one motion reads (motiondb.raw.planning.PlannedInputs), as far as its
    motion.yaml can be read: a motion with problems still gets the inputs it names, so that
    fixing them reruns it (ingestion reports the problems)."""
    return planned_inputs(RAW, motion)


def _entity_files(spec):
    return [str(p) for p in spec.definitions]


def motion_inputs(wildcards):
    """Raw files one motion's ingestion reads: its metadata, its files and static trials, the
    subjects, objects and dataset marker sets it names."""
    spec = _motion_spec(wildcards.motion)
    return {
        "spec": raw("motions", wildcards.motion, "motion.yaml"),
        "dataset": raw("dataset.yaml"),
        "files": [str(p) for p in spec.files] + _entity_files(spec),
    }


def subject_and_object_files(wildcards):
    """Subject, object and marker set files one motion's reconstruction reads (sizes, object
    markers, the dataset's own marker sets)."""
    return _entity_files(_motion_spec(wildcards.motion))


def video_inputs(wildcards):
    """A motion's raw videos and their manual blur override files (those that exist)."""
    return [str(p) for p in _motion_spec(wildcards.motion).videos]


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
    return [str(p) for p in definition_files(RAW)]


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
