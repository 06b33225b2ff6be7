"""Radau IIA (order 5) for an ensemble of independent cases, and its Newton linear algebra
(docs/model.md §4.2).

The method, error estimate, step-size control and dense output are those of Hairer & Wanner,
*Solving ODEs II*, §IV.8 (RADAU5), as in scipy's ``Radau``, from which the constants below are
taken. :class:`EnsembleRadau` advances K cases together, each with its own step size, error
control, Newton convergence and Jacobian: every decision is taken per case, and every batched
operation computes each case on its own, so a case's step sequence (and its bits) are those it
has alone. What differs from ``scipy.integrate.Radau``:

* the right-hand side is evaluated for all cases and all three stages in one call
  ``fun(t (K, 3), Y (K, 3, n), idx)``;
* the Newton linear algebra is pluggable (:class:`NewtonAlgebra`): the model brings its own
  (the chain's is :class:`eelpipe.model.newton.StageNewton`: the muscle terms of the Jacobian
  are rebuilt at every stage and at the first iteration of every attempt, so that Newton
  converges across the Hill muscles' regime switches); :class:`DenseNewton` serves any small
  ODE (tests). The solver imports nothing of the model;
* when the Newton iteration fails, the Jacobian is first re-evaluated at the *predicted end of
  the step* (from the previous step's collocation polynomial) before the step is halved.

The accuracy of a step is governed only by the error estimate, never by the Newton matrices.

Names: ``h_step`` is the step size (h in the formulas; the chain's link length is
``eelpipe.model.chain.Chain.link_m``), ``C_NODES`` the collocation nodes (the chain's summation
matrix is ``Chain.C_sum``), ``K`` the number of cases of the solver and ``n_batch`` the number of
cases a Newton-algebra call works on (k in shape comments and einsum subscripts).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..util.linalg import lu_factor_each, lu_solve_each

Array = NDArray[np.float64]

S6 = 6.0 ** 0.5
C_NODES = np.array([(4.0 - S6) / 10.0, (4.0 + S6) / 10.0, 1.0])     # collocation nodes c_i
E = np.array([-13.0 - 7.0 * S6, -13.0 + 7.0 * S6, -1.0]) / 3.0       # embedded error formula
A = np.array([[(88.0 - 7.0 * S6) / 360.0, (296.0 - 169.0 * S6) / 1800.0, (-2.0 + 3.0 * S6) / 225.0],
              [(296.0 + 169.0 * S6) / 1800.0, (88.0 + 7.0 * S6) / 360.0, (-2.0 - 3.0 * S6) / 225.0],
              [(16.0 - S6) / 36.0, (16.0 + S6) / 36.0, 1.0 / 9.0]])  # Butcher matrix
A_INV = np.linalg.inv(A)
MU_REAL = 3.0 + 3.0 ** (2.0 / 3.0) - 3.0 ** (1.0 / 3.0)               # real eigenvalue of A^-1
P = np.array([[13.0 / 3.0 + 7.0 * S6 / 3.0, -23.0 / 3.0 - 22.0 * S6 / 3.0, 10.0 / 3.0 + 5.0 * S6],
              [13.0 / 3.0 - 7.0 * S6 / 3.0, -23.0 / 3.0 + 22.0 * S6 / 3.0, 10.0 / 3.0 - 5.0 * S6],
              [1.0 / 3.0, -8.0 / 3.0, 10.0 / 3.0]])                  # dense-output polynomial
MIN_FACTOR, MAX_FACTOR = 0.2, 10.0

RUNNING, FINISHED, FAILED = 0, 1, 2


def _rms(x: Array) -> Array:
    """Root mean square over every axis but the first (one value per case)."""
    return np.sqrt(np.mean(x * x, axis=tuple(range(1, x.ndim))))


class Model(Protocol):
    """What :class:`EnsembleRadau` needs from the right-hand side."""

    def rhs(self, t: Array, Y: Array, idx: Array) -> Array: ...


#: a Jacobian, a factored system: named arrays (k, ...) or per-case lists, one entry per case
Parts = dict[str, Any]


class NewtonAlgebra(Protocol):
    """The Newton linear algebra :class:`EnsembleRadau` is given (the model's own, e.g.
    :class:`eelpipe.model.newton.StageNewton`, or :class:`DenseNewton`). Every call works on
    k cases at once, each on its own; the solver stores and slices the parts per case."""

    def jacobian(self, t: Array, y: Array, idx: Array) -> Parts:
        """The Jacobian at ``t`` (k,), ``y`` (k, n) of the cases ``idx``, in parts."""
        ...

    def error_system(self, J: Parts, c: Array) -> Parts:
        """Factor c I - J (c (k,) = MU_REAL / h) for the error estimate."""
        ...

    def error_solve(self, s: Parts, r: Array) -> Array:
        """Solve (c I - J) x = r, ``r`` (k, n) -> (k, n), with the factors of error_system."""
        ...

    def stage_system(self, J: Parts, Ah: Array, hA: Array, t: Array, Y: Array,
                     idx: Array) -> Parts:
        """Factor the Newton matrix of the collocation system (h A)^-1 (x) I - blockdiag(J_i):
        ``Ah`` = (h A)^-1 and ``hA`` = h A (k, 3, 3); ``t`` (k, 3) and ``Y`` (k, 3, n) the
        stage times and states of the current iterate (for stage-wise terms)."""
        ...

    def stage_solve(self, s: Parts, R: Array) -> Array:
        """The Newton increment of the stage increments, ``R`` (k, 3, n) -> (k, 3, n)."""
        ...


class Slots:
    """Per-case arrays of a fixed number of slots, written and read at positions."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.arrays: dict[str, Any] = {}

    def put(self, pos: Array, values: dict[str, Any]) -> None:
        for key, v in values.items():
            if isinstance(v, list):
                store = self.arrays.setdefault(key, [None] * self.n)
                for p_, vi in zip(pos, v, strict=True):
                    store[p_] = vi
            else:
                store = self.arrays.get(key)
                if store is None:
                    store = np.zeros((self.n, *v.shape[1:]), dtype=v.dtype)
                    self.arrays[key] = store
                store[pos] = v

    def get(self, pos: Array) -> dict[str, Any]:
        """The values at ``pos``; every slot in order gives the stored arrays themselves (read
        them before the next :meth:`put`)."""
        if _is_all(pos, self.n):
            return dict(self.arrays)
        return {key: ([v[p_] for p_ in pos] if isinstance(v, list) else v[pos])
                for key, v in self.arrays.items()}


