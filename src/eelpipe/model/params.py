"""The parameter object: every model constant with its unit, default and validation.

`ModelParams` is a frozen dataclass. Each field carries metadata ``unit`` and ``doc`` (and
``choices`` for options), so the netCDF writer, the CLI and the docs can list them. Section numbers
refer to ``docs/model.md`` (our restatement of the model specification).

Construction validates everything: a negative modulus, ``D`` outside [0, 1], fewer than 4 links or an
unknown option raise :class:`ParameterError` naming the offending field.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any


class ParameterError(ValueError):
    """A model parameter has an invalid value; the message names the parameter."""


#: the study's body: its viscosity (Pa s) and number of links, the defaults of ModelParams and of
#: case ids; the one definition (the claims, the figures, the tables, the calibration and the
#: workflow's case list use it). The baseline case of the study is E = 0.1 MPa, D = 0.01, f = 1 Hz
#: on this body in water.
STUDY_MU_B_PA_S = 3.0e3
STUDY_N_LINKS = 40


def _p(default: Any, unit: str, doc: str, *, choices: tuple[str, ...] | None = None,
       minimum: float | None = None, maximum: float | None = None,
       exclusive_min: bool = False) -> Any:
    meta = {"unit": unit, "doc": doc, "choices": choices, "minimum": minimum,
            "maximum": maximum, "exclusive_min": exclusive_min}
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class ModelParams:
    """All parameters of one swimming case (SI units unless the name says otherwise)."""

    # --- the case axes --------------------------------------------------------------------------
    E_Pa: float = _p(1.0e5, "Pa", "Young's modulus of the body (model §1.4)", minimum=0.0,
                     exclusive_min=True)
    D: float = _p(0.01, "1", "muscle actuation amplitude, fraction of sigma_ref (model §3.4)",
                  minimum=0.0, maximum=1.0)
    freq_Hz: float = _p(1.0, "Hz", "activation (= tail-beat) frequency f (model §3.1)",
                        minimum=0.0, exclusive_min=True)
    mu_b_Pa_s: float = _p(STUDY_MU_B_PA_S, "Pa s", "body viscosity (Kelvin-Voigt, model §1.4)",
                          minimum=0.0)

    # --- body -----------------------------------------------------------------------------------
    n_links: int = _p(STUDY_N_LINKS, "1", "number of rigid links N (model §1.1)", minimum=4)
    length_m: float = _p(0.20, "m", "body length L", minimum=0.0, exclusive_min=True)
    rho_body_kg_m3: float = _p(1000.0, "kg m-3", "body density", minimum=0.0, exclusive_min=True)
    geometry: str = _p("swapped", "", "which semi-axis lies in the bending plane (model §7 A1/A2): "
                       "'literal' = b lateral (w = b/2, Taylor radius a), "
                       "'swapped' = a lateral (w = a/2, Taylor radius b)",
                       choices=("literal", "swapped"))
    inertia: str = _p("slice+rod", "", "link rotary inertia J_i: 'slice' = rho*I*h only, "
                      "'slice+rod' = adds m h^2/12 (model §1.1)", choices=("slice", "slice+rod"))

    # --- joints ---------------------------------------------------------------------------------
    moment: str = _p("continuum", "", "joint moment: 'linear' (study Eq. 11), 'exact' "
                     "(G_L L_L - G_R L_R) or 'continuum' (Eq. 11 without its O(h^2) tension "
                     "term -(h^2/4)(f_L+f_R) psi/h, the h -> 0 limit; model §1.3, §7 A21). "
                     "Calibration round 2 (docs/model-choices.md §5): 'continuum'",
                     choices=("linear", "exact", "continuum"))

    # --- muscle ---------------------------------------------------------------------------------
    muscle_model: str = _p("hill", "", "muscle force: 'hill' (CE-SE, chi = P/P0) or 'caf_only' "
                           "(chi = CaF) (model §3.3, §7 A9)", choices=("hill", "caf_only"))
    sigma_ref_Pa: float = _p(2.0e6, "Pa", "stress for D = 1 (model §3.4). Calibration round 2 "
                             "(docs/model-choices.md §5): 2 MPa, option B-like (D in units of "
                             "2 MPa); option A would be P0 = 60.86 kPa",
                             minimum=0.0)
    force_scaling: str = _p("relative", "", "meaning of D (model §3.4, §7 A8): 'absolute' = "
                            "f = D sigma_ref_Pa a b chi (sigma_ref a stress); 'relative' = "
                            "sigma_ref = sigma_ref_per_E * E_Pa (D measured against the body's "
                            "own stiffness). Calibration round 3 (docs/model-choices.md §8): "
                            "'relative' (the study's Fig. 12 trends at 3-5 Hz; 'absolute' "
                            "reverses them)", choices=("absolute", "relative"))
    sigma_ref_per_E: float = _p(20.0, "1", "c in sigma_ref = c E_Pa, used only with "
                                "force_scaling = 'relative' (model §3.4 option C)", minimum=0.0)
    lambda_act_L: float = _p(1.0, "1", "activation wavelength in body lengths (model §3.1). "
                             "Calibration round 2 (docs/model-choices.md §5): 1.0 L, the lower "
                             "end of the searched range", minimum=0.0, exclusive_min=True)
    duty: float = _p(0.3, "1", "stimulus duty cycle delta (model §3.1); with duty_scaling = "
                     "'duration' the duty at duty_ref_freq_Hz. Calibration round 3 "
                     "(docs/model-choices.md §8): 0.3 (the public lamprey codes use 0.36)", minimum=0.0,
                     maximum=1.0, exclusive_min=True)
    duty_scaling: str = _p("fraction", "", "how the stimulus pulse scales with f (model §3.1, "
                           "an open choice): 'fraction' = the pulse is the fraction duty of "
                           "every cycle; 'duration' = the pulse keeps its duration "
                           "duty / duty_ref_freq_Hz, capped at half a cycle (left and right "
                           "never on together): duty(f) = min(duty f / duty_ref_freq_Hz, 0.5)",
                           choices=("fraction", "duration"))
    duty_ref_freq_Hz: float = _p(1.0, "Hz", "frequency at which duty_scaling = 'duration' has "
                                 "the duty cycle duty", minimum=0.0, exclusive_min=True)
    s_active_L: float = _p(0.1, "1", "muscles start here (in body lengths from the head tip); "
                           "the head before it is passive",
                           minimum=0.0, maximum=1.0)
    s_active_end_L: float = _p(0.95, "1", "muscles act up to here (in body lengths); the tail "
                               "tip beyond is "
                               "passive (1 = muscles to the tip). Default 0.95 L, where the "
                               "study's thickness profile turns into the linear tail taper: "
                               "with muscles to the tip the preferred curvature grows like 1/a "
                               "and the model does not converge in N (docs/model-choices.md "
                               "§5.4)", minimum=0.0, maximum=1.0)
    active_edge: str = _p("cell", "", "how the ends of the muscled span [s_active_L, "
                          "s_active_end_L] are discretised: 'cell' = each joint's muscle is "
                          "weighted by the active fraction of its cell [s_j - h/2, s_j + h/2] "
                          "(a joint exactly at an end gets half; the ends sit where they are "
                          "for every N); 'joint' = every joint inside the span carries a full "
                          "muscle (the ends move by h/2 with N, an O(h) error; "
                          "docs/model-choices.md §5.4)", choices=("cell", "joint"))
    k1_per_s: float = _p(9.6, "s-1", "calcium release rate k1 (model §3.2, set P1)", minimum=0.0)
    k2_per_s: float = _p(5.9, "s-1", "calcium re-uptake rate k2", minimum=0.0)
    k3_per_s: float = _p(65.0, "s-1", "calcium binding rate k3", minimum=0.0)
    k4_per_s: float = _p(45.0, "s-1", "calcium unbinding rate k4", minimum=0.0)
    ca_C: float = _p(2.0, "1", "total calcium C", minimum=0.0)
    ca_S: float = _p(6.0, "1", "SR uptake constant S", minimum=0.0)
    calcium_start: str = _p("periodic", "", "the muscles' calcium kinetics at t = 0 "
                            "(docs/model.md §4.3): 'periodic' = every muscle on its periodic "
                            "calcium orbit at its own stimulus phase from the start (the body "
                            "still starts straight and at rest; the periodic state does not "
                            "depend on it, and the run reaches it sooner: "
                            "docs/model-choices.md §17); 'rest' = Ca = CaF = 0, each muscle at "
                            "rest until its first stimulus onset (model §3.3; MODEL_VERSION "
                            "1-11)", choices=("periodic", "rest"))
    P0_mN_mm2: float = _p(60.86, "mN mm-2", "maximal isometric stress P0", minimum=0.0,
                          exclusive_min=True)
    Lm0_mm: float = _p(2.7, "mm", "muscle reference length", minimum=0.0, exclusive_min=True)
    mu_SE_mN_mm3: float = _p(600.0, "mN mm-3", "series-elastic stiffness", minimum=0.0,
                             exclusive_min=True)
    ls0_mm: float = _p(0.234, "mm", "series-elastic rest length", minimum=0.0)
    lc0_mm: float = _p(2.6, "mm", "CE optimal length", minimum=0.0)
    lambda2_per_mm2: float = _p(-2.23, "mm-2", "force-length curvature lambda_2")
    alpha_p_s_mm: float = _p(1.33, "s mm-1", "eccentric force-velocity slope", minimum=0.0)
    alpha_m_s_mm: float = _p(0.3, "s mm-1", "concentric force-velocity slope; 1/alpha_m is "
                             "the top shortening speed (3.3 mm/s = 1.2 Lm0/s). Calibration "
                             "round 3 (docs/model-choices.md §8): 0.3 (the public lamprey codes use "
                             "0.4)", minimum=0.0)
    alpha_max: float = _p(1.8, "1", "eccentric force-velocity cap", minimum=1.0)
    se_smooth_mm: float = _p(0.0, "mm", "C^1 smoothing width of the SE slack (0 = exact max)",
                             minimum=0.0)
    fv_smooth_mN_mm2: float = _p(0.0, "mN mm-2", "C^1 blending width of the force-velocity "
                                 "slope switch at v_c = 0 (0 = exact)", minimum=0.0)
    B_ce_mN_s_mm3: float = _p(1.0, "mN s mm-3", "CE regularising damper B (model §3.3)",
                              minimum=0.0, exclusive_min=True)

    # --- fluid ----------------------------------------------------------------------------------
    fluid: bool = _p(True, "", "Taylor resistive water forces on/off (model §2)")
    rho_f_kg_m3: float = _p(1000.0, "kg m-3", "water density", minimum=0.0)
    mu_f_Pa_s: float = _p(1.0e-3, "Pa s", "water dynamic viscosity", minimum=0.0)
    C_D: float = _p(2.0, "1", "Taylor normal form-drag coefficient (model §2, §7 A22). Physical "
                    "range 1-2: circular cylinder ~1.0-1.2 (the study's 1), ellipse of the "
                    "body's section broadside ~1.5-1.6, thin flat plate broadside ~2.0. "
                    "Calibration round 2 (docs/model-choices.md §5): 2.0", minimum=0.0)
    C_T: float = _p(1.35, "1", "Taylor tangential coefficient (model §2, §7 A22). Range "
                    "1.35-2.7: 2.7 as printed in the public codes; 1.35 = half of it, for the "
                    "radius-vs-diameter doubt about Taylor's normalisation (a factor 2, not "
                    "checked against Taylor 1952). Calibration round 2 "
                    "(docs/model-choices.md §5): 1.35", minimum=0.0)
    vn_eps_m_s: float = _p(0.0, "m s-1", "regularisation |v_n| -> sqrt(v_n^2 + eps^2) (0 = literal)",
                           minimum=0.0)

    # --- metrics --------------------------------------------------------------------------------
    wave_speed_definition: str = _p("curvature", "", "which body wave 'V' is in the Lighthill "
                                    "efficiency eta = (1 + U/V)/2 and in wave_speed_BL_per_s "
                                    "(model §4.4, §7 A16): 'displacement' (lateral-displacement "
                                    "wave) or 'curvature' (curvature wave); both speeds are "
                                    "always stored. A metric choice, not dynamics. Calibration "
                                    "round 2 (docs/model-choices.md §5): 'curvature'",
                                    choices=("displacement", "curvature"))
    cod_frame: str = _p("body_line", "", "frame of the midline that the COD analyses for the "
                        "travelling index (model §5, §7 A23): 'com' = lateral displacement in "
                        "the centre-of-mass frame aligned with the mean heading (rigid yaw and "
                        "heave kept); 'body_line' = each snapshot's least-squares straight "
                        "line removed (rigid yaw and heave excluded). A metric choice, not "
                        "dynamics. Calibration round 3 (docs/model-choices.md §8): "
                        "'body_line'", choices=("com", "body_line"))

    # --- numerics -------------------------------------------------------------------------------
    solver: str = _p("radau", "", "integrator: 'radau' (eelpipe's ensemble Radau IIA stepper "
                     "with the structured Jacobian and block-eliminated LUs: the fast path; "
                     "several cases may share one run without changing each other's numbers) "
                     "or 'reference' (textbook solve_ivp Radau, dense finite-difference "
                     "Jacobian, fixed end time, for benchmarks)",
                     choices=("radau", "reference"))
    rtol: float = _p(1.0e-3, "1", "solver relative tolerance", minimum=0.0, exclusive_min=True)
    atol_scale: float = _p(1.0, "1", "multiplier on the component-wise absolute tolerances",
                           minimum=0.0, exclusive_min=True)
    dt_out_s: float = _p(1.0e-3, "s", "output interval in the analysis window", minimum=0.0,
                         exclusive_min=True)
    t_min_s: float = _p(0.0, "s", "minimum simulated time before steady state may be declared "
                        "(the speed restart makes a floor unnecessary; a run that relaxes from "
                        "rest, speed_restarts = 0, needs about 12 s: docs/model.md §4.3)",
                        minimum=0.0)
    t_max_s: float = _p(60.0, "s", "maximum simulated time (60 s = 30 cycles at the lowest swept "
                        "f = 0.5 Hz)", minimum=0.0, exclusive_min=True)
    min_cycles: int = _p(1, "1", "minimum number of cycles before steady state (with "
                         "speed_restarts = 0 use t_min_s = 12 and min_cycles = 20: "
                         "docs/model.md §4.3)", minimum=1)
    steady_tol: float = _p(2.0e-3, "1", "steady when the remaining change of the cycle-mean "
                           "speed, predicted from its last three points steady_span_s apart, is "
                           "below this (relative; docs/model.md §4.3)", minimum=0.0,
                           exclusive_min=True)
    steady_floor_BL_per_s: float = _p(0.01, "s-1", "absolute floor of the steady test (in body "
                                      "lengths per second): when "
                                      "the three cycle speeds of the steady criterion (from "
                                      "cycle 3 m on) and the final speed they predict are all "
                                      "below it, the run ends "
                                      "with status 'stationary' (the "
                                      "body does not swim: a dry body's integration drift "
                                      "reaches 0.008 BL/s; docs/model.md §4.3); 0 = off",
                                      minimum=0.0)
    steady_span_s: float = _p(1.0, "s", "time span between the points of the steady criterion "
                              "and of the speed restart: m = ceil(steady_span_s f) cycles (one "
                              "cycle at f <= 1 Hz, five at 5 Hz)", minimum=0.0,
                              exclusive_min=True)
    speed_restarts: int = _p(8, "1", "at most this many speed restarts (docs/model.md §4.3, "
                             "rule: speed_restart_rule); 0 = relax from rest. MODEL_VERSION 8 "
                             "= 2 restarts with the rule 'aitken'", minimum=0)
    speed_restart_rule: str = _p("force_balance", "", "how the speed restart sets the forward "
                                 "speed and how the run is judged steady (docs/model.md §4.3): "
                                 "'force_balance' = at the end of every cycle from "
                                 "speed_restart_from_s on, the speed change at which that cycle's "
                                 "motion would not accelerate (its mean water force changed by "
                                 "minus its change of momentum; eelpipe.run.restart) is the "
                                 "predicted remaining change: steady when it is at most steady_tol "
                                 "with speed_settle_cycles and an analysis window since the last "
                                 "restart, a restart when it exceeds speed_restart_tol; 'aitken' = "
                                 "from cycle 3 m on and 2 m + 1 cycles after the last restart, the "
                                 "cycle speeds U(k-2m), U(k-m), U(k) extrapolated (Aitken "
                                 "delta^2; MODEL_VERSION 6-8). Either way the body's velocity is "
                                 "shifted along the swimming direction, the three-point steady "
                                 "criterion applies and the analysis window lies after the last "
                                 "restart",
                                 choices=("force_balance", "aitken"))
    speed_restart_from_s: float = _p(1.0, "s", "speed_restart_rule = force_balance: the first "
                                     "prediction at the end of cycle ceil(speed_restart_from_s "
                                     "f) (at least the first; the undulation builds up in it)",
                                     minimum=0.0)
    speed_restart_tol: float = _p(2.0e-3, "1", "speed_restart_rule = force_balance: a restart "
                                  "only when the predicted change of the speed exceeds this "
                                  "(relative); the run is steady when it is at most steady_tol "
                                  "(docs/model.md §4.3)", minimum=0.0)
    speed_restart_min_tau_T: float = _p(0.25, "1", "speed_restart_rule = force_balance: no "
                                        "restart of a body whose forward speed relaxes faster "
                                        "than this many cycles (tau = M / (-dF/dU) of the "
                                        "cycle's force balance, eelpipe.run.restart."
                                        "force_balance): it gets to its orbit by itself within "
                                        "a cycle, and a restart's own transient would only delay "
                                        "it (docs/model-choices.md §15); 0 = restart every "
                                        "body (MODEL_VERSION 9)", minimum=0.0)
    speed_settle_cycles: int = _p(1, "1", "speed_restart_rule = force_balance: whole cycles "
                                  "between the last restart (or the start from rest) and the "
                                  "analysis window. 0 biases the metrics of the cycle after a "
                                  "large restart by up to 2 % while its force balance looks "
                                  "steady (docs/model-choices.md §15)", minimum=0)
    avg_cycles: int = _p(1, "1", "minimum number of whole cycles averaged for the metrics: the "
                         "analysis window is max(avg_cycles, ceil(analysis_span_s f)) cycles",
                         minimum=1)
    analysis_span_s: float = _p(0.0, "s", "the analysis window spans at least this long: "
                                "max(avg_cycles, ceil(analysis_span_s f)) cycles (one cycle at "
                                "every f by default; on the periodic orbit every cycle is the "
                                "same). 1.0 = MODEL_VERSION 6-10, whose window was at least "
                                "steady_span_s (five cycles at 5 Hz): docs/model-choices.md §16",
                                minimum=0.0)
    buckling_rule: str = _p("fold", "", "when a run stops as 'buckled': 'fold' = some joint angle "
                            "|psi_j| exceeds psi_fold_rad (the chain has folded; K_eff <= 0 alone "
                            "is recorded, not fatal), 'keff' = the first time min K_eff <= 0 "
                            "(model §1.3 caution, conservative; never fires with moment = continuum, whose K_eff "
                            "= 2kw^2 > 0)", choices=("fold", "keff"))
    psi_fold_rad: float = _p(1.5707963267948966, "rad", "joint angle treated as a folded chain "
                             "(buckling_rule = fold)", minimum=0.0, exclusive_min=True)
    wall_limit_s: float = _p(600.0, "s", "give up (status 'timeout') after this wall time",
                             minimum=0.0, exclusive_min=True)

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            meta = f.metadata
            if f.type in ("bool",) or isinstance(f.default, bool):
                if not isinstance(value, bool):
                    raise ParameterError(f"parameter {f.name!r} must be true/false, got {value!r}")
                continue
            if meta.get("choices"):
                if value not in meta["choices"]:
                    raise ParameterError(f"parameter {f.name!r} = {value!r} is not one of "
                                         f"{', '.join(meta['choices'])}")
                continue
            if isinstance(f.default, int):
                if isinstance(value, bool) or not isinstance(value, int | float) \
                        or float(value) != int(value):
                    raise ParameterError(f"parameter {f.name!r} must be an integer, got {value!r}")
                object.__setattr__(self, f.name, int(value))
                value = int(value)
            elif isinstance(f.default, float):
                if isinstance(value, bool) or not isinstance(value, int | float):
                    raise ParameterError(f"parameter {f.name!r} must be a number, got {value!r}")
                object.__setattr__(self, f.name, float(value))
                value = float(value)
                if not math.isfinite(value):
                    raise ParameterError(f"parameter {f.name!r} must be finite, got {value!r}")
            lo, hi = meta.get("minimum"), meta.get("maximum")
            if lo is not None and (value < lo or (meta.get("exclusive_min") and value == lo)):
                rel = ">" if meta.get("exclusive_min") else ">="
                raise ParameterError(f"parameter {f.name!r} = {value!r} must be {rel} {lo}")
            if hi is not None and value > hi:
                raise ParameterError(f"parameter {f.name!r} = {value!r} must be <= {hi}")
        if self.s_active_end_L <= self.s_active_L:
            raise ParameterError(f"parameter 's_active_end_L' = {self.s_active_end_L} must be > "
                                 f"'s_active_L' = {self.s_active_L}")
        if self.t_max_s < self.t_min_s:
            raise ParameterError(f"parameter 't_max_s' = {self.t_max_s} must be >= "
                                 f"'t_min_s' = {self.t_min_s}")

    # ---------------------------------------------------------------------------------------------
    def replace(self, **changes: Any) -> ModelParams:
        """Return a copy with some fields changed (validated again)."""
        unknown = set(changes) - set(field_names())
        if unknown:
            raise ParameterError(f"unknown parameter(s): {', '.join(sorted(unknown))}")
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @property
    def period_s(self) -> float:
        return 1.0 / self.freq_Hz

    @property
    def span_cycles(self) -> int:
        """m = ceil(steady_span_s f): the cycles of the steady criterion's span and of the speed
        restart's sample spacing (docs/model.md §4.3)."""
        return max(1, math.ceil(self.steady_span_s * self.freq_Hz - 1e-9))

    @property
    def analysis_cycles(self) -> int:
        """Whole cycles of the analysis window the metrics average:
        max(avg_cycles, ceil(analysis_span_s f))."""
        return max(self.avg_cycles, math.ceil(self.analysis_span_s * self.freq_Hz - 1e-9))

    @property
    def stimulus_duty(self) -> float:
        """The duty cycle of the stimulus at this f (model §3.1): ``duty``, or with
        ``duty_scaling = 'duration'`` min(duty f / duty_ref_freq_Hz, 0.5)."""
        if self.duty_scaling == "duration":
            return min(self.duty * self.freq_Hz / self.duty_ref_freq_Hz, 0.5)
        return self.duty

    @property
    def sigma_ref_effective_Pa(self) -> float:
        """The stress that D multiplies (Pa): ``sigma_ref_Pa`` or ``sigma_ref_per_E * E_Pa``."""
        if self.force_scaling == "relative":
            return self.sigma_ref_per_E * self.E_Pa
        return self.sigma_ref_Pa


