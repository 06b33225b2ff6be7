#!/usr/bin/env bash
# Accept the current smoke results as the new goldens (after a deliberate model change).
# Run the smoke study first:  snakemake -j2 --configfile config/smoke.yaml
# Each `eelpipe check --update` prints the differences it accepts.
set -euo pipefail
cd "$(dirname "$0")/.."
eelpipe check results/tables/cases.csv --against tests/golden/smoke_cases.csv --update
for f in fig10_speed_vs_freq fig11_efficiency_vs_freq fig12_speed_vs_stiffness; do
    eelpipe check "results/figures/$f.csv" --against "tests/golden/$f.csv" --update
done
