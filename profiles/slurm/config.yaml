# Workflow profile for a SLURM cluster, through Snakemake's SLURM executor plugin
# (snakemake-executor-plugin-slurm, in requirements.lock):
#
#   snakemake --workflow-profile profiles/slurm            (from the repository's directory)
#
# Every rule is one SLURM job with the threads and `resources:` (mem_mb, runtime in minutes)
# that rules/*.smk declare from the default study's measured benchmarks (README, "Running on a
# SLURM cluster"); a job that runs out of memory or time is retried once with twice both.
# Your cluster's account and partition go under default-resources, e.g.
#   slurm_account: mylab
#   slurm_partition: batch
executor: slurm
# jobs queued or running at once
jobs: 100
# the shared file system may show a job's outputs on the submitting node a little later
latency-wait: 60
rerun-incomplete: true
retries: 1
default-resources:
  mem_mb: 1000
  runtime: 20
# job states from squeue (clusters without an accounting database have no sacct); finished
# jobs must stay in squeue for a while: MinJobAge of slurm.conf ≥ 300 s
slurm-status-command: squeue
