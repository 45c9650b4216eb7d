# Snakemake profile of the workflow on a SLURM cluster (snakemake-executor-plugin-slurm):
#   snakemake --workflow-profile profiles/slurm [--slurm-... site options] [--config ...]
# Every rule is one thread (libx264 and BLAS on one thread; numba is not parallel). Memory
# (MB) per rule is well above what each rule took (results/benchmarks/; a batch job holds one
# motion at a time, the dataset-wide ones no frame data, so memory does not grow with the motion
# count). Runtime (minutes) grows with the motions per batch (jobs.batches): raise it for large
# batches (--set-resources reconstruct:runtime=...). SLURM may kill a job above its limits.
# A batch costs two submissions: its ingestion (group "ingest"), then its other stages as one
# SLURM job (group "batch"). Ingestion stays apart because with ik.calibrate the calibrate job
# reads every batch's ingestion and every reconstruction waits for it (a group may not depend
# on itself through a job outside it).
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
  ingest: {mem_mb: 1000, runtime: 60}
  calibrate: {mem_mb: 1500, runtime: 60}
  reconstruct: {mem_mb: 1500, runtime: 240}
  analysis: {mem_mb: 1500, runtime: 120}
  video: {mem_mb: 1500, runtime: 240}
  table_parts: {mem_mb: 1000, runtime: 30}
  tables: {mem_mb: 2000, runtime: 20}
  privacy: {mem_mb: 1000, runtime: 10}
  index: {mem_mb: 1000, runtime: 10}
  site: {mem_mb: 2000, runtime: 30}
  release: {mem_mb: 2000, runtime: 30}
  model_exports: {mem_mb: 1000, runtime: 10}
groups:
  ingest: ingest
  reconstruct: batch
  analysis: batch
  video: batch
  table_parts: batch
