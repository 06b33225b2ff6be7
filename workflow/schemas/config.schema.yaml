$schema: "https://json-schema.org/draft/2020-12/schema"
title: eelpipe workflow configuration
description: >
  Configuration of the eelpipe Snakemake workflow (config/config.yaml; documented key by key in
  config/README.md). Every mapping is closed (additionalProperties: false), so a misspelt key is an
  error, and every number must be a YAML number: PyYAML reads `1e5` as the STRING "1e5", write
  `1.0e+5` or `100000.0` instead.
type: object
additionalProperties: false
required: [baseline, grids]

$defs:
  positive:
    type: number
    exclusiveMinimum: 0
  fraction:
    type: number
    minimum: 0
    maximum: 1
  positive_range:
    description: "{log: {start, stop, num}} (num log-spaced values) or {linear: {start, stop, step}}"
    type: object
    additionalProperties: false
    minProperties: 1
    maxProperties: 1
    properties:
      log:
        type: object
        additionalProperties: false
        required: [start, stop, num]
        properties:
          start: {$ref: "#/$defs/positive"}
          stop: {$ref: "#/$defs/positive"}
          num: {type: integer, minimum: 1}
      linear:
        type: object
        additionalProperties: false
        required: [start, stop, step]
        properties:
          start: {$ref: "#/$defs/positive"}
          stop: {$ref: "#/$defs/positive"}
          step: {$ref: "#/$defs/positive"}
  fraction_range:
    description: "{log: {start, stop, num}} or {linear: {start, stop, step}} with values in [0, 1]"
    type: object
    additionalProperties: false
    minProperties: 1
    maxProperties: 1
    properties:
      log:
        type: object
        additionalProperties: false
        required: [start, stop, num]
        properties:
          start: {type: number, exclusiveMinimum: 0, maximum: 1}
          stop: {type: number, exclusiveMinimum: 0, maximum: 1}
          num: {type: integer, minimum: 1}
      linear:
        type: object
        additionalProperties: false
        required: [start, stop, step]
        properties:
          start: {$ref: "#/$defs/fraction"}
          stop: {$ref: "#/$defs/fraction"}
          step: {$ref: "#/$defs/positive"}
  positive_grid:
    description: "a non-empty list of positive numbers and/or range objects, or one range object"
    type: [array, object]
    if: {type: array}
    then:
      minItems: 1
      items:
        if: {type: object}
        then: {$ref: "#/$defs/positive_range"}
        else: {$ref: "#/$defs/positive"}
    else: {$ref: "#/$defs/positive_range"}
  fraction_grid:
    description: "a non-empty list of numbers in [0, 1] and/or range objects, or one range object"
    type: [array, object]
    if: {type: array}
    then:
      minItems: 1
      items:
        if: {type: object}
        then: {$ref: "#/$defs/fraction_range"}
        else: {$ref: "#/$defs/fraction"}
    else: {$ref: "#/$defs/fraction_range"}

