"""Calibration round 3 (issue 18): the study's central result, speed against stiffness (Fig. 12).

Rounds 1-2 (:mod:`eelpipe.calibrate.round1`, :mod:`eelpipe.calibrate.round2`) scored candidates on
the baseline and rejected those whose sweep corners folded. Round 3 scores every candidate on the
study's own statements about Fig. 12 (the claims S1-S4 of :mod:`eelpipe.results.claims`,
docs/claims.md) **and** on the baseline targets B1, B4, B5, with steady runs of a declared subset of
the Fig. 12 grid. One set of defaults for every figure; nothing is tuned per figure or per case.

The declared search (written before any run; docs/model-choices.md §8 restates it)
---------------------------------------------------------------------------------
Cases (:data:`SUBSET`): E in {10, 31.6, 100, 316, 1000} kPa x D in {0.03, 0.07, 0.15} x
f in {1, 2, 3, 4, 5} Hz (75 cases, every other point of Fig. 12's 9-point E axis and half of its
D lines), plus the baseline (E = 0.1 MPa, D = 0.01, f = 1 Hz). mu_b = 3 kPa s, N = 40, water,
the package's steady stop (MODEL_VERSION 7 run protocol).

Candidates are changes to the MODEL_VERSION 7 defaults (:data:`BASE`):

* stage **Q1 one at a time** (:data:`Q1`): the reading of D (``force_scaling`` absolute with
  sigma_ref = 2 MPa as today, relative with c = 20 and 30, i.e. the baseline's 2 and 3 MPa) and,
  under the relative reading, each open choice of how the muscle follows a fast stimulus, one at
  a time: the Hill force-velocity limit (``alpha_m_s_mm`` 0.4 -> 0.2, 0.1 s/mm: top shortening
  speed 2.5 -> 5, 10 mm/s, i.e. 0.9 -> 1.9, 3.7 L_m0/s), the series-elastic stiffness
  (``mu_SE_mN_mm3`` 300, 1200), how the stimulus duty scales with f (``duty_scaling``
  duration: a pulse of fixed 0.36 s, capped at half a cycle), ``duty`` 0.25 / 0.5, the activation
  wavelength (``lambda_act_L`` 1.2) and Taylor's tangential constant (``C_T`` 2.7, as printed).
* stage **Q2 combinations** (:func:`q2_candidates`): the changes of the :data:`N_COMBINE` best
  Q1 candidates other than the reading of D, combined pairwise under the best reading.
* stage **Q3 refinement** (:data:`Q3`, declared after Q1's results and before Q2's): half
  steps of Q1's two best changes, alone and together.
* The frame of the COD midline (MODEL §7 A23) is a metric choice: every run records the
  travelling index in both frames (``zeta_com``, ``zeta_line``), and B5 is scored with each.
* Not searched: the calcium table's interpolation. It is not a modelling choice: the table is
  an exact integration on 2000 points per cycle with a C1 cubic-Hermite interpolant (docs/model.md
  §3.2), whose error (~1e-8 in CaF) is far below anything a figure shows. The study's calcium
  rates k1-k4 stay.

Score (:func:`score`): the claims of :mod:`eelpipe.results.claims` evaluated on the candidate's
table; the loss counts the scored claims that do not hold (S1a .. S4, B1, B4, B5: one each; S2c is
``no data`` on the subset for every candidate, its D lines above 0.03 having two points) and adds the squared misses of the
quantitative ones in units of their tolerance (S4's three speeds against 15 %, B1 against 5 %, the
B4 wave speed against 5 % and efficiency against 1 point), so among candidates failing the same
claims the closer one wins. Ties go to the earlier candidate of the declared list.

Every run is cached in ``runs_round3.csv`` (one row per case and candidate); a rerun computes
only what is missing. ``eelpipe calibrate --round 3``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from ..model.params import STUDY_MU_B_PA_S, STUDY_N_LINKS, ModelParams
from ..run.status import WITH_METRICS, Status
from .common import ERROR, StampedRunCache

#: the declared Fig. 12 subset: (E_Pa, D, freq_Hz)
E_SUBSET_PA = (1.0e4, 3.16228e4, 1.0e5, 3.16228e5, 1.0e6)
D_SUBSET = (0.03, 0.07, 0.15)
F_SUBSET_HZ = (1.0, 2.0, 3.0, 4.0, 5.0)
BASELINE_CASE = (1.0e5, 0.01, 1.0)
SUBSET = (BASELINE_CASE, *((E, D, f) for f in F_SUBSET_HZ for D in D_SUBSET
                           for E in E_SUBSET_PA))

#: what every candidate is a change of: the MODEL_VERSION 7 defaults, with the run protocol
#: pinned (these enter the cache keys)
BASE = {"mu_b_Pa_s": STUDY_MU_B_PA_S, "n_links": STUDY_N_LINKS, "fluid": True, "t_min_s": 0.0,
        "t_max_s": 60.0,
        "min_cycles": 1, "steady_tol": 2.0e-3, "steady_span_s": 1.0, "avg_cycles": 1,
        "speed_restarts": 2, "speed_restart_rule": "aitken", "atol_scale": 1.0, "rtol": 1.0e-3,
        "analysis_span_s": 1.0, "calcium_start": "rest"}
#: the MODEL_VERSION 7 values of the defaults that MODEL_VERSION 8 changed (from this round),
#: applied under every candidate so that the round reproduces with any later package defaults
PINNED = {"force_scaling": "absolute", "sigma_ref_Pa": 2.0e6, "sigma_ref_per_E": 20.0,
          "alpha_m_s_mm": 0.4, "duty": 0.36, "duty_scaling": "fraction",
          "cod_frame": "com", "steady_floor_BL_per_s": 0.0}
#: the model the round searches (its cache stamp): MODEL_VERSION 7 with PINNED
SEARCHED_MODEL = "7"

ABSOLUTE = {"force_scaling": "absolute", "sigma_ref_Pa": 2.0e6}
RELATIVE = {"force_scaling": "relative", "sigma_ref_per_E": 20.0}

#: stage Q1: (name, changes), declared before any run
Q1: tuple[tuple[str, dict[str, Any]], ...] = (
    ("absolute", ABSOLUTE),
    ("relative", RELATIVE),
    ("relative_c30", {**RELATIVE, "sigma_ref_per_E": 30.0}),
    ("relative_alpha_m0.2", {**RELATIVE, "alpha_m_s_mm": 0.2}),
    ("relative_alpha_m0.1", {**RELATIVE, "alpha_m_s_mm": 0.1}),
    ("relative_mu_SE300", {**RELATIVE, "mu_SE_mN_mm3": 300.0}),
    ("relative_mu_SE1200", {**RELATIVE, "mu_SE_mN_mm3": 1200.0}),
    ("relative_duty_duration", {**RELATIVE, "duty_scaling": "duration"}),
    ("relative_duty0.25", {**RELATIVE, "duty": 0.25}),
    ("relative_duty0.5", {**RELATIVE, "duty": 0.5}),
    ("relative_lambda1.2", {**RELATIVE, "lambda_act_L": 1.2}),
    ("relative_C_T2.7", {**RELATIVE, "C_T": 2.7}),
)
#: stage Q3 (declared after Q1's results, before Q2's): Q1's two best changes, the shorter
#: pulse (duty 0.25) and the faster muscle (alpha_m 0.2), both overshoot S4 at 3-4 Hz while
#: approaching it at 5 Hz; Q3 halves each step from today's value (duty 0.36 -> 0.3,
#: alpha_m 0.4 -> 0.3) alone and together
Q3: tuple[tuple[str, dict[str, Any]], ...] = (
    ("relative_alpha_m0.3", {**RELATIVE, "alpha_m_s_mm": 0.3}),
    ("relative_duty0.3", {**RELATIVE, "duty": 0.3}),
    ("relative_alpha_m0.3+duty0.3", {**RELATIVE, "alpha_m_s_mm": 0.3, "duty": 0.3}),
)
#: how many of the best Q1 candidates' changes Q2 combines pairwise
N_COMBINE = 3
READING_FIELDS = ("force_scaling", "sigma_ref_Pa", "sigma_ref_per_E")

METRICS = ("speed_BL_per_s", "wave_speed_BL_per_s", "wave_speed_disp_BL_per_s",
           "wave_speed_curv_BL_per_s", "efficiency", "traveling_index", "zeta_line",
           "t_end_s", "wall_s")
RUN_COLUMNS = ("key", "candidate", "changes", "E_Pa", "D", "freq_Hz", "status", *METRICS)
#: cases per ensemble job (one job per worker process at a time)
CHUNK = 19


def case_changes(changes: dict[str, Any], case: tuple[float, float, float]) -> dict[str, Any]:
    E, D, f = case
    return {**BASE, **changes, "E_Pa": E, "D": D, "freq_Hz": f}


def run_key(changes: dict[str, Any], case: tuple[float, float, float]) -> str:
    return json.dumps(case_changes(changes, case), sort_keys=True)


class Cache(StampedRunCache):
    """``runs_round3.csv``: one row per simulated case, appended as soon as its job finishes
    (floats as %.10g); valid for one searched model (:data:`SEARCHED_MODEL`); ``timeout`` and
    ``error`` rows are rerun, not reused."""

    def __init__(self, path: Path) -> None:
        super().__init__(path, SEARCHED_MODEL, RUN_COLUMNS, ("E_Pa", "D", "freq_Hz", *METRICS),
                         rerun_statuses=(Status.TIMEOUT.value, ERROR), float_spec=".10g")


def simulate_chunk(jobs: Sequence[tuple[str, dict[str, Any], tuple[float, float, float]]],
                   ) -> list[dict[str, Any]]:
    """Simulate (candidate, changes, case) jobs as one ensemble run (single-threaded BLAS);
    one row of :data:`RUN_COLUMNS` per job."""
    import time

    from threadpoolctl import threadpool_limits

    from ..results.casedata import build_case
    from ..results.metrics import case_metrics
    from ..run.integrate import simulate_cases

    params = [ModelParams().replace(**{**PINNED, **case_changes(ch, case)})
              for _n, ch, case in jobs]
    t0 = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"):
        try:
            results = simulate_cases(params)
        except Exception as exc:  # noqa: BLE001 - a failed job is a data point
            return [{"key": run_key(ch, case), "candidate": n, "changes": json.dumps(ch),
                     "E_Pa": case[0], "D": case[1], "freq_Hz": case[2],
                     "status": ERROR, **dict.fromkeys(METRICS, math.nan),
                     "message": f"{type(exc).__name__}: {exc}"} for n, ch, case in jobs]
    share = (time.perf_counter() - t0) / max(len(jobs), 1)
    rows = []
    for (name, ch, case), res in zip(jobs, results, strict=True):
        cd = build_case(res)
        m = {k: float(cd[k].values) if k in cd else math.nan for k in METRICS[:6]}
        m["zeta_line"] = math.nan
        if res.status in WITH_METRICS and "body_x" in cd:
            cd.attrs["param_cod_frame"] = "body_line"
            m["zeta_line"] = case_metrics(cd)["traveling_index"]
        rows.append({"key": run_key(ch, case), "candidate": name, "changes": json.dumps(ch),
                     "E_Pa": case[0], "D": case[1], "freq_Hz": case[2], "status": res.status,
                     **m, "t_end_s": float(res.stats.get("t_end_s", math.nan)),
                     "wall_s": share})
    return rows


def run_candidates(cache: Cache, candidates: Sequence[tuple[str, dict[str, Any]]],
                   cases: Sequence[tuple[float, float, float]], workers: int,
                   log: Callable[[str], None]) -> dict[str, list[dict[str, Any]]]:
    """Every (candidate, case) not in the cache, in ensemble chunks on ``workers`` processes;
    returns candidate name -> its rows in case order."""
    todo = [(n, ch, c) for n, ch in candidates for c in cases
            if run_key(ch, c) not in cache.rows]
    if todo:
        log(f"[round 3] {len(todo)} simulations to run "
            f"({len(candidates) * len(cases) - len(todo)} cached)")
    chunks = [todo[i:i + CHUNK] for i in range(0, len(todo), CHUNK)]
    done = 0
    if chunks:
        with ProcessPoolExecutor(max_workers=max(1, workers)) as ex:
            futs = [ex.submit(simulate_chunk, ch) for ch in chunks]
            for fut in as_completed(futs):
                rows = fut.result()
                cache.add_rows(rows)
                done += len(rows)
                names = sorted({r["candidate"] for r in rows})
                log(f"[round 3 {done}/{len(todo)}] {', '.join(names)}: "
                    f"{sum(r['status'] == Status.OK for r in rows)}/{len(rows)} ok")
    return {n: [cache.rows[run_key(ch, c)] for c in cases] for n, ch in candidates}


def table_of(rows: Sequence[dict[str, Any]], zeta: str = "traveling_index"):
    """A candidate's runs as a cases.csv-like table (the columns :mod:`eelpipe.results.claims`
    reads); ``zeta`` picks the travelling index's frame (``traveling_index`` = COM,
    ``zeta_line``)."""
    import pandas as pd

    recs = []
    for r in rows:
        recs.append({"E_Pa": r["E_Pa"], "D": r["D"], "freq_Hz": r["freq_Hz"],
                     "mu_Pa_s": BASE["mu_b_Pa_s"], "n_links": BASE["n_links"], "fluid": True,
                     "status": r["status"], "speed_BL_per_s": r["speed_BL_per_s"],
                     "wave_speed_BL_per_s": r["wave_speed_BL_per_s"],
                     "efficiency": r["efficiency"], "traveling_index": r[zeta]})
    return pd.DataFrame.from_records(recs)


#: quantitative misses added to the loss: (label, E_Pa, D, freq_Hz, metric, target, tolerance,
#: relative?) -- S4's three speeds (15 %), B1 (5 %), B4's wave speed (5 %) and efficiency (1 pt)
MISSES = (
    ("S4 3 Hz", 1.0e6, 0.15, 3.0, "speed_BL_per_s", 1.5, 0.15, True),
    ("S4 4 Hz", 1.0e6, 0.15, 4.0, "speed_BL_per_s", 1.3, 0.15, True),
    ("S4 5 Hz", 1.0e6, 0.15, 5.0, "speed_BL_per_s", 0.8, 0.15, True),
    ("B1 U", *BASELINE_CASE, "speed_BL_per_s", 0.60, 0.05, True),
    ("B4 V", *BASELINE_CASE, "wave_speed_BL_per_s", 1.05, 0.05, True),
    ("B4 eta", *BASELINE_CASE, "efficiency", 0.786, 0.01, False),
)
#: the claims that enter the loss (one point each when they do not hold)
SCORED_CLAIMS = ("B1", "B4-V", "B4-eta", "B5", "S1a", "S1b", "S2a", "S2b", "S2c", "S3a", "S3b",
                 "S3c", "S4")


def _value(rows: Sequence[dict[str, Any]], E: float, D: float, f: float, metric: str) -> float:
    for r in rows:
        if (math.isclose(r["E_Pa"], E, rel_tol=1e-6) and math.isclose(r["D"], D, rel_tol=1e-9)
                and math.isclose(r["freq_Hz"], f, rel_tol=1e-9)):
            return float(r[metric]) if r["status"] in WITH_METRICS else math.nan
    return math.nan


def score(name: str, changes: dict[str, Any], rows: Sequence[dict[str, Any]],
          zeta: str = "traveling_index") -> dict[str, Any]:
    """One candidate's verdicts (claim id -> holds / fails / no data), measured values and
    loss = failed scored claims + sum of squared misses in units of their tolerance."""
    from ..results.claims import evaluate

    results = {c.id: c for c in evaluate(table_of(rows, zeta))}
    out: dict[str, Any] = {"candidate": name, "cod_frame": "com" if zeta == "traveling_index"
                           else "body_line", "changes": json.dumps(changes, sort_keys=True)}
    n_fail = 0
    for cid in SCORED_CLAIMS:
        r = results.get(cid)
        verdict = r.verdict if r is not None else "no data"
        out[cid] = verdict
        out[f"{cid}_measured"] = r.measured if r is not None else ""
        n_fail += verdict != "holds"
    miss2 = 0.0
    for label, E, D, f, metric, target, tol, rel in MISSES:
        v = _value(rows, E, D, f, metric)
        out[label] = v
        err = (v - target) / (target * tol if rel else tol)
        miss2 += err * err if math.isfinite(err) else 100.0
    out["zeta_baseline"] = _value(rows, *BASELINE_CASE, zeta)
    out["n_claims_not_holding"] = n_fail
    out["sum_sq_misses"] = miss2
    out["loss"] = n_fail + miss2
    out["n_ok"] = sum(r["status"] == Status.OK for r in rows)
    out["n_cases"] = len(rows)
    out["statuses"] = ";".join(sorted({r["status"] for r in rows}))
    out["core_s"] = float(sum(r["wall_s"] for r in rows if math.isfinite(r["wall_s"])))
    return out


def _non_reading(changes: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in changes.items() if k not in READING_FIELDS}


def q2_candidates(scored: Sequence[dict[str, Any]]) -> list[tuple[str, dict[str, Any]]]:
    """Stage Q2: the reading of D of the best Q1 candidate, with the non-reading changes of the
    N_COMBINE best Q1 candidates that have any, combined pairwise (and all together)."""
    import itertools

    q1 = dict(Q1)
    ranked = sorted((s for s in scored if s["candidate"] in q1 and s["cod_frame"] == "com"),
                    key=lambda s: s["loss"])
    if not ranked:
        return []
    best = q1[ranked[0]["candidate"]]
    reading = {k: v for k, v in best.items() if k in READING_FIELDS}
    extras = [(s["candidate"], _non_reading(q1[s["candidate"]])) for s in ranked
              if _non_reading(q1[s["candidate"]])][:N_COMBINE]
    out = []
    for k in (2, 3):
        for combo in itertools.combinations(extras, k):
            keys = [set(c[1]) for c in combo]
            if any(a & b for a, b in itertools.combinations(keys, 2)):
                continue                      # two values of one parameter: not a combination
            ch = dict(reading)
            for _n, c in combo:
                ch.update(c)
            name = "+".join(n for n, _ in combo)
            if reading.get("force_scaling") == "absolute":
                name = "absolute:" + name
            out.append((name, ch))
    return out


SCORE_ORDER = ("candidate", "cod_frame", "loss", "n_claims_not_holding", "sum_sq_misses",
               *SCORED_CLAIMS, *(m[0] for m in MISSES), "zeta_baseline", "n_ok", "n_cases",
               "statuses", "core_s", "changes", *(f"{c}_measured" for c in SCORED_CLAIMS))


def search(out_dir: Path, workers: int = 2, log: Callable[[str], None] = print,
           quick: bool = False) -> dict[str, Any]:
    """Stages Q1 and Q2 on the declared subset; every candidate scored in both COD frames.
    Returns the scored rows (best first) and the chosen candidate (lowest loss, COM frame
    unless the body-line frame scores lower on the same runs)."""
    cache = Cache(out_dir / "runs_round3.csv")
    cases: Sequence[tuple[float, float, float]] = SUBSET
    q1: Sequence[tuple[str, dict[str, Any]]] = Q1
    if quick:          # tests: two candidates, the baseline and three 1 Hz cases
        cases = (BASELINE_CASE, (1.0e4, 0.03, 1.0), (1.0e5, 0.03, 1.0), (1.0e6, 0.03, 1.0))
        q1 = Q1[:2]
    runs = run_candidates(cache, q1, cases, workers, log)
    scored = [score(n, ch, runs[n], z) for n, ch in q1 for z in ("traveling_index", "zeta_line")]
    if not quick:
        q2 = q2_candidates(scored)
        runs2 = run_candidates(cache, [*q2, *Q3], cases, workers, log)
        scored += [score(n, ch, runs2[n], z) for n, ch in [*q2, *Q3]
                   for z in ("traveling_index", "zeta_line")]
    order = {n: i for i, (n, _c) in enumerate(q1)}
    scored.sort(key=lambda s: (s["loss"], order.get(s["candidate"], len(order))))
    return {"scored": scored, "chosen": scored[0] if scored else None,
            "n_simulations": len(cache.rows),
            "simulation_core_s": float(sum(r["wall_s"] for r in cache.rows.values()
                                           if math.isfinite(r["wall_s"])))}
