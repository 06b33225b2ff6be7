"""Time integration from rest to the quasi-steady state, one case or many (docs/model.md §4).

``simulate_cases(params)`` integrates several cases in one process as one ensemble
(:class:`eelpipe.solver.radau.EnsembleRadau` on :class:`eelpipe.model.chain.ChainEnsemble`): each
case keeps its own step size, error control, Newton iteration, samples, steady-state stop and
status, and leaves the batch when it is done. Cases of different structure (N, muscle model, moment
form) go in separate ensembles. A case's numbers do not depend on which cases share its run
(tests/test_ensemble.py checks this bit for bit). ``simulate_case(p)`` is the one-case call.

Each case is sampled every ``dt_out_s`` through the solver's dense output; its cycle-mean
centre-of-mass speed is taken at the end of every activation cycle. With the default
``speed_restart_rule = 'force_balance'``, from the end of the first second on every cycle's force
balance (:mod:`eelpipe.run.restart`) predicts the remaining change of the speed: the body's
velocity is set to it while it exceeds ``speed_restart_tol`` (unless the body's speed relaxes
within a fraction of a cycle by itself), and the run is steady when it is within ``steady_tol``
with a settling cycle and an analysis window since the last restart (docs/model.md §4.3). With
``'aitken'`` (MODEL_VERSION 6-8) the speed is extrapolated from three
span points after 3m cycles (m = ceil(``steady_span_s`` f)). Either way the run also stops when
the remaining change of the cycle speed predicted from its last three span points
(:func:`eelpipe.run.steady.remaining_speed_change`) is below ``steady_tol`` (after ``t_min_s``,
``min_cycles`` and a whole analysis window (:attr:`ModelParams.analysis_cycles`) since the last
applied restart), or at ``t_max_s``.

The muscle stimulus is discontinuous, but only the calcium kinetics see it; they are integrated
exactly beforehand (:class:`eelpipe.model.muscle.CalciumTable`), so the mechanical right-hand side
is C^1 in time and the solver needs no restarts.

``solver='reference'`` integrates the same right-hand side with a textbook
``solve_ivp(method='Radau')`` call (scipy's Radau IIA, dense finite-difference Jacobian) to
``t_end_s`` (or ``t_max_s``), without the steady-state stop or the buckling checks, for
side-by-side benchmarks.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from ..model.chain import Chain, ChainBlowUp, ChainEnsemble
from ..model.newton import StageNewton
from ..model.params import ModelParams
from ..solver.radau import FAILED, RUNNING, EnsembleRadau
from .restart import force_balance
from .status import Status
from .steady import steady_stop

Array = NDArray[np.float64]

#: |angle| (rad) or |COM speed| (m/s) beyond these means the run has blown up
ANGLE_LIMIT_RAD = 1.0e3
SPEED_LIMIT_M_S = 50.0


@dataclass
class SimResult:
    """Raw result of one integration: samples every dt_out over the whole run."""

    params: ModelParams
    chain: Chain
    t: Array                     # (n_samples,)
    y: Array                     # (n_samples, n_state)
    t_cycle: Array               # cycle boundaries k T reached, (n_cycles+1,)
    y_cycle: Array               # states there
    status: str                  # a Status value (eelpipe.run.status)
    message: str
    stats: dict[str, float] = field(default_factory=dict)


#: component-wise absolute tolerances (§4.2), before ``atol_scale``
ATOL_POSITION_M_RAD = 1e-9          # x, y (m) and link angles phi (rad)
ATOL_VELOCITY_M_S = 1.5e-4          # velocity of the first link's centre (m/s)
ATOL_ANGULAR_VELOCITY_RAD_S = 1.5e-3  # link angular velocities (rad/s)
ATOL_CE_LENGTH_MM = 1e-6            # Hill CE lengths l_c (mm)
ATOL_ENERGY_J = 1e-9                # energy quadratures (J)


def absolute_tolerances(chain: Chain, scale: float = 1.0) -> Array:
    """Component-wise atol (§4.2), shape (n_state,), all times ``scale``: 1e-9 m / rad for
    positions and angles, 1.5e-4 m/s for the first link centre's velocity, 1.5e-3 rad/s for the
    link angular velocities, 1e-6 mm for l_c, 1e-9 J for the energy quadratures.

    The velocity floors are small against the velocities' amplitudes but not against their zero
    crossings: with a floor of 1e-7 the passive head links' angular velocities, which cross zero
    twice a cycle, would set the step size. These floors take about half the steps of that one,
    with the steady speed within 1.2e-3 relative of 60 s runs from rest on eight cases at
    0.5-5 Hz (how they were sized: docs/model-choices.md §4 item 6, §7).
    """
    atol = np.empty(chain.n_state)
    nq = chain.nq
    atol[:nq] = ATOL_POSITION_M_RAD
    atol[nq:nq + 2] = ATOL_VELOCITY_M_S
    atol[nq + 2:2 * nq] = ATOL_ANGULAR_VELOCITY_RAD_S
    atol[chain.i_lc:chain.i_en] = ATOL_CE_LENGTH_MM
    atol[chain.i_en:] = ATOL_ENERGY_J
    return atol * scale


def _com(chain: Chain, y: Array) -> Array:
    x, yy = chain.com(y[..., :chain.nq])
    return np.stack([x, yy], axis=-1)


class _CaseRun:
    """One case's bookkeeping in an ensemble run: samples, cycles, stop criteria, status."""

    def __init__(self, p: ModelParams, chain: Chain, y0: Array, t_end_s: float | None,
                 progress: Callable[[float, float, int], None] | None) -> None:
        self.p, self.chain, self.t_end_s, self.progress = p, chain, t_end_s, progress
        self.T = p.period_s
        self.t_bound = t_end_s if t_end_s is not None else p.t_max_s
        self.t_samples: list[Array] = [np.array([0.0])]
        self.y_samples: list[Array] = [y0[None, :]]
        self.next_n = 1
        self.t_cyc = [0.0]
        self.y_cyc = [y0.copy()]
        self.cycle_speeds: list[float] = []
        self.status: str = Status.NOT_STEADY.value
        self.message = f"t_max_s = {self.t_bound} reached before the steady criterion"
        self.done = False
        self.wall_s = 0.0
        self.m_span = p.span_cycles
        self.k_ref = 0                          # cycle of the last applied speed restart
        self.n_restarts = 0
        self.restarts: list[tuple[float, float]] = []
        self.pending_restart: tuple[float, Array] | None = None

    def finish(self, status: Status, message: str) -> None:
        self.status, self.message, self.done = status.value, message, True

    def after_step(self, t_new: float, ycur: Array, dense: Callable[[Array], Array],
                   finished: bool) -> None:
        """Checks, samples and cycle bookkeeping after one accepted step."""
        p, ch = self.p, self.chain
        if np.max(np.abs(ycur[2:ch.nq])) > ANGLE_LIMIT_RAD or \
                np.hypot(*ycur[ch.nq:ch.nq + 2]) > SPEED_LIMIT_M_S:
            self.finish(Status.DIVERGED, f"state left the physical range at t = {t_new:.6g} s")
            return
        if p.buckling_rule == "keff" and p.D > 0.0:
            keff = ch.k_eff_min(ycur[:ch.nq], t_new, ycur[ch.i_lc:ch.i_en])
            if keff <= 0.0:
                self.finish(Status.BUCKLED, f"muscle-induced buckling: min K_eff = {keff:.3g} "
                            f"N m^2 <= 0 at t = {t_new:.6g} s (model §1.3)")
                return
        elif p.buckling_rule == "fold":
            psi = np.abs(np.diff(ycur[2:ch.nq]))
            j = int(np.argmax(psi))
            if psi[j] > p.psi_fold_rad:
                self.finish(Status.BUCKLED, f"the chain folded: |psi| = {psi[j]:.3g} rad > "
                            f"psi_fold_rad at joint {j + 1} (s = {ch.body.s_joint[j]:.4g} m), "
                            f"t = {t_new:.6g} s")
                return
        T = self.T
        restart = None
        while self.t_cyc[-1] + T <= t_new + 1e-12:
            tk = self.t_cyc[-1] + T
            yk = dense(np.array([min(tk, t_new)]))[0]
            self.t_cyc.append(tk)
            self.y_cyc.append(yk)
            k = len(self.t_cyc) - 1
            d = _com(ch, self.y_cyc[-1]) - _com(ch, self.y_cyc[-2])
            U = float(np.hypot(*d)) / T
            self.cycle_speeds.append(U)
            if self.progress is not None:
                self.progress(tk, U, k)
            if self.t_end_s is not None:
                continue
            if self._steady(k, tk):
                break
            restart = self._restart(k, tk, yk, d, dense)
            if restart is not None:
                # the next cycle starts from the restarted state: the cycle record and the
                # sample at t_k (taken from the first step after the restart) hold it
                self.y_cyc[-1] = restart[1]
                break
            if self.done:
                break
        dt = p.dt_out_s
        if restart is None:
            last_n = int(np.floor(t_new / dt + 1e-9))
        else:
            last_n = int(np.ceil(restart[0] / dt - 1e-9)) - 1
        if last_n >= self.next_n:
            tt = np.arange(self.next_n, last_n + 1) * dt
            self.t_samples.append(tt)
            self.y_samples.append(dense(tt))
            self.next_n = last_n + 1
        if restart is not None:
            self.pending_restart = restart
            return
        if finished and not self.done:
            if self.t_end_s is not None:
                self.finish(Status.OK, f"fixed end time {self.t_end_s} s reached")
            else:
                self.done = True

    # ---- steady state and speed restarts (docs/model.md §4.3) ------------------------------------
    def _steady(self, k: int, tk: float) -> bool:
        """The steady criterion at the end of cycle k (:func:`eelpipe.run.steady.steady_stop`);
        finishes the case when it stops."""
        stop = steady_stop(self.p, self.m_span, self.k_ref, k, tk, self.cycle_speeds)
        if stop is None:
            return False
        self.finish(*stop)
        return True

    def _restart(self, k: int, tk: float, yk: Array, d: Array,
                 dense: Callable[[Array], Array]) -> tuple[float, Array] | None:
        """Speed restart (docs/model.md §4.3) at the end of a cycle k that is not steady, by
        ``speed_restart_rule``: (t_k, the state with the body's velocity shifted along the last
        cycle's COM displacement ``d``), or None. The force-balance rule may instead finish the
        case as steady."""
        if self.p.speed_restart_rule == "aitken":
            if not self._may_restart(tk, self.p.analysis_cycles):
                return None
            return self._aitken_restart(k, tk, yk, d)
        return self._force_balance(k, tk, yk, d, dense)

    def _may_restart(self, tk: float, cycles_after: int) -> bool:
        """Restarts left, and room for ``cycles_after`` cycles after one at ``tk`` (an analysis
        window, so that a run that ends at ``t_max_s`` has one after its last restart)."""
        return self.n_restarts < self.p.speed_restarts and \
            tk + cycles_after * self.T <= self.t_bound + 1e-9

    def _force_balance(self, k: int, tk: float, yk: Array, d: Array,
                       dense: Callable[[Array], Array]) -> tuple[float, Array] | None:
        """The force-balance rule (docs/model.md §4.3, :mod:`eelpipe.run.restart`) at the end
        of every cycle k from ``speed_restart_from_s`` on: dU, the speed change at which cycle
        k's motion would not accelerate along the swimming direction
        (:func:`eelpipe.run.restart.force_balance`), is the predicted remaining change of the
        speed.
        Steady (the case finishes ``ok``) when |dU| <= ``steady_tol`` U(k) and a whole analysis
        window lies after ``speed_settle_cycles`` past the last restart (without a restart: after
        the first prediction); a restart by dU when |dU| > ``speed_restart_tol`` U(k) and the
        speed's relaxation time is at least ``speed_restart_min_tau_T`` cycles; otherwise
        nothing (the next cycle predicts again, and the three-point criterion still applies).
        Nothing either when there is no such speed or the body does not swim (U(k) and U(k) + dU
        below ``steady_floor_BL_per_s``: the steady test's floor decides)."""
        p = self.p
        k_first = max(1, int(np.ceil(p.speed_restart_from_s * p.freq_Hz - 1e-9)))
        if k < k_first:
            return None
        dist = float(np.hypot(*d))
        U = dist / self.T
        if not U > 0.0:
            return None
        e = d / dist
        t_s, y_s = self._cycle_samples(tk, yk, dense)
        fb = force_balance(self.chain, t_s, y_s, e, U)
        if fb is None or max(U, U + fb[0]) < p.steady_floor_BL_per_s * p.length_m:
            return None
        dU, tau_s = fb
        change = abs(dU) / U
        after = p.speed_settle_cycles + p.analysis_cycles
        # the analysis window starts a settling time after the last restart or, without one,
        # at the first prediction (the undulation builds up before it)
        window_from = self.k_ref + p.speed_settle_cycles if self.n_restarts else k_first
        if change <= p.steady_tol and k >= window_from + p.analysis_cycles:
            self.finish(Status.OK, (
                f"steady after {k} cycles: the force balance of the last cycle predicts a "
                f"remaining change of the speed of {dU / U:+.2e} (tol {p.steady_tol})"))
            return None
        # a body whose speed relaxes within a fraction of a cycle gets there by itself: a
        # restart would only add its own transient (docs/model-choices.md §15)
        if change > p.speed_restart_tol and tau_s >= p.speed_restart_min_tau_T * self.T \
                and self._may_restart(tk, after):
            return self._apply_restart(k, tk, yk, dU, e)
        return None

    def _cycle_samples(self, tk: float, yk: Array, dense: Callable[[Array], Array],
                       ) -> tuple[Array, Array]:
        """Times (n,) and states (n, n_state) over the cycle [t_(k-1), t_k] that ends at ``tk``
        in this step: its start state (after a restart, the restarted one), the output samples
        strictly inside (stored ones, the rest from this step's ``dense`` output) and ``yk``."""
        dt = self.p.dt_out_s
        t0 = self.t_cyc[-2]
        n_lo = int(np.floor(t0 / dt + 1e-9)) + 1           # first sample after t0
        n_hi = int(np.ceil(tk / dt - 1e-9)) - 1            # last sample before tk
        ts, ys = [np.array([t0])], [self.y_cyc[-2][None, :]]
        stored_t, stored_y = [], []
        for tt, yy in zip(reversed(self.t_samples), reversed(self.y_samples), strict=True):
            keep = (tt > t0 + 1e-12) & (tt < tk - 1e-12)
            stored_t.append(tt[keep])
            stored_y.append(yy[keep])
            if tt.size and tt[0] <= t0 + 1e-12:
                break
        ts += stored_t[::-1]
        ys += stored_y[::-1]
        n_dense = np.arange(max(n_lo, self.next_n), n_hi + 1)
        if n_dense.size:
            ts.append(n_dense * dt)
            ys.append(dense(n_dense * dt))
        ts.append(np.array([tk]))
        ys.append(yk[None, :])
        return np.concatenate(ts), np.concatenate(ys, axis=0)

    def _apply_restart(self, k: int, tk: float, yk: Array, dU: float, e: Array,
                       ) -> tuple[float, Array]:
        """The restarted state at t_k: every link's velocity shifted by dU e."""
        y = yk.copy()
        nq = self.chain.nq
        y[nq:nq + 2] += dU * e                 # a uniform velocity shift of every link
        self.k_ref = k                         # the analysis window starts after this restart
        self.n_restarts += 1
        self.restarts.append((tk, dU))
        return tk, y

    def _aitken_restart(self, k: int, tk: float, yk: Array, d: Array,
                        ) -> tuple[float, Array] | None:
        """Aitken speed restart (docs/model.md §4.3) at the end of a cycle k that is not
        steady, from cycle 3m on and 2m + 1 cycles after the last applied restart (three clean
        span points): extrapolate the cycle speed (Aitken delta^2 on U(k-2m), U(k-m), U(k)) and
        return (t_k, state with the velocity shifted along the last cycle's COM displacement by
        the predicted remaining change), or None when the approach is not a monotone
        contraction or the change is negligible or implausible."""
        p, m = self.p, self.m_span
        if k < max(3 * m, self.k_ref + 1 + 2 * m):
            return None
        U0, U1, U2 = (self.cycle_speeds[j - 1] for j in (k - 2 * m, k - m, k))
        d1, d2 = U1 - U0, U2 - U1
        # only a monotone, contracting approach is extrapolated
        if not (d1 * d2 > 0.0 and abs(d2) < 0.95 * abs(d1)) or U2 <= 0.0:
            return None
        dU = -d2 * d2 / (d2 - d1)
        if abs(dU) <= p.steady_tol * U2 or abs(dU) > 5.0 * U2:
            return None
        e = d / max(float(np.hypot(*d)), 1e-300)
        return self._apply_restart(k, tk, yk, dU, e)

    def result(self, solver: EnsembleRadau, i: int) -> SimResult:
        t_all = np.concatenate(self.t_samples)
        y_all = np.concatenate(self.y_samples, axis=0)
        stats = {"nfev": float(solver.nfev[i]), "njev": float(solver.njev[i]),
                 "nlu": float(solver.nlu[i]), "n_steps": float(solver.n_steps[i]),
                 "n_newton_iter": float(solver.n_iter[i]),
                 "n_rejected": float(solver.n_rejected[i]),
                 "n_newton_fail": float(solver.n_newton_fail[i]),
                 "wall_time_s": self.wall_s, "t_end_s": float(self.t_cyc[-1]),
                 "speed_restart_t_s": self.restarts[-1][0] if self.restarts else float("nan"),
                 "speed_restart_dU_m_s": sum(r[1] for r in self.restarts)}
        if self.status == Status.OK and self.t_end_s is None:
            # drop samples beyond the last cycle boundary when we stopped on steady state (the
            # sample times increase: the kept ones are a leading slice)
            n_keep = int(np.searchsorted(t_all, self.t_cyc[-1] + 1e-9, side="right"))
            t_all, y_all = t_all[:n_keep], y_all[:n_keep]
        return SimResult(self.p, self.chain, t_all, y_all, np.array(self.t_cyc),
                         np.array(self.y_cyc), self.status, self.message, stats)