class DenseNewton:
    """Newton linear algebra with a dense Jacobian ``jac(t (k,), y (k, n)) -> (k, n, n)``, for
    small ODEs (tests): dense LUs of c I - J and of (hA)^-1 (x) I - I (x) J."""

    def __init__(self, jac: Any) -> None:
        self.jac = jac

    def jacobian(self, t: Array, y: Array, idx: Array) -> dict[str, Array]:
        return {"J": np.asarray(self.jac(t, y), dtype=float)}

    def error_system(self, J: dict[str, Array], c: Array) -> dict[str, Any]:
        n = J["J"].shape[-1]
        return {"lu": lu_factor_each(c[:, None, None] * np.eye(n) - J["J"])}

    def error_solve(self, s: dict[str, Any], r: Array) -> Array:
        return lu_solve_each(s["lu"], r)

    def stage_system(self, J: dict[str, Array], Ah: Array, hA: Array, t: Array, Y: Array,
                     idx: Array) -> dict[str, Any]:
        n = J["J"].shape[-1]
        M = np.stack([np.kron(Ahi, np.eye(n)) - np.kron(np.eye(3), Ji)
                      for Ahi, Ji in zip(Ah, J["J"], strict=True)])
        return {"lu": lu_factor_each(M)}

    def stage_solve(self, s: dict[str, Any], R: Array) -> Array:
        n_batch, _, n = R.shape
        return lu_solve_each(s["lu"], R.reshape(n_batch, 3 * n)).reshape(n_batch, 3, n)


def _is_all(pos: Array, n: int) -> bool:
    """Whether the positions ``pos`` are 0, 1, ..., n-1."""
    return len(pos) == n and bool(np.array_equal(pos, np.arange(n)))


