"""A Radau IIA (order 5) stepper for the chain, with batched stages (docs/model.md §4.2).

The method, error estimate, step-size control and dense output are those of Hairer & Wanner,
*Solving ODEs II*, §IV.8 (RADAU5), as in scipy's ``Radau``, from which the constants below are
taken. What differs from ``scipy.integrate.Radau``:

* the three stage right-hand sides are evaluated in one batched call ``fun(t (3,), Y (3, n))``
  (:meth:`eelpipe.chain.Chain.rhs_stages`), which costs little more than one call;
* the Newton linear algebra is pluggable (:class:`TransformedNewton` is the classical
  simplified Newton with one real and one complex LU of ``c I - J``;
  :class:`eelpipe.chain.StageNewton` rebuilds the muscle terms of the Jacobian at every
  iteration and every stage, so that Newton converges across the Hill muscles' regime switches);
* when the Newton iteration fails, the Jacobian is first re-evaluated at the *predicted end of
  the step* (from the previous step's collocation polynomial) before the step is halved.

The accuracy of a step is governed only by the error estimate, never by the Newton matrices.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

S6 = 6.0 ** 0.5
C = np.array([(4.0 - S6) / 10.0, (4.0 + S6) / 10.0, 1.0])           # collocation nodes
E = np.array([-13.0 - 7.0 * S6, -13.0 + 7.0 * S6, -1.0]) / 3.0       # embedded error formula
A = np.array([[(88.0 - 7.0 * S6) / 360.0, (296.0 - 169.0 * S6) / 1800.0, (-2.0 + 3.0 * S6) / 225.0],
              [(296.0 + 169.0 * S6) / 1800.0, (88.0 + 7.0 * S6) / 360.0, (-2.0 - 3.0 * S6) / 225.0],
              [(16.0 - S6) / 36.0, (16.0 + S6) / 36.0, 1.0 / 9.0]])  # Butcher matrix
A_INV = np.linalg.inv(A)
MU_REAL = 3.0 + 3.0 ** (2.0 / 3.0) - 3.0 ** (1.0 / 3.0)               # eigenvalues of A^-1
MU_COMPLEX = (3.0 + 0.5 * (3.0 ** (1.0 / 3.0) - 3.0 ** (2.0 / 3.0))
              - 0.5j * (3.0 ** (5.0 / 6.0) + 3.0 ** (7.0 / 6.0)))
T = np.array([[0.09443876248897524, -0.14125529502095421, 0.03002919410514742],
              [0.25021312296533332, 0.20412935229379994, -0.38294211275726192],
              [1.0, 1.0, 0.0]])
TI = np.array([[4.17871859155190428, 0.32768282076106237, 0.52337644549944951],
               [-4.17871859155190428, -0.32768282076106237, 0.47662355450055044],
               [0.50287263494578682, -2.57192694985560522, 0.59603920482822492]])
P = np.array([[13.0 / 3.0 + 7.0 * S6 / 3.0, -23.0 / 3.0 - 22.0 * S6 / 3.0, 10.0 / 3.0 + 5.0 * S6],
              [13.0 / 3.0 - 7.0 * S6 / 3.0, -23.0 / 3.0 + 22.0 * S6 / 3.0, 10.0 / 3.0 - 5.0 * S6],
              [1.0 / 3.0, -8.0 / 3.0, 10.0 / 3.0]])                  # dense-output polynomial
MIN_FACTOR, MAX_FACTOR = 0.2, 10.0


def _rms(x: Array) -> float:
    return float(np.sqrt(np.mean(x * x)))


class Solves(Protocol):
    def solve(self, b: Array) -> Array: ...


class NewtonAlgebra(Protocol):
    """Linear algebra of the Newton iteration (what :class:`RadauIIA` needs)."""

    #: rebuild the stage system from the current stage states at the first Newton iteration
    #: of every attempt and whenever the iteration contracts slower than ``rebuild_rate``
    per_iteration: bool

    def error_lu(self, J: Any, c: float) -> Solves:
        """Factor ``c I - J`` (for the error estimate)."""

    def stage_system(self, J: Any, h: float, t: Array, Y: Array) -> Solves:
        """Solver of ``((h A)^-1 (x) I - J_stages) dZ = R`` for R of shape (3, n)."""


class TransformedNewton:
    """Classical simplified Newton for RADAU5: one Jacobian for all stages, decoupled by the
    eigenvectors of A into one real and one complex system (Hairer & Wanner IV.8)."""

    per_iteration = False

    def __init__(self, factor: Callable[[Array], Solves]) -> None:
        self.factor = factor
        self.nlu = 0

    def error_lu(self, J: Array, c: float) -> Solves:
        self.nlu += 1
        return self.factor(c * np.eye(J.shape[0]) - J)

    def stage_system(self, J: Array, h: float, t: Array, Y: Array) -> Solves:
        n = J.shape[0]
        self.nlu += 2
        return _Transformed(self.factor(MU_REAL / h * np.eye(n) - J),
                            self.factor(MU_COMPLEX / h * np.eye(n) - J))


class _Transformed:
    def __init__(self, lu_real: Solves, lu_complex: Solves) -> None:
        self.lu_real, self.lu_complex = lu_real, lu_complex

    def solve(self, R: Array) -> Array:
        V = TI @ R
        dW = np.empty_like(V)
        dW[0] = self.lu_real.solve(V[0])
        dc = self.lu_complex.solve(V[1] + 1j * V[2])
        dW[1], dW[2] = dc.real, dc.imag
        return T @ dW


class Dense:
    """Collocation polynomial of one step: y(t) for t in [t_old, t_new] (any shape of t)."""

    def __init__(self, t_old: float, t_new: float, y_old: Array, Q: Array) -> None:
        self.t_old, self.t_new, self.h = t_old, t_new, t_new - t_old
        self.y_old, self.Q = y_old, Q

    def __call__(self, t: float | Array) -> Array:
        """States at ``t``: shape (n,) for a scalar, (n, len(t)) for an array."""
        x = (np.asarray(t, dtype=float) - self.t_old) / self.h
        pw = np.stack([x, x * x, x * x * x])                          # (3, ...)
        y = np.tensordot(self.Q, pw, axes=(1, 0))
        return y + (self.y_old if y.ndim == 1 else self.y_old[:, None])


class RadauIIA:
    """Adaptive Radau IIA stepper; call :meth:`step` until ``status`` is not 'running'.

    Parameters
    ----------
    fun : callable ``fun(t (k,), Y (k, n)) -> (k, n)``, batched right-hand side.
    jac : callable ``jac(t, y)``, a Jacobian in the form ``algebra`` understands.
    algebra : the Newton linear algebra (:class:`NewtonAlgebra`).
    t0, y0, t_bound : start time (s), state (n,), end time (s).
    rtol, atol : relative tolerance and absolute tolerance (scalar or (n,)).
    newton_maxiter : Newton iterations per attempt.
    rebuild_rate : (per-iteration algebras) rebuild the stage system when an iteration
        contracts by less than this factor.
    abort_rate, predictive_abort : give up an attempt when the contraction rate reaches
        ``abort_rate``, or (``predictive_abort``) when the rate predicts no convergence within
        ``newton_maxiter`` iterations (the classical RADAU5 test).
    """

    def __init__(self, fun: Callable[[Array, Array], Array], jac: Callable[[float, Array], Any],
                 algebra: NewtonAlgebra, t0: float, y0: Array, t_bound: float,
                 rtol: float, atol: float | Array, newton_maxiter: int = 6,
                 max_step: float = np.inf, rebuild_rate: float = 0.2,
                 abort_rate: float = 1.0, predictive_abort: bool = True) -> None:
        self.fun, self.jac_fun, self.algebra = fun, jac, algebra
        self.rebuild_rate = rebuild_rate
        self.abort_rate, self.predictive_abort = abort_rate, predictive_abort
        self.t, self.y = float(t0), np.array(y0, dtype=float)
        self.t_bound = float(t_bound)
        self.rtol, self.atol = rtol, np.broadcast_to(np.asarray(atol, dtype=float), self.y.shape)
        self.newton_maxiter, self.max_step = newton_maxiter, max_step
        self.n = self.y.size
        self.njev = self.n_steps = self.n_rejected = self.n_newton_fail = self.n_iter = 0
        self.f = self._fun1(self.t, self.y)
        self.newton_tol = max(10.0 * np.finfo(float).eps / rtol, min(0.03, rtol ** 0.5))
        self.h_abs = self._initial_step()
        self.h_abs_old: float | None = None
        self.error_norm_old: float | None = None
        self.J = self._jac(self.t, self.y)
        self.current_jac = True
        self.system: Solves | None = None
        self._h_system: float | None = None                  # step size ``system`` was built for
        self._lu_err: tuple[Any, float, Solves] | None = None
        self.sol: Dense | None = None
        self.status, self.message = "running", ""

    # ---- helpers ------------------------------------------------------------------------------
    def _fun1(self, t: float, y: Array) -> Array:
        return self.fun(np.array([t]), y[None, :])[0]

    def _jac(self, t: float, y: Array) -> Any:
        self.njev += 1
        return self.jac_fun(t, y)

    def _initial_step(self) -> float:
        """Hairer-Wanner's starting-step heuristic (order 5), as in scipy."""
        scale = self.atol + np.abs(self.y) * self.rtol
        d0, d1 = _rms(self.y / scale), _rms(self.f / scale)
        h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        h0 = min(h0, self.t_bound - self.t)
        f1 = self._fun1(self.t + h0, self.y + h0 * self.f)
        d2 = _rms((f1 - self.f) / scale) / h0
        h1 = max(1e-6, h0 * 1e-3) if d1 <= 1e-15 and d2 <= 1e-15 else \
            (0.01 / max(d1, d2)) ** 0.25
        return min(100.0 * h0, h1, self.max_step)

    def _newton(self, t: float, y: Array, h: float, Z0: Array, scale: Array,
                ) -> tuple[bool, int, Array, float]:
        """Newton iteration on the collocation system Z = h A F(y + Z)."""
        A_h = A_INV / h
        Z = Z0.copy()
        tt = t + h * C
        dZ_norm_old = None
        rate = np.nan
        for k in range(self.newton_maxiter):
            Y = y + Z
            F = self.fun(tt, Y)
            self.n_iter += 1
            if not np.all(np.isfinite(F)):
                return False, k + 1, Z, np.inf
            rebuilt = False
            if self.system is None or (self.algebra.per_iteration and k == 0):
                self.system = self.algebra.stage_system(self.J, h, tt, Y)
                rebuilt = True
            R = F - A_h @ Z
            dZ = self.system.solve(R)
            dZ_norm = _rms(dZ / scale)
            if dZ_norm_old is not None:
                rate = dZ_norm / dZ_norm_old
                if rate > self.rebuild_rate and self.algebra.per_iteration and not rebuilt:
                    # slow contraction: the muscles changed regime; rebuild at the iterate
                    self.system = self.algebra.stage_system(self.J, h, tt, Y)
                    dZ = self.system.solve(R)
                    dZ_norm = _rms(dZ / scale)
                    rate = dZ_norm / dZ_norm_old
                if rate >= self.abort_rate or (self.predictive_abort and rate < 1.0 and (
                        rate ** (self.newton_maxiter - k) / (1.0 - rate) * dZ_norm
                        > self.newton_tol)):
                    return False, k + 1, Z, rate
            Z += dZ
            if dZ_norm == 0.0 or (dZ_norm_old is not None and rate < 1.0
                                  and rate / (1.0 - rate) * dZ_norm < self.newton_tol):
                return True, k + 1, Z, rate
            dZ_norm_old = dZ_norm
        return False, self.newton_maxiter, Z, rate

    @staticmethod
    def _predict_factor(h_abs: float, h_abs_old: float | None, err: float,
                        err_old: float | None) -> float:
        if err_old is None or h_abs_old is None or err == 0.0:
            mult = 1.0
        else:
            mult = h_abs / h_abs_old * (err_old / err) ** 0.25
        with np.errstate(divide="ignore"):
            return min(1.0, mult) * err ** -0.25

    # ---- one step -----------------------------------------------------------------------------
    def step(self) -> None:
        """Advance by one accepted step (or set ``status`` to 'failed' / 'finished')."""
        t, y, f = self.t, self.y, self.f
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        h_abs, h_abs_old, err_old = self.h_abs, self.h_abs_old, self.error_norm_old
        if h_abs > self.max_step:
            h_abs, h_abs_old, err_old = self.max_step, None, None
        elif h_abs < min_step:
            h_abs, h_abs_old, err_old = min_step, None, None
        rejected = False
        while True:
            if h_abs < min_step:
                self.status, self.message = "failed", "step size fell below the minimum"
                return
            t_new = min(t + h_abs, self.t_bound)
            h = t_new - t
            h_abs = h
            if h != self._h_system:
                self.system = None
                self._h_system = h
            Z0 = np.zeros((3, self.n)) if self.sol is None else self.sol(t + h * C).T - y
            scale = self.atol + np.abs(y) * self.rtol
            tried_predicted = False
            while True:
                converged, n_iter, Z, rate = self._newton(t, y, h, Z0, scale)
                if converged:
                    break
                self.n_newton_fail += 1
                if not tried_predicted and self.sol is not None:
                    # Jacobian at the predicted end of the step (the muscles' regime there)
                    self.J = self._jac(t_new, y + Z0[-1])
                    self.current_jac = False
                    tried_predicted = True
                elif not self.current_jac:
                    self.J = self._jac(t, y)
                    self.current_jac = True
                    tried_predicted = True
                else:
                    break
                self.system = None
            if not converged:
                h_abs *= 0.5
                continue
            y_new = y + Z[-1]
            ZE = Z.T @ E / h
            if self._lu_err is None or self._lu_err[0] is not self.J or self._lu_err[1] != h:
                self._lu_err = (self.J, h, self.algebra.error_lu(self.J, MU_REAL / h))
            lu_err = self._lu_err[2]
            error = lu_err.solve(f + ZE)
            scale = self.atol + np.maximum(np.abs(y), np.abs(y_new)) * self.rtol
            err = _rms(error / scale)
            safety = 0.9 * (2 * self.newton_maxiter + 1) / (2 * self.newton_maxiter + n_iter)
            if rejected and err > 1.0:
                error = lu_err.solve(self._fun1(t, y + error) + ZE)
                err = _rms(error / scale)
            if err > 1.0:
                fac = self._predict_factor(h_abs, h_abs_old, err, err_old)
                h_abs *= max(MIN_FACTOR, safety * fac)
                rejected = True
                self.n_rejected += 1
                continue
            break
        recompute_jac = n_iter > 2 and rate > 1e-3
        fac = min(MAX_FACTOR, safety * self._predict_factor(h_abs, h_abs_old, err, err_old))
        if not recompute_jac and fac < 1.2:
            fac = 1.0
        f_new = self._fun1(t_new, y_new)
        if recompute_jac:
            self.J = self._jac(t_new, y_new)
            self.current_jac = True
            self.system = None
        else:
            self.current_jac = False
        self.h_abs_old, self.error_norm_old = h_abs, err
        self.h_abs = h_abs * fac
        self.sol = Dense(t, t_new, y, Z.T @ P)
        self.t, self.y, self.f = t_new, y_new, f_new
        self.n_steps += 1
        if t_new >= self.t_bound:
            self.status = "finished"

    def dense_output(self) -> Dense:
        """Interpolant of the last accepted step."""
        assert self.sol is not None
        return self.sol
