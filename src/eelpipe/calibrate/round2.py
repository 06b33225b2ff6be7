"""Calibration round 2 (issue 11): the open choices that move the tail's stability and the thrust.

Round 1 (:mod:`eelpipe.calibrate.round1`) searched geometry x muscle law x duty x sigma_ref x
lambda_act on the baseline only, and its sigma_ref was capped by the buckling bound of Eq. 11's
tension term (docs/model-choices.md §1.6). Round 2 adds the choices the study leaves open that move
that bound and the thrust, and scores every candidate on the baseline **and** on a declared probe
set of sweep cases from the edges of Figs. 10-18: a candidate with any folded, diverged or timed-out
probe is rejected. Nothing is tuned per figure or per case.

The declared search (written before any run; docs/model-choices.md §5 restates it)
-----------------------------------------------------------------------------------
Fixed: ``muscle_model = hill`` (the study's text, round 1 §2.4), ``mu_b_Pa_s`` = 3 kPa s (the
targets' own condition), N = 40, ``buckling_rule = fold``.

* stage **R1 screen** (baseline, Hill, fixed 8 s, Aitken-extrapolated U, metrics over the last 2
  cycles), the full grid:
  ``moment`` in :data:`MOMENTS` x ``geometry`` in :data:`GEOMETRIES` x the baseline's stress
  D sigma_ref / D (:data:`SIGMA_GRID`, per geometry) x ``lambda_act_L`` in :data:`LAMBDA_GRID` x
  ``C_D`` in :data:`C_D_GRID` x ``C_T`` in :data:`C_T_GRID`, duty 0.36. Scored with the round-1
  loss (:func:`eelpipe.calibrate.round1.loss_of`) for both readings of V (displacement, curvature).
* stage **R2 duty**: the :data:`N_DUTY` best distinct R1 settings rerun with ``duty`` in
  :data:`DUTY_GRID` (same protocol).
* stage **R3 probes**: the :data:`N_PROBED` best distinct settings of R1 + R2, each with both
  readings of D's scaling (``force_scaling`` absolute, and relative with
  ``sigma_ref_per_E`` = sigma / E_baseline, so the baseline itself is unchanged), run on every
  case of :data:`PROBES` for :data:`PROBE_T_END_S` s. Any probe that ends ``buckled``,
  ``diverged`` or ``timeout`` rejects the candidate (loss = inf).
* stage **R4 confirm**: the :data:`N_CONFIRM` best distinct probe-surviving settings rerun on the
  baseline with the package's steady-state stop; the chosen candidate is the confirmed one with
  the smallest loss (a tie between the two readings of D, which give the same baseline, goes
  to ``absolute``, the reading of MODEL_VERSION <= 4).

* stage **R5 final** (added after R1-R4, from the N-convergence study, docs/model-choices.md
  §5.4): the chosen candidate with :data:`FINAL_SPAN` (tail tip passive, cell-weighted ends of
  the muscled span), steady at N = 40 and N = 100 and on every probe. These are the package
  defaults.

R1-R4 run on :data:`SEARCH_BASE` (muscles to the tail tip, as in MODEL_VERSION <= 4).

Cost (measured, 2 cores): see docs/model-choices.md §5. Every simulation is cached in
``runs_round2.csv`` (one row per distinct parameter set and protocol), so a rerun only computes
what is missing; ``eelpipe calibrate --round 2``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

from ..model.params import STUDY_MU_B_PA_S, ModelParams
from ..run.status import WITH_METRICS, Status
from .common import (
    BASELINE,
    CONFIRM,
    ERROR,
    SCREEN,
    WAVE_DEFS,
    Protocol,
    StampedRunCache,
    eta_of,
    loss_of,
    simulate_metrics,
)

MOMENTS = ("linear", "continuum")
GEOMETRIES = ("swapped", "literal")
#: the baseline's D*sigma_ref/D (Pa) per geometry: swapped from round 1's buckling-capped 1.15 MPa
#: up to 4 MPa; literal (5-10x weaker lever, round 1) 6-24 MPa
SIGMA_GRID = {"swapped": (1.15e6, 1.5e6, 2.0e6, 3.0e6, 4.0e6),
              "literal": (6.0e6, 12.0e6, 18.0e6, 24.0e6)}
LAMBDA_GRID = (1.0, 1.1, 1.2, 1.3, 1.45)
#: normal form-drag coefficient: circular cylinder ~1.0-1.2 (the study's 1), an ellipse of the
#: body's section aspect ratio (b/a ~ 2) broadside ~1.5-1.6, a thin flat plate broadside ~2.0
C_D_GRID = (1.0, 1.5, 2.0)
#: Taylor's tangential constant: 2.7 as printed, and 1.35 (half) for the radius-vs-diameter
#: doubt of its normalisation (docs/model-choices.md §5.1)
C_T_GRID = (1.35, 2.7)
DUTY_GRID = (0.25, 0.5)
SCALINGS = ("absolute", "relative")
N_DUTY = 4
N_PROBED = 8
N_CONFIRM = 3

#: (E_Pa, D, freq_Hz, figures): edges of Figs. 10-18 that the default config contains
PROBES = (
    (1.0e3, 0.01, 3.0, "14"),
    (2.0e3, 0.03, 0.5, "16-17"), (2.0e3, 0.03, 2.5, "16-17"), (2.0e3, 0.03, 5.0, "16-17"),
    (2.0e3, 0.15, 0.5, "16-17"), (2.0e3, 0.15, 2.5, "16-17"), (2.0e3, 0.15, 5.0, "16-17"),
    (6.0e3, 0.03, 0.5, "10-11, 16-17"), (6.0e3, 0.03, 2.5, "10-11"), (6.0e3, 0.03, 5.0, "10-11"),
    (6.0e3, 0.18, 0.5, "10-11"), (6.0e3, 0.18, 2.5, "10-11"), (6.0e3, 0.18, 5.0, "10-11"),
    (1.0e4, 0.01, 1.0, "18"),
    (2.0e4, 0.01, 0.5, "15"), (2.0e4, 0.01, 5.0, "15"),
    (1.0e6, 0.01, 3.0, "14"),
    (1.0e6, 0.03, 0.5, "10-13, 16-17"), (1.0e6, 0.03, 2.5, "10-11"), (1.0e6, 0.03, 5.0, "10-13"),
    (1.0e6, 0.18, 0.5, "10-11"), (1.0e6, 0.18, 2.5, "10-11"), (1.0e6, 0.18, 5.0, "10-13"),
)
PROBE_T_END_S = 4.0
PROBE = Protocol(PROBE_T_END_S, 1, 300.0)
#: probe statuses that reject a candidate ('error': the simulation raised, see _worker)
FAILED_STATUSES = (Status.BUCKLED.value, Status.DIVERGED.value, Status.TIMEOUT.value, ERROR)

FIXED = {"muscle_model": "hill", "mu_b_Pa_s": STUDY_MU_B_PA_S}
#: the model stages R1-R4 search on: the MODEL_VERSION 4 muscled span (muscles to the tail tip,
#: full muscles at every joint in the span); defaults added later do not change what R1-R4
#: reproduce
SEARCH_BASE = ModelParams(s_active_end_L=1.0, active_edge="joint",
                          # defaults that MODEL_VERSION 8 changed, pinned to round 2's model
                          force_scaling="absolute", cod_frame="com", steady_floor_BL_per_s=0.0,
                          alpha_m_s_mm=0.4, duty_scaling="fraction",
                          # and the run protocol that MODEL_VERSION 9, 11 and 12 changed
                          speed_restart_rule="aitken", speed_restarts=2, analysis_span_s=1.0,
                          calcium_start="rest")
#: stage R5 (docs/model-choices.md §5.4): the chosen candidate with the muscled span that makes
#: the baseline converge in N (found in the B3 study after R1-R4), confirmed on the baseline at
#: N = 40 and N = 100 (steady) and on every probe
FINAL_SPAN = {"s_active_end_L": 0.95, "active_edge": "cell"}
CHOICE_FIELDS = ("moment", "geometry", "force_scaling", "sigma_ref_Pa", "sigma_ref_per_E",
                 "lambda_act_L", "duty", "C_D", "C_T")
METRIC_FIELDS = ("status", "U", "U_extrap", "V_disp", "V_curv", "zeta", "k_eff_min_N_m2",
                 "tail_amp_mm", "t_end_s", "wall_s")
RUN_COLUMNS = ("key", "stage", "protocol", "changes", *METRIC_FIELDS)


def setting(moment: str, geometry: str, sigma_Pa: float, lam: float, C_D: float, C_T: float,
            duty: float = 0.36, scaling: str = "absolute") -> dict[str, Any]:
    """A candidate as ModelParams changes; ``sigma_Pa`` is the baseline's sigma_ref."""
    c = {"moment": moment, "geometry": geometry, "lambda_act_L": lam, "C_D": C_D, "C_T": C_T,
         "duty": duty, "force_scaling": scaling, "sigma_ref_Pa": sigma_Pa,
         "sigma_ref_per_E": sigma_Pa / BASELINE["E_Pa"], **FIXED}
    return c


