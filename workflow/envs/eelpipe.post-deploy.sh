#!/usr/bin/env bash
# Run by Snakemake (--sdm conda) once, inside the environment of eelpipe.yaml, right after it
# created it: install the eelpipe source tree that the workflow itself imports, editable (code
# changes need no new environment) and without dependencies (eelpipe.yaml has them; no build
# isolation, hatchling is in the environment). EELPIPE_SRC is set by workflow/rules/common.smk.
set -euo pipefail
if [[ -z ${EELPIPE_SRC:-} || ! -f ${EELPIPE_SRC}/pyproject.toml ]]; then
    echo "eelpipe.post-deploy.sh: EELPIPE_SRC='${EELPIPE_SRC:-}' is not an eelpipe source tree;" \
        "export EELPIPE_SRC=/path/to/eelpipe (the folder with pyproject.toml)" >&2
    exit 1
fi
python -m pip install --no-deps --no-build-isolation --quiet -e "$EELPIPE_SRC"
python -c 'import eelpipe, sys; print(f"eelpipe {eelpipe.MODEL_VERSION=} from {eelpipe.__file__}", file=sys.stderr)'
