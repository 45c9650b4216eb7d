# Helpers shared by the rules: the results layout (motiondb.layout), the typed options
# (motiondb.options), the project's data files each job reads, and the motion list.
import os
import sys
from functools import cache

from motiondb.body.model import DEFAULT_MODEL
from motiondb.jobs.batches import batches, update_trigger
from motiondb.jobs import describe as describe_job, ingest as ingest_job
from motiondb.layout import DESCRIBE, FILE_TABLES, PARTITIONED, SITE_STAGES, STAGES, Layout
from motiondb.options import from_config
from motiondb.raw.loader import validate_dataset
from motiondb.raw.markersets import known_ids, problems as marker_set_problems
from motiondb.raw.messages import problems_report
from motiondb.raw.planning import PlanCache, definition_files, motion_folders
from motiondb.resources import MARKERSET_DIR, SCHEMA_DIR
from motiondb.taxonomy import DEFAULT_TREE_PATH, load_tree
from motiondb.workflow import disk_hint, hold_results, run_summary, share_workdir, unwritable


wildcard_constraints:
    motion=r"[a-z0-9](?:[a-z0-9_-]{0,62}[a-z0-9])?",
    batch=r"b[0-9]+",


LAYOUT = Layout(config["results"])
OPTIONS = from_config(config)
SAMPLE = not config["raw"]
RAW = str(LAYOUT.sample) if SAMPLE else config["raw"]
PLANS = PlanCache(RAW, LAYOUT.planning_state)
# The project's own data files, inputs of every job whose code reads them.
MODEL = str(DEFAULT_MODEL)
MARKER_SETS = sorted(str(p) for p in MARKERSET_DIR.glob("*.yaml"))
TAXONOMY = str(DEFAULT_TREE_PATH)
SCHEMAS = sorted(str(p) for p in SCHEMA_DIR.glob("*.yaml"))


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
    """The raw dataset's motion folders, listed once; the problems planning sees are printed
    once (a short list; not fatal: the motions concerned fail alone): those of the dataset's
    names and dataset, subject, object and marker set files, and motion files that cannot be
    read. A motion's other problems are its failure when ingested (`motiondb validate` lists
    every problem up front); planning reads each motion.yaml once, so it stays cheap."""
    folders = motion_folders(RAW)
    problems = validate_dataset(
        RAW, resolve_tag=load_tree().resolve, marker_sets=known_ids(RAW), motions=False
    ) + [str(e) for e in marker_set_problems(RAW)]
    problems += [spec.problem for m in folders.ids if (spec := _planned(m)).problem]
    try:
        PLANS.save(folders.ids)
    except OSError as exc:
        raise unwritable(LAYOUT.root, exc) from None
    if problems:
        print(problems_report(RAW, sorted(problems)), file=sys.stderr)
    return folders


def _planned(motion):
    """What a motion's ingestion reads, as far as its motion.yaml can be read (planned once
    per run, and kept between runs while nothing it looked at changed)."""
    return PLANS.planned(motion)


def _batches():
    """The non-empty batches of motions (motiondb.jobs.batches), batch -> its motions."""
    return _batches_of(tuple(motion_ids()))


@cache
def _batches_of(ids):
    return batches(ids, OPTIONS.batches)


def sample_folder(wildcards):
    """The sample's folder when the workflow generates it: a job whose parameters list motions
    reads the checkpoint, so it names the checkpoint's output as an input (on a cluster its
    job plans without the checkpoint's job)."""
    return [str(LAYOUT.sample)] if SAMPLE else []


def batch_ids():
    """The planned batches, sorted."""
    return list(_batches())


def batch_motions(wildcards):
    """The motions of the job's batch."""
    return list(_batches()[wildcards.batch])


def batch_trigger(stage, job):
    """The trigger file of the job's batch of ``stage`` (an input function): what planning saw
    of each motion's raw files (``job.trigger(RAW, motion, planned)``) and the formats the job
    writes (``job.OUTPUT_FORMATS``), written when that changed
    (motiondb.jobs.batches.update_trigger). The job's raw files are not its declared inputs:
    Snakemake would match every one against every rule's outputs."""

    def inputs(wildcards):
        path = LAYOUT.batch_trigger(stage, wildcards.batch)
        try:
            update_trigger(path, {m: job.trigger(RAW, m, _planned(m))
                                  for m in batch_motions(wildcards)}, job.OUTPUT_FORMATS)
        except OSError as exc:
            raise unwritable(LAYOUT.root, exc) from None
        return str(path)

    return inputs


def stage_record(stage):
    """The batch record of ``stage`` for the job's batch (an input function)."""
    return lambda wildcards: LAYOUT.batch_record(stage, wildcards.batch)


def stage_records(*stages):
    """Every batch record of the ``stages``, stage by stage (an input function)."""
    return lambda wildcards: [LAYOUT.batch_record(s, b) for s in stages for b in batch_ids()]


def part_files(name):
    """Every batch's part of the partitioned table ``name`` (an input function)."""
    return lambda wildcards: [LAYOUT.table_part(name, b) for b in batch_ids()]


def table_files(wildcards):
    """Every dataset table file: the tables made from metadata and every part of the others."""
    return [
        *(LAYOUT.table(name) for name in FILE_TABLES),
        *(LAYOUT.table_part(name, b) for name in PARTITIONED for b in batch_ids()),
    ]


def metadata_files(wildcards):
    """The raw dataset's description, subject and object files (after the sample exists)."""
    motion_ids()
    return [str(p) for p in definition_files(RAW)]


def all_outputs(wildcards):
    """Every final output of the workflow."""
    return [
        *[LAYOUT.model(name) for name in ("mmm_report.json", "mmm.urdf", "mmm.osim", "mmm.xml")],
        *table_files(wildcards),
        LAYOUT.report("run.json"),
        LAYOUT.index,
        LAYOUT.site / "index.html",
        *[LAYOUT.batch_record(stage, b) for stage in STAGES for b in batch_ids()],
        *[LAYOUT.batch_record(DESCRIBE, b) for b in batch_ids()],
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