def _key(changes: dict[str, Any], proto: Protocol) -> str:
    return json.dumps({**changes, "protocol": proto.label}, sort_keys=True)


class Cache(StampedRunCache):
    """``runs_round2.csv``: one row per simulation, appended as soon as it finishes; valid for
    one MODEL_VERSION (its keys hold only the searched choices); wall-time-limited runs
    (``timeout``) are rerun, not reused."""

    def __init__(self, path: Path) -> None:
        from .. import MODEL_VERSION

        super().__init__(path, MODEL_VERSION, RUN_COLUMNS, METRIC_FIELDS[1:])


def _worker(changes: dict[str, Any], proto: Protocol) -> dict[str, Any]:
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        try:
            return simulate_metrics(changes, proto, SEARCH_BASE)
        except Exception as exc:  # noqa: BLE001 - a failed candidate is a data point
            return {"status": ERROR, "U": math.nan, "U_extrap": math.nan,
                    "V_disp": math.nan, "V_curv": math.nan, "zeta": math.nan,
                    "k_eff_min_N_m2": math.nan, "tail_amp_mm": math.nan, "t_end_s": math.nan,
                    "wall_s": math.nan, "message": f"{type(exc).__name__}: {exc}"}


def run_many(cache: Cache, stage: str, jobs: Iterable[tuple[dict[str, Any], Protocol]],
             workers: int, log: Callable[[str], None]) -> list[dict[str, Any]]:
    """Run (changes, protocol) jobs not yet cached on ``workers`` processes; rows in job order."""
    jobs = list(jobs)
    keys = [_key(c, p) for c, p in jobs]
    todo = {k: j for k, j in zip(keys, jobs, strict=True) if k not in cache.rows}
    if todo:
        log(f"[{stage}] {len(todo)} new simulations ({len(jobs) - len(todo)} cached)")
    done = 0
    if workers <= 1:
        results = ((k, _worker(*j)) for k, j in todo.items())
        for k, m in results:
            done += 1
            _store(cache, stage, k, todo[k], m, done, len(todo), log)
    else:
        with ProcessPoolExecutor(max_workers=workers) as ex:
            fut = {ex.submit(_worker, *j): k for k, j in todo.items()}
            for f in as_completed(fut):
                k = fut[f]
                done += 1
                _store(cache, stage, k, todo[k], f.result(), done, len(todo), log)
    return [cache.rows[k] for k in keys]