def _subset(s: dict[str, Any], pos: Array) -> dict[str, Any]:
    """The entries of ``s`` (arrays or lists of one item per case) at ``pos``; all of them in
    order gives ``s`` itself."""
    n = next((len(v) for v in s.values()
              if isinstance(v, list) or (isinstance(v, np.ndarray) and v.ndim)), None)
    if n is not None and _is_all(pos, n):
        return s
    return {key: ([v[i] for i in pos] if isinstance(v, list) else v[pos]) for key, v in s.items()}


def _predict_factor(h_abs: Array, h_abs_old: Array, err: Array, err_old: Array) -> Array:
    """Step-size factor of Hairer & Wanner's predictive controller (as scipy), per case."""
    with np.errstate(divide="ignore", invalid="ignore"):
        mult = np.where(np.isnan(err_old) | np.isnan(h_abs_old) | (err == 0.0), 1.0,
                        h_abs / h_abs_old * (err_old / err) ** 0.25)
        return np.minimum(1.0, mult) * err ** -0.25


class EnsembleRadau:
    """Adaptive Radau IIA for K independent cases; call :meth:`step` while any case runs.

    Parameters
    ----------
    model : ``model.rhs(t (k, S), Y (k, S, n), idx) -> (k, S, n)`` for the cases ``idx``.
    algebra : the Newton linear algebra (:class:`NewtonAlgebra`).
    t0, y0, t_bound : start times (K,), states (K, n), end times (K,) (s).
    rtol, atol : relative tolerances (K,) and absolute tolerances (K, n).
    newton_maxiter : Newton iterations per attempt.
    rebuild_rate : rebuild a case's stage system when an iteration contracts by less than this
        factor (the muscles changed regime).
    abort_rate : give up an attempt when the contraction rate reaches it.

    Per case: ``t``, ``y``, ``status`` (RUNNING, FINISHED, FAILED), ``message`` and the counters
    ``nfev``, ``njev``, ``nlu``, ``n_steps``, ``n_rejected``, ``n_newton_fail``, ``n_iter``.
    A case whose right-hand side stops being finite fails with ``blown_up`` set.
    """

    def __init__(self, model: Model, algebra: NewtonAlgebra, t0: Array, y0: Array, t_bound: Array,
                 rtol: Array, atol: Array, newton_maxiter: int = 8, max_step: float = np.inf,
                 rebuild_rate: float = 0.2, abort_rate: float = 2.0) -> None:
        self.model, self.alg = model, algebra
        y0 = np.array(y0, dtype=float)
        K, n = y0.shape
        self.K, self.n = K, n
        self.t = np.array(t0, dtype=float).reshape(K)
        self.y = y0
        self.t_bound = np.broadcast_to(np.asarray(t_bound, dtype=float), (K,)).copy()
        self.rtol = np.broadcast_to(np.asarray(rtol, dtype=float), (K,)).copy()
        self.atol = np.broadcast_to(np.asarray(atol, dtype=float), (K, n)).copy()
        self.newton_maxiter, self.max_step = newton_maxiter, max_step
        self.rebuild_rate, self.abort_rate = rebuild_rate, abort_rate
        self.newton_tol = np.maximum(10.0 * np.finfo(float).eps / self.rtol,
                                     np.minimum(0.03, self.rtol ** 0.5))
        z = np.zeros(K, dtype=np.int64)
        self.nfev, self.njev, self.nlu = z.copy(), z.copy(), z.copy()
        self.n_steps, self.n_rejected, self.n_newton_fail, self.n_iter = (z.copy(), z.copy(),
                                                                          z.copy(), z.copy())
        self.status = np.full(K, RUNNING, dtype=np.int8)
        self.message = [""] * K
        self.blown_up = np.zeros(K, dtype=bool)
        self.f = np.zeros((K, n))
        self.h_abs = np.zeros(K)
        self.h_abs_old = np.full(K, np.nan)
        self.err_old = np.full(K, np.nan)
        self.current_jac = np.ones(K, dtype=bool)
        self.J = Slots(K)
        self.errsys: list[dict[str, Any] | None] = [None] * K
        self.err_h = np.full(K, np.nan)
        self.has_sol = np.zeros(K, dtype=bool)
        self.sol_t_old = np.zeros(K)
        self.sol_h = np.ones(K)
        self.sol_y_old = np.zeros((K, n))
        self.sol_Q = np.zeros((K, n, 3))
        # per-case position in the step's control flow
        self.need_start = np.ones(K, dtype=bool)
        self.new_h = np.zeros(K, dtype=bool)
        self.rejected = np.zeros(K, dtype=bool)
        self.tried_predicted = np.zeros(K, dtype=bool)
        # the predicted-end retry followed an attempt with the current state's Jacobian
        self.pred_after_current = np.zeros(K, dtype=bool)
        self.h_step = np.zeros(K)
        self.t_new = np.zeros(K)
        self.Z0 = np.zeros((K, 3, n))
        self.restart(np.arange(K), self.t, self.y)

    # ---- helpers ------------------------------------------------------------------------------
    def _fun1(self, t: Array, y: Array, idx: Array) -> Array:
        self.nfev[idx] += 1
        return self.model.rhs(t[:, None], y[:, None, :], idx)[:, 0]

    def _jac(self, t: Array, y: Array, idx: Array) -> None:
        self.njev[idx] += 1
        self.J.put(idx, self.alg.jacobian(t, y, idx))
        for i in idx:
            self.errsys[i] = None

    def _fail(self, idx: Array, message: str, blown: bool = False) -> None:
        for i in idx:
            self.status[i] = FAILED
            self.message[i] = message.format(t=self.t[i])
            self.blown_up[i] = blown

    def _check_finite(self, F: Array, idx: Array) -> Array:
        """Mask of cases whose values are finite; the others fail as blown up."""
        ok = np.all(np.isfinite(F.reshape(F.shape[0], -1)), axis=1)
        if not ok.all():
            self._fail(idx[~ok], "right-hand side not finite at t = {t:.6g} s", blown=True)
        return ok

    def restart(self, idx: Array, t: Array, y: Array) -> None:
        """(Re)start cases ``idx`` at ``t``, ``y``: a new initial step, a fresh Jacobian, no
        step history (as at t0; used after a state change such as a velocity restart)."""
        idx = np.asarray(idx, dtype=np.int64)
        self.t[idx], self.y[idx] = t, y
        self.status[idx] = RUNNING
        f = self._fun1(self.t[idx], self.y[idx], idx)
        ok = self._check_finite(f, idx)
        idx, f = idx[ok], f[ok]
        if idx.size == 0:
            return
        self.f[idx] = f
        # Hairer-Wanner's starting-step heuristic (order 5), as in scipy
        y0 = self.y[idx]
        scale = self.atol[idx] + np.abs(y0) * self.rtol[idx, None]
        d0, d1 = _rms(y0 / scale), _rms(f / scale)
        with np.errstate(divide="ignore", invalid="ignore"):
            h0 = np.where((d0 < 1e-5) | (d1 < 1e-5), 1e-6, 0.01 * d0 / d1)
        h0 = np.maximum(np.minimum(h0, self.t_bound[idx] - self.t[idx]), 1e-12)
        f1 = self._fun1(self.t[idx] + h0, y0 + h0[:, None] * f, idx)
        d2 = _rms((f1 - f) / scale) / h0
        with np.errstate(divide="ignore"):
            h1 = np.where((d1 <= 1e-15) & (d2 <= 1e-15), np.maximum(1e-6, h0 * 1e-3),
                          (0.01 / np.maximum(d1, d2)) ** 0.25)
        self.h_abs[idx] = np.minimum(np.minimum(100.0 * h0, h1), self.max_step)
        self.h_abs_old[idx] = np.nan
        self.err_old[idx] = np.nan
        self.has_sol[idx] = False
        self.need_start[idx] = True
        self.new_h[idx] = False
        self._jac(self.t[idx], self.y[idx], idx)
        self.current_jac[idx] = True

    def dense(self, i: int, t: float | Array) -> Array:
        """Case i's collocation polynomial of its last accepted step at ``t``: (n,) for a scalar,
        (len(t), n) for an array."""
        x = (np.atleast_1d(np.asarray(t, dtype=float)) - self.sol_t_old[i]) / self.sol_h[i]
        pw = np.stack([x, x * x, x * x * x])                            # (3, nt)
        y = (self.sol_Q[i] @ pw).T + self.sol_y_old[i]
        return y[0] if np.ndim(t) == 0 else y

    # ---- Newton on the collocation system Z = h A F(y + Z) ---------------------------------------
    def _newton(self, act: Array) -> tuple[Array, Array, Array, Array]:
        n_batch = act.size
        h_step = self.h_step[act]
        y = self.y[act]
        Z = self.Z0[act].copy()
        scale = self.atol[act] + np.abs(y) * self.rtol[act, None]
        A_h = A_INV[None] / h_step[:, None, None]                     # (h A)^-1
        hA = h_step[:, None, None] * A[None]
        tt = self.t[act, None] + h_step[:, None] * C_NODES
        tol = self.newton_tol[act]
        Jp = self.J.get(act)
        conv = np.zeros(n_batch, dtype=bool)
        n_it = np.full(n_batch, self.newton_maxiter)
        rate = np.full(n_batch, np.nan)
        dZ_old = np.full(n_batch, np.nan)
        live = np.arange(n_batch)
        systems = Slots(n_batch)
        for it in range(self.newton_maxiter):
            ids = act[live]
            Y = y[live, None, :] + Z[live]
            F = self.model.rhs(tt[live], Y, ids)
            self.nfev[ids] += 3
            self.n_iter[ids] += 1
            ok = self._check_finite(F, ids)
            if not ok.all():
                n_it[live[~ok]] = it + 1
                live, Y, F, ids = live[ok], Y[ok], F[ok], ids[ok]
                if live.size == 0:
                    break
            if it == 0:
                systems.put(live, self.alg.stage_system(_subset(Jp, live), A_h[live], hA[live],
                                                        tt[live], Y, ids))
                self.nlu[ids] += 1
            R = F - A_h[live] @ Z[live]
            s = systems.get(live)
            dZ = self.alg.stage_solve(s, R)
            dZ_norm = _rms(dZ / scale[live, None, :])
            r = np.full(live.size, np.nan)
            abort = np.zeros(live.size, dtype=bool)
            if it > 0:
                r = dZ_norm / dZ_old[live]
                slow = r > self.rebuild_rate
                if slow.any():
                    # slow contraction: the muscles changed regime; rebuild at the iterate
                    sl = np.nonzero(slow)[0]
                    systems.put(live[sl], self.alg.stage_system(
                        _subset(Jp, live[sl]), A_h[live[sl]], hA[live[sl]], tt[live[sl]], Y[sl],
                        ids[sl]))
                    self.nlu[ids[sl]] += 1
                    dZ[sl] = self.alg.stage_solve(systems.get(live[sl]), R[sl])
                    dZ_norm[sl] = _rms(dZ[sl] / scale[live[sl], None, :])
                    r[sl] = dZ_norm[sl] / dZ_old[live[sl]]
                abort = r >= self.abort_rate
            rate[live] = r
            go = ~abort
            Z[live[go]] += dZ[go]
            with np.errstate(divide="ignore", invalid="ignore"):
                done = go & ((dZ_norm == 0.0) | ((it > 0) & (r < 1.0)
                                                 & (r / (1.0 - r) * dZ_norm < tol[live])))
            conv[live[done]] = True
            n_it[live[done | abort]] = it + 1
            dZ_old[live] = dZ_norm
            live = live[go & ~done]
            if live.size == 0:
                break
        return conv, n_it, Z, rate

    # ---- one attempt per running case ------------------------------------------------------------
    def step(self) -> Array:
        """One step attempt for every running case; returns the cases that accepted a step.

        Per case: :meth:`_predict` (a new step size and the starting iterate from the last
        collocation polynomial), :meth:`_newton` (solve the collocation system), on failure
        :meth:`_after_newton_failure` (a fresh Jacobian or a halved step), else
        :meth:`_error_estimate` and :meth:`_reject` or :meth:`_accept`."""
        run = np.nonzero(self.status == RUNNING)[0]
        if run.size == 0:
            return run
        self._predict(run)
        act = run[self.status[run] == RUNNING]
        if act.size == 0:
            return act
        conv, n_it, Z, rate = self._newton(act)
        alive = self.status[act] == RUNNING
        self._after_newton_failure(act[~conv & alive])
        cpos = np.nonzero(conv & alive)[0]
        if cpos.size == 0:
            return cpos
        cv, Zc = act[cpos], Z[cpos]
        y, y_new = self.y[cv], self.y[cv] + Zc[:, -1]
        err = self._error_estimate(cv, Zc, y, y_new)
        m = self.newton_maxiter
        safety = 0.9 * (2 * m + 1) / (2 * m + n_it[cpos])
        rej = err > 1.0
        if rej.any():
            self._reject(cv[rej], err[rej], safety[rej])
        ok = ~rej
        if not ok.any():
            return np.zeros(0, dtype=np.int64)
        recompute = (n_it[cpos][ok] > 2) & (rate[cpos][ok] > 1e-3)
        return self._accept(cv[ok], err[ok], safety[ok], recompute, Zc[ok], y[ok], y_new[ok])

    def _predict(self, run: Array) -> None:
        """Step sizes of the running cases that start a step (clipped to [min_step, max_step])
        or take a new one: the step end ``t_new`` and the starting iterate ``Z0`` (the previous
        step's collocation polynomial extrapolated, else zero). A step size below the minimum
        fails the case."""
        t = self.t
        min_step = 10.0 * np.abs(np.nextafter(t, np.inf) - t)
        st = run[self.need_start[run]]
        if st.size:
            big = st[self.h_abs[st] > self.max_step]
            small = st[self.h_abs[st] < min_step[st]]
            self.h_abs[big] = self.max_step
            self.h_abs[small] = min_step[small]
            for grp in (big, small):
                self.h_abs_old[grp] = np.nan
                self.err_old[grp] = np.nan
            self.rejected[st] = False
            self.need_start[st] = False
            self.new_h[st] = True
        nh = run[self.new_h[run]]
        if nh.size == 0:
            return
        tiny = self.h_abs[nh] < min_step[nh]
        self._fail(nh[tiny], "step size fell below the minimum at t = {t:.6g} s")
        nh = nh[~tiny]
        t_new = np.minimum(t[nh] + self.h_abs[nh], self.t_bound[nh])
        h_step = t_new - t[nh]
        self.h_abs[nh] = h_step
        self.h_step[nh], self.t_new[nh] = h_step, t_new
        Z0 = np.zeros((nh.size, 3, self.n))
        hs = nh[self.has_sol[nh]]
        if hs.size:
            pos = np.nonzero(self.has_sol[nh])[0]
            x = ((t[hs, None] + self.h_step[hs, None] * C_NODES) - self.sol_t_old[hs, None]) \
                / self.sol_h[hs, None]                                   # (k, 3)
            pw = np.stack([x, x * x, x * x * x], axis=1)                 # (k, 3 powers, 3)
            Z0[pos] = (self.sol_Q[hs] @ pw).transpose(0, 2, 1) \
                + (self.sol_y_old[hs] - self.y[hs])[:, None, :]
        self.Z0[nh] = Z0
        self.tried_predicted[nh] = False
        self.pred_after_current[nh] = False
        self.new_h[nh] = False

    def _after_newton_failure(self, nf: Array) -> None:
        """Newton failed for the cases ``nf``: a fresh Jacobian first (at the predicted end of
        the step, then at the current state), then half the step.

        A case whose failed attempt had the Jacobian of its current state, and whose retry with
        the predicted-end Jacobian failed too, gets its current state's Jacobian back and half
        the step at once: a retry with that Jacobian would repeat the first attempt bit for bit
        (same state, step and starting iterate), and fail the same way."""
        if nf.size == 0:
            return
        self.n_newton_fail[nf] += 1
        pred = nf[~self.tried_predicted[nf] & self.has_sol[nf]]
        rest = nf[~np.isin(nf, pred)]
        cur = rest[~self.current_jac[rest]]
        repeat = cur[self.pred_after_current[cur]]
        halve = rest[~np.isin(rest, cur) | np.isin(rest, repeat)]
        if pred.size:
            self.pred_after_current[pred] = self.current_jac[pred]
            self._jac(self.t_new[pred], self.y[pred] + self.Z0[pred, -1], pred)
            self.current_jac[pred] = False
            self.tried_predicted[pred] = True
        if cur.size:
            self._jac(self.t[cur], self.y[cur], cur)
            self.current_jac[cur] = True
            self.tried_predicted[cur] = True
        self.h_abs[halve] *= 0.5
        self.new_h[halve] = True

    def _error_estimate(self, cv: Array, Zc: Array, y: Array, y_new: Array) -> Array:
        """The scaled error norm of the converged cases ``cv`` (stage increments ``Zc``): the
        embedded estimate solved with c I - J (c = MU_REAL/h, factored once per Jacobian and
        step size), solved once more after a rejection; non-finite counts as inf."""
        h_step = self.h_step[cv]
        ZE = np.einsum("ksn,s->kn", Zc, E) / h_step[:, None]
        need = [i for i in cv if self.errsys[i] is None or self.err_h[i] != self.h_step[i]]
        if need:
            need = np.array(need)
            s = self.alg.error_system(self.J.get(need), MU_REAL / self.h_step[need])
            self.nlu[need] += 1
            for j, i in enumerate(need):
                self.errsys[i] = _subset(s, [j])
                self.err_h[i] = self.h_step[i]
        s = _concat([self.errsys[i] for i in cv])
        error = self.alg.error_solve(s, self.f[cv] + ZE)
        scale = self.atol[cv] + np.maximum(np.abs(y), np.abs(y_new)) * self.rtol[cv, None]
        err = _rms(error / scale)
        err[~np.isfinite(err)] = np.inf        # a non-finite estimate rejects the step
        redo = np.nonzero(self.rejected[cv] & (err > 1.0))[0]
        if redo.size:
            f2 = self._fun1(self.t[cv[redo]], y[redo] + error[redo], cv[redo])
            e2 = self.alg.error_solve(_subset(s, redo), f2 + ZE[redo])
            e2n = _rms(e2 / scale[redo])
            err[redo] = np.where(np.isfinite(e2n), e2n, np.inf)
        return err

    def _reject(self, rj: Array, err: Array, safety: Array) -> None:
        """Reject the step of the cases ``rj``: a smaller step from the predictive controller."""
        fac = _predict_factor(self.h_abs[rj], self.h_abs_old[rj], err, self.err_old[rj])
        self.h_abs[rj] *= np.maximum(MIN_FACTOR, safety * fac)
        self.rejected[rj] = True
        self.n_rejected[rj] += 1
        self.new_h[rj] = True

    def _accept(self, ac: Array, err: Array, safety: Array, recompute: Array, Zc: Array,
                y: Array, y_new: Array) -> Array:
        """Accept the step of the cases ``ac``: the new state, its right-hand side, the dense
        output, the next step size and (after a slow Newton convergence) a fresh Jacobian.
        Returns the accepted cases whose new right-hand side is finite; a case that reached
        its end is finished."""
        h_a = self.h_abs[ac]
        fac = np.minimum(MAX_FACTOR, safety * _predict_factor(h_a, self.h_abs_old[ac], err,
                                                              self.err_old[ac]))
        fac = np.where(~recompute & (fac < 1.2), 1.0, fac)
        t_new = self.t_new[ac]
        f_new = self._fun1(t_new, y_new, ac)
        fin = self._check_finite(f_new, ac)
        self.h_abs_old[ac], self.err_old[ac] = h_a, err
        self.h_abs[ac] = h_a * fac
        self.sol_t_old[ac], self.sol_h[ac] = self.t[ac], self.h_step[ac]
        self.sol_y_old[ac] = y
        self.sol_Q[ac] = Zc.transpose(0, 2, 1) @ P
        self.has_sol[ac] = True
        self.t[ac], self.y[ac], self.f[ac] = t_new, y_new, f_new
        self.n_steps[ac] += 1
        self.need_start[ac] = True
        rc = ac[recompute & fin]
        if rc.size:
            self._jac(self.t[rc], self.y[rc], rc)
            self.current_jac[rc] = True
        self.current_jac[ac[~recompute]] = False
        done = ac[(t_new >= self.t_bound[ac]) & fin]
        self.status[done] = FINISHED
        return ac[fin]


def _concat(items: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key in items[0]:
        v0 = items[0][key]
        if isinstance(v0, list):
            out[key] = [x for it in items for x in it[key]]
        else:
            out[key] = np.concatenate([it[key] for it in items])
    return out
