# The full study under three readings of the study's open model choices, side by side
# (docs/model-choices.md; config/README.md, "Readings"):
#
#   snakemake -j2 --configfile config/readings.yaml
#
# Merged over config/config.yaml (every figure, every grid). Each reading gets its own tables and
# figures under results/readings/<name>/; results/comparison/ holds, for Figs. 10-17, every
# reading's curves in the same panels with a table of their headline numbers, and the study's
# claims with one verdict column per reading. Case files live in one folder per parameter set
# (results/cases for the package defaults, results/cases/p<hash> otherwise), so `calibrated`
# reuses the case files of a plain `snakemake -j2` run, and a reading whose parameters equal
# another's runs nothing twice.
#
# Cost: each reading whose parameters differ is a full study of its own, 1127 simulations.
# Measured (MODEL_VERSION 8, 2026-12-19, from nothing): 2 h 05 min wall on 2 cores shared with
# two test runs, 2.8 core-h (simulate jobs: 29.5, 33.4 and 41.3 core-min for calibrated,
# absolute-D, study-literal); alone about 1.5 h, about 1 h on top of a finished default run.
# Disk: about 2.1 GB of case files per reading.

readings:
  # the package defaults (calibration rounds 2 and 3, docs/model-choices.md §5, §8)
  calibrated: {}
  # the other reading of D: the stress D multiplies is sigma_ref_Pa = 2 MPa for every body,
  # instead of 20 E (model §3.4, §7 A8; docs/model-choices.md §8.3-8.4). Same baseline case.
  absolute-D:
    force_scaling: absolute
  # the study taken literally where the calibration chose otherwise: Taylor's coefficients of
  # the study (C_D = 1, C_T = 2.7), Eq. 11's linear joint moment, and the efficiency's body-wave
  # speed V from the lateral-displacement wave (docs/model-choices.md §5)
  study-literal:
    C_D: 1.0
    C_T: 2.7
    moment: linear
    wave_speed_definition: displacement
