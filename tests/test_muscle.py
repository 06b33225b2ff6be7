import itertools

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from eelpipe.model import muscle as mus
from eelpipe.model.params import ModelParams


@pytest.mark.parametrize(("f", "peak", "trough"),
                         [(1, 0.99, 0.01), (2, 0.87, 0.07), (3, 0.75, 0.14), (5, 0.61, 0.24)])
def test_caf_peak_and_trough(f, peak, trough):
    """Steady isometric cycle, set P1, duty 0.36 (model §3.2 check values)."""
    _, caf = mus.isometric_caf_cycle(f, ModelParams(duty=0.36))
    assert caf.max() == pytest.approx(peak, abs=0.01)
    assert caf.min() == pytest.approx(trough, abs=0.01)


def _direct(lag, p, t_end):
    """Reference: integrate one muscle from rest, restarting at every stimulus switch."""
    T = 1.0 / p.freq_Hz
    sw = []
    for k in range(-1, int(t_end * p.freq_Hz) + 2):
        sw += [(k + lag) * T, (k + lag + p.duty) * T]
    sw = sorted(x for x in set(sw) if 0 < x < t_end)
    edges = [0.0, *sw, t_end]
    y = np.zeros(2)
    ts, cafs = [], []
    for a, b in itertools.pairwise(edges):
        u = float(mus.stimulus(0.5 * (a + b), np.array([lag]), p)[0])

        def rhs(_t, yy, u=u):
            dca, dcaf = mus.calcium_rhs(yy[0], yy[1], u, p)
            return [dca, dcaf]
        te = np.linspace(a, b, 7)
        sol = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=1e-11, atol=1e-13, t_eval=te)
        ts.append(sol.t)
        cafs.append(sol.y[1])
        y = sol.y[:, -1]
    return np.concatenate(ts), np.concatenate(cafs)


@pytest.mark.parametrize("lag", [0.0, 0.1, 0.45, 0.7, 1.3])
def test_table_matches_direct_integration(lag):
    """calcium_start = 'rest': the table is the kinetics integrated from Ca = CaF = 0."""
    p = ModelParams(freq_Hz=2.0, calcium_start="rest")
    table = mus.CalciumTable(np.array([lag]), p)
    t, caf_ref = _direct(lag, p, 6.0)
    caf_tab = np.array([table.caf(tt)[0][0] for tt in t])
    np.testing.assert_allclose(caf_tab, caf_ref, atol=2e-7)


@pytest.mark.parametrize("f", [0.5, 2.0, 5.0])
def test_periodic_start_is_the_rest_start_after_its_transient(f):
    """calcium_start = 'periodic' (the default): from t = 0 every muscle is where a muscle
    started from rest is once its transient has died out, i.e. on its periodic orbit; checked
    against the rest start read whole cycles later and against a direct integration from rest
    over 20 cycles, for muscles whose stimulus is on and off at t = 0."""
    lags = np.array([0.0, 0.1, 0.45, 0.7, 1.3])
    T = 1.0 / f
    rest = mus.CalciumTable(lags, ModelParams(freq_Hz=f, calcium_start="rest"))
    per = mus.CalciumTable(lags, ModelParams(freq_Hz=f))
    assert ModelParams().calcium_start == "periodic"
    n = per.n_transient_cycles
    assert n >= 2                                     # there is a transient to skip
    t = np.linspace(0.0, 2.0 * T, 801)
    caf_per, dcaf_per = per.caf(t)
    caf_rest, dcaf_rest = rest.caf(t + (n + 1) * T)
    np.testing.assert_allclose(caf_per, caf_rest, atol=1e-9)
    np.testing.assert_allclose(dcaf_per, dcaf_rest, atol=1e-6 * f)
    np.testing.assert_allclose(per.caf(t + T)[0], caf_per, atol=1e-9)   # periodic from t = 0
    assert np.all(caf_per[0] > 0.0)                   # no muscle at rest at t = 0
    assert np.any(caf_rest[0] > 0.0) and np.any(rest.caf(0.0)[0] == 0.0)
    # the periodic orbit is where a direct integration from rest ends up
    p_rest = ModelParams(freq_Hz=f, calcium_start="rest")
    for j in (0, 3):
        t_d, caf_d = _direct(lags[j], p_rest, 20.0 * T)
        late = t_d > 18.0 * T
        caf_tab = per.caf(t_d[late] - 18.0 * T)[0][:, j]
        np.testing.assert_allclose(caf_tab, caf_d[late], atol=2e-7)


