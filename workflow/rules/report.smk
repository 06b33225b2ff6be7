# `snakemake --report results/report.html` (needs pygments): the figures flagged with report(...) in
# common.smk (figure_outputs), each with the caption workflow/report/figure.rst (its text from the
# figure's entry in eelpipe.figures.registry), under this global description.


report: "../report/workflow.rst"
