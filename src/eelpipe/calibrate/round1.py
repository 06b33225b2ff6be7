"""Calibration of the model's open choices on the study's baseline case only (issue 4).

Everything here runs the *baseline* case (E = 0.1 MPa, D = 0.01, f = 1 Hz, N = 40) and nothing
else; no figure or sweep case is ever used to choose a value. The reasoning behind every choice
is in ``docs/model-choices.md``.

Targets (the study's baseline, B1-B5)
-------------------------------------
* B1  mean asymptotic swimming speed U = 0.60 BL/s
* B3  N = 100 and N = 40 give speeds within 0.1 %
* B4  body-wave speed V = 1.05 BL/s and Lighthill efficiency eta = (1 + U/V)/2 = 78.6 %
* B5  COD travelling index zeta = 0.672
(B2, the qualitative shape of the COM velocity, is not scored.)

The open choices searched
-------------------------
* discrete: ``geometry`` (literal | swapped), ``muscle_model`` (caf_only | hill), the stimulus
  duty cycle ``duty`` (0.25 | 0.36 | 0.50), and which body wave "V" means (displacement |
  curvature; a scoring choice, no extra simulation);
* continuous (2-D grid): ``sigma_ref_Pa`` (per-geometry grid, :data:`SIGMA_GRID`) x
  ``lambda_act_L`` (:data:`LAMBDA_GRID`);
* ``mu_b_Pa_s`` 3 vs 1 kPa s is run as evidence for the best screened candidates (stage 2), but
  the targets are defined at 3 kPa s, so it is not a free knob of the fit (see the doc).

Loss (stated once, used for every candidate)
--------------------------------------------
With V the candidate's wave-speed definition and eta = (1 + U/V)/2 computed with that V::

    loss = ((U/0.60 - 1)/0.05)^2 + ((V/1.05 - 1)/0.05)^2
         + ((eta - 0.786)/0.01)^2 + ((zeta - 0.672)/0.05)^2

i.e. every term is the squared error in units of the issue's tolerance (5 % on U and V, one
percentage point on eta, 0.05 on zeta); a candidate meeting every tolerance has loss <= 4. A
candidate that buckles, diverges or times out has loss = inf.

Protocol (cost control)
-----------------------
* stage 1 "screen": ``caf_only`` (cheap), every (geometry, duty, sigma_ref, lambda_act) of the
  grid, fixed end time :data:`SCREEN_T_END_S` = 8 s, metrics over the last 2 cycles. U is still
  rising at 8 s (time constant ~2.5 s), so the screen also records ``U_extrap``, an Aitken
  extrapolation of the last three cycle speeds, and the screening loss uses it;
* stage 2: mu_b = 1 kPa s at the best screened settings (evidence only);
* stage 3: ``hill`` for the best (duty, lambda_act) pairs of each geometry, over that geometry's
  sigma_ref grid, same fixed-time protocol;
* stage 4 "confirm": the best candidates of stage 1 and 3 rerun with the real steady-state stop
  (package defaults ``t_min_s`` / ``min_cycles`` / ``steady_tol``, metrics over 5 cycles); the
  chosen candidate is the confirmed one with the smallest loss.

Every simulation is cached in ``runs.csv`` (one row per distinct parameter set and protocol), so
a rerun only computes what is missing. Outputs: ``candidates.csv`` (every scored candidate),
``chosen.yaml``, ``sensitivity.csv`` (+-20 % on each chosen continuous value), and
``results/tables/reference_check.csv`` + ``results/figures/reference_check.png``.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from ..model.params import ModelParams
from ..run.status import WITH_METRICS
from ..util.files import atomic_output
from .common import (
    B3_T_END_S,
    BASELINE,
    CONFIRM,
    CONFIRM_WALL_LIMIT_S,
    SCREEN,
    SCREEN_AVG_CYCLES,
    SCREEN_WALL_LIMIT_S,
    TARGET_ETA,
    TARGET_U,
    TARGET_V,
    TARGET_ZETA,
    WAVE_DEFS,
    Protocol,
    append_csv_row,
    baseline_params,
    eta_of,
    fmt_value,
    loss_of,
    simulate_metrics,
)

# ---- targets and loss ----------------------------------------------------------------------------

# ---- the declared search -------------------------------------------------------------------------

GEOMETRIES = ("swapped", "literal")
DUTY_GRID = (0.25, 0.36, 0.50)
LAMBDA_GRID = (1.0, 1.15, 1.3, 1.45)
#: sigma_ref grid per geometry (Pa). Swapped: option A (P0 = 60.86 kPa) up to just below the
#: tail-buckling bound at D = 0.01 (~1.2 MPa). Literal (42x larger stability margin, stiffer
#: section): 1-12 MPa.
SIGMA_GRID = {"swapped": (6.086e4, 2.5e5, 5.0e5, 7.5e5, 1.0e6, 1.15e6),
              "literal": (1.0e6, 2.0e6, 4.0e6, 6.0e6, 8.0e6, 1.2e7)}
MU_B_ALTERNATIVE = 1.0e3
N_HILL_PAIRS_PER_GEOMETRY = 2
N_CONFIRM_PER_MODEL = 2
#: the muscle law is fixed by the study's text, not by the loss (see search())
CHOSEN_MUSCLE_MODEL = "hill"

SENSITIVITY_T_END_S = 12.0
SENS_FIELDS = ("sigma_ref_Pa", "lambda_act_L", "duty", "mu_b_Pa_s")

#: the tiny search of ``--quick`` (tests): 2 screened candidates, 2 s runs
QUICK = {"t_end_s": 2.0, "sigma": {"swapped": (1.0e6,)}, "lambda": (1.0, 1.3), "duty": (0.36,)}

CHOICE_FIELDS = ("geometry", "muscle_model", "duty", "sigma_ref_Pa", "lambda_act_L", "mu_b_Pa_s")
RUN_COLUMNS = ("key", "stage", *CHOICE_FIELDS, "n_links", "protocol", "status", "U", "U_extrap",
               "V_disp", "V_curv", "zeta", "k_eff_min_N_m2", "tail_amp_mm", "t_end_s", "wall_s")


SENS = Protocol(SENSITIVITY_T_END_S, SCREEN_AVG_CYCLES, SCREEN_WALL_LIMIT_S)


# ---- running one candidate (cached) --------------------------------------------------------------

def run_key(changes: dict[str, Any], proto: Protocol) -> str:
    return json.dumps({**{k: changes[k] for k in sorted(changes)}, "protocol": proto.label},
                      sort_keys=True)


class RunCache:
    """``runs.csv``: one row per simulation (appended as soon as it finishes)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.rows: dict[str, dict[str, Any]] = {}
        if path.exists():
            with open(path, newline="") as fh:
                for row in csv.DictReader(fh):
                    self.rows[row["key"]] = _parse_row(row)

    def get(self, key: str) -> dict[str, Any] | None:
        return self.rows.get(key)

    def add(self, row: dict[str, Any]) -> None:
        self.rows[row["key"]] = row
        append_csv_row(self.path, row, RUN_COLUMNS)


