"""The force-balance speed restart (docs/model.md §4.3): the forward speed at which the last
cycle's body motion would feel no net water force.

Water is the only external force on the chain, so on a periodic orbit the cycle mean of the net
water force is zero. During the approach from rest it is not: the body is too slow, and the mean
force accelerates it. Given the states sampled over the last cycle, :func:`force_free_speed_change`
finds the uniform change dU of every link's velocity along the swimming direction e at which
that cycle's mean water force along e vanishes. The shape of the motion is held as it was; it
adapts to the new speed within a cycle or two, so a few such restarts bring a run to its
periodic orbit (their fixed point is the orbit itself: there dU = 0).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from ..model.chain import Chain

Array = NDArray[np.float64]

#: the root is searched for U + dU below this (m/s): far beyond any swimming speed of the model
MAX_SPEED_M_S = 20.0


def mean_forward_water_force(chain: Chain, t_s: Array, y: Array, direction: Array,
                             dU_m_s: float) -> float:
    """Cycle mean (N) of the net water force along ``direction`` (2,), trapezoidal over the
    samples ``t_s`` (n,) s and states ``y`` (n, n_state) that span the cycle, with every link's
    velocity shifted by ``dU_m_s * direction`` (:meth:`Chain.water_force`)."""
    nq = chain.nq
    Fx, Fy = chain.water_force(y[:, :nq], y[:, nq:2 * nq], dU_m_s * direction)
    f = Fx * direction[0] + Fy * direction[1]
    return float(np.trapezoid(f, t_s) / (t_s[-1] - t_s[0]))


def force_free_speed_change(chain: Chain, t_s: Array, y: Array, direction: Array,
                            U_m_s: float) -> float | None:
    """The change dU (m/s) of the swimming speed ``U_m_s`` along the unit vector ``direction``
    (2,) at which the last cycle's mean water force along it vanishes
    (:func:`mean_forward_water_force` = 0), for that cycle's samples ``t_s`` (n,) s and states
    ``y`` (n, n_state). None when there is no such speed in [0, MAX_SPEED_M_S] (no thrust at
    all, or no water). Deterministic (Brent's method to 1e-12 m/s)."""
    if not chain.fluid or t_s.size < 3:
        return None

    def F(dU: float) -> float:
        return mean_forward_water_force(chain, t_s, y, direction, dU)

    lo = -U_m_s                                      # the body at rest along e
    if not F(lo) > 0.0:
        return None                                  # the motion makes no thrust at rest
    hi = max(U_m_s, 1e-3)
    while F(hi) > 0.0:                               # widen until the drag wins
        if U_m_s + hi >= MAX_SPEED_M_S:
            return None
        hi = min(2.0 * hi, MAX_SPEED_M_S - U_m_s)
    return float(brentq(F, lo, hi, xtol=1e-12, rtol=4.0 * np.finfo(float).eps, maxiter=200))
