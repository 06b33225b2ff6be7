# `snakemake --report results/report.html` (needs pygments). The report shows:
# * the figures flagged with report(...) in common.smk (figure_outputs), each with the caption
#   workflow/report/figure.rst (its text from the figure's entry in eelpipe.figures.registry);
# * under TABLE_CATEGORY, the tables a reader needs to trust them (common.smk report_table, each
#   with its caption in workflow/report/, which renders the CSV): the study's claims checked on
#   the case table (claims.csv, below), the status counts per figure (figure_outcomes.csv,
#   below), the optimal-stiffness table (rule aggregate) and every parameter of the simulations
#   with the model version (model_parameters.csv, below);
# * the global description workflow/report/workflow.rst: the model version, the config, the
#   claims, the status counts and the optimal-stiffness table.
# The three rules run in the workflow's process (run:, like figure_spec) and only call the
# package (through common.smk's write_claims / write_figure_outcomes / write_model_parameters).


report: "../report/workflow.rst"


# The reference study's statements (eelpipe.claims.CLAIMS) checked on the case table: holds /
# fails / no data per claim (docs/claims.md). The claims' ids and targets are a param, so a new
# or changed claim rebuilds the table (rerun trigger "params").
rule claims:
    input:
        table=TABLES["csv"],
    output:
        csv=report_table(REPORT_TABLES["claims"], "claims.rst", "study claims"),
    log:
        "logs/report/claims.log",
    params:
        claims=claims_fingerprint(),
    localrule: True
    run:
        write_claims(input.table, output.csv, log[0])


# How the cases of each selected figure ended (ok / buckled / not_steady / other), from the
# figures' specs and the case table (eelpipe.outcomes).
rule figure_outcomes:
    input:
        table=TABLES["csv"],
        specs=[f"results/figures/specs/{name}.json" for name in SELECTED],
    output:
        csv=report_table(REPORT_TABLES["outcomes"], "figure_outcomes.rst",
                         "status counts per figure"),
    log:
        "logs/report/figure_outcomes.log",
    localrule: True
    run:
        write_figure_outcomes(input.specs, input.table, output.csv, log[0])


# MODEL_VERSION, the eelpipe version and every model parameter of the simulations: the
# ModelParams defaults, config sim_overrides and case_defaults (eelpipe.params.parameter_table).
# The versions are params, so a new MODEL_VERSION rebuilds the table (rerun trigger "params").
rule model_parameters:
    output:
        csv=report_table(REPORT_TABLES["parameters"], "model_parameters.rst",
                         "model parameters"),
    log:
        "logs/report/model_parameters.log",
    params:
        overrides=SIM_OVERRIDES,
        common=CASE_DEFAULTS,
        model_version=str(eelpipe.MODEL_VERSION),
        version=str(eelpipe.__version__),
    localrule: True
    run:
        write_model_parameters(output.csv, params, log[0])