def _parse_row(row: dict[str, str]) -> dict[str, Any]:
    out: dict[str, Any] = dict(row)
    for k in ("duty", "sigma_ref_Pa", "lambda_act_L", "mu_b_Pa_s", "U", "U_extrap", "V_disp",
              "V_curv", "zeta", "k_eff_min_N_m2", "tail_amp_mm", "t_end_s", "wall_s"):
        try:
            out[k] = float(row[k])
        except (TypeError, ValueError):
            out[k] = math.nan
    out["n_links"] = int(float(row.get("n_links") or 40))
    return out


#: the model round 1 searched on (the MODEL_VERSION 4 defaults of everything it did not search);
#: later defaults do not change what ``eelpipe calibrate --round 1`` reproduces
ROUND1_BASE = ModelParams(moment="linear", C_D=1.0, C_T=2.7, s_active_end_L=1.0,
                          active_edge="joint", wave_speed_definition="displacement",
                          # defaults that MODEL_VERSION 8 changed, pinned to round 1's model
                          force_scaling="absolute", cod_frame="com",
                          steady_floor_BL_per_s=0.0, alpha_m_s_mm=0.4, duty_scaling="fraction",
                          # and the run protocol that MODEL_VERSION 9, 11 and 12 changed
                          speed_restart_rule="aitken", speed_restarts=2, analysis_span_s=1.0,
                          calcium_start="rest")


