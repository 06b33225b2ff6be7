# Simulations: <case folder>/<case_id>.nc (layout: docs/case-file.md), one file per case. The
# folder is results/cases for the package defaults and results/cases/p<hash> for any other
# parameter set (eelpipe.run.readings.case_dir; config `sim_overrides` and `readings`), so a file is
# found by every parameter that changes its numbers, and readings with the same parameters share
# their files.
#
# The cases still to run (no file yet, or a file of another MODEL_VERSION; common.smk:
# SIM_CHUNKS) are dealt into at most config["sim_jobs"] jobs per case folder by a hash of their
# id; each job, rule simulate_<chunk>, integrates its cases together as one ensemble (`eelpipe
# simulate-cases`: every case keeps its own step control, and its numbers are bit for bit those
# it gets alone) and writes each file as soon as its case is done. A finished case is in no
# ensemble job, and a job's case list is a param derived from its outputs (Snakemake does not
# record it), so adding, removing or re-dealing cases never reruns a finished one. A case that
# diverges is a result, not a failure: the job exits 0 and records the status in the file. The
# recorded params are rerun triggers: bump eelpipe.MODEL_VERSION (a model change) and every
# simulation reruns.
#
# Rule `simulate` (one case per job, the same command and params) makes any other canonical case
# file of a folder of the config on request, and all of them with sim_jobs: 0.

#: the command of both simulate rules (the same text, so a file made by either is fresh for both)
SIMULATE_SHELL = (
    f"{SIM_SHELL_ENV} eelpipe simulate-cases {{params.case_ids}} "
    "{params.set_args} --out-dir {params.out_dir} > {log} 2>&1"
)


# `--set-resources simulate:NAME=VALUE` (e.g. a SLURM account and partition, docs/cluster.md)
# reaches every simulate job, the ensemble jobs included
_SIM_SET_RESOURCES = {
    k: (v.raw if hasattr(v, "raw") else v)
    for k, v in dict(workflow.resource_settings.overwrite_resources.get("simulate", {})).items()
}

for _chunk, _cases in SIM_CHUNKS.items():

    rule:
        name:
            f"simulate_{_chunk}"
        output:
            _cases,
        log:
            f"logs/simulate/{_chunk}.log",
        benchmark:
            f"results/benchmarks/simulate/{_chunk}.tsv"
        # by expected cost (eelpipe.run.cost.job_priority): the simulate jobs start before the
        # table and figure jobs, the longest expected first, so that the last to start are short
        priority: sim_priority(_cases)
        group:
            "sims"
        threads: 1  # Snakemake exports OMP/OPENBLAS/MKL_NUM_THREADS=1: single-threaded BLAS
        resources:
            **_SIM_SET_RESOURCES,
            mem_mb=sim_mem_mb(_cases),
            runtime=sim_runtime_min(_cases),
        params:
            case_ids=case_ids_of_output,
            set_args=SIM_SET_ARGS[SIM_CHUNK_DIRS[_chunk]],
            out_dir=out_dir_of_output,
            model_version=eelpipe.MODEL_VERSION,
        shell:
            SIMULATE_SHELL


rule simulate:
    output:
        nc="results/cases/{case}.nc",
    log:
        "logs/simulate/{case}.log",
    benchmark:
        "results/benchmarks/simulate/{case}.tsv"
    group:
        "sims"
    threads: 1  # Snakemake exports OMP/OPENBLAS/MKL_NUM_THREADS=1: single-threaded BLAS per job
    resources:
        mem_mb=simulate_mem_mb,
        runtime=sim_runtime_min(lambda wildcards: [wildcards.case]),
    params:
        case_ids=simulate_one_case_ids,
        set_args=simulate_one_set_args,
        out_dir=out_dir_of_output,
        model_version=eelpipe.MODEL_VERSION,
    shell:
        SIMULATE_SHELL


if SIM_CHUNKS:
    workflow.ruleorder(*[f"simulate_{c}" for c in SIM_CHUNKS], "simulate")


# The record of a case folder's parameter set (eelpipe.run.readings.case_set_record): its key and
# the parameters that differ from the package defaults.
rule case_set_parameters:
    output:
        json="results/cases/{key}/parameters.json",
    log:
        "logs/simulate/{key}_parameters.log",
    wildcard_constraints:
        key=r"p[0-9a-f]{10}",
    localrule: True
    params:
        record=lambda wildcards: case_set_record(
            CASE_SETS[_case_dir_of_wildcard(f"{wildcards.key}/")][0]
        ),
    run:
        write_json(output.json, params.record, log[0])
