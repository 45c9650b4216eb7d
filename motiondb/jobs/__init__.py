"""The workflow's per-batch jobs: each per-motion stage for a batch of motions in one process
(:mod:`motiondb.jobs.batches`), and the batch's parts of the partitioned tables."""
