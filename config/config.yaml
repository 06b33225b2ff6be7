# eelpipe workflow configuration: the full study (every figure of docs/FIGURES-like table in
# config/README.md). Validated against workflow/schemas/config.schema.yaml before anything runs;
# every key is documented in config/README.md.
#
# HOW TO WRITE NUMBERS. Snakemake reads this file with PyYAML (YAML 1.1), which reads `1e5`,
# `1e+5` and `0.1e6` as the STRING "1e5", not as a number. Write an exponent with a dot AND a
# signed exponent (`1.0e+5`, `6.0e-3`) or write the number out (`100000.0`). The schema rejects
# the string forms with "'1e5' is not of type 'number'".
#
# GRIDS are lists of numbers and/or range objects (all values are merged, sorted, deduplicated):
#   [1.0, 2.0, 3.0]
#   [{log: {start: 1.0e+4, stop: 1.0e+6, num: 9}}]        # 9 log-spaced values, ends included
#   [{linear: {start: 0.5, stop: 5.0, step: 0.5}}]        # 0.5, 1.0, ..., 5.0
#   [2.0e+3, {log: {start: 1.0e+4, stop: 1.0e+6, num: 5}}]
# Keep ranges inside a list here: `--configfile other.yaml` merges mappings key by key but
# replaces lists, so an override of a list-valued grid replaces it cleanly.
#
# Numbers are rounded to 6 significant digits (the case-id spelling) before use, so grids of
# different figures share a simulation whenever their values agree to 6 digits.
#
# This full config has 1127 unique cases (`snakemake -n` prints the job count).

# Figures built by the default target `all` (names: eelpipe.figures.registry, animation included).
figures: [fig03, fig04, fig06, fig07, fig08, fig09, fig10, fig11, fig12, fig13, fig14, fig15,
          fig16, fig17, fig18, animation]

# Baseline case: figures 4, 6, 7, 8, 9 and the animation (E = 0.1 MPa, D = 0.01, f = 1 Hz).
baseline:
  E_Pa: 1.0e+5
  D: 0.01
  freq_Hz: 1.0

# Axes that are not swept (study values: body viscosity 3 kPa s, 40 links).
case_defaults:
  mu_b_Pa_s: 3000.0
  n_links: 40

# Model parameters given to every simulation as `--set NAME=VALUE` (ModelParams names); empty =
# the model defaults. Part of every case's identity: a set that differs from the defaults has its
# own case folder, results/cases/p<key>/ (changing it runs every simulation into another folder).
# Several sets side by side: `readings` (config/readings.yaml, config/README.md).
# Calibrated model choices (eelpipe calibrate --round 2 and --round 3 ->
# results/calibration/chosen_round2.yaml, chosen_round3.yaml; docs/model-choices.md §5, §8) are
# the package defaults: moment=continuum, geometry=swapped, muscle_model=hill,
# force_scaling=relative, sigma_ref_per_E=20.0, lambda_act_L=1.0, duty=0.3,
# alpha_m_s_mm=0.3, C_D=2.0, C_T=1.35, s_active_end_L=0.95, active_edge=cell,
# mu_b_Pa_s=3000.0, buckling_rule=fold, wave_speed_definition=curvature, cod_frame=body_line.
# The other reading of D: {force_scaling: absolute} (sigma_ref_Pa = 2 MPa; the same baseline).
# Override any of them here, e.g. {muscle_model: caf_only}.
sim_overrides: {}

# Simulate jobs: the cases still to run are dealt into at most this many ensemble jobs by
# frequency and stiffness at about equal expected cost (a finished case is in no job, so adding a
# case runs only that case); 0 = one job per case. See config/README.md.
sim_jobs: 12

grids:
  # Fig 3: muscle force over one activation cycle (muscle model alone, no simulation).
  fig03:
    freq_Hz: [1.0, 3.0, 5.0]

  # Fig 10 / 11: speed / efficiency vs f, one panel per E (0.006, 0.06, 0.6, 1.0 MPa), lines D.
  fig10:
    E_Pa: &E_freq_panels [6.0e+3, 6.0e+4, 6.0e+5, 1.0e+6]
    D: &D_default [0.03, 0.05, 0.07, 0.11, 0.15, 0.18]
    freq_Hz: &f_half_steps [{linear: {start: 0.5, stop: 5.0, step: 0.5}}]
  fig11:
    E_Pa: *E_freq_panels
    D: *D_default
    freq_Hz: *f_half_steps

  # Fig 12 / 13: speed / efficiency vs E (log axis, 10 kPa - 1 MPa), one panel per f, lines D.
  fig12:
    E_Pa: &E_stiffness_axis [{log: {start: 1.0e+4, stop: 1.0e+6, num: 9}}]
    D: *D_default
    freq_Hz: &f_panels [1.0, 2.0, 3.0, 4.0, 5.0]
  fig13:
    E_Pa: *E_stiffness_axis
    D: *D_default
    freq_Hz: *f_panels

  # Fig 14: speed, efficiency, traveling index vs E (1 kPa - 1 MPa) at D = 0.01, f = 3 Hz;
  # midline envelopes at E = 0.004, 0.02, 0.4 MPa.
  fig14:
    E_Pa: [{log: {start: 1.0e+3, stop: 1.0e+6, num: 19}}]
    D: 0.01
    freq_Hz: 3.0
    envelope_E_Pa: [4.0e+3, 2.0e+4, 4.0e+5]

  # Fig 15: traveling index, speed, efficiency vs f at D = 0.01, E = 0.02 MPa; envelopes f = 1, 3, 5.
  fig15:
    freq_Hz: [{linear: {start: 0.5, stop: 5.0, step: 0.25}}]
    E_Pa: 2.0e+4
    D: 0.01
    envelope_freq_Hz: [1.0, 3.0, 5.0]

  # Fig 16 / 17: fixed soft body (E = 0.002 MPa) vs the best E in 0.002 - 1 MPa per (f, D),
  # panels D. The E grid contains every fig 10 and fig 12 value, so those cases are shared and the
  # figure (best E over all table rows in [min, max] of this grid) agrees with
  # results/tables/optimal_stiffness.csv (best E over exactly this grid).
  fig16:
    E_Pa: &E_variable [2.0e+3, 3.0e+3, 4.0e+3, 6.0e+3, 6.0e+4, 6.0e+5,
                       {log: {start: 1.0e+4, stop: 1.0e+6, num: 17}}]
    E_soft_Pa: &E_soft 2.0e+3
    D: &D_variable [0.03, 0.07, 0.11, 0.15]
    freq_Hz: *f_half_steps
  fig17:
    E_Pa: *E_variable
    E_soft_Pa: *E_soft
    D: *D_variable
    freq_Hz: *f_half_steps

  # Fig 18: midline snapshots with and without water (each E is run twice), D = 0.01, f = 1 Hz.
  fig18:
    E_Pa: [1.0e+4, 5.0e+4, 9.0e+4]
    D: 0.01
    freq_Hz: 1.0
