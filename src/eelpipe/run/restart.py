"""The force-balance speed restart (docs/model.md §4.3): from the last cycle's motion and its
change of momentum, the forward speed at which that motion would neither speed up nor slow down.

Water is the only external force on the chain, so over a cycle the mean net water force is the
body's change of momentum, M dV / T, and on a periodic orbit both are zero. During the approach
from rest the body is too slow and the mean force accelerates it. Given the states sampled over
the last cycle, :func:`force_free_speed_change` finds the uniform change dU of every link's
velocity along the swimming direction e that changes that cycle's mean water force along e by
-M dV.e / T: the speed at which the cycle's momentum would not change. The shape of the motion is
held as it was; it adapts to the new speed within a cycle or two, so a few such restarts bring a
run to its periodic orbit (their fixed point is the orbit itself: there dV = 0 and dU = 0).

Measuring dV instead of assuming the mean force equals M dV / T makes the fixed point the orbit
the integrator actually follows: at its tolerance the computed motion's momentum balance holds to
a few 1e-4 of the forces (tests/test_restart.py), which at 0.5 Hz amounts to a quarter of a per
cent of the speed, more than the steady test's tolerance (docs/model-choices.md §14).

:func:`force_balance` also returns the forward speed's relaxation time tau = M / (-dF/dU) at the
predicted speed; a body with tau well below a cycle reaches its orbit within a cycle by itself,
and the run does not restart it (docs/model-choices.md §15).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from ..model.chain import Chain

Array = NDArray[np.float64]

#: the root is searched for U + dU below this (m/s): far beyond any swimming speed of the model
MAX_SPEED_M_S = 20.0
#: relative step of the central difference of the mean force's slope (force_balance)
RELAXATION_STEP = 1e-4


def mean_forward_water_force(chain: Chain, t_s: Array, y: Array, direction: Array,
                             dU_m_s: float) -> float:
    """Cycle mean (N) of the net water force along ``direction`` (2,), trapezoidal over the
    samples ``t_s`` (n,) s and states ``y`` (n, n_state) that span the cycle, with every link's
    velocity shifted by ``dU_m_s * direction`` (:meth:`Chain.water_force`)."""
    return _forward_force_curve(chain, t_s, y, direction)(dU_m_s)


def _forward_force_curve(chain: Chain, t_s: Array, y: Array, direction: Array,
                         ) -> Callable[[float], float]:
    """dU -> :func:`mean_forward_water_force`, with the link velocities and tangents of the
    samples computed once (a root search evaluates it some 40 times)."""
    nq = chain.nq
    vx, vy = chain.velocities(y[:, :nq], y[:, nq:2 * nq])
    phi = y[:, 2:nq]
    cs, sn = np.cos(phi), np.sin(phi)
    span_s = t_s[-1] - t_s[0]

    def mean_force(dU_m_s: float) -> float:
        Fx, Fy = chain.water_force_at(vx, vy, cs, sn, dU_m_s * direction)
        f = Fx * direction[0] + Fy * direction[1]
        return float(np.trapezoid(f, t_s) / span_s)

    return mean_force


def momentum_change_rate(chain: Chain, y: Array, direction: Array, duration_s: float) -> float:
    """M (V_end - V_start).e / duration (N): the body's change of momentum along ``direction``
    between the first and the last of the states ``y`` (n, n_state), per unit time."""
    nq = chain.nq
    vx, vy = chain.velocities(y[[0, -1], :nq], y[[0, -1], nq:2 * nq])
    P = np.stack([vx @ chain.m, vy @ chain.m], axis=-1) @ direction     # (2,) kg m/s
    return float(P[1] - P[0]) / duration_s


def force_free_speed_change(chain: Chain, t_s: Array, y: Array, direction: Array,
                            U_m_s: float) -> float | None:
    """The change dU (m/s) of the swimming speed ``U_m_s`` along the unit vector ``direction``
    (2,) that changes the last cycle's mean water force along it by minus the cycle's rate of
    change of momentum (:func:`mean_forward_water_force` (dU) - (0) = -:func:`momentum_change_rate`),
    for that cycle's samples ``t_s`` (n,) s and states ``y`` (n, n_state): the speed at which the
    cycle's motion would not accelerate. None when there is no such speed in
    [0, MAX_SPEED_M_S] (no thrust at all, or no water). Deterministic (Brent's method to
    1e-12 m/s)."""
    fb = force_balance(chain, t_s, y, direction, U_m_s)
    return None if fb is None else fb[0]


def force_balance(chain: Chain, t_s: Array, y: Array, direction: Array, U_m_s: float,
                  ) -> tuple[float, float] | None:
    """:func:`force_free_speed_change` and the forward speed's relaxation time there (s):
    (dU, tau) with tau = M / (-dF/dU), M the body's mass and dF/dU the slope of the cycle's mean
    forward water force at U + dU (a central difference), inf when the force does not fall
    with the speed. A speed error decays about as exp(-t / tau). None as
    :func:`force_free_speed_change`."""
    if not chain.fluid or t_s.size < 3:
        return None
    mean_force = _forward_force_curve(chain, t_s, y, direction)
    target = mean_force(0.0) - momentum_change_rate(chain, y, direction, float(t_s[-1] - t_s[0]))

    def excess(dU: float) -> float:
        return mean_force(dU) - target

    lo = -U_m_s                                      # the body at rest along e
    if not excess(lo) > 0.0:
        return None                                  # the motion makes no thrust at rest
    hi = max(U_m_s, 1e-3)
    while excess(hi) > 0.0:                          # widen until the drag wins
        if U_m_s + hi >= MAX_SPEED_M_S:
            return None
        hi = min(2.0 * hi, MAX_SPEED_M_S - U_m_s)
    dU = float(brentq(excess, lo, hi, xtol=1e-12, rtol=4.0 * np.finfo(float).eps,
                      maxiter=200))
    h = RELAXATION_STEP * max(U_m_s + dU, 1e-3)
    slope = (mean_force(dU + h) - mean_force(dU - h)) / (2.0 * h)      # N s/m
    tau_s = float(chain.M_tot / -slope) if slope < 0.0 else float("inf")
    return dU, tau_s