def _store(cache: Cache, stage: str, key: str, job: tuple[dict[str, Any], Protocol],
           m: dict[str, Any], done: int, total: int, log: Callable[[str], None]) -> None:
    changes, proto = job
    row = {"key": key, "stage": stage, "protocol": proto.label,
           "changes": json.dumps(changes, sort_keys=True), **m}
    cache.add(row)
    log(f"[{stage} {done}/{total}] {_short(changes)}: {m['status']} U={m['U']:.4f} "
        f"(extrap {m['U_extrap']:.4f}) Vd={m['V_disp']:.3f} Vc={m['V_curv']:.3f} "
        f"zeta={m['zeta']:.3f} wall {m['wall_s']:.1f}s")


def _short(c: dict[str, Any]) -> str:
    case = "" if "E_Pa" not in c else f"E={c['E_Pa']:g} D={c['D']:g} f={c['freq_Hz']:g} "
    return (f"{case}{c['moment']}/{c['geometry']}/{c['force_scaling']} "
            f"sigma={c['sigma_ref_Pa']:.3g} lam={c['lambda_act_L']:g} duty={c['duty']:g} "
            f"C_D={c['C_D']:g} C_T={c['C_T']:g}")


def score(row: dict[str, Any], wave_def: str, use_extrap: bool) -> dict[str, Any]:
    """Loss of one baseline run read with one wave definition (round-1 loss)."""
    U = row["U"]
    U_used = row["U_extrap"] if use_extrap and np.isfinite(row["U_extrap"]) else U
    V = row["V_disp"] if wave_def == "disp" else row["V_curv"]
    ok = row["status"] in WITH_METRICS
    ch = json.loads(row["changes"])
    return {**{f: ch.get(f) for f in CHOICE_FIELDS}, "stage": row["stage"],
            "protocol": row["protocol"], "status": row["status"], "wave_def": wave_def,
            "U": U, "U_used": U_used, "V_disp": row["V_disp"], "V_curv": row["V_curv"], "V": V,
            "eta": eta_of(U_used, V), "zeta": row["zeta"],
            "loss": loss_of(U_used, V, row["zeta"]) if ok else math.inf,
            "k_eff_min_N_m2": row["k_eff_min_N_m2"], "wall_s": row["wall_s"]}


