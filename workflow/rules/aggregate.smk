# Scalar metrics of every case of a reading -> <root>/tables/cases.csv (one row per case, sorted
# by case id), cases.nc (E_Pa x D x freq_Hz hypercube of the water cases at the case_defaults mu
# and N) and optimal_stiffness.csv (best E per (freq_Hz, D) over the fig16/fig17 grid). <root> is
# results (no named readings: rule aggregate) or results/readings/<name> (rule
# aggregate_<name>). The list of case files is long, so it goes to `eelpipe aggregate` through a
# manifest file. Every case file must hold the reading's parameters and this MODEL_VERSION
# (cases_parameters.json, `eelpipe aggregate --expect`): a stale file is named, never used.

for _r in READINGS:

    rule:
        name:
            f"aggregate{rule_suffix(_r)}"
        input:
            cases=ALL_CASE_FILES[_r],
        output:
            csv=TABLES[_r]["csv"],
            nc=TABLES[_r]["nc"],
            optimal=report_table(
                TABLES[_r]["optimal"], "optimal_stiffness.rst", "optimal stiffness", _r
            ),
            manifest=f"{reading_root(_r)}/tables/cases_manifest.txt",
            optimal_ids=f"{reading_root(_r)}/tables/optimal_stiffness_cases.txt",
            expect=f"{reading_root(_r)}/tables/cases_parameters.json",
        log:
            f"logs/aggregate{rule_suffix(_r)}.log",
        localrule: True
        threads: 2  # the case files are read in two processes (`eelpipe aggregate --jobs`)
        params:
            mu_b_Pa_s=fmt_num(MU_B_PA_S),
            n_links=N_LINKS,
            optimal_cases=OPTIMAL_CASES[_r],
            expect={
                "model_version": eelpipe.MODEL_VERSION,
                "overrides": dict(sorted(READING_OVERRIDES[_r].items())),
            },
        run:
            write_lines(output.manifest, input.cases)
            write_lines(output.optimal_ids, params.optimal_cases)
            write_json(output.expect, params.expect, log[0])
            shell(
                "eelpipe aggregate --manifest {output.manifest} --out-csv {output.csv}"
                " --out-nc {output.nc} --nc-mu-Pa-s {params.mu_b_Pa_s} --nc-n-links"
                " {params.n_links} --optimal-csv {output.optimal} --optimal-cases"
                " {output.optimal_ids} --expect {output.expect} --jobs {threads} > {log} 2>&1"
            )


rule tables:
    input:
        [path for r in READINGS for path in TABLES[r].values()],
    localrule: True
