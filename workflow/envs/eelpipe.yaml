# Software of the eelpipe jobs, for `snakemake --sdm conda` (only then is it used; a plain
# `snakemake` runs the jobs with the Python environment that runs Snakemake, where
# `pip install -e '.[dev]'` put eelpipe). See docs/cluster.md, "Software environment".
#
# The dependencies of pyproject.toml's [project] (same lower bounds; tests/test_lint.py checks
# that the two lists agree). eelpipe itself is not on a conda channel: Snakemake runs
# eelpipe.post-deploy.sh (next to this file) once in the new environment, which installs the
# eelpipe source tree of the workflow into it, editable and without dependencies.
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python >=3.11
  - pip
  - hatchling >=1.26
  - numpy >=1.26
  - scipy >=1.13
  - xarray >=2025.1
  - netcdf4 >=1.7
  - matplotlib-base >=3.9
  - pillow >=10
  - pandas >=2.2
  - pyyaml >=6
  - threadpoolctl >=3.1