def _rank(c: dict[str, Any]) -> tuple[float, bool]:
    """Order of candidates: loss, then the 'absolute' reading of D first (ties)."""
    return (c["loss"], c["force_scaling"] != "absolute")


def _setting_of(c: dict[str, Any]) -> tuple[Any, ...]:
    return tuple(c[f] for f in CHOICE_FIELDS if f not in ("force_scaling", "sigma_ref_per_E"))


def _best_distinct(cands: list[dict[str, Any]], n: int) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    seen: set[tuple[Any, ...]] = set()
    for c in sorted([c for c in cands if np.isfinite(c["loss"])], key=lambda c: c["loss"]):
        k = _setting_of(c)
        if k not in seen:
            seen.add(k)
            out.append(c)
        if len(out) >= n:
            break
    return out


def _changes(c: dict[str, Any], scaling: str | None = None) -> dict[str, Any]:
    return setting(c["moment"], c["geometry"], c["sigma_ref_Pa"], c["lambda_act_L"], c["C_D"],
                   c["C_T"], c["duty"], scaling or c["force_scaling"])


def _probe_jobs(base: dict[str, Any], probes: Iterable[tuple[float, float, float, str]],
                proto: Protocol) -> list[tuple[dict[str, Any], Protocol]]:
    return [({**base, "E_Pa": E, "D": D, "freq_Hz": f}, proto) for E, D, f, _fig in probes]


def _probe_outcome(base: dict[str, Any], probes: tuple[tuple[float, float, float, str], ...],
                   rows: list[dict[str, Any]]) -> tuple[int, str, list[dict[str, Any]]]:
    """Failed-probe count, their description and one output row per probe of ``base``."""
    failed = [(E, D, f, r["status"]) for (E, D, f, _), r in zip(probes, rows, strict=True)
              if r["status"] in FAILED_STATUSES]
    out = [{**base, "E_Pa": E, "D": D, "freq_Hz": f, "figures": fig, "status": r["status"],
            "U": r["U"], "k_eff_min_N_m2": r["k_eff_min_N_m2"], "t_end_s": r["t_end_s"],
            "wall_s": r["wall_s"]} for (E, D, f, fig), r in zip(probes, rows, strict=True)]
    return len(failed), ";".join(f"E{E:g}/D{D:g}/f{f:g}:{s}" for E, D, f, s in failed), out


def screen_grid() -> list[dict[str, Any]]:
    return [setting(m, g, s, lam, cd, ct)
            for m in MOMENTS for g in GEOMETRIES for s in SIGMA_GRID[g] for lam in LAMBDA_GRID
            for cd in C_D_GRID for ct in C_T_GRID]