class Runner:
    def __init__(self, cache: RunCache, log: Callable[[str], None] = print,
                 base: ModelParams | None = None) -> None:
        self.cache, self.log, self.base = cache, log, base or ROUND1_BASE
        self.n_new = 0

    def __call__(self, stage: str, changes: dict[str, Any], proto: Protocol) -> dict[str, Any]:
        full = {f: getattr(baseline_params(changes, proto, self.base), f) for f in CHOICE_FIELDS}
        full["n_links"] = int(changes.get("n_links", BASELINE["n_links"]))
        key = run_key(full, proto)
        hit = self.cache.get(key)
        if hit is not None:
            return hit
        m = simulate_metrics(changes, proto, self.base)
        row = {"key": key, "stage": stage, **full, "protocol": proto.label, **m}
        self.cache.add(row)
        self.n_new += 1
        self.log(f"[{stage}] {_fmt_choice(full)} {proto.label}: {m['status']} U={m['U']:.4f} "
                 f"(extrap {m['U_extrap']:.4f}) Vd={m['V_disp']:.3f} Vc={m['V_curv']:.3f} "
                 f"zeta={m['zeta']:.3f} wall {m['wall_s']:.1f}s")
        return row


def _fmt_choice(c: dict[str, Any]) -> str:
    return (f"{c['geometry']}/{c['muscle_model']} duty={c['duty']:g} "
            f"sigma={c['sigma_ref_Pa']:.4g} lam={c['lambda_act_L']:g} mu={c['mu_b_Pa_s']:g}")


# ---- scoring -------------------------------------------------------------------------------------

CAND_COLUMNS = ("stage", "protocol", *CHOICE_FIELDS, "wave_def", "status", "U", "U_used",
                "V_disp", "V_curv", "V", "eta", "zeta", "loss", "k_eff_min_N_m2", "tail_amp_mm",
                "wall_s")


def score(row: dict[str, Any], wave_def: str, use_extrap: bool) -> dict[str, Any]:
    U = row["U"]
    extrap_ok = use_extrap and np.isfinite(row.get("U_extrap", math.nan))
    U_used = row["U_extrap"] if extrap_ok else U
    V = row["V_disp"] if wave_def == "disp" else row["V_curv"]
    ok = row["status"] in WITH_METRICS
    out = {k: row.get(k) for k in ("stage", "protocol", *CHOICE_FIELDS, "status", "U", "V_disp",
                                   "V_curv", "zeta", "k_eff_min_N_m2", "tail_amp_mm", "wall_s")}
    out.update(wave_def=wave_def, U_used=U_used, V=V, eta=eta_of(U_used, V),
               loss=loss_of(U_used, V, row["zeta"]) if ok else math.inf)
    return out


def scored(rows: Iterable[dict[str, Any]], use_extrap: bool) -> list[dict[str, Any]]:
    return [score(r, w, use_extrap) for r in rows for w in WAVE_DEFS]


def _best(cands: list[dict[str, Any]]) -> dict[str, Any] | None:
    finite = [c for c in cands if np.isfinite(c["loss"])]
    return min(finite, key=lambda c: c["loss"]) if finite else None


# ---- the search ----------------------------------------------------------------------------------

