"""Regression check of a results table against a committed golden table.

``compare(results, golden)`` matches rows by ``case_id`` and compares every metric with the
per-metric tolerances of :data:`TOLERANCES` (the one place they are stated). A value passes when
``|a - b| <= atol + rtol * |b|``; NaN equals NaN (a diverged case must stay diverged); the
``status`` column must be equal. Missing and extra cases are failures.

Why these tolerances: the same code, config and library versions reproduce the tables byte for
byte (the simulations are deterministic), so the goldens catch any change of the numbers. The
tolerances only absorb what legitimately differs between machines or library versions: floating
point summation order in BLAS/LAPACK and libm, which can move the cycle at which the steady-state
criterion fires by one. One more cycle changes the cycle-mean speed by at most ``steady_tol``
(2e-3 relative by default), so speeds get rtol 5e-3; wave speeds come from a phase fit over the
same window (rtol 1e-2); efficiency and travelling index are O(1) quantities (atol 5e-3, 1e-2).
The solver tolerance (rtol 1e-3) moves the metrics by ~1e-4 relative, well inside these bands.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

#: metric -> (rtol, atol, reason)
TOLERANCES: dict[str, tuple[float, float, str]] = {
    "speed_BL_per_s": (5e-3, 1e-4, ("steady stop may fire one cycle later (steady_tol 2e-3); "
                                    "absolute floor: without water the COM drifts by ~3e-5 BL/s "
                                    "(momentum is conserved only to the solver tolerance)")),
    "speed_m_per_s": (5e-3, 2e-5, "same as speed_BL_per_s (L = 0.2 m)"),
    "wave_speed_BL_per_s": (1e-2, 1e-6, "phase fit over the analysis window"),
    "wave_speed_disp_BL_per_s": (1e-2, 1e-6, "phase fit over the analysis window"),
    "wave_speed_curv_BL_per_s": (1e-2, 1e-6, "phase fit over the analysis window"),
    "efficiency": (0.0, 5e-3, "0.5 (1 + U/V): inherits the speed tolerances"),
    "efficiency_pct": (0.0, 0.5, "figure data: efficiency in %, same band as efficiency"),
    "traveling_index": (0.0, 1e-2, "COD of the window; O(1) quantity"),
    "cod_energy_fraction": (0.0, 1e-2, "COD of the window; O(1) quantity"),
    "lateral_com_freq_Hz": (1e-2, 1e-6, "FFT peak of a few cycles"),
    "forward_com_freq_Hz": (1e-2, 1e-6, "FFT peak of a few cycles"),
    "muscle_work_per_cycle_J": (1e-2, 1e-9, "per-cycle energy over the window"),
    "fluid_dissipation_per_cycle_J": (1e-2, 1e-9, "per-cycle energy over the window"),
    "damping_per_cycle_J": (1e-2, 1e-9, "per-cycle energy over the window"),
    "tail_amplitude_m": (1e-2, 1e-7, "envelope over the window"),
    "head_amplitude_m": (1e-2, 1e-7, "envelope over the window"),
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


def _num(text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def compare(results: str | Path, golden: str | Path,
            tolerances: dict[str, tuple[float, float, str]] | None = None,
            rtol: float | None = None, atol: float | None = None) -> list[Difference]:
    """All differences between two tables beyond tolerance (empty list = pass)."""
    tol = dict(TOLERANCES if tolerances is None else tolerances)
    if rtol is not None or atol is not None:
        tol = {k: (rtol if rtol is not None else r, atol if atol is not None else a, why)
               for k, (r, a, why) in tol.items()}
    _, res = read_table(results)
    gcols, gold = read_table(golden)
    out: list[Difference] = []
    for cid in sorted(set(gold) - set(res)):
        out.append(Difference(cid, "*", "missing", "present", "case missing from the results"))
    for cid in sorted(set(res) - set(gold)):
        out.append(Difference(cid, "*", "present", "missing", "case not in the golden table"))
    for cid in sorted(set(res) & set(gold)):
        r, g = res[cid], gold[cid]
        if r.get("status") != g.get("status"):
            out.append(Difference(cid, "status", str(r.get("status")), str(g.get("status")),
                                  "status changed"))
        for col in gcols:
            if col not in tol:
                continue
            if col not in r:
                out.append(Difference(cid, col, "missing", g[col], "column missing"))
                continue
            a, b = _num(r[col]), _num(g[col])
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
