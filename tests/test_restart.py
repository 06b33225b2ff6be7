"""The force-balance speed restart (docs/model.md §4.3, eelpipe.run.restart): the water force it
balances is the one the dynamics integrates, and the speed it predicts cancels a cycle's change of
momentum."""

import numpy as np
import pytest

from eelpipe.model.chain import Chain
from eelpipe.model.params import ModelParams
from eelpipe.run.integrate import simulate_case, simulate_cases
from eelpipe.run.restart import (
    force_balance,
    force_free_speed_change,
    mean_forward_water_force,
    momentum_change_rate,
)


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


def test_the_predicted_speed_change_cancels_the_cycles_change_of_momentum(from_rest):
    """The restart's speed change shifts the cycle's mean water force by minus the body's
    measured rate of change of momentum: at U + dU the cycle's motion would not accelerate."""
    res = from_rest
    ch, T = res.chain, res.params.period_s
    t, y = _cycle(res, 2)
    e, dist = _direction(ch, y)
    U = dist / T
    dU = force_free_speed_change(ch, t, y, e, U)
    assert dU is not None and dU > 0.0                      # still too slow after 2 s
    F0 = mean_forward_water_force(ch, t, y, e, 0.0)
    dP = momentum_change_rate(ch, y, e, T)
    assert dP == pytest.approx(F0, rel=1e-3)                 # the momentum balance, as above
    assert mean_forward_water_force(ch, t, y, e, dU) - F0 == pytest.approx(-dP, rel=1e-9)
    # the force falls with the speed, so that root is the only one above rest
    grid = np.linspace(-U, U + 3.0 * dU, 9)
    F = [mean_forward_water_force(ch, t, y, e, g) for g in grid]
    assert np.all(np.diff(F) < 0.0)


def test_a_body_that_makes_no_thrust_has_no_force_free_speed():
    """A straight body at rest feels no water force and keeps its momentum: nothing pushes it,
    so there is no speed to restart it at; a dry body feels no water at all."""
    ch = Chain(ModelParams())
    t = np.linspace(0.0, 1.0, 11)
    y = np.tile(ch.initial_state(), (t.size, 1))
    e = np.array([-1.0, 0.0])
    assert mean_forward_water_force(ch, t, y, e, 0.0) == 0.0
    assert force_free_speed_change(ch, t, y, e, 0.0) is None
    dry = Chain(ModelParams(fluid=False))
    y[:, dry.nq] = -0.1                                     # even when it moves
    assert force_free_speed_change(dry, t, y, e, 0.1) is None


@pytest.mark.parametrize("settle", [0, 1])
def test_force_balance_restarts_and_steady_stop_on_the_baseline(settle):
    """The baseline (m = 1 cycle at 1 Hz): restarts from the end of cycle 1 on, and the steady
    stop by the force balance ``speed_settle_cycles`` and a one-cycle window after the last one
    (the default, one settling cycle, and none)."""
    p = ModelParams(speed_settle_cycles=settle)
    res = simulate_case(p)
    assert res.status == "ok", res.message
    assert res.message.startswith("steady after") and "force balance" in res.message
    t_restart = res.stats["speed_restart_t_s"]
    assert t_restart in (1.0, 2.0, 3.0)
    assert res.stats["t_end_s"] == pytest.approx(t_restart + settle + 1.0)
    assert res.stats["speed_restart_dU_m_s"] > 0.0          # from rest the body is too slow


