# `snakemake --report results/report.html` (needs pygments): the figures flagged with report(...) in
# figures.smk, with the captions in workflow/report/, under this global description.


report: "../report/workflow.rst"
