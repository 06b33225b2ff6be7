# One rule per figure: `eelpipe figure NAME --out-prefix results/figures/<NAME>_<slug> [--table
# results/tables/cases.csv] [--case-files CASE.nc ...] --spec results/figures/specs/<NAME>.json`
# -> <prefix>.png, .pdf and .csv (the plotted numbers). Names and slugs: eelpipe.figures.registry.
# The spec JSON is the resolved config block of the figure (see config/README.md, "Figure specs").
# Figures are quick, so they run on the local machine also under a cluster profile (localrule).

FIGURE_SHELL = (
    "eelpipe figure {params.name} --out-prefix {params.prefix} {params.data_args}"
    " --spec {input.spec} > {log} 2>&1"
)


rule figure_spec:
    output:
        spec="results/figures/specs/{fig}.json",
    log:
        "logs/figures/{fig}_spec.log",
    params:
        spec=lambda wildcards: figure_spec(wildcards.fig),
    localrule: True
    run:
        write_json(output.spec, params.spec, log[0])


rule fig03:
    input:
        unpack(figure_inputs("fig03")),
    output:
        **figure_outputs("fig03"),
    log:
        "logs/figures/fig03.log",
    params:
        name="fig03",
        prefix=prefix_of_output,
        data_args=figure_data_args,
        summary=figure_summary("fig03"),
    localrule: True
    shell:
        FIGURE_SHELL


rule fig04:
    input:
        unpack(figure_inputs("fig04")),
    output:
        **figure_outputs("fig04"),
    log:
        "logs/figures/fig04.log",
    params:
        name="fig04",
        prefix=prefix_of_output,
        data_args=figure_data_args,
        summary=figure_summary("fig04"),
    localrule: True
    shell:
        FIGURE_SHELL


rule fig06:
    input:
        unpack(figure_inputs("fig06")),
    output:
        **figure_outputs("fig06"),
    log:
        "logs/figures/fig06.log",
    params:
        name="fig06",
        prefix=prefix_of_output,
        data_args=figure_data_args,
        summary=figure_summary("fig06"),
    localrule: True
    shell:
        FIGURE_SHELL


rule fig07:
    input:
        unpack(figure_inputs("fig07")),
    output:
        **figure_outputs("fig07"),
    log:
        "logs/figures/fig07.log",
    params:
        name="fig07",
        prefix=prefix_of_output,
        data_args=figure_data_args,
        summary=figure_summary("fig07"),
    localrule: True
    shell:
        FIGURE_SHELL


rule fig08:
    input:
        unpack(figure_inputs("fig08")),
    output:
        **figure_outputs("fig08"),
    log:
        "logs/figures/fig08.log",
    params:
        name="fig08",
        prefix=prefix_of_output,
        data_args=figure_data_args,
        summary=figure_summary("fig08"),
    localrule: True
    shell:
        FIGURE_SHELL


rule fig09:
    input:
        unpack(figure_inputs("fig09")),
    output:
        **figure_outputs("fig09"),
    log:
        "logs/figures/fig09.log",
    params:
        name="fig09",
        prefix=prefix_of_output,
        data_args=figure_data_args,
        summary=figure_summary("fig09"),
    localrule: True
    shell:
        FIGURE_SHELL


rule fig10:
    input:
        unpack(figure_inputs("fig10")),
    output:
        **figure_outputs("fig10"),
    log:
        "logs/figures/fig10.log",
    params:
        name="fig10",
        prefix=prefix_of_output,
        data_args=figure_data_args,
        summary=figure_summary("fig10"),
    localrule: True
    shell:
        FIGURE_SHELL


rule fig11:
    input:
        unpack(figure_inputs("fig11")),
    output:
        **figure_outputs("fig11"),
    log:
        "logs/figures/fig11.log",
    params:
        name="fig11",
        prefix=prefix_of_output,
        data_args=figure_data_args,
        summary=figure_summary("fig11"),
    localrule: True
    shell:
        FIGURE_SHELL


rule fig12:
    input:
        unpack(figure_inputs("fig12")),
    output:
        **figure_outputs("fig12"),
    log:
        "logs/figures/fig12.log",
    params:
        name="fig12",
        prefix=prefix_of_output,
        data_args=figure_data_args,
        summary=figure_summary("fig12"),
    localrule: True
    shell:
        FIGURE_SHELL


rule fig13:
    input:
        unpack(figure_inputs("fig13")),
    output:
        **figure_outputs("fig13"),
    log:
        "logs/figures/fig13.log",
    params:
        name="fig13",
        prefix=prefix_of_output,
        data_args=figure_data_args,
        summary=figure_summary("fig13"),
    localrule: True
    shell:
        FIGURE_SHELL


rule fig14:
    input:
        unpack(figure_inputs("fig14")),
    output:
        **figure_outputs("fig14"),
    log:
        "logs/figures/fig14.log",
    params:
        name="fig14",
        prefix=prefix_of_output,
        data_args=figure_data_args,
        summary=figure_summary("fig14"),
    localrule: True
    shell:
        FIGURE_SHELL


rule fig15:
    input:
        unpack(figure_inputs("fig15")),
    output:
        **figure_outputs("fig15"),
    log:
        "logs/figures/fig15.log",
    params:
        name="fig15",
        prefix=prefix_of_output,
        data_args=figure_data_args,
        summary=figure_summary("fig15"),
    localrule: True
    shell:
        FIGURE_SHELL


rule fig16:
    input:
        unpack(figure_inputs("fig16")),
    output:
        **figure_outputs("fig16"),
    log:
        "logs/figures/fig16.log",
    params:
        name="fig16",
        prefix=prefix_of_output,
        data_args=figure_data_args,
        summary=figure_summary("fig16"),
    localrule: True
    shell:
        FIGURE_SHELL


rule fig17:
    input:
        unpack(figure_inputs("fig17")),
    output:
        **figure_outputs("fig17"),
    log:
        "logs/figures/fig17.log",
    params:
        name="fig17",
        prefix=prefix_of_output,
        data_args=figure_data_args,
        summary=figure_summary("fig17"),
    localrule: True
    shell:
        FIGURE_SHELL


rule fig18:
    input:
        unpack(figure_inputs("fig18")),
    output:
        **figure_outputs("fig18"),
    log:
        "logs/figures/fig18.log",
    params:
        name="fig18",
        prefix=prefix_of_output,
        data_args=figure_data_args,
        summary=figure_summary("fig18"),
    localrule: True
    shell:
        FIGURE_SHELL


rule animation:
    input:
        unpack(figure_inputs("animation")),
    output:
        gif=report(
            f"{figure_prefix('animation')}.gif",
            caption="../report/animation.rst",
            category="Animation",
            labels={"figure": "animation", "file": "gif"},
        ),
    log:
        "logs/figures/animation.log",
    params:
        name="animation",
        prefix=prefix_of_output,
        data_args=figure_data_args,
        summary=figure_summary("animation"),
    localrule: True
    shell:
        FIGURE_SHELL
