"""The Radau IIA stepper (eelpipe.solver.radau) on problems with known solutions."""

import numpy as np
import pytest

from eelpipe.solver import radau


class _Model:
    """y' = fun(t, y) for k cases at S states: the interface EnsembleRadau calls."""

    def __init__(self, fun):
        self.fun = fun

    def rhs(self, t, Y, idx):
        return self.fun(t, Y)


def _solver(fun, L, y0, t_end, **kw):
    y0 = np.atleast_2d(y0)
    k = y0.shape[0]
    alg = radau.DenseNewton(lambda t, y: np.broadcast_to(L, (t.shape[0], *L.shape)))
    return radau.EnsembleRadau(_Model(fun), alg, np.zeros(k), y0, np.full(k, t_end),
                               rtol=kw.pop("rtol"), atol=kw.pop("atol"), **kw)


def _stiff_linear():
    """y' = L (y - g(t)) + g'(t), g = (sin t, cos 2t, 1 + t^2): y = g for y(0) = g(0)."""
    L = np.array([[-1e4, 0.0, 0.0], [5.0, -30.0, 0.0], [0.0, 2e3, -3e3]])

    def g(t):
        t = np.asarray(t)
        return np.stack([np.sin(t), np.cos(2 * t), 1 + t * t], axis=-1)

    def dg(t):
        t = np.asarray(t)
        return np.stack([np.cos(t), -2 * np.sin(2 * t), 2 * t], axis=-1)

    def fun(t, Y):
        return np.einsum("...j,ij->...i", Y - g(t), L) + dg(t)

    return L, g, fun


@pytest.mark.parametrize("rtol", [1e-3, 1e-6])
def test_stiff_linear_problem_is_solved_to_tolerance(rtol):
    L, g, fun = _stiff_linear()
    solver = _solver(fun, L, g(0.0), 3.0, rtol=rtol, atol=rtol * 1e-3)
    err_dense = []
    while solver.status[0] == radau.RUNNING:
        if solver.step().size:
            tm = solver.sol_t_old[0] + 0.5 * solver.sol_h[0]
            err_dense.append(np.max(np.abs(solver.dense(0, tm) - g(tm))))
    assert solver.status[0] == radau.FINISHED and solver.t[0] == 3.0
    err_end = np.max(np.abs(solver.y[0] - g(3.0)))
    assert err_end < 20 * rtol
    assert max(err_dense) < 50 * rtol           # the collocation polynomial between steps
    assert solver.n_steps[0] < (60 if rtol == 1e-3 else 400)


def test_order_five_on_a_smooth_problem():
    """Fixed steps (a huge tolerance never rejects and max_step sets h): error ~ h^5."""
    _, g, _ = _stiff_linear()
    L = np.array([[-2.0, 1.0, 0.0], [0.0, -1.0, 0.5], [0.3, 0.0, -0.5]])

    def f2(t, Y):
        return np.einsum("...j,ij->...i", Y - g(t), L) + np.stack(
            [np.cos(t), -2 * np.sin(2 * t), 2 * t], axis=-1)

    errs = []
    for h in (0.2, 0.1):
        s = _solver(f2, L, g(0.0), 2.0, rtol=1e3, atol=1e3, max_step=h)
        s.h_abs[:] = h
        while s.status[0] == radau.RUNNING:
            s.step()
            s.h_abs[:] = h
        errs.append(np.max(np.abs(s.y[0] - g(2.0))))
    order = np.log2(errs[0] / errs[1])
    assert 4.0 < order < 6.5


def test_a_failed_newton_attempt_is_never_repeated_bit_for_bit():
    """After a Newton failure with the Jacobian of the current state, and another with the
    predicted-end Jacobian, the step is halved at once: a retry with the current state's Jacobian
    again would be the first attempt once more (same state, step, starting iterate and
    Jacobian) and fail the same way. A Jacobian far too small (2 % of the true one, times
    1 + y^2 so that the predicted-end one differs from the current one) makes Newton diverge on
    long steps of y' = -1e4 (y - cos t), so the solver meets many such failures."""
    lam = 1e4

    def fun(t, Y):
        return -lam * (Y - np.cos(t)[..., None])

    def jac_bad(t, y):
        return (-0.02 * lam * (1.0 + y * y))[:, :, None]

    solver = radau.EnsembleRadau(_Model(fun), radau.DenseNewton(jac_bad), np.zeros(1),
                                 np.array([[1.0]]), np.array([0.01]), rtol=np.array([1e-6]),
                                 atol=np.array([[1e-9]]))
    attempts = []
    newton = solver._newton

    def spy(act):
        key = (solver.t[0], solver.h_step[0], solver.Z0[0].tobytes(),
               solver.J.arrays["J"][0].tobytes())
        conv, n_it, Z, rate = newton(act)
        attempts.append((key, bool(conv[0])))
        return conv, n_it, Z, rate

    solver._newton = spy
    while solver.status[0] == radau.RUNNING:
        solver.step()
    assert solver.status[0] == radau.FINISHED
    failed = [k for k, ok in attempts if not ok]
    assert len(failed) >= 5, "the problem should make Newton fail on long steps"
    assert all(failed.count(k) == 1 for k in failed), "a failed attempt was repeated"
    np.testing.assert_allclose(solver.y[0, 0], np.cos(0.01), rtol=1e-5)
