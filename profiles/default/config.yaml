# Default Snakemake profile of the workflow (picked up automatically): use both cores and keep
# going when a job fails, so that one broken motion never stops the others. Job reasons are not
# printed (they repeat every path); job blocks and errors are, so a failed job names its motion.
cores: 2
keep-going: true
rerun-incomplete: true
quiet: [reason, host]
