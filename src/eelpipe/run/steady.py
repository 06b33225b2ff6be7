"""The steady-state criterion (docs/model.md §4.3): when a run from rest has reached its
quasi-steady swimming, or does not swim at all, judged on its cycle-mean speeds."""

from __future__ import annotations

from collections.abc import Sequence

from ..model.params import ModelParams
from .status import Status


def remaining_speed_change(U0: float, U1: float, U2: float) -> float:
    """Predicted remaining change of the cycle speed, relative to U2, from three speeds one
    span apart (docs/model.md §4.3): |d2| max(1, r/(1-r)) / U2 with d1 = U1 - U0, d2 = U2 - U1,
    r = min(d2/d1, 0.95) for a monotone approach (d1 d2 > 0), |d2| / U2 otherwise."""
    d1, d2 = U1 - U0, U2 - U1
    change = abs(d2) / max(abs(U2), 1e-12)
    if d1 * d2 > 0.0:
        r = min(d2 / d1, 0.95)
        change *= max(1.0, r / (1.0 - r))
    return change


def steady_stop(p: ModelParams, m: int, k_ref: int, k: int, tk: float,
                cycle_speeds: Sequence[float]) -> tuple[Status, str] | None:
    """Whether a run stops at the end of cycle ``k`` (time ``tk``), and how: (status, message),
    else None. ``cycle_speeds[j - 1]`` is the speed of cycle j, ``m`` = ceil(steady_span_s f)
    the span in cycles, ``k_ref`` the cycle of the last applied speed restart.

    The remaining change of the cycle speed predicted from the last three span points U(k-2m),
    U(k-m), U(k) (:func:`remaining_speed_change`) below ``steady_tol`` is steady (``ok``); the
    three speeds and the predicted final one below ``steady_floor_BL_per_s`` is ``stationary``.
    Judged only when the three points lie after the last applied speed restart, a whole analysis
    window (:attr:`ModelParams.analysis_cycles`) fits since it, t >= t_min_s and k >= min_cycles."""
    if k < max(p.min_cycles, 2, k_ref + p.analysis_cycles, k_ref + 1 + 2 * m) \
            or tk < p.t_min_s - 1e-12:
        return None
    U0, U1, U2 = (cycle_speeds[j - 1] for j in (k - 2 * m, k - m, k))
    change = remaining_speed_change(U0, U1, U2)
    # absolute floor: the three speeds AND the predicted final speed are below it (a body still
    # accelerating from rest is not stationary, however slow it is now), judged on span points
    # after the first span (the start-up cycles are no part of the approach)
    floor_m_s = p.steady_floor_BL_per_s * p.length_m
    U_final = U2 + change * max(abs(U2), 1e-12)
    if k >= 3 * m and max(U0, U1, U2, U_final) < floor_m_s:
        return Status.STATIONARY, (
            "the body does not swim: cycle speeds "
            f"{U0 / p.length_m:.2g}, {U1 / p.length_m:.2g}, {U2 / p.length_m:.2g} BL/s "
            f"after {k} cycles "
            f"(predicted final {U_final / p.length_m:.2g}) are below "
            f"steady_floor_BL_per_s = {p.steady_floor_BL_per_s}")
    if change <= p.steady_tol:
        return Status.OK, (
            f"steady after {k} cycles: predicted remaining change of the "
            f"cycle speed {change:.2e} (last change {abs(U2 - U1) / max(U2, 1e-12):.2e} "
            f"over {m} cycle(s); tol {p.steady_tol})")
    return None
