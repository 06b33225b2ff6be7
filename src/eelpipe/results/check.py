"""Regression check of a results table against a committed golden table.

``compare(results, golden)`` matches rows by ``case_id``. Every other column of either table
must be classified here, in exactly one place:

* :data:`TOLERANCES` -- metrics, compared with a per-metric tolerance and its reason: a value
  passes when ``|a - b| <= atol + rtol * |b|``; NaN equals NaN (a diverged case must stay
  diverged). ``--rtol``/``--atol`` override these.
* :data:`CASE_AXES` -- the case parameters (also spelt in the case id), compared to 1e-9
  relative.
* :data:`EXACT` -- text columns that must be equal (``status``, ...).
* :data:`NOT_COMPARED` -- columns deliberately not compared, each with the reason.
* :data:`STATIONARY_FRAME_METRICS` -- body-frame metrics, not compared for a case that both
  tables call ``stationary`` (a body that does not swim has no swimming direction to measure
  them in; the reason is at the constant).

A column in none of them is an error (``ValueError`` naming the column and the table; exit 2 on
the command line), never a silent skip. Missing and extra cases, and a compared column missing
from either table, are failures.

Why these tolerances: the same code, config and library versions reproduce the tables byte for
byte (the simulations are deterministic), so the goldens catch any change of the numbers. The
tolerances only absorb what legitimately differs between machines or library versions: floating
point summation order in BLAS/LAPACK and libm. Differences that small can flip discrete solver
decisions (a rejected step, one Newton iteration more): then the step sequence changes and every
metric moves by about the solver's local error, and the cycle at which the steady-state
criterion fires can move by one. One more cycle changes the cycle-mean speed by at most
``steady_tol`` (2e-3 relative by default), so speeds get rtol 5e-3; wave speeds come from a phase
fit over the same window (rtol 1e-2); efficiency and travelling index are O(1) quantities (atol
5e-3, 1e-2).

The bands of the diagnostic columns (energy balance, K_eff minimum, largest joint angle) were
sized by a stand-in for another machine: the ten swimming cases of the smoke goldens of the
time (MODEL_VERSION 4) rerun with
rtol changed by a factor 1 + 1e-6, 1.05 and 0.95. Each gives a different step sequence (even
the 1e-6 change moves nfev and n_steps by up to ~10 %), and the largest moves were: 2.8e-4
(absolute) in the energy balance error, 4.4e-9 N m^2 in K_eff_min (at most 2e-3 of its
muscle-force term; 8e-3 relative), 5e-4 relative in the largest joint angle; for comparison
3e-4 relative in the swimming speeds (5e-5 BL/s in the dry case) and 5e-3 in the amplitudes.
Each new band is at least three times the largest move and still catches a real change of the
model or of its bookkeeping. With the continuum moment (the default) K_eff_min is the
smallest 2kw^2, a constant of the body that the band reproduces exactly; the largest joint
angle of the smoke goldens is 0.016-0.54 rad.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from ..run.status import Status

#: metric -> (rtol, atol, reason)
TOLERANCES: dict[str, tuple[float, float, str]] = {
    "speed_BL_per_s": (5e-3, 1e-4, ("steady stop may fire one cycle later (steady_tol 2e-3); "
                                    "absolute floor: without water the COM drifts by ~1e-4 BL/s "
                                    "(momentum is conserved only to the solver tolerance; "
                                    "moves by up to 5e-5 BL/s with the step sequence)")),
    "speed_m_per_s": (5e-3, 2e-5, "same as speed_BL_per_s (L = 0.2 m)"),
    "wave_speed_BL_per_s": (1e-2, 1e-6, "phase fit over the analysis window"),
    "wave_speed_disp_BL_per_s": (1e-2, 1e-6, "phase fit over the analysis window"),
    "wave_speed_curv_BL_per_s": (1e-2, 1e-6, "phase fit over the analysis window"),
    "efficiency": (0.0, 5e-3, "0.5 (1 + U/V): inherits the speed tolerances"),
    "efficiency_pct": (0.0, 0.5, "figure data: efficiency in %, same band as efficiency"),
    "traveling_index": (0.0, 1e-2, "COD of the window; O(1) quantity"),
    "cod_energy_fraction": (0.0, 1e-2, "COD of the window; O(1) quantity"),
    "lateral_com_freq_Hz": (1e-2, 1e-6, "largest harmonic of the window (periodic: exact)"),
    "forward_com_freq_Hz": (1e-2, 1e-6, "largest harmonic of the window (periodic: exact)"),
    "muscle_work_per_cycle_J": (1e-2, 1e-9, "per-cycle energy over the window"),
    "fluid_dissipation_per_cycle_J": (1e-2, 1e-9, "per-cycle energy over the window"),
    "damping_per_cycle_J": (1e-2, 1e-9, "per-cycle energy over the window"),
    "tail_amplitude_m": (1e-2, 1e-7, "envelope over the window"),
    "head_amplitude_m": (1e-2, 1e-7, "envelope over the window"),
    "energy_balance_rel_error": (0.0, 1e-3, (
        "an integration error itself (|value| <= 1.1e-3 in the smoke goldens, of the order of "
        "the solver rtol 1e-3), so absolute: it moves by up to 2.8e-4 with the step sequence; a "
        "missing or double-counted power term moves it by O(0.1)")),
    "k_eff_min_N_m2": (1e-2, 1e-8, (
        "EI_tail - (h^2/4)(f_L + f_R) at the worst joint and sample (moment = linear or "
        "exact; with continuum simply the smallest 2kw^2): can be near 0, so an "
        "absolute floor of 2e-3 of the largest muscle-force term of the smoke grid (~5e-6 "
        "N m^2; the term moves by up to 2e-3 of itself, 4.4e-9 N m^2, with the step "
        "sequence) plus 1 %")),
    "max_joint_angle_rad": (5e-3, 1e-4, (
        "largest |psi_j| over the output samples of the window (0.016-0.54 rad in the smoke "
        "goldens): moves by up to 5e-4 relative with the step sequence; same band as the "
        "speeds")),
}

#: case parameter column -> reason; compared to rtol 1e-9 (they are written as %.10g), never
#: loosened by --rtol/--atol: a difference means the row is not the case its id says
CASE_AXES: dict[str, str] = {
    "E_Pa": "Young's modulus of the case (in its id)",
    "E_MPa": "figure data: the same modulus in MPa",
    "D": "actuation amplitude of the case (in its id)",
    "freq_Hz": "activation frequency of the case (in its id)",
    "mu_Pa_s": "body viscosity of the case (in its id)",
    "n_links": "number of links of the case (in its id)",
}
CASE_AXES_RTOL = 1e-9

#: text column -> reason; must be equal
EXACT: dict[str, str] = {
    "status": ("how the run ended (ok, not_steady, buckled, ...) or, in figure data, whether the "
               "case was plotted: a changed status is a real change"),
    "fluid": "water on/off of the case (in its id)",
    "model_version": ("the eelpipe.MODEL_VERSION the golden was made with: another version "
                      "changes the numbers on purpose, so the goldens must be regenerated"),
}

#: column -> reason it is not compared
NOT_COMPARED: dict[str, str] = {
    "message": ("free text: the fold message quotes the time and angle at which the step that "
                "folded the chain ended, which move with the step sequence; status is compared"),
    "nfev": "solver work: floating-point differences flip step decisions (up to ~10 % here)",
    "njev": "solver work: floating-point differences flip step decisions (up to ~20 % here)",
    "nlu": "solver work: floating-point differences flip step decisions (up to ~10 % here)",
    "n_steps": "solver work: floating-point differences flip step decisions (up to ~10 % here)",
    "t_end_s": ("last cycle boundary reached: moves by a whole period (1/f) when the steady "
                "stop fires one cycle later or a fold lands on the other side of a boundary; "
                "status and the metrics say how the run ended"),
    "wall_time_s": "machine speed and load (not in the aggregated tables, which stay "
                   "byte-identical; listed so a table that has it can still be checked)",
}

#: metrics measured in the body frame (lateral displacement ``body_y`` perpendicular to the mean
#: swimming direction), which are not compared where both tables say the case is ``stationary``.
#: A body that does not swim has no swimming direction: the frame's axis is then the direction of
#: the COM's drift over the window (2e-5 to 3e-5 m), which floating-point differences between
#: CPUs turn freely (same code and libraries, the smoke's dry case: head amplitude 0.0142 m on the
#: machine of the goldens, 0.0190 m on an AMD EPYC; its drift direction is 4 deg off the body
#: axis there, 22 deg in the full study's dry case). The status itself is compared, and so are the
#: frame-free metrics (work, dissipation, joint angles, the curvature wave).
STATIONARY_FRAME_METRICS: dict[str, str] = {
    "head_amplitude_m": "envelope of body_y",
    "tail_amplitude_m": "envelope of body_y",
    "traveling_index": "COD of body_y",
    "cod_energy_fraction": "COD of body_y",
    "wave_speed_disp_BL_per_s": "phase of body_y",
}

KEY = "case_id"


@dataclass
class Difference:
    case_id: str
    column: str
    result: str
    golden: str
    detail: str


def read_table(path: str | Path) -> tuple[list[str], dict[str, dict[str, str]]]:
    """Columns and rows (by case_id) of a CSV table; raises ValueError naming the file."""
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            reader = csv.DictReader(fh)
            cols = list(reader.fieldnames or [])
            if KEY not in cols:
                raise ValueError(f"{path}: no {KEY!r} column")
            rows = {r[KEY]: r for r in reader}
    except FileNotFoundError:
        raise ValueError(f"table not found: {path}") from None
    return cols, rows


def _num(text: str | None) -> float | None:
    """The value of a numeric cell: NaN for an empty cell or NaN, None for other text."""
    if text is None or not text.strip():
        return math.nan
    try:
        return float(text)
    except ValueError:
        return None


def compare(results: str | Path, golden: str | Path,
            tolerances: dict[str, tuple[float, float, str]] | None = None,
            rtol: float | None = None, atol: float | None = None) -> list[Difference]:
    """All differences between two tables beyond tolerance (empty list = pass).

    Raises ValueError when a table cannot be read or has a column that is neither compared nor
    listed in :data:`NOT_COMPARED` (the message names the column).
    """
    tol = dict(TOLERANCES if tolerances is None else tolerances)
    if rtol is not None or atol is not None:
        tol = {k: (rtol if rtol is not None else r, atol if atol is not None else a, why)
               for k, (r, a, why) in tol.items()}
    tol.update({c: (CASE_AXES_RTOL, 0.0, why) for c, why in CASE_AXES.items()})
    rcols, res = read_table(results)
    gcols, gold = read_table(golden)
    known = {KEY, *tol, *EXACT, *NOT_COMPARED}
    unknown = [f"column {c!r} of {golden}" for c in gcols if c not in known] + [
        f"column {c!r} of {results}" for c in rcols if c not in known and c not in gcols]
    if unknown:
        raise ValueError("no tolerance and no reason not to compare: " + "; ".join(unknown)
                         + " (give it a tolerance in eelpipe.results.check.TOLERANCES or a "
                           "reason in NOT_COMPARED)")
    compared = [c for c in dict.fromkeys([*gcols, *rcols])
                if c != KEY and c not in NOT_COMPARED]
    out: list[Difference] = []
    for col in compared:
        if col not in rcols:
            out.append(Difference("*", col, "missing", "present", "column missing from the "
                                                                   "results"))
        elif col not in gcols:
            out.append(Difference("*", col, "present", "missing", "column not in the golden "
                                                                   "table"))
    compared = [c for c in compared if c in rcols and c in gcols]
    for cid in sorted(set(gold) - set(res)):
        out.append(Difference(cid, "*", "missing", "present", "case missing from the results"))
    for cid in sorted(set(res) - set(gold)):
        out.append(Difference(cid, "*", "present", "missing", "case not in the golden table"))
    for cid in sorted(set(res) & set(gold)):
        r, g = res[cid], gold[cid]
        no_frame = (r.get("status") or "").strip() == (g.get("status") or "").strip() == Status.STATIONARY
        for col in compared:
            if no_frame and col in STATIONARY_FRAME_METRICS:
                continue
            if col in EXACT:
                if (r[col] or "").strip() != (g[col] or "").strip():
                    out.append(Difference(cid, col, str(r[col]), str(g[col]),
                                          f"{col} changed (compared exactly)"))
                continue
            a, b = _num(r[col]), _num(g[col])
            if a is None or b is None:
                out.append(Difference(cid, col, str(r[col]), str(g[col]), "not a number"))
                continue
            rt, at, _ = tol[col]
            if math.isnan(a) and math.isnan(b):
                continue
            if math.isnan(a) != math.isnan(b) or abs(a - b) > at + rt * abs(b):
                rel = abs(a - b) / abs(b) if b not in (0.0,) and not math.isnan(a + b) else math.nan
                out.append(Difference(cid, col, r[col], g[col],
                                      f"|diff| = {abs(a - b):.3g} (rel {rel:.2e}) > "
                                      f"atol {at:g} + rtol {rt:g}*|golden|"))
    return out


def format_report(diffs: list[Difference]) -> str:
    if not diffs:
        return "all cases and metrics within tolerance"
    w = max(len(d.case_id) for d in diffs)
    lines = [f"{'case_id':{w}s}  {'metric':28s} {'result':>14s} {'golden':>14s}  detail"]
    for d in diffs:
        lines.append(f"{d.case_id:{w}s}  {d.column:28s} {d.result:>14s} {d.golden:>14s}  "
                     f"{d.detail}")
    lines.append(f"{len(diffs)} difference(s) out of tolerance")
    return "\n".join(lines)