def search(out_dir: Path, workers: int = 2, log: Callable[[str], None] = print,
           quick: bool = False) -> dict[str, Any]:
    """Stages R1-R5; returns candidates, probe rows, the chosen (R4) and the final (R5) one."""
    cache = Cache(out_dir / "runs_round2.csv")
    if quick:   # tests: two screened settings, two probes, short runs
        screen = Protocol(2.0, 1, 120.0)
        grid = [setting("continuum", "swapped", 2.0e6, 1.0, 2.0, 2.7),
                setting("linear", "swapped", 1.15e6, 1.45, 1.0, 2.7)]
        probes = PROBES[:1] + PROBES[-1:]
        probe_proto = Protocol(0.5, 1, 120.0)
        confirm = Protocol(2.0, 1, 120.0)
        n_duty, n_probed, n_confirm, duties = 0, 2, 1, ()
    else:
        screen, grid, probes, probe_proto, confirm = SCREEN, screen_grid(), PROBES, PROBE, CONFIRM
        n_duty, n_probed, n_confirm, duties = N_DUTY, N_PROBED, N_CONFIRM, DUTY_GRID
    r1 = run_many(cache, "R1-screen", [(c, screen) for c in grid], workers, log)
    cands = [score(r, w, True) for r in r1 for w in WAVE_DEFS]
    # R2: duty for the best distinct settings
    r2_jobs = [({**_changes(c), "duty": d}, screen) for c in _best_distinct(cands, n_duty)
               for d in duties]
    r2 = run_many(cache, "R2-duty", r2_jobs, workers, log)
    cands += [score(r, w, True) for r in r2 for w in WAVE_DEFS]
    # R3: probes for the best distinct settings, both scalings of D
    finalists = _best_distinct(cands, n_probed)
    probed = [(c, sc) for c in finalists for sc in SCALINGS]
    r3 = run_many(cache, "R3-probes", [j for c, sc in probed
                                       for j in _probe_jobs(_changes(c, sc), probes, probe_proto)],
                  workers, log)
    probe_rows = []
    survivors = []
    for i, (c, sc) in enumerate(probed):
        n_failed, failures, rows = _probe_outcome(_changes(c, sc), probes,
                                                  r3[i * len(probes):(i + 1) * len(probes)])
        probe_rows += rows
        cand = {**c, "force_scaling": sc, "n_probe_failed": n_failed, "probe_failures": failures}
        if not n_failed:
            survivors.append(cand)
        cands.append({**cand, "stage": "R3-probes",
                      "loss": cand["loss"] if not n_failed else math.inf})
    # R4: confirm the best survivors with the steady stop
    conf_cands = []       # the best distinct settings (a tie of the two D readings: absolute)
    for c in sorted(survivors, key=_rank):
        if _setting_of(c) not in {_setting_of(x) for x in conf_cands}:
            conf_cands.append(c)
    conf_cands = conf_cands[:n_confirm]
    r4 = run_many(cache, "R4-confirm", [(_changes(c), confirm) for c in conf_cands], workers, log)
    confirmed = []
    for c, r in zip(conf_cands, r4, strict=True):
        s = score(r, c["wave_def"], False)
        s.update(force_scaling=c["force_scaling"], n_probe_failed=0, stage="R4-confirm")
        confirmed.append(s)
    cands += confirmed
    finite = [c for c in confirmed if np.isfinite(c["loss"])]
    # ties (the two readings of D give the same baseline) go to today's reading, 'absolute'
    chosen = min(finite, key=_rank) if finite else None
    # R5: the chosen candidate with the converging muscled span (FINAL_SPAN)
    final: dict[str, Any] | None = None
    if chosen is not None:
        fin = {**_changes(chosen), **FINAL_SPAN}
        r5 = run_many(cache, "R5-final", [(fin, confirm), ({**fin, "n_links": 100}, confirm),
                                          *_probe_jobs(fin, probes, probe_proto)], workers, log)
        final = score(r5[0], chosen["wave_def"], False)
        final.update(force_scaling=chosen["force_scaling"], stage="R5-final", **FINAL_SPAN)
        final["U_N100"] = r5[1]["U"]
        final["n_probe_failed"], final["probe_failures"], rows = _probe_outcome(fin, probes,
                                                                                r5[2:])
        probe_rows += rows
        cands.append(final)
    return {"candidates": cands, "probes": probe_rows, "chosen": chosen, "final": final,
            "survivors": survivors,
            "n_simulations": len(cache.rows),
            "simulation_core_s": float(np.nansum([r["wall_s"] for r in cache.rows.values()]))}


CAND_COLUMNS = ("stage", "protocol", *CHOICE_FIELDS, *FINAL_SPAN, "wave_def", "status", "U",
                "U_used", "V_disp", "V_curv", "V", "eta", "zeta", "loss", "U_N100",
                "n_probe_failed", "probe_failures", "k_eff_min_N_m2", "wall_s")
PROBE_COLUMNS = (*CHOICE_FIELDS, *FINAL_SPAN, "E_Pa", "D", "freq_Hz", "figures", "status", "U",
                 "k_eff_min_N_m2", "t_end_s", "wall_s")