properties:
  figures:
    description: >
      Which figures the default target `all` builds (names from eelpipe.figures.registry plus
      `animation`). Only the cases these figures need are simulated.
    type: array
    minItems: 1
    uniqueItems: true
    items:
      enum: [fig03, fig04, fig06, fig07, fig08, fig09, fig10, fig11, fig12, fig13, fig14, fig15,
             fig16, fig17, fig18, animation]
    default: [fig03, fig04, fig06, fig07, fig08, fig09, fig10, fig11, fig12, fig13, fig14, fig15,
              fig16, fig17, fig18, animation]

  baseline:
    description: The baseline case (figures 4, 6, 7, 8, 9 and the animation).
    type: object
    additionalProperties: false
    required: [E_Pa, D, freq_Hz]
    properties:
      E_Pa: {$ref: "#/$defs/positive", description: "Young's modulus [Pa]"}
      D: {$ref: "#/$defs/fraction", description: "muscle actuation amplitude [1]"}
      freq_Hz: {$ref: "#/$defs/positive", description: "activation frequency [Hz]"}

  case_defaults:
    description: Case axes that are not swept; every simulated case uses them.
    type: object
    additionalProperties: false
    default: {}
    properties:
      mu_b_Pa_s:
        description: "body viscosity [Pa s]"
        type: number
        minimum: 0
        default: 3000.0
      n_links:
        description: "number of rigid links N"
        type: integer
        minimum: 4
        default: 40

  grids:
    description: One block per figure that has its own parameter grid.
    type: object
    additionalProperties: false
    properties:
      fig03:
        description: "muscle model alone (no simulation): force over one cycle per frequency"
        type: object
        additionalProperties: false
        required: [freq_Hz]
        properties:
          freq_Hz: {$ref: "#/$defs/positive_grid"}
      fig10: &freq_panels
        description: "speed (fig10) / efficiency (fig11) vs freq_Hz, one panel per E_Pa, one line per D"
        type: object
        additionalProperties: false
        required: [E_Pa, D, freq_Hz]
        properties:
          E_Pa: {$ref: "#/$defs/positive_grid"}
          D: {$ref: "#/$defs/fraction_grid"}
          freq_Hz: {$ref: "#/$defs/positive_grid"}
      fig11: *freq_panels
      fig12: &stiffness_panels
        description: "speed (fig12) / efficiency (fig13) vs E_Pa, one panel per freq_Hz, one line per D"
        type: object
        additionalProperties: false
        required: [E_Pa, D, freq_Hz]
        properties:
          E_Pa: {$ref: "#/$defs/positive_grid"}
          D: {$ref: "#/$defs/fraction_grid"}
          freq_Hz: {$ref: "#/$defs/positive_grid"}
      fig13: *stiffness_panels
      fig14:
        description: "sweep of E_Pa at one (D, freq_Hz); midline envelopes at envelope_E_Pa"
        type: object
        additionalProperties: false
        required: [E_Pa, D, freq_Hz, envelope_E_Pa]
        properties:
          E_Pa: {$ref: "#/$defs/positive_grid"}
          D: {$ref: "#/$defs/fraction"}
          freq_Hz: {$ref: "#/$defs/positive"}
          envelope_E_Pa: {$ref: "#/$defs/positive_grid"}
      fig15:
        description: "sweep of freq_Hz at one (E_Pa, D); midline envelopes at envelope_freq_Hz"
        type: object
        additionalProperties: false
        required: [freq_Hz, E_Pa, D, envelope_freq_Hz]
        properties:
          freq_Hz: {$ref: "#/$defs/positive_grid"}
          E_Pa: {$ref: "#/$defs/positive"}
          D: {$ref: "#/$defs/fraction"}
          envelope_freq_Hz: {$ref: "#/$defs/positive_grid"}
      fig16: &variable_stiffness
        description: >
          fixed soft body (E_soft_Pa) vs the best E_Pa of the grid per (freq_Hz, D); one panel
          per D; fig16 speed, fig17 efficiency
        type: object
        additionalProperties: false
        required: [E_Pa, E_soft_Pa, D, freq_Hz]
        properties:
          E_Pa: {$ref: "#/$defs/positive_grid"}
          E_soft_Pa: {$ref: "#/$defs/positive"}
          D: {$ref: "#/$defs/fraction_grid"}
          freq_Hz: {$ref: "#/$defs/positive_grid"}
      fig17: *variable_stiffness
      fig18:
        description: "midline snapshots with and without water, one row per E_Pa"
        type: object
        additionalProperties: false
        required: [E_Pa, D, freq_Hz]
        properties:
          E_Pa: {$ref: "#/$defs/positive_grid"}
          D: {$ref: "#/$defs/fraction"}
          freq_Hz: {$ref: "#/$defs/positive"}

  sim_jobs:
    description: >
      How many simulate jobs the cases are dealt into, by a hash of the case id (so adding a
      case changes one job, and a job's cases are integrated together as one ensemble,
      `eelpipe simulate-cases`); 0 = one `eelpipe simulate` job per case.
    type: integer
    minimum: 0
    default: 64

  sim_overrides:
    description: >
      Model parameters passed to every `eelpipe simulate` job as `--set NAME=VALUE` (and to the
      fig03 spec). Names and limits are those of eelpipe.params.ModelParams; the case axes
      (E_Pa, D, freq_Hz, mu_b_Pa_s, n_links, fluid) are set by the grids instead.
    type: object
    additionalProperties: false
    default: {}
    properties:
      # BEGIN generated by workflow/scripts/sync_config_schema.py: do not edit by hand
      length_m:
        description: "body length L [m]; default 0.2"
        type: number
        exclusiveMinimum: 0.0
      rho_body_kg_m3:
        description: "body density [kg m-3]; default 1000.0"
        type: number
        exclusiveMinimum: 0.0
      geometry:
        description: "which semi-axis lies in the bending plane (model §7 A1/A2): 'literal' = b lateral (w = b/2, Taylor radius a), 'swapped' = a lateral (w = a/2, Taylor radius b); default 'swapped'"
        enum: ["literal", "swapped"]
      inertia:
        description: "link rotary inertia J_i: 'slice' = rho*I*h only, 'slice+rod' = adds m h^2/12 (model §1.1); default 'slice+rod'"
        enum: ["slice", "slice+rod"]
      moment:
        description: "joint moment: 'linear' (study Eq. 11), 'exact' (G_L L_L - G_R L_R) or 'continuum' (Eq. 11 without its O(h^2) tension term -(h^2/4)(f_L+f_R) psi/h, the h -> 0 limit; model §1.3, §7 A21). Calibration round 2 (docs/model-choices.md §5): 'continuum'; default 'continuum'"
        enum: ["linear", "exact", "continuum"]
      muscle_model:
        description: "muscle force: 'hill' (CE-SE, chi = P/P0) or 'caf_only' (chi = CaF) (model §3.3, §7 A9); default 'hill'"
        enum: ["hill", "caf_only"]
      sigma_ref_Pa:
        description: "stress for D = 1 (model §3.4). Calibration round 2 (docs/model-choices.md §5): 2 MPa, option B-like (D in units of 2 MPa); option A would be P0 = 60.86 kPa [Pa]; default 2000000.0"
        type: number
        minimum: 0.0
      force_scaling:
        description: "meaning of D (model §3.4, §7 A8): 'absolute' = f = D sigma_ref_Pa a b chi (sigma_ref a stress); 'relative' = sigma_ref = sigma_ref_per_E * E_Pa (D measured against the body's own stiffness); default 'absolute'"
        enum: ["absolute", "relative"]
      sigma_ref_per_E:
        description: "c in sigma_ref = c E_Pa, used only with force_scaling = 'relative' (model §3.4 option C); default 20.0"
        type: number
        minimum: 0.0
      lambda_act_L:
        description: "activation wavelength in body lengths (model §3.1). Calibration round 2 (docs/model-choices.md §5): 1.0 L, the lower end of the searched range [L]; default 1.0"
        type: number
        exclusiveMinimum: 0.0
      duty:
        description: "stimulus duty cycle delta (model §3.1); default 0.36"
        type: number
        exclusiveMinimum: 0.0
        maximum: 1.0
      s_active_L:
        description: "muscles start here; the head before it is passive [L]; default 0.1"
        type: number
        minimum: 0.0
        maximum: 1.0
      s_active_end_L:
        description: "muscles act up to here; the tail tip beyond is passive (1 = muscles to the tip). Default 0.95 L, where the study's thickness profile turns into the linear tail taper: with muscles to the tip the preferred curvature grows like 1/a and the model does not converge in N (docs/model-choices.md §5.4) [L]; default 0.95"
        type: number
        minimum: 0.0
        maximum: 1.0
      active_edge:
        description: "how the ends of the muscled span [s_active_L, s_active_end_L] are discretised: 'cell' = each joint's muscle is weighted by the active fraction of its cell [s_j - h/2, s_j + h/2] (a joint exactly at an end gets half; the ends sit where they are for every N); 'joint' = every joint inside the span carries a full muscle (MODEL_VERSION <= 4; the ends move by h/2 with N, an O(h) error; docs/model-choices.md §5.4); default 'cell'"
        enum: ["cell", "joint"]
      k1_per_s:
        description: "calcium release rate k1 (model §3.2, set P1) [s-1]; default 9.6"
        type: number
        minimum: 0.0
      k2_per_s:
        description: "calcium re-uptake rate k2 [s-1]; default 5.9"
        type: number
        minimum: 0.0
      k3_per_s:
        description: "calcium binding rate k3 [s-1]; default 65.0"
        type: number
        minimum: 0.0
      k4_per_s:
        description: "calcium unbinding rate k4 [s-1]; default 45.0"
        type: number
        minimum: 0.0
      ca_C:
        description: "total calcium C; default 2.0"
        type: number
        minimum: 0.0
      ca_S:
        description: "SR uptake constant S; default 6.0"
        type: number
        minimum: 0.0
      P0_mN_mm2:
        description: "maximal isometric stress P0 [mN mm-2]; default 60.86"
        type: number
        exclusiveMinimum: 0.0
      Lm0_mm:
        description: "muscle reference length [mm]; default 2.7"
        type: number
        exclusiveMinimum: 0.0
      mu_SE_mN_mm3:
        description: "series-elastic stiffness [mN mm-3]; default 600.0"
        type: number
        exclusiveMinimum: 0.0
      ls0_mm:
        description: "series-elastic rest length [mm]; default 0.234"
        type: number
        minimum: 0.0
      lc0_mm:
        description: "CE optimal length [mm]; default 2.6"
        type: number
        minimum: 0.0
      lambda2_per_mm2:
        description: "force-length curvature lambda_2 [mm-2]; default -2.23"
        type: number
      alpha_p_s_mm:
        description: "eccentric force-velocity slope [s mm-1]; default 1.33"
        type: number
        minimum: 0.0
      alpha_m_s_mm:
        description: "concentric force-velocity slope [s mm-1]; default 0.4"
        type: number
        minimum: 0.0
      alpha_max:
        description: "eccentric force-velocity cap; default 1.8"
        type: number
        minimum: 1.0
      se_smooth_mm:
        description: "C^1 smoothing width of the SE slack (0 = exact max) [mm]; default 0.0"
        type: number
        minimum: 0.0
      fv_smooth_mN_mm2:
        description: "C^1 blending width of the force-velocity slope switch at v_c = 0 (0 = exact) [mN mm-2]; default 0.0"
        type: number
        minimum: 0.0
      B_ce_mN_s_mm3:
        description: "CE regularising damper B (model §3.3) [mN s mm-3]; default 1.0"
        type: number
        exclusiveMinimum: 0.0
      rho_f_kg_m3:
        description: "water density [kg m-3]; default 1000.0"
        type: number
        minimum: 0.0
      mu_f_Pa_s:
        description: "water dynamic viscosity [Pa s]; default 0.001"
        type: number
        minimum: 0.0
      C_D:
        description: "Taylor normal form-drag coefficient (model §2, §7 A22). Physical range 1-2: circular cylinder ~1.0-1.2 (the study's 1), ellipse of the body's section broadside ~1.5-1.6, thin flat plate broadside ~2.0. Calibration round 2 (docs/model-choices.md §5): 2.0; default 2.0"
        type: number
        minimum: 0.0
      C_T:
        description: "Taylor tangential coefficient (model §2, §7 A22). Range 1.35-2.7: 2.7 as printed in the public codes; 1.35 = half of it, for the radius-vs-diameter doubt about Taylor's normalisation (a factor 2, not checked against Taylor 1952). Calibration round 2 (docs/model-choices.md §5): 1.35; default 1.35"
        type: number
        minimum: 0.0
      vn_eps_m_s:
        description: "regularisation |v_n| -> sqrt(v_n^2 + eps^2) (0 = literal) [m s-1]; default 0.0"
        type: number
        minimum: 0.0
      wave_speed_definition:
        description: "which body wave 'V' is in the Lighthill efficiency eta = (1 + U/V)/2 and in wave_speed_BL_per_s (model §4.4, §7 A16): 'displacement' (lateral-displacement wave) or 'curvature' (curvature wave); both speeds are always stored. A metric choice, not dynamics. Calibration round 2 (docs/model-choices.md §5): 'curvature'; default 'curvature'"
        enum: ["displacement", "curvature"]
      solver:
        description: "integrator: 'radau' (eelpipe's ensemble Radau IIA stepper with the structured Jacobian and block-eliminated LUs: the fast path; several cases may share one run without changing each other's numbers) or 'reference' (textbook solve_ivp Radau, dense finite-difference Jacobian, fixed end time, for benchmarks); default 'radau'"
        enum: ["radau", "reference"]
      rtol:
        description: "solver relative tolerance; default 0.001"
        type: number
        exclusiveMinimum: 0.0
      atol_scale:
        description: "multiplier on the component-wise absolute tolerances; default 1.0"
        type: number
        exclusiveMinimum: 0.0
      dt_out_s:
        description: "output interval in the analysis window [s]; default 0.001"
        type: number
        exclusiveMinimum: 0.0
      t_min_s:
        description: "minimum simulated time before steady state may be declared (12 s until MODEL_VERSION 5, when every run relaxed from rest; the speed restart makes the floor unnecessary: docs/model.md §4.3) [s]; default 0.0"
        type: number
        minimum: 0.0
      t_max_s:
        description: "maximum simulated time (60 s = 30 cycles at the lowest swept f = 0.5 Hz) [s]; default 60.0"
        type: number
        exclusiveMinimum: 0.0
      min_cycles:
        description: "minimum number of cycles before steady state (20 until MODEL_VERSION 5; with speed_restarts = 0 use t_min_s = 12 and min_cycles = 20 as then); default 1"
        type: integer
        minimum: 1
      steady_tol:
        description: "steady when the remaining change of the cycle-mean speed, predicted from its last three points steady_span_s apart, is below this (relative; docs/model.md §4.3); default 0.002"
        type: number
        exclusiveMinimum: 0.0
      steady_span_s:
        description: "time span between the points of the steady criterion and of the speed restart: m = ceil(steady_span_s f) cycles (one cycle at f <= 1 Hz, five at 5 Hz) [s]; default 1.0"
        type: number
        exclusiveMinimum: 0.0
      speed_restarts:
        description: "Aitken restarts of the forward speed (docs/model.md §4.3): at a cycle that is not steady, from cycle 3 m on and 2 m + 1 cycles after the last restart, the cycle speeds U(k-2m), U(k-m), U(k) are extrapolated (Aitken delta^2) and the body's velocity is shifted along the swimming direction by the predicted remaining change; 0 = relax from rest as until MODEL_VERSION 5; default 2"
        type: integer
        minimum: 0
      avg_cycles:
        description: "minimum number of whole cycles averaged for the metrics: the analysis window is max(avg_cycles, m) cycles, m = ceil(steady_span_s f), so it spans at least steady_span_s (5 cycles until MODEL_VERSION 6); default 1"
        type: integer
        minimum: 1
      buckling_rule:
        description: "when a run stops as 'buckled': 'fold' = some joint angle |psi_j| exceeds psi_fold_rad (the chain has folded; K_eff <= 0 alone is recorded, not fatal), 'keff' = the first time min K_eff <= 0 (model §1.3 caution, conservative; never fires with moment = continuum, whose K_eff = 2kw^2 > 0); default 'fold'"
        enum: ["fold", "keff"]
      psi_fold_rad:
        description: "joint angle treated as a folded chain (buckling_rule = fold) [rad]; default 1.5707963267948966"
        type: number
        exclusiveMinimum: 0.0
      wall_limit_s:
        description: "give up (status 'timeout') after this wall time [s]; default 600.0"
        type: number
        exclusiveMinimum: 0.0
      # END generated