def simulate_case(p: ModelParams, progress: Callable[[float, float, int], None] | None = None,
                  chain: Chain | None = None, t_end_s: float | None = None) -> SimResult:
    """Integrate one case from rest (§4.3). ``t_end_s`` forces a fixed end time (no steady stop).

    ``progress(t, cycle_speed, cycle)`` is called at the end of every cycle.
    """
    if p.solver == "reference":
        wall0 = time.perf_counter()
        chain = chain or Chain(p)
        atol = absolute_tolerances(chain, p.atol_scale)
        t_bound = t_end_s if t_end_s is not None else p.t_max_s
        return _reference(p, chain, chain.initial_state(), atol, t_bound, wall0)
    return simulate_cases([p], progress=None if progress is None else [progress],
                          chains=None if chain is None else [chain], t_end_s=t_end_s)[0]


def simulate_cases(params: Sequence[ModelParams],
                   progress: Sequence[Callable[[float, float, int], None] | None] | None = None,
                   chains: Sequence[Chain] | None = None, t_end_s: float | None = None,
                   on_result: Callable[[int, SimResult], None] | None = None,
                   ) -> list[SimResult]:
    """Integrate several cases from rest as ensembles; results in the order of ``params``.

    Cases are grouped by :attr:`Chain.structure` (one ensemble per group). ``progress[i]`` (or
    None) is case i's per-cycle callback; ``chains`` optionally gives prebuilt chains;
    ``on_result(i, result)`` is called as soon as case i is done (e.g. to write its file, so
    that an interrupted run keeps what it finished).
    """
    params = list(params)
    if any(p.solver != "radau" for p in params):
        raise ValueError("simulate_cases integrates solver = 'radau' cases; use simulate_case "
                         "for solver = 'reference'")
    chains = list(chains) if chains is not None else [Chain(p) for p in params]
    progress = list(progress) if progress is not None else [None] * len(params)
    groups: dict[object, list[int]] = {}
    for i, ch in enumerate(chains):
        groups.setdefault(ch.structure, []).append(i)
    results: list[SimResult | None] = [None] * len(params)
    for members in groups.values():
        done = None if on_result is None else \
            (lambda j, r, members=members: on_result(members[j], r))
        out = _simulate_ensemble([params[i] for i in members], [chains[i] for i in members],
                                 [progress[i] for i in members], t_end_s, done)
        for i, r in zip(members, out, strict=True):
            results[i] = r
    return [r for r in results if r is not None]