def search(out_dir: Path, quick: bool = False, log: Callable[[str], None] = print
           ) -> dict[str, Any]:
    """Run stages 1-4; return {'candidates': [...], 'chosen': {...}, 'runner': Runner}."""
    cache = RunCache(out_dir / "runs.csv")
    run = Runner(cache, log)
    if quick:
        screen = Protocol(QUICK["t_end_s"], 1, SCREEN_WALL_LIMIT_S)
        sig, lams, duties = QUICK["sigma"], QUICK["lambda"], QUICK["duty"]
    else:
        screen, sig, lams, duties = SCREEN, SIGMA_GRID, LAMBDA_GRID, DUTY_GRID
    cands: list[dict[str, Any]] = []
    # stage 1: caf_only screen over the full grid
    s1 = []
    for geo in sig:
        for duty in duties:
            for lam in lams:
                for sg in sig[geo]:
                    s1.append(run("screen", {"geometry": geo, "muscle_model": "caf_only",
                                             "duty": duty, "lambda_act_L": lam,
                                             "sigma_ref_Pa": sg}, screen))
    c1 = scored(s1, use_extrap=True)
    cands += c1
    if quick:
        chosen = _best(c1) or c1[0]
        return {"candidates": cands, "chosen": chosen, "runner": run}
    # stage 2: mu_b = 1 kPa s at the two best screened settings (evidence only)
    for c in sorted([c for c in c1 if np.isfinite(c["loss"])], key=lambda c: c["loss"])[:2]:
        r = run("mu_b", {**{f: c[f] for f in CHOICE_FIELDS}, "mu_b_Pa_s": MU_B_ALTERNATIVE},
                screen)
        cands += [score(r, c["wave_def"], True)]
    # stage 3: hill over the sigma grid for the best (duty, lambda) pairs of each geometry
    s3 = []
    for geo in sig:
        pairs: list[tuple[float, float]] = []
        for c in sorted([c for c in c1 if c["geometry"] == geo and np.isfinite(c["loss"])],
                        key=lambda c: c["loss"]):
            pr = (c["duty"], c["lambda_act_L"])
            if pr not in pairs:
                pairs.append(pr)
            if len(pairs) >= N_HILL_PAIRS_PER_GEOMETRY:
                break
        for duty, lam in pairs:
            for sg in sig[geo]:
                s3.append(run("hill", {"geometry": geo, "muscle_model": "hill", "duty": duty,
                                       "lambda_act_L": lam, "sigma_ref_Pa": sg}, screen))
    c3 = scored(s3, use_extrap=True)
    cands += c3
    # stage 4: confirm the best of each muscle model with the steady-state stop
    conf = []
    for group in (c1, c3):
        picked: list[tuple[Any, ...]] = []
        for c in sorted([c for c in group if np.isfinite(c["loss"])], key=lambda c: c["loss"]):
            k = tuple(c[f] for f in CHOICE_FIELDS)
            if k not in picked:
                picked.append(k)
                conf.append(run("confirm", {f: c[f] for f in CHOICE_FIELDS}, CONFIRM))
            if len(picked) >= N_CONFIRM_PER_MODEL:
                break
    c4 = scored(conf, use_extrap=False)
    cands += c4
    loss_min = _best(c4) or _best(cands)
    # decision rule for the muscle law (docs/model-choices.md): the baseline cannot tell the two
    # laws apart (both miss B1 by ~half); caf_only wins only because, at the buckling-limited
    # sigma_ref, it delivers more force. The study text (force depends on muscle length and
    # shortening velocity) decides: the chosen candidate is the best confirmed Hill candidate.
    chosen = _best([c for c in c4 if c["muscle_model"] == CHOSEN_MUSCLE_MODEL]) or loss_min
    return {"candidates": cands, "chosen": chosen, "loss_minimiser": loss_min, "runner": run}


# ---- outputs -------------------------------------------------------------------------------------

def write_candidates(cands: list[dict[str, Any]], path: Path) -> None:
    order = sorted(cands, key=lambda c: (c["loss"] if np.isfinite(c["loss"]) else 1e300))
    with atomic_output(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=CAND_COLUMNS)
        w.writeheader()
        for c in order:
            w.writerow({k: fmt_value(c.get(k)) for k in CAND_COLUMNS})


def write_chosen(chosen: dict[str, Any], path: Path, extra: dict[str, Any]) -> None:
    import yaml

    doc = {
        "chosen": {f: (float(chosen[f]) if isinstance(chosen[f], float) else chosen[f])
                   for f in CHOICE_FIELDS},
        "wave_definition": "displacement" if chosen["wave_def"] == "disp" else "curvature",
        "protocol": chosen["protocol"],
        "metrics": {"U_BL_per_s": float(chosen["U_used"]), "V_disp_BL_per_s":
                    float(chosen["V_disp"]), "V_curv_BL_per_s": float(chosen["V_curv"]),
                    "eta": float(chosen["eta"]), "zeta": float(chosen["zeta"]),
                    "loss": float(chosen["loss"])},
        "targets": {"U_BL_per_s": TARGET_U, "V_BL_per_s": TARGET_V, "eta": TARGET_ETA,
                    "zeta": TARGET_ZETA},
        "loss": "((U/0.60-1)/0.05)^2 + ((V/1.05-1)/0.05)^2 + ((eta-0.786)/0.01)^2 "
                "+ ((zeta-0.672)/0.05)^2",
        **extra,
    }
    with atomic_output(path) as tmp, open(tmp, "w") as fh:
        fh.write("# eelpipe calibration result (eelpipe calibrate); see docs/model-choices.md\n")
        yaml.safe_dump(doc, fh, sort_keys=False)


