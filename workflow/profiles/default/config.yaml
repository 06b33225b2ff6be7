# Default workflow profile for local runs. Snakemake looks for profiles/default/ in the working
# directory and next to the Snakefile it runs (at the repository root, the root Snakefile that
# includes workflow/Snakefile): profiles/default is a symlink to this folder, so a bare
# `snakemake -j2` (or `snakemake`) from the root picks these settings up; a cluster run names
# `--workflow-profile workflow/profiles/slurm` instead.

# 2 cores on the reference machine: two single-threaded simulations at a time. Each simulate job
# has `threads: 1`, so Snakemake exports OMP_NUM_THREADS=OPENBLAS_NUM_THREADS=MKL_NUM_THREADS=1
# (multi-threaded BLAS competing for the cores slows the solver many times over).
cores: 2
# Default resources of jobs that do not set their own (the figure/aggregate rules).
default-resources:
  mem_mb: 1000
  runtime: 15
# An interrupted job leaves an incomplete output; rerun it instead of stopping with an error.
rerun-incomplete: true
# The greedy scheduler: fast and deterministic for ~1000 independent jobs (the ILP one is slow).
scheduler: greedy
printshellcmds: true
# Rules with a `run:` block (the figure specs, the report tables, the aggregate's manifest; each
# writes a small file) run in a thread of this process. Without this, Snakemake spawns a new
# Snakemake process for each such job, which re-imports Snakemake and its plugins and re-parses
# the workflow: about 1-2 s each, and about 10 s on a machine where the SLURM client is installed
# but no controller answers (the SLURM executor plugin asks `scontrol show config` at import and
# waits for its timeout). The smoke config's figures and tables: 156 s -> 31 s on 2 cores, 50 s ->
# 21 s without that wait (docs/performance.md, "Workflow overhead"); the outputs are
# byte-identical either way. The heavy work of every rule still runs in its own `eelpipe` process
# (shell).
force-use-threads: true
show-failed-logs: true
# A diverged simulation exits 0 (its status is in the file), so a failing job is a real error:
# stop at the first one.
keep-going: false
# `snakemake --report`: the stylesheet added to the report (wide tables scroll; see the file).
report-stylesheet: workflow/report/style.css
