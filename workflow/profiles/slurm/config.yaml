# Snakemake workflow profile: run the eelpipe workflow through SLURM.
#
#   pip install -r requirements/lock.txt -e '.[slurm]'   # snakemake + the slurm executor plugin
#   snakemake --workflow-profile workflow/profiles/slurm --configfile config/smoke.yaml
#
# Only the simulate jobs go through sbatch: rules simulate_[<key>_]sims<NNN> (an ensemble of cases
# each, config sim_jobs) and simulate (one case). They carry `group: "sims"`, so up to 2 of them share
# one SLURM job (`group-components` below). Every other rule (all, aggregate, tables,
# figure_spec, the figures, animation) is a localrule (`localrule: True`): it runs on the machine
# where you start Snakemake, which stays there and polls SLURM. Details: docs/cluster.md.
#
# No account or partition here on purpose: they are site-specific. Add yours with
#   --default-resources slurm_account=myproj slurm_partition=compute
# (on the command line this REPLACES the default-resources below, so repeat
# mem_mb/runtime), or better in your own global profile (~/.config/snakemake/<name>/),
# see docs/cluster.md. Without them the plugin uses the cluster's default partition and
# submits without -A.
#
# Environment: the plugin submits with `sbatch --export=ALL`, so variables set in the
# shell that runs snakemake reach the jobs. A profile cannot set values for them; the simulate
# rules set HDF5_USE_FILE_LOCKING=FALSE in their own command (HDF5 file locks fail on many
# cluster file systems). Their runtime comes from the measured per-case cost (eelpipe.run.cost).
# BLAS/OpenMP are single-threaded without any setting: Snakemake's shell() sets
# OMP/OPENBLAS/MKL/... _NUM_THREADS to the rule's `threads` (1 for simulate) inside the job.

executor: slurm

# Without an accounting database (slurmdbd) `sacct` exists but fails, and the plugin then
# waits forever. squeue works everywhere as long as the cluster's MinJobAge (how long
# finished jobs stay visible) is at least 3 × the init seconds below; otherwise the plugin
# falls back to sacct by itself. With accounting, sacct also reports failure reasons;
# override with --slurm-status-command sacct if you prefer that.
slurm-status-command: squeue
# First status check after this many seconds (plugin default 40 s: far too slow for
# short jobs). Each poll in which nothing finished adds 10 s, up to 180 s.
slurm-init-seconds-before-status-checks: 2

jobs: 50                # at most this many SLURM jobs queued/running at once
# Widest a group job may get. Without it, Snakemake sums the CPUs of all jobs in a group
# that could run in parallel and may ask for more CPUs than any node has: such a job
# is accepted by sbatch and then pends forever (Reason=PartitionConfig).
cores: 2
latency-wait: 60        # shared file systems may show outputs late
rerun-incomplete: true
retries: 1              # a failed/killed job is retried once; resources scale with `attempt`
scheduler: greedy
printshellcmds: true
show-failed-logs: true
# The localrules with a `run:` block (figure specs, report tables, the aggregate's manifest) run
# in a thread of this Snakemake process instead of a new Snakemake process each (as in the
# default profile; docs/performance.md, "Workflow overhead").
force-use-threads: true

default-resources:
  - mem_mb=1000*attempt
  - runtime=30*attempt  # minutes (sbatch -t)

# No set-resources here, on purpose:
# * the simulate rules set their own mem_mb (300 MB + 30 MB per case, × attempt) and runtime (the measured
#   per-case cost of the job's cases, in whole minutes, at least 1, × attempt: eelpipe.run.cost;
#   3 min for the full study's 12 jobs, which take 1.7-2.0 min alone, docs/cluster.md);
# * profiles are not merged key by key inside a key: this (workflow) profile overrides
#   whole keys of a --profile given with it. Leaving `set-resources` out lets your own
#   profile (or --set-resources on the command line) add account and partition:
#     set-resources:
#       simulate: {slurm_account: myproj, slurm_partition: compute}
#   All SLURM jobs are simulate jobs: the other rules are localrules.

# The simulate rules carry `group: "sims"` (workflow/rules/simulate.smk): each ensemble job
# already holds ~94 cases (config sim_jobs); `sims=2` => up to 2 simulate jobs per SLURM job,
# run `cores` at a time inside the allocation.
group-components:
  - sims=2