def field_names() -> list[str]:
    return [f.name for f in fields(ModelParams)]


def field_info() -> dict[str, dict[str, Any]]:
    """name -> {unit, doc, choices, default} for every parameter."""
    return {f.name: {**f.metadata, "default": f.default} for f in fields(ModelParams)}


#: parameters that vary from case to case (the case id's axes, :data:`CASE_KEYS`), listed as
#: ``per case`` in :func:`parameter_table` unless a value common to every case is given
PER_CASE = "per case"

#: columns of :func:`parameter_table`
PARAMETER_COLUMNS = ("name", "value", "unit", "source", "description")


def format_value(value: Any) -> str:
    """A parameter value as table text: ``true``/``false``, ints, floats in full (``repr``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def parameter_table(overrides: dict[str, Any] | None = None,
                    common: dict[str, Any] | None = None, *,
                    override_source: str = "override",
                    common_source: str = "common to every case") -> list[dict[str, str]]:
    """Every parameter a simulation uses: one row per :class:`ModelParams` field (its order),
    keys :data:`PARAMETER_COLUMNS`, after two rows with ``MODEL_VERSION`` and the eelpipe
    version.

    ``overrides`` (e.g. the workflow config's ``sim_overrides``) and ``common`` (case axes shared
    by every case, e.g. ``mu_b_Pa_s``, ``n_links``) replace the defaults; their rows name
    ``override_source`` / ``common_source``, the others ``default``, the case axes that are in
    neither ``per case`` (their values are the case ids'). Raises :class:`ParameterError` on an
    unknown name or an invalid value (the values are validated as :class:`ModelParams`)."""
    from .. import MODEL_VERSION, __version__

    overrides, common = dict(overrides or {}), dict(common or {})
    ModelParams().replace(**overrides, **common)  # validates names and values
    rows = [
        {"name": "MODEL_VERSION", "value": str(MODEL_VERSION), "unit": "", "source": "eelpipe",
         "description": "model version (eelpipe.MODEL_VERSION; bumped when a change alters "
                        "simulated numbers)"},
        {"name": "eelpipe_version", "value": str(__version__), "unit": "", "source": "eelpipe",
         "description": "version of the eelpipe package"},
    ]
    for name, info in field_info().items():
        if name in overrides:
            value, source = format_value(overrides[name]), override_source
        elif name in common:
            value, source = format_value(common[name]), common_source
        elif name in CASE_KEYS:
            value, source = PER_CASE, "case id"
        else:
            value, source = format_value(info["default"]), "default"
        doc = info["doc"]
        if info.get("choices"):
            doc += f" [{' | '.join(info['choices'])}]"
        rows.append({"name": name, "value": value, "unit": info["unit"], "source": source,
                     "description": doc})
    return rows


def write_parameter_table(path: Any, rows: list[dict[str, str]]) -> None:
    """Write :func:`parameter_table` rows as CSV (atomically, deterministic)."""
    import csv

    from ..util.files import atomic_output

    with atomic_output(path) as tmp, open(tmp, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=PARAMETER_COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)


def coerce(name: str, text: str) -> Any:
    """Convert a command-line string ``text`` to the type of parameter ``name``."""
    info = field_info()
    if name not in info:
        raise ParameterError(f"unknown parameter {name!r}; known: {', '.join(field_names())}")
    default = info[name]["default"]
    if isinstance(default, bool):
        low = text.strip().lower()
        if low in ("1", "true", "on", "yes"):
            return True
        if low in ("0", "false", "off", "no"):
            return False
        raise ParameterError(f"parameter {name!r} must be true/false, got {text!r}")
    if isinstance(default, int):
        try:
            as_float = float(text)
        except ValueError:
            raise ParameterError(f"parameter {name!r} must be an integer, got {text!r}") from None
        if as_float != int(as_float):
            raise ParameterError(f"parameter {name!r} must be an integer, got {text!r}")
        return int(as_float)
    if isinstance(default, float):
        try:
            return float(text)
        except ValueError:
            raise ParameterError(f"parameter {name!r} must be a number, got {text!r}") from None
    return text


# ---- canonical case identifiers -------------------------------------------------------------------

def fmt_num(x: float) -> str:
    """Canonical short spelling of a number for file names: 100000.0 -> '100000', 1e6 -> '1e+06',
    0.01 -> '0.01'.

    Uses 6 significant digits, so float noise (0.1 + 0.2) disappears.
    """
    s = format(float(x), ".6g")
    return s


CASE_KEYS = ("E_Pa", "D", "freq_Hz", "mu_b_Pa_s", "n_links", "fluid")


def case_id(E_Pa: float, D: float, freq_Hz: float, mu_b_Pa_s: float = STUDY_MU_B_PA_S,
            n_links: int = STUDY_N_LINKS, fluid: bool = True) -> str:
    """Readable canonical id, e.g. ``E100000_D0.01_f1_mu3000_N40_water``."""
    return (f"E{fmt_num(E_Pa)}_D{fmt_num(D)}_f{fmt_num(freq_Hz)}_mu{fmt_num(mu_b_Pa_s)}"
            f"_N{int(n_links)}_{'water' if fluid else 'dry'}")


def parse_case_id(cid: str) -> dict[str, Any]:
    """Inverse of :func:`case_id`; raises ParameterError on a malformed id."""
    parts = cid.split("_")
    try:
        if len(parts) != 6 or not (parts[0][0] == "E" and parts[1][0] == "D" and parts[2][0] == "f"
                                   and parts[3][:2] == "mu" and parts[4][0] == "N"
                                   and parts[5] in ("water", "dry")):
            raise ValueError
        return {"E_Pa": float(parts[0][1:]), "D": float(parts[1][1:]),
                "freq_Hz": float(parts[2][1:]), "mu_b_Pa_s": float(parts[3][2:]),
                "n_links": int(parts[4][1:]), "fluid": parts[5] == "water"}
    except (ValueError, IndexError):
        raise ParameterError(f"malformed case id {cid!r} (expected like "
                             f"'{case_id(1e5, 0.01, 1.0)}')") from None
