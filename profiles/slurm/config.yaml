# Snakemake profile of the workflow on a SLURM cluster (snakemake-executor-plugin-slurm):
#   snakemake --workflow-profile profiles/slurm [--slurm-... site options] [--config ...]
# Every rule is one thread (libx264 and BLAS on one thread; numba is not parallel). Memory
# (MB) and runtime (minutes) per rule are well above what each rule took on the 14-motion sample
# (results/benchmarks/: at most 410 MB, 1 minute); the dataset-wide rules grow with the motion
# count, raise them for large datasets (--set-resources tables:mem_mb=...). SLURM may kill a
# job above its memory.
# One motion's four stages run as one SLURM job (group "motion"), so a motion costs one
# submission and one Snakemake start-up instead of four.
executor: slurm
jobs: 100
keep-going: true
rerun-incomplete: true
quiet: [reason, host]
# The shared file system may show a job's outputs to the submitting host late.
latency-wait: 60
default-resources:
  mem_mb: 1000
  runtime: 10
set-resources:
  sample_dataset: {mem_mb: 1000, runtime: 10}
  ingest_motion: {mem_mb: 1000, runtime: 10}
  reconstruct_motion: {mem_mb: 1500, runtime: 30}
  analyse_motion: {mem_mb: 1500, runtime: 30}
  video_motion: {mem_mb: 1500, runtime: 30}
  tables: {mem_mb: 2000, runtime: 20}
  privacy: {mem_mb: 1000, runtime: 10}
  index: {mem_mb: 1000, runtime: 10}
  site: {mem_mb: 2000, runtime: 30}
  release: {mem_mb: 2000, runtime: 30}
  model_exports: {mem_mb: 1000, runtime: 10}
groups:
  ingest_motion: motion
  reconstruct_motion: motion
  analyse_motion: motion
  video_motion: motion