def _simulate_ensemble(params: list[ModelParams], chains: list[Chain],
                       progress: list[Callable[[float, float, int], None] | None],
                       t_end_s: float | None,
                       on_result: Callable[[int, SimResult], None] | None,
                       ) -> list[SimResult]:
    K = len(params)
    ens = ChainEnsemble(chains)
    y0 = np.stack([ch.initial_state() for ch in chains])
    atol = np.stack([absolute_tolerances(ch, p.atol_scale) for ch, p in zip(chains, params,
                                                                             strict=True)])
    runs = [_CaseRun(p, ch, y0[i], t_end_s, progress[i])
            for i, (p, ch) in enumerate(zip(params, chains, strict=True))]
    t_bound = np.array([r.t_bound for r in runs])
    wall0 = time.perf_counter()
    solver = EnsembleRadau(ens, StageNewton(ens), np.zeros(K), y0, t_bound,
                           rtol=np.array([p.rtol for p in params]), atol=atol)
    share = (time.perf_counter() - wall0) / K
    for r in runs:
        r.wall_s += share
    active = np.ones(K, dtype=bool)
    results: list[SimResult | None] = [None] * K

    def retire(i: int) -> None:
        active[i] = False
        results[i] = runs[i].result(solver, i)
        if on_result is not None:
            on_result(i, results[i])

    for i in np.nonzero(solver.status == FAILED)[0]:
        runs[i].finish(Status.DIVERGED, solver.message[i])
        retire(i)
    while active.any():
        t0 = time.perf_counter()
        n_run = int(np.count_nonzero(active))
        accepted = solver.step()
        for i in accepted:
            r = runs[i]
            r.after_step(float(solver.t[i]), solver.y[i], lambda tt, i=i: solver.dense(i, tt),
                         bool(solver.status[i] != RUNNING))
        todo = [i for i in accepted if runs[i].pending_restart is not None]
        if todo:
            ids = np.array(todo)
            solver.restart(ids, np.array([runs[i].pending_restart[0] for i in todo]),
                           np.stack([runs[i].pending_restart[1] for i in todo]))
            for i in todo:
                runs[i].pending_restart = None
        for i in np.nonzero(active & (solver.status == FAILED))[0]:
            runs[i].finish(Status.DIVERGED if solver.blown_up[i] else Status.SOLVER_FAILED,
                           solver.message[i])
        share = (time.perf_counter() - t0) / max(n_run, 1)
        for i in np.nonzero(active)[0]:
            runs[i].wall_s += share
            if runs[i].done:
                solver.status[i] = FAILED if solver.status[i] == RUNNING else solver.status[i]
                retire(i)
            elif runs[i].wall_s > params[i].wall_limit_s:
                runs[i].finish(Status.TIMEOUT, f"wall time limit {params[i].wall_limit_s} s "
                               f"exceeded at t = {solver.t[i]:.4g} s")
                solver.status[i] = FAILED
                retire(i)
    return [r for r in results if r is not None]


