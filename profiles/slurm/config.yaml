# Snakemake profile: every job goes to SLURM through snakemake-executor-plugin-slurm
# (pinned in environment.lock, extra `slurm`).  Run from the repository root on a login node:
#
#     snakemake --profile profiles/slurm results/paper2d/summary.csv
#
# Each rule's own threads / mem_mb / runtime (workflow/rules/*.smk, scaled from the benchmark
# records, see workflow/rules/common.smk) become sbatch's --cpus-per-task / --mem / --time.
# For a real site set the partition and account (here, or on the command line with
# --default-resources slurm_partition=... slurm_account=...); without them the plugin uses the
# cluster's default partition and tries to guess an account from sacct.
executor: slurm
jobs: 200                   # jobs queued or running at once
latency-wait: 120           # s to wait for outputs on a shared file system after a job ends
keep-going: true            # one failed compaction does not stop the others
retries: 1                  # resubmit a failed job once (e.g. a node failure)
local-cores: 1              # rules marked localrules run on the submitting node
rerun-triggers: [mtime, params, input, software-env, code]   # Snakemake's default
default-resources:          # for any rule without its own (every rule here declares both)
  mem_mb: 1000
  runtime: 10               # minutes
  # slurm_partition: "<partition>"   # site specific: `sinfo -s` lists them
  # slurm_account: "<account>"       # site specific: `sacctmgr show assoc user=$USER`
slurm-keep-successful-logs: true     # keep .snakemake/slurm_logs/rule_*/<wildcards>/<jobid>.log
# slurm-logdir: /scratch/$USER/mechtemp-slurm-logs   # default .snakemake/slurm_logs
# slurm-status-command: squeue      # if the site has no accounting (sacct) database
