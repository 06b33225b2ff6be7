"""The Radau IIA stepper (eelpipe.radau) on problems with known solutions."""

import numpy as np
import pytest

from eelpipe import radau


class _LU:
    def __init__(self, W):
        self.W = W

    def solve(self, b):
        return np.linalg.solve(self.W, b)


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
        return (Y - g(t)) @ L.T + dg(t)

    return L, g, fun


@pytest.mark.parametrize("rtol", [1e-3, 1e-6])
def test_stiff_linear_problem_is_solved_to_tolerance(rtol):
    L, g, fun = _stiff_linear()
    solver = radau.RadauIIA(fun, lambda t, y: L, radau.TransformedNewton(_LU), 0.0, g(0.0), 3.0,
                            rtol=rtol, atol=rtol * 1e-3)
    t_dense, err_dense = [], []
    while solver.status == "running":
        solver.step()
        sol = solver.dense_output()
        tm = 0.5 * (sol.t_old + sol.t_new)
        t_dense.append(tm)
        err_dense.append(np.max(np.abs(sol(tm) - g(tm))))
    assert solver.status == "finished" and solver.t == 3.0
    err_end = np.max(np.abs(solver.y - g(3.0)))
    assert err_end < 20 * rtol
    assert max(err_dense) < 50 * rtol           # the collocation polynomial between steps
    assert solver.n_steps < (60 if rtol == 1e-3 else 400)


def test_order_five_on_a_smooth_problem():
    """Fixed steps (a huge tolerance never rejects and max_step sets h): error ~ h^5."""
    _, g, _ = _stiff_linear()
    L = np.array([[-2.0, 1.0, 0.0], [0.0, -1.0, 0.5], [0.3, 0.0, -0.5]])

    def f2(t, Y):
        return (Y - g(t)) @ L.T + np.stack([np.cos(t), -2 * np.sin(2 * t), 2 * t], axis=-1)

    errs = []
    for h in (0.2, 0.1):
        s = radau.RadauIIA(f2, lambda t, y: L, radau.TransformedNewton(_LU), 0.0, g(0.0), 2.0,
                           rtol=1e3, atol=1e3, max_step=h)
        s.h_abs = h
        while s.status == "running":
            s.step()
            s.h_abs = h
        errs.append(np.max(np.abs(s.y - g(2.0))))
    order = np.log2(errs[0] / errs[1])
    assert 4.0 < order < 6.5
