# Scalar metrics of every case -> results/tables/cases.csv (one row per case, sorted by case id),
# cases.nc (E_Pa x D x freq_Hz hypercube of the water cases at the case_defaults mu and N) and
# optimal_stiffness.csv (best E per (freq_Hz, D) over the fig16/fig17 grid).
# The list of case files is long, so it goes to `eelpipe aggregate` through a manifest file.


rule aggregate:
    input:
        cases=ALL_CASE_FILES,
    output:
        csv=TABLES["csv"],
        nc=TABLES["nc"],
        optimal=report_table(TABLES["optimal"], "optimal_stiffness.rst", "optimal stiffness"),
        manifest="results/tables/cases_manifest.txt",
        optimal_ids="results/tables/optimal_stiffness_cases.txt",
    log:
        "logs/aggregate.log",
    params:
        mu_b_Pa_s=fmt_num(MU_B_PA_S),
        n_links=N_LINKS,
        optimal_cases=OPTIMAL_CASES,
    localrule: True
    run:
        write_lines(output.manifest, input.cases)
        write_lines(output.optimal_ids, params.optimal_cases)
        shell(
            "eelpipe aggregate --manifest {output.manifest} --out-csv {output.csv}"
            " --out-nc {output.nc} --nc-mu-Pa-s {params.mu_b_Pa_s} --nc-n-links {params.n_links}"
            " --optimal-csv {output.optimal} --optimal-cases {output.optimal_ids} > {log} 2>&1"
        )


rule tables:
    input:
        list(TABLES.values()),
    localrule: True
