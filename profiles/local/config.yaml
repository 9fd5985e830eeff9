# Snakemake profile: every job on this machine, with the same per-rule threads and resources
# as profiles/slurm (so mem_mb is respected locally too).
#
#     snakemake --profile profiles/local results/smoke2d/summary.csv
cores: all
keep-going: false
rerun-triggers: [mtime, params, input, software-env, code]   # Snakemake's default
default-resources:
  mem_mb: 1000
  runtime: 10               # minutes (informative locally)
