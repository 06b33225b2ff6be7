"""Time integration of one case from rest to the quasi-steady state (docs/model.md §4).

``simulate_case(p)`` steps a stiff implicit solver, samples the solution every ``dt_out_s``
through the solver's dense output, checks the cycle-averaged centre-of-mass speed at the end of
every activation cycle and stops when it has converged (``steady_tol``) after ``t_min_s`` and
``min_cycles``, or at ``t_max_s``.

The solver is ``p.solver``: ``radau`` (default) is eelpipe's own Radau IIA stepper
(:class:`eelpipe.radau.RadauIIA`, order 5, L-stable) with the three stage right-hand sides
batched, the chain's structured Jacobian and block-eliminated LUs; its Newton algebra is
:class:`eelpipe.chain.StageNewton` (``newton = 'stage'``) or the classical simplified Newton
:class:`eelpipe.radau.TransformedNewton` (``newton = 'simplified'``). ``bdf`` is scipy's BDF
with the same Jacobian and LUs.

The muscle stimulus is discontinuous, but only the calcium kinetics see it; they are integrated
exactly beforehand (:class:`eelpipe.muscle.CalciumTable`), so the mechanical right-hand side is
C^1 in time and the solver needs no restarts.

``solver='reference'`` integrates the same right-hand side with a textbook
``solve_ivp(method='Radau')`` call (scipy's Radau IIA, dense finite-difference Jacobian) to
``t_end_s`` (or ``t_max_s``), without the steady-state stop or the buckling checks, for
side-by-side benchmarks.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import BDF, solve_ivp

from .chain import Chain, ChainBlowUp, StageNewton
from .params import ModelParams
from .radau import RadauIIA, TransformedNewton

Array = NDArray[np.float64]

#: |angle| (rad) or |COM speed| (m/s) beyond these means the run has blown up
ANGLE_LIMIT_RAD = 1.0e3
SPEED_LIMIT_M_S = 50.0


class WallTimeExceeded(RuntimeError):
    pass


class Buckled(RuntimeError):
    pass


@dataclass
class SimResult:
    """Raw result of one integration: samples every dt_out over the whole run."""

    params: ModelParams
    chain: Chain
    t: Array                     # (n_samples,)
    y: Array                     # (n_samples, n_state)
    t_cycle: Array               # cycle boundaries k T reached, (n_cycles+1,)
    y_cycle: Array               # states there
    status: str
    message: str
    stats: dict[str, float] = field(default_factory=dict)


#: component-wise absolute tolerances (§4.2), before ``atol_scale``
ATOL_POSITION_M_RAD = 1e-9          # x, y (m) and link angles phi (rad)
ATOL_VELOCITY_M_S = 5e-5            # velocity of the first link's centre (m/s)
ATOL_ANGULAR_VELOCITY_RAD_S = 5e-4  # link angular velocities (rad/s)
ATOL_CE_LENGTH_MM = 1e-6            # Hill CE lengths l_c (mm)
ATOL_ENERGY_J = 1e-9                # energy quadratures (J)


def absolute_tolerances(chain: Chain, scale: float = 1.0) -> Array:
    """Component-wise atol (§4.2), shape (n_state,), all times ``scale``: 1e-9 m / rad for
    positions and angles, 5e-5 m/s for the first link centre's velocity, 5e-4 rad/s for the
    link angular velocities, 1e-6 mm for l_c, 1e-9 J for the energy quadratures.

    The velocity floors are small against the velocities' amplitudes but not against their zero
    crossings: with a 1e-7 floor (MODEL_VERSION <= 3) the passive head links' angular
    velocities, which cross zero twice a cycle, set the step size. The present floors take
    about a third fewer steps and move the steady speed by at most 1.5e-3 relative (7e-5 BL/s)
    against a tight reference at 0.5-5 Hz (docs/model-choices.md §4, item 6).
    """
    atol = np.empty(chain.n_state)
    nq = chain.nq
    atol[:nq] = ATOL_POSITION_M_RAD
    atol[nq:nq + 2] = ATOL_VELOCITY_M_S
    atol[nq + 2:2 * nq] = ATOL_ANGULAR_VELOCITY_RAD_S
    atol[chain.i_lc:chain.i_en] = ATOL_CE_LENGTH_MM
    atol[chain.i_en:] = ATOL_ENERGY_J
    return atol * scale


def _use_structured_lu(solver: BDF, chain: Chain) -> None:
    """Make a scipy Radau/BDF stepper factorise c I - J with the chain's block elimination."""

    def lu(A: Array) -> object:
        solver.nlu += 1
        return chain.factor(A)

    def solve_lu(LU: object, b: Array) -> Array:
        return LU.solve(b)  # type: ignore[attr-defined]

    solver.lu = lu
    solver.solve_lu = solve_lu


