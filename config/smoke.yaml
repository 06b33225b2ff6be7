# Smoke study: every rule and every figure on a coarse grid with short runs (a few minutes on 2
# cores). Used by CI:
#
#   snakemake --configfile config/smoke.yaml
#
# It is merged over config/config.yaml (mappings key by key, lists replaced), so it sets every
# grid. Grids overlap on purpose: 22 unique cases in all (snakemake -n shows the count).
# Numbers: write 1.0e+5, not 1e5 (PyYAML reads 1e5 as a string; see config/config.yaml).

figures: [fig03, fig04, fig06, fig07, fig08, fig09, fig10, fig11, fig12, fig13, fig14, fig15,
          fig16, fig17, fig18, animation]

baseline:
  E_Pa: 1.0e+5
  D: 0.01
  freq_Hz: 1.0

case_defaults:
  mu_b_Pa_s: 3000.0
  n_links: 40

# 22 cases in 6 ensemble jobs (the full config: 64), so the jobs integrate several cases each.
sim_jobs: 6

# Short runs: steady-state test after 2 s / 2 cycles, stop at 3 s, metrics over the last
# cycle (avg_cycles = 1; until MODEL_VERSION 10 two at 2 Hz). No speed restart
# fits before 3 s. With MODEL_VERSION 12, 13 cases stop steady on the force balance (after 2 or
# 3 cycles at 1 Hz, 6 at 2 Hz), 6 end not_steady, the two dry bodies and E = 1 kPa are
# stationary;
# tests/test_workflow_config.py requires at least one steady stop in the smoke goldens.
sim_overrides:
  t_min_s: 2.0
  t_max_s: 3.0
  min_cycles: 2
  avg_cycles: 1

grids:
  fig03:
    freq_Hz: [1.0, 3.0]
  fig10:
    E_Pa: &E_panels [6.0e+4, 1.0e+6]
    D: &D_lines [0.05, 0.11]
    freq_Hz: &f_lines [{linear: {start: 1.0, stop: 2.0, step: 1.0}}]
  fig11:
    E_Pa: *E_panels
    D: *D_lines
    freq_Hz: *f_lines
  fig12:
    E_Pa: &E_axis [{log: {start: 1.0e+4, stop: 1.0e+6, num: 3}}]
    D: *D_lines
    freq_Hz: *f_lines
  fig13:
    E_Pa: *E_axis
    D: *D_lines
    freq_Hz: *f_lines
  fig14:
    E_Pa: [{log: {start: 1.0e+3, stop: 1.0e+5, num: 3}}]
    D: 0.01
    freq_Hz: 1.0
    envelope_E_Pa: [1.0e+4, 1.0e+5]
  fig15:
    freq_Hz: [{linear: {start: 1.0, stop: 2.0, step: 1.0}}]
    E_Pa: 1.0e+5
    D: 0.01
    envelope_freq_Hz: [1.0, 2.0]
  fig16:
    E_Pa: *E_axis
    E_soft_Pa: 1.0e+4
    D: *D_lines
    freq_Hz: *f_lines
  fig17:
    E_Pa: *E_axis
    E_soft_Pa: 1.0e+4
    D: *D_lines
    freq_Hz: *f_lines
  fig18:
    E_Pa: [1.0e+4, 1.0e+5]
    D: 0.01
    freq_Hz: 1.0