def test_the_state_recorded_at_a_restart_is_the_restarted_one():
    """At a restart instant t_k the cycle record and the output sample hold the restarted state
    (with ``speed_settle_cycles`` = 0 the analysis window starts there): the forward COM
    velocity jumps between the samples t_k - dt and t_k, by the restart's dU, and the jumps add
    up to the run's total dU.

    At a restart instant both are the restarted state itself, bit for bit. At the other cycle
    boundaries both are the last step's collocation polynomial at t_k, evaluated once for the
    cycle record and once among the step's output samples (a matrix product over another number
    of points), so they agree to rounding, not necessarily bit for bit (MODEL_VERSION 12's
    baseline: 1 ulp in one of 159 components at t = 4 s)."""
    p = ModelParams()
    res = simulate_case(p)
    ch, nq = res.chain, res.chain.nq
    vx, vy = ch.velocities(res.y[:, :nq], res.y[:, nq:2 * nq])
    e = np.array([-1.0, 0.0])                               # the baseline swims toward -x
    v_fwd = (vx @ ch.m * e[0] + vy @ ch.m * e[1]) / ch.M_tot
    jumps = []
    for k, tk in enumerate(res.t_cycle[1:-1], start=1):
        i = int(np.argmin(np.abs(res.t - tk)))
        assert abs(res.t[i] - tk) < 1e-9
        jumps.append(v_fwd[i] - v_fwd[i - 1])
        # the baseline restarts at the end of every cycle from its first prediction (1 s) to
        # its last restart (in the stats; 3 s with MODEL_VERSION 12)
        if tk <= res.stats["speed_restart_t_s"]:
            np.testing.assert_array_equal(res.y[i], res.y_cycle[k])
        else:
            np.testing.assert_allclose(res.y[i], res.y_cycle[k], rtol=1e-15, atol=1e-18)
    jumps = np.array(jumps)
    big = np.abs(jumps) > 1e-3                              # 1 ms of acceleration is far less
    assert big.any()
    assert res.stats["speed_restart_t_s"] > res.t_cycle[1 + int(np.argmax(big))]   # 2 restarts
    assert jumps[big].sum() == pytest.approx(res.stats["speed_restart_dU_m_s"], rel=0.02)


def _last_cycle_speed(res):
    ch = res.chain
    cx, cy = ch.com(res.y_cycle[-2:, :ch.nq])
    return float(np.hypot(np.diff(cx), np.diff(cy))[0]) / res.params.period_s


def test_a_body_that_relaxes_within_a_cycle_is_not_restarted():
    """E = 0.1 MPa, D = 0.07 at 0.5 Hz: the forward speed relaxes within about 0.15 cycles
    (speed_restart_min_tau_T = 0.25): no restart, and the same speed within steady_tol as the
    same case restarted as under MODEL_VERSION 9 (speed_restart_min_tau_T = 0), which needs
    more cycles."""
    kw = {"E_Pa": 1e5, "D": 0.07, "freq_Hz": 0.5}
    alone, restarted = simulate_cases([ModelParams(**kw),
                                       ModelParams(**kw, speed_restart_min_tau_T=0.0)])
    assert alone.status == restarted.status == "ok"
    assert np.isnan(alone.stats["speed_restart_t_s"])
    assert not np.isnan(restarted.stats["speed_restart_t_s"])
    assert alone.stats["t_end_s"] < restarted.stats["t_end_s"]
    U_a, U_r = _last_cycle_speed(alone), _last_cycle_speed(restarted)
    assert abs(U_a / U_r - 1.0) <= ModelParams().steady_tol


@pytest.mark.parametrize("kw, n_cycles", [({}, 5), ({"E_Pa": 1e6, "D": 0.03}, 4)])
def test_the_relaxation_time_is_that_of_the_approach_from_rest(kw, n_cycles):
    """tau = M / (-dF/dU) from a cycle's force balance is the time constant of the cycle speed's
    approach to its orbit from rest: the differences U(k+1) - U(k) from cycle 2 on fall by about
    exp(-T/tau) per cycle, tau within 30 % of the force balance's (measured: the baseline 1.5 s
    against 1.38 s, tau about 1.4 T; E = 1 MPa, D = 0.03, 0.34 s against 0.31 s, tau about
    0.3 T, which reaches its orbit within 2e-3 in three cycles)."""
    res = simulate_case(ModelParams(**kw), t_end_s=float(n_cycles))
    ch, T = res.chain, res.params.period_s
    cx, cy = ch.com(res.y_cycle[:, :ch.nq])
    U = np.hypot(np.diff(cx), np.diff(cy)) / T                  # cycle speeds, m/s
    k = 3
    sel = (res.t >= (k - 1) * T - 1e-9) & (res.t <= k * T + 1e-9)
    d = np.array([cx[k] - cx[k - 1], cy[k] - cy[k - 1]])
    fb = force_balance(ch, res.t[sel], res.y[sel], d / np.hypot(*d), U[k - 1])
    assert fb is not None
    dU = np.abs(np.diff(U[1:]))                                 # from cycle 2 on
    assert np.all(np.diff(dU) < 0.0)
    slope = np.polyfit(np.arange(dU.size), np.log(dU), 1)[0]
    assert -T / slope == pytest.approx(fb[1], rel=0.3)