def _com(chain: Chain, y: Array) -> Array:
    x, yy = chain.com(y[..., :chain.nq])
    return np.stack([x, yy], axis=-1)


def simulate_case(p: ModelParams, progress: Callable[[float, float, int], None] | None = None,
                  chain: Chain | None = None, t_end_s: float | None = None) -> SimResult:
    """Integrate one case from rest (§4.3). ``t_end_s`` forces a fixed end time (no steady stop).

    ``progress(t, cycle_speed, cycle)`` is called at the end of every cycle.
    """
    wall0 = time.perf_counter()
    chain = chain or Chain(p)
    y0 = chain.initial_state()
    atol = absolute_tolerances(chain, p.atol_scale)
    T = p.period_s
    t_bound = t_end_s if t_end_s is not None else p.t_max_s
    if p.solver == "reference":
        return _reference(p, chain, y0, atol, t_bound, wall0)

    if p.solver == "radau":
        if p.newton == "stage":
            algebra = StageNewton(chain)
            # a rebuilt system converges across regime switches, but its first contraction
            # rates are poor predictors: no predictive abort, a few more iterations
            solver = RadauIIA(chain.rhs_stages, algebra.jac, algebra, 0.0, y0, t_bound,
                              rtol=p.rtol, atol=atol, newton_maxiter=8, abort_rate=2.0,
                              predictive_abort=False)
        else:
            solver = RadauIIA(chain.rhs_stages, chain.jac, TransformedNewton(chain.factor), 0.0,
                              y0, t_bound, rtol=p.rtol, atol=atol)
    else:
        solver = BDF(chain.rhs, 0.0, y0, t_bound, rtol=p.rtol, atol=atol, jac=chain.jac)
        _use_structured_lu(solver, chain)
    dt = p.dt_out_s
    t_samples: list[Array] = [np.array([0.0])]
    y_samples: list[Array] = [y0[None, :]]
    next_n = 1
    t_cyc = [0.0]
    y_cyc = [y0.copy()]
    cycle_speeds: list[float] = []
    status, message = "not_steady", f"t_max_s = {t_bound} reached before the steady criterion"
    n_steps = 0
    try:
        while solver.status == "running":
            solver.step()
            n_steps += 1
            if solver.status == "failed":
                status, message = "solver_failed", str(solver.message)
                break
            t_new = solver.t
            ycur = solver.y
            if not np.all(np.isfinite(ycur)) or \
                    np.max(np.abs(ycur[2:chain.nq])) > ANGLE_LIMIT_RAD or \
                    np.hypot(*ycur[chain.nq:chain.nq + 2]) > SPEED_LIMIT_M_S:
                raise ChainBlowUp(f"state left the physical range at t = {t_new:.6g} s")
            if p.buckling_rule == "keff" and p.D > 0.0:
                keff = chain.k_eff_min(ycur[:chain.nq], t_new, ycur[chain.i_lc:chain.i_en])
                if keff <= 0.0:
                    raise Buckled(f"muscle-induced buckling: min K_eff = {keff:.3g} N m^2 <= 0 "
                                  f"at t = {t_new:.6g} s (model §1.3)")
            elif p.buckling_rule == "fold":
                psi = np.abs(np.diff(ycur[2:chain.nq]))
                j = int(np.argmax(psi))
                if psi[j] > p.psi_fold_rad:
                    raise Buckled(f"the chain folded: |psi| = {psi[j]:.3g} rad > psi_fold_rad at "
                                  f"joint {j + 1} (s = {chain.body.s_joint[j]:.4g} m), "
                                  f"t = {t_new:.6g} s")
            dense = None
            last_n = int(np.floor(t_new / dt + 1e-9))
            if last_n >= next_n:
                dense = solver.dense_output()
                tt = np.arange(next_n, last_n + 1) * dt
                t_samples.append(tt)
                y_samples.append(np.atleast_2d(dense(tt).T))
                next_n = last_n + 1
            stop = False
            while t_cyc[-1] + T <= t_new + 1e-12:
                if dense is None:
                    dense = solver.dense_output()
                tk = t_cyc[-1] + T
                yk = dense(min(tk, t_new))
                t_cyc.append(tk)
                y_cyc.append(yk)
                k = len(t_cyc) - 1
                d = _com(chain, y_cyc[-1]) - _com(chain, y_cyc[-2])
                U = float(np.hypot(*d)) / T
                cycle_speeds.append(U)
                if progress is not None:
                    progress(tk, U, k)
                if t_end_s is None and k >= max(p.min_cycles, 2) and tk >= p.t_min_s - 1e-12:
                    U_prev = cycle_speeds[-2]
                    if abs(U - U_prev) <= p.steady_tol * max(U, 1e-12):
                        status = "ok"
                        message = (f"steady after {k} cycles: cycle speed changed by "
                                   f"{abs(U - U_prev) / max(U, 1e-12):.2e} (tol {p.steady_tol})")
                        stop = True
                        break
            if stop:
                break
            if t_end_s is not None and solver.status == "finished":
                status, message = "ok", f"fixed end time {t_end_s} s reached"
            if time.perf_counter() - wall0 > p.wall_limit_s:
                raise WallTimeExceeded(f"wall time limit {p.wall_limit_s} s exceeded at "
                                       f"t = {t_new:.4g} s")
    except ChainBlowUp as exc:
        status, message = "diverged", str(exc)
    except Buckled as exc:
        status, message = "buckled", str(exc)
    except WallTimeExceeded as exc:
        status, message = "timeout", str(exc)
    except (FloatingPointError, np.linalg.LinAlgError, ValueError) as exc:
        status, message = "solver_failed", f"{type(exc).__name__}: {exc}"
    t_all = np.concatenate(t_samples)
    y_all = np.concatenate(y_samples, axis=0)
    stats = {"nfev": float(chain.nfev), "njev": float(getattr(solver, "njev", 0)),
             "nlu": float(getattr(getattr(solver, "algebra", solver), "nlu", 0)),
             "n_steps": float(n_steps), "n_newton_iter": float(getattr(solver, "n_iter", np.nan)),
             "n_rejected": float(getattr(solver, "n_rejected", np.nan)),
             "n_newton_fail": float(getattr(solver, "n_newton_fail", np.nan)),
             "wall_time_s": time.perf_counter() - wall0, "t_end_s": float(t_cyc[-1])}
    # drop samples beyond the last cycle boundary when we stopped on steady state
    if status == "ok" and t_end_s is None:
        keep = t_all <= t_cyc[-1] + 1e-9
        t_all, y_all = t_all[keep], y_all[keep]
    return SimResult(p, chain, t_all, y_all, np.array(t_cyc), np.array(y_cyc), status, message,
                     stats)


