# One job per unique case: results/cases/<case_id>.nc (layout: docs/case-file.md).
#
# The case id is the wildcard (canonical spelling from eelpipe.params.case_id, checked in
# simulate_case_args), so a case shared by several figures is simulated once. A case that diverges
# is a result, not a failure: `eelpipe simulate` exits 0 and records the status in the file.
# The params below are rerun triggers: bump eelpipe.MODEL_VERSION (a model change) or edit
# `sim_overrides` and every simulation reruns; editing a grid only adds/removes cases.


rule simulate:
    output:
        nc="results/cases/{case}.nc",
    log:
        "logs/simulate/{case}.log",
    benchmark:
        "results/benchmarks/simulate/{case}.tsv"
    params:
        case_args=simulate_case_args,
        set_args=SIM_SET_ARGS,
        model_version=eelpipe.MODEL_VERSION,
    threads: 1  # Snakemake exports OMP/OPENBLAS/MKL_NUM_THREADS=1: single-threaded BLAS per job
    resources:
        mem_mb=simulate_mem_mb,
        runtime=simulate_runtime_min,
    shell:
        "eelpipe simulate {params.case_args} {params.set_args} --out {output.nc} > {log} 2>&1"
