# Helpers shared by the rules: the results layout (motiondb.layout), the typed options
# (motiondb.options), the project's data files each job reads, and the motion list.
import os
import sys
from functools import cache
from pathlib import Path

from motiondb.body.model import DEFAULT_MODEL
from motiondb.errors import InputError
from motiondb.layout import STAGES, TABLES, Layout, stage_tables
from motiondb.options import from_config
from motiondb.raw.loader import load_object, validate_dataset
from motiondb.raw.markersets import known_ids, problems as marker_set_problems
from motiondb.raw.messages import problems_report
from motiondb.raw.planning import definition_files, motion_folders, planned_inputs
from motiondb.resources import MARKERSET_DIR, SCHEMA_DIR
from motiondb.taxonomy import DEFAULT_TREE_PATH, load_tree
from motiondb.workflow import disk_hint, hold_results, run_summary, share_workdir


wildcard_constraints:
    motion=r"[a-z0-9](?:[a-z0-9_-]{0,62}[a-z0-9])?",


LAYOUT = Layout(config["results"])
OPTIONS = from_config(config)
SAMPLE = not config["raw"]
RAW = str(LAYOUT.sample) if SAMPLE else config["raw"]
# The project's own data files, inputs of every job whose code reads them.
MODEL = str(DEFAULT_MODEL)
MARKER_SETS = sorted(str(p) for p in MARKERSET_DIR.glob("*.yaml"))
TAXONOMY = str(DEFAULT_TREE_PATH)
SCHEMAS = sorted(str(p) for p in SCHEMA_DIR.glob("*.yaml"))


def raw(*parts):
    """Path inside the raw dataset."""
    return os.path.join(RAW, *parts)


def motion_outputs(stage):
    """The per-motion tables ``stage`` writes, by name, with the {motion} wildcard."""
    return {name: LAYOUT.motion_table("{motion}", name) for name in stage_tables(stage)}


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


@cache
def _object_mesh(definition):
    """The mesh file of an object file (none when the file has problems: ingestion reports
    them)."""
    try:
        return [str(load_object(RAW, Path(definition).stem).mesh_source)]
    except InputError:
        return []


def motion_inputs(wildcards):
    """Raw files one motion's ingestion reads: its metadata, its files, static trials, videos
    and their blur override files, the subjects, objects (and their meshes) and dataset marker
    sets it names. Later stages read what ingestion found in its manifest."""
    spec = _motion_spec(wildcards.motion)
    meshes = [m for p in spec.definitions if p.parent.name == "objects" for m in _object_mesh(p)]
    return {
        "spec": raw("motions", wildcards.motion, "motion.yaml"),
        "dataset": raw("dataset.yaml"),
        "files": sorted({str(p) for p in (*spec.files, *spec.videos)})
        + _entity_files(spec) + meshes,
    }


def motion_manifests(wildcards):
    """Every motion's manifest (also its ingestion status)."""
    return [LAYOUT.manifest(m) for m in motion_ids()]


def motion_statuses(wildcards):
    """Every motion's status files of the stages after ingestion, stage by stage."""
    return [LAYOUT.status(m, stage) for stage in STAGES[1:] for m in motion_ids()]


def motion_tables(wildcards):
    """Every motion's per-motion tables, table by table (all motions of a table together)."""
    return [LAYOUT.motion_table(m, name) for stage in STAGES for name in stage_tables(stage)
            for m in motion_ids()]


def site_per_motion(wildcards):
    """The results the motion pages and the player read: manifests, and the per-motion tables
    of the capture, the reconstruction and the analysis they show."""
    names = ("markers", "force_plates", "force_sensors", "imu", *stage_tables("reconstruct"),
             *stage_tables("analysis"))
    return [path for m in motion_ids()
            for path in (LAYOUT.manifest(m), *(LAYOUT.motion_table(m, n) for n in names))]


def metadata_files(wildcards):
    """The raw dataset's description, subject and object files (after the sample exists)."""
    motion_ids()
    return [str(p) for p in definition_files(RAW)]


def all_outputs(wildcards):
    """Every final output of the workflow."""
    return [
        *[LAYOUT.model(name) for name in ("mmm_report.json", "mmm.urdf", "mmm.osim")],
        *[LAYOUT.table(name) for name in TABLES],
        LAYOUT.report("run.json"),
        LAYOUT.index,
        *[LAYOUT.mmm(m) for m in motion_ids()],
        LAYOUT.site / "index.html",
        *[LAYOUT.videos(m) for m in motion_ids()],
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
    RESULTS_LOCK.append(hold_results(LAYOUT.root, os.getcwd()))


def finish_run(log):
    """After the last job: the summary; exit status 1 when a motion failed (the other
    outputs are complete)."""
    text, failed = run_summary(LAYOUT.report("run.json"))
    if text:
        print(text, file=sys.stderr)
    if failed:
        sys.exit(1)


def report_error(log):
    """When a job failed (not a motion's recorded failure: a bug, a kill, the disk)."""
    hint = disk_hint(LAYOUT.root)
    print("MotionDB: a job failed; the error is above and in the job's log below "
          f"{LAYOUT.log()}" + (f"; {hint}" if hint else ""), file=sys.stderr)