def _reference(p: ModelParams, chain: Chain, y0: Array, atol: Array, t_bound: float,
               wall0: float) -> SimResult:
    """Textbook path: one solve_ivp(Radau) call, scipy's dense FD Jacobian, t_eval grid."""
    T = p.period_s
    n_out = int(np.floor(t_bound / p.dt_out_s + 1e-9))
    t_eval = np.arange(n_out + 1) * p.dt_out_s
    status, message = "ok", f"fixed end time {t_bound} s reached"
    try:
        sol = solve_ivp(chain.rhs, (0.0, t_bound), y0, method="Radau", t_eval=t_eval,
                        rtol=p.rtol, atol=atol, dense_output=True)
        if sol.status != 0:
            status, message = "solver_failed", sol.message
        t_all, y_all = sol.t, sol.y.T
        n_cyc = int(np.floor(t_all[-1] / T + 1e-9))
        t_cyc = np.arange(n_cyc + 1) * T
        y_cyc = sol.sol(t_cyc).T
        stats = {"nfev": float(chain.nfev), "njev": float(sol.njev), "nlu": float(sol.nlu)}
    except ChainBlowUp as exc:
        status, message = "diverged", str(exc)
        t_all, y_all = np.zeros(1), y0[None, :]
        t_cyc, y_cyc = np.zeros(1), y0[None, :]
        stats = {"nfev": float(chain.nfev), "njev": 0.0, "nlu": 0.0}
    stats.update({"n_steps": float("nan"), "wall_time_s": time.perf_counter() - wall0,
                  "t_end_s": float(t_cyc[-1])})
    return SimResult(p, chain, t_all, y_all, t_cyc, y_cyc, status, message, stats)
