"""The force-balance speed restart (docs/model.md §4.3, eelpipe.run.restart): the water force it
balances is the one the dynamics integrates, and the speed it predicts makes a cycle force-free."""

import numpy as np
import pytest

from eelpipe.model.chain import Chain
from eelpipe.model.params import ModelParams
from eelpipe.run.integrate import simulate_case
from eelpipe.run.restart import force_free_speed_change, mean_forward_water_force


@pytest.fixture(scope="module")
def from_rest():
    """The baseline 3 s from rest with a fixed end time (no restart, no stop)."""
    return simulate_case(ModelParams(), t_end_s=3.0)


def _cycle(res, k):
    """Samples (t, y) of cycle k, both ends included."""
    T = res.params.period_s
    sel = (res.t >= (k - 1) * T - 1e-9) & (res.t <= k * T + 1e-9)
    return res.t[sel], res.y[sel]


def _com_velocity(ch, y):
    vx, vy = ch.velocities(y[..., :ch.nq], y[..., ch.nq:2 * ch.nq])
    return np.stack([vx @ ch.m, vy @ ch.m], axis=-1) / ch.M_tot


def _direction(ch, y):
    x, yy = ch.com(y[:, :ch.nq])
    d = np.array([x[-1] - x[0], yy[-1] - yy[0]])
    return d / np.hypot(*d), np.hypot(*d)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_the_mean_water_force_over_a_cycle_is_the_bodys_change_of_momentum(from_rest, k):
    """Momentum balance: water is the only external force on the chain (joint moments are
    internal), so the cycle mean of the net water force (:meth:`Chain.water_force`) is M_tot
    times the change of the COM velocity over the cycle divided by T, in both directions. The
    body accelerates from rest here, so the forward force is far from zero."""
    res = from_rest
    ch, T = res.chain, res.params.period_s
    t, y = _cycle(res, k)
    assert t[-1] - t[0] == pytest.approx(T)
    e, _ = _direction(ch, y)
    n = np.array([-e[1], e[0]])
    dV = _com_velocity(ch, y[-1]) - _com_velocity(ch, y[0])
    forward = mean_forward_water_force(ch, t, y, e, 0.0)
    assert forward == pytest.approx(ch.M_tot * (dV @ e) / T, rel=1e-3)   # measured 2-4e-4
    assert forward > 0.0                                    # the body is still accelerating
    lateral = mean_forward_water_force(ch, t, y, n, 0.0)
    assert lateral == pytest.approx(ch.M_tot * (dV @ n) / T, abs=1e-3 * abs(forward))


def test_the_predicted_speed_change_makes_the_cycle_force_free(from_rest):
    res = from_rest
    ch, T = res.chain, res.params.period_s
    t, y = _cycle(res, 2)
    e, dist = _direction(ch, y)
    U = dist / T
    dU = force_free_speed_change(ch, t, y, e, U)
    assert dU is not None and dU > 0.0                      # still too slow after 2 s
    F0 = mean_forward_water_force(ch, t, y, e, 0.0)
    assert abs(mean_forward_water_force(ch, t, y, e, dU)) < 1e-9 * F0
    # the force falls with the speed, so that root is the only one above rest
    grid = np.linspace(-U, U + 3.0 * dU, 9)
    F = [mean_forward_water_force(ch, t, y, e, g) for g in grid]
    assert np.all(np.diff(F) < 0.0)


def test_a_body_that_makes_no_thrust_has_no_force_free_speed():
    """A straight body coasting obliquely to its axis feels only drag (nothing pushes it at rest;
    Taylor's tangential force needs a normal velocity, so not along the axis), and a dry body
    feels nothing: no restart speed in either case."""
    ch = Chain(ModelParams())
    t = np.linspace(0.0, 1.0, 11)
    v = np.array([-0.08, -0.06])                            # 0.1 m/s, 37 degrees off the axis
    y = np.tile(ch.initial_state(), (t.size, 1))
    y[:, ch.nq:ch.nq + 2] = v                               # no rotation
    y[:, :2] += t[:, None] * v
    e = v / np.hypot(*v)
    assert mean_forward_water_force(ch, t, y, e, 0.0) < 0.0     # drag
    assert force_free_speed_change(ch, t, y, e, 0.1) is None
    dry = Chain(ModelParams(fluid=False))
    assert force_free_speed_change(dry, t, y, e, 0.1) is None


def test_force_balance_restarts_stop_once_the_change_is_within_steady_tol():
    """The baseline: restarts at the ends of cycles 1 and 2 (m = 1 at 1 Hz), none after the
    first change below steady_tol, and the steady stop three cycles after the last restart."""
    p = ModelParams()
    res = simulate_case(p)
    assert res.status == "ok" and res.message.startswith("steady after"), res.message
    t_restart = res.stats["speed_restart_t_s"]
    assert t_restart in (1.0, 2.0, 3.0)
    assert res.stats["t_end_s"] == pytest.approx(t_restart + 3.0)
    assert res.stats["speed_restart_dU_m_s"] > 0.0          # from rest the body is too slow