def _reference(p: ModelParams, chain: Chain, y0: Array, atol: Array, t_bound: float,
               wall0: float) -> SimResult:
    """Textbook path: one solve_ivp(Radau) call, scipy's dense FD Jacobian, t_eval grid."""
    T = p.period_s
    n_out = int(np.floor(t_bound / p.dt_out_s + 1e-9))
    t_eval = np.arange(n_out + 1) * p.dt_out_s
    status, message = Status.OK.value, f"fixed end time {t_bound} s reached"
    nfev = [0]

    def fun(t: float, y: Array) -> Array:
        nfev[0] += 1
        return chain.rhs(t, y)

    try:
        sol = solve_ivp(fun, (0.0, t_bound), y0, method="Radau", t_eval=t_eval,
                        rtol=p.rtol, atol=atol, dense_output=True)
        if sol.status != 0:
            status, message = Status.SOLVER_FAILED.value, sol.message
        t_all, y_all = sol.t, sol.y.T
        n_cyc = int(np.floor(t_all[-1] / T + 1e-9))
        t_cyc = np.arange(n_cyc + 1) * T
        y_cyc = sol.sol(t_cyc).T
        stats = {"nfev": float(nfev[0]), "njev": float(sol.njev), "nlu": float(sol.nlu)}
    except ChainBlowUp as exc:
        status, message = Status.DIVERGED.value, str(exc)
        t_all, y_all = np.zeros(1), y0[None, :]
        t_cyc, y_cyc = np.zeros(1), y0[None, :]
        stats = {"nfev": float(nfev[0]), "njev": 0.0, "nlu": 0.0}
    stats.update({"n_steps": float("nan"), "wall_time_s": time.perf_counter() - wall0,
                  "t_end_s": float(t_cyc[-1])})
    return SimResult(p, chain, t_all, y_all, t_cyc, y_cyc, status, message, stats)