def test_table_is_c1_in_time():
    p = ModelParams(freq_Hz=1.0)
    table = mus.CalciumTable(np.array([0.2, 0.75]), p)
    t = np.linspace(0.0, 8.0, 40001)
    vals = np.array([table.caf(tt)[0] for tt in t])
    ders = np.array([table.caf(tt)[1] for tt in t])
    dt = t[1] - t[0]
    # the value has no jumps and its derivative is the returned one
    assert np.max(np.abs(np.diff(vals, axis=0))) < 0.01
    np.testing.assert_allclose(np.diff(vals, axis=0) / dt, 0.5 * (ders[1:] + ders[:-1]),
                               atol=2e-3)
    # the derivative has no jumps either: |d2 CaF/dt2| <= k3 k1 C + ... ~ 2e3 s^-2 here
    assert np.max(np.abs(np.diff(ders, axis=0))) < 2.0e3 * dt


def _hill_states(p, rng, n):
    """n random (L_m, l_c, CaF) about the rest lengths of ``p``."""
    lc = p.Lm0_mm - p.ls0_mm + 0.05 * rng.standard_normal(n)
    Lm = p.Lm0_mm * (1 + 0.03 * rng.standard_normal(n))
    return Lm, lc, rng.uniform(0, 1, n)


def _assert_hill_derivatives_match_finite_differences(p, Lm, lc, caf, e):
    h = mus.hill(Lm, lc, caf, p, derivatives=True)
    dvc_dlc = (mus.hill(Lm, lc + e, caf, p)["vc"] - mus.hill(Lm, lc - e, caf, p)["vc"]) / (2 * e)
    dP_dLm = (mus.hill(Lm + e, lc, caf, p)["P"] - mus.hill(Lm - e, lc, caf, p)["P"]) / (2 * e)
    np.testing.assert_allclose(h["dvc_dlc"], dvc_dlc, rtol=1e-4, atol=1e-3)
    np.testing.assert_allclose(h["dP_dLm"], dP_dLm, rtol=1e-4, atol=1e-3)


def test_hill_derivatives_match_finite_differences():
    p = ModelParams()
    Lm, lc, caf = _hill_states(p, np.random.default_rng(3), 50)
    _assert_hill_derivatives_match_finite_differences(p, Lm, lc, caf, e=1e-7)


def test_ce_velocity_branches():
    p = ModelParams(fv_smooth_mN_mm2=0.0)
    lc = np.full(3, p.lc0_mm)
    caf = np.ones(3)
    F = p.P0_mN_mm2
    P = np.array([0.5 * F, F, 1.2 * F])
    v = mus.ce_velocity(P, lc, caf, p)
    assert v[0] < 0 and v[1] == 0 and v[2] > 0                     # shorten / hold / lengthen
    # the series condition holds on each branch: B v + F alpha(v) = P
    alpha = np.where(v >= 0, np.minimum(1 + p.alpha_p_s_mm * v, p.alpha_max), 1 + p.alpha_m_s_mm * v)
    np.testing.assert_allclose(p.B_ce_mN_s_mm3 * v + F * alpha, P, rtol=1e-12)
    np.testing.assert_allclose(mus.hill(np.full(3, 0.0), lc, caf, p)["P"], 0.0)  # slack SE