def sensitivity(run: Runner, chosen: dict[str, Any], proto: Protocol = SENS
                ) -> list[dict[str, Any]]:
    """U, eta, zeta at the chosen values and with each continuous choice moved by +-20 %."""
    base = {f: chosen[f] for f in CHOICE_FIELDS}
    wave = chosen["wave_def"]
    rows = []
    r0 = run("sens", base, proto)
    s0 = score(r0, wave, False)
    rows.append({"parameter": "(chosen)", "factor": 1.0, "value": "", **_sens_vals(s0, s0)})
    for f in SENS_FIELDS:
        for fac in (0.8, 1.2):
            val = base[f] * fac
            if f == "duty" and val > 1:
                continue
            r = run("sens", {**base, f: val}, proto)
            s = score(r, wave, False)
            rows.append({"parameter": f, "factor": fac, "value": val, **_sens_vals(s, s0)})
    return rows


def _sens_vals(s: dict[str, Any], s0: dict[str, Any]) -> dict[str, Any]:
    U, eta, zeta = s["U"], s["eta"], s["zeta"]
    return {"status": s["status"], "protocol": s["protocol"], "U": U, "eta": eta, "zeta": zeta,
            "V_disp": s["V_disp"], "V_curv": s["V_curv"],
            "dU_rel": U / s0["U"] - 1 if np.isfinite(U) else math.nan,
            "deta_abs": eta - s0["eta"], "dzeta_abs": zeta - s0["zeta"]}


SENS_COLUMNS = ("parameter", "factor", "value", "status", "protocol", "U", "dU_rel", "eta",
                "deta_abs", "zeta", "dzeta_abs", "V_disp", "V_curv")


def b3_pair(run: Runner, choice: dict[str, Any], t_end_s: float = B3_T_END_S
            ) -> tuple[float, float]:
    proto = Protocol(t_end_s, SCREEN_AVG_CYCLES, CONFIRM_WALL_LIMIT_S)
    r40 = run("b3", {**choice, "n_links": 40}, proto)
    r100 = run("b3", {**choice, "n_links": 100}, proto)
    return r40["U"], r100["U"]


# ---- buckling corners of the sweeps with the chosen values ---------------------------------------

#: (E_Pa, D, freq_Hz) corners of the study's sweeps (config/config.yaml grids), spot-checked
BUCKLING_CORNERS = ((2.0e3, 0.18, 1.0), (2.0e3, 0.03, 1.0), (2.0e3, 0.18, 5.0), (1.0e3, 0.01, 3.0),
                    (2.0e4, 0.01, 1.0), (6.0e4, 0.03, 1.0), (1.0e5, 0.18, 3.0), (1.0e6, 0.18, 5.0),
                    (1.0e6, 0.18, 1.0))
BUCKLING_T_END_S = 1.5


def buckling_rows(choice: dict[str, Any], corners: Iterable[tuple[float, float, float]] =
                  BUCKLING_CORNERS, t_end_s: float = BUCKLING_T_END_S,
                  log: Callable[[str], None] = print) -> list[dict[str, Any]]:
    """Short spot runs (t_end_s) of sweep corners with the chosen values: buckled or not."""
    from ..run.integrate import simulate_case

    rows = []
    base = ROUND1_BASE.replace(**{f: choice[f] for f in CHOICE_FIELDS})
    for E, D, f in corners:
        p = base.replace(E_Pa=E, D=D, freq_Hz=f, wall_limit_s=120.0)
        t0 = time.perf_counter()
        res = simulate_case(p, t_end_s=t_end_s)
        ch = res.chain
        # the static bound D sigma_ref (chi_L + chi_R)/E < 4 pi w^2/h^2, at chi_L + chi_R = 1
        w = ch.w[ch.active]
        margin = float(np.min(4 * np.pi * w**2 / ch.link_m**2))
        rows.append({"E_Pa": E, "D": D, "freq_Hz": f, "status": res.status,
                     "D_sigma_over_E": D * p.sigma_ref_effective_Pa / E, "bound_4pi_w2_h2_min": margin,
                     "t_reached_s": float(res.t[-1]) if res.t.size else 0.0,
                     "wall_s": time.perf_counter() - t0, "message": res.message})
        log(f"[buckling] E={E:g} D={D:g} f={f:g}: {res.status} (D sigma/E = "
            f"{D * p.sigma_ref_effective_Pa / E:.3g}, bound {margin:.3g})")
    return rows


BUCKLING_COLUMNS = ("E_Pa", "D", "freq_Hz", "status", "D_sigma_over_E", "bound_4pi_w2_h2_min",
                    "t_reached_s", "wall_s", "message")