def test_stimulus_travels_head_to_tail():
    p = ModelParams()
    s = np.array([0.02, 0.1, 0.2])
    lag = mus.stimulus_phase_lag(s, p)
    assert np.all(np.diff(lag) > 0)
    assert mus.stimulus(0.0, np.array([0.0]), p)[0] == 1.0
    assert mus.stimulus(0.37, np.array([0.0]), p)[0] == 0.0


@pytest.mark.parametrize("eps", [1e-3, 1e-2])
def test_smooth_pos_bounds_the_exact_positive_part(eps):
    """softplus (se_smooth_mm > 0, docs/model.md §3.3): max(x, 0) <= s(x) <= max(x, 0) + eps ln 2,
    its derivative lies in [0, 1] and is the finite difference of s (to rounding)."""
    x = np.linspace(-0.05, 0.05, 2001)
    s, ds = mus.smooth_pos(x, eps)
    exact = np.maximum(x, 0.0)
    assert np.all(s >= exact - 1e-15) and np.all(s <= exact + eps * np.log(2.0) + 1e-15)
    assert np.all((ds >= 0.0) & (ds <= 1.0)) and 0.0 < ds[1000] < 1.0
    np.testing.assert_allclose(np.diff(s) / np.diff(x), 0.5 * (ds[1:] + ds[:-1]), atol=1e-3)


def test_smoothed_hill_has_its_derivatives_and_tends_to_the_exact_model():
    """The smoothing options se_smooth_mm (SE slack) and fv_smooth_mN_mm2 (force-velocity slope
    switch): the analytic derivatives match finite differences with both on, and the smoothed
    model tends to the exact one as the widths go to zero."""
    base = ModelParams()
    Lm, lc, caf = _hill_states(base, np.random.default_rng(5), 200)
    p = base.replace(se_smooth_mm=1e-3, fv_smooth_mN_mm2=0.5)
    _assert_hill_derivatives_match_finite_differences(p, Lm, lc, caf, e=1e-8)
    exact = mus.hill(Lm, lc, caf, base.replace(se_smooth_mm=0.0, fv_smooth_mN_mm2=0.0))
    errs = []
    for width in (1e-3, 1e-5, 1e-7):
        q = base.replace(se_smooth_mm=width, fv_smooth_mN_mm2=500.0 * width)
        errs.append(np.max(np.abs(mus.hill(Lm, lc, caf, q)["P"] - exact["P"])))
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-3 * max(errs[0], 1e-12)


def test_duty_scaling_duration_keeps_the_pulse_length_up_to_half_a_cycle():
    """duty_scaling = duration (model §3.1): the pulse lasts duty / duty_ref_freq_Hz seconds
    until it would exceed half a cycle; 'fraction' keeps the fraction."""
    frac = ModelParams(duty=0.36, freq_Hz=3.0)
    assert frac.stimulus_duty == 0.36
    for f, want in [(0.5, 0.18), (1.0, 0.36), (1.25, 0.45), (2.0, 0.5), (5.0, 0.5)]:
        p = ModelParams(duty=0.36, duty_scaling="duration", freq_Hz=f)
        assert p.stimulus_duty == pytest.approx(want)
        # the stimulus and the calcium table see it: on just before duty, off just after
        T = 1.0 / f
        assert mus.stimulus(0.999 * want * T, np.array([0.0]), p)[0] == 1.0
        assert mus.stimulus(1.001 * want * T, np.array([0.0]), p)[0] == 0.0
    # a longer pulse at 3 Hz raises the isometric CaF peak over the fixed fraction's
    _, caf_frac = mus.isometric_caf_cycle(3.0, frac)
    _, caf_dur = mus.isometric_caf_cycle(3.0, ModelParams(duty=0.36, duty_scaling="duration"))
    assert caf_dur.max() > caf_frac.max() + 0.02
    # at the reference frequency both readings are the same model
    _, a = mus.isometric_caf_cycle(1.0, frac)
    _, b = mus.isometric_caf_cycle(1.0, ModelParams(duty=0.36, duty_scaling="duration"))
    np.testing.assert_array_equal(a, b)
