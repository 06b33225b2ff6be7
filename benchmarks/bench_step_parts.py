"""Where one case's run time goes, part by part: prints tables, asserts nothing.

What a fresh ``eelpipe simulate`` of one case pays for, measured without a profiler (cProfile
inflates the many small numpy calls of a single case by about a third):

1. **The fresh process's fixed costs**: interpreter start-up and the imports a ``simulate`` job
   performs (numpy, scipy.linalg for the LU factorisations, scipy.integrate for the calcium
   kinetics), the minimum over ``--repeat`` fresh processes; the calcium table (``Chain(p)``);
   building and writing the case file.
2. **The integration, split at the layer boundary**: every call from the solver into the model
   layer (``ChainEnsemble.rhs`` and ``jacobian``, ``StageNewton.stage_system``,
   ``stage_solve``, ``error_system``, ``error_solve``) is counted and timed, so the integration's
   wall time splits into the model's calls (their count x their cost) and the solver's own
   bookkeeping (step-size control, Newton control, dense output, the run protocol's checks).
3. **Per-call cost against batch size**: the same model calls at a fixed state for ensembles of
   B copies of the case, per call and per case, so the Python/numpy call overhead of a
   single case (B = 1) shows against the arithmetic it amortises over a batch.

    python benchmarks/bench_step_parts.py                         # the baseline (~30 s)
    python benchmarks/bench_step_parts.py --set freq_Hz=5 --batch 1 16
    python benchmarks/bench_step_parts.py --job 5 --job-cases 40   # and 4.: a sweep job
    python benchmarks/bench_step_parts.py --scipy-window 2    # and 5.: steps against scipy

4. With ``--job J``: the same split for one of the full study's 12 simulate jobs (its first
   ``--job-cases`` cases as one ensemble, as ``eelpipe simulate-cases`` runs them), with the run
   protocol's per-case work after each accepted step (``after_step``: the range and fold checks,
   the output samples, the cycle ends' force balance) timed as a part of its own.

5. With ``--scipy-window S``: the steps this solver takes over (0, S) from rest, beside scipy's
   ``solve_ivp(method="Radau")`` at the same tolerances with the chain's structured Jacobian
   (``Chain.jac``) and with scipy's finite-difference one (slow: ~20 s for 2 s of the baseline).

BLAS is pinned to one thread, as in the workflow. The machine is shared: compare parts measured
in the same run, not absolute times from different runs.
"""

from __future__ import annotations

import argparse
import functools
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
from threadpoolctl import threadpool_limits

from bench_overhead import PY, SIM_IMPORTS, min_of

from eelpipe.model.chain import Chain, ChainEnsemble
from eelpipe.model.newton import StageNewton
from eelpipe.model.muscle import CalciumTable
from eelpipe.model.params import ModelParams
from eelpipe.results import casedata, io
from eelpipe.run.integrate import absolute_tolerances, simulate_case
from eelpipe.solver.radau import A, A_INV, C_NODES

#: the model layer's entry points the solver calls (class, method)
ENTRY_POINTS = [(ChainEnsemble, "rhs"), (ChainEnsemble, "jacobian"),
                (StageNewton, "stage_system"), (StageNewton, "stage_solve"),
                (StageNewton, "error_system"), (StageNewton, "error_solve")]


class LayerTimer:
    """Counts and times the calls into the model layer; nested calls (``stage_system`` calling
    ``joint_derivatives``) are inside their caller's time, counted once."""

    def __init__(self, entry_points: list[tuple[type, str]] | None = None) -> None:
        self.entry_points = ENTRY_POINTS if entry_points is None else entry_points
        self.calls: dict[str, int] = {}
        self.time_s: dict[str, float] = {}
        self.depth = 0
        self._saved: list[tuple[type, str, object]] = []

    def __enter__(self) -> LayerTimer:
        for cls, name in self.entry_points:
            orig = getattr(cls, name)
            self._saved.append((cls, name, orig))
            setattr(cls, name, self._wrap(f"{cls.__name__}.{name}", orig))
        return self

    def __exit__(self, *exc: object) -> None:
        for cls, name, orig in self._saved:
            setattr(cls, name, orig)

    def _wrap(self, key: str, fn):  # noqa: ANN001, ANN202 - a benchmark's shim
        self.calls[key], self.time_s[key] = 0, 0.0

        @functools.wraps(fn)
        def timed(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
            if self.depth:
                return fn(*args, **kwargs)
            self.depth += 1
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.time_s[key] += time.perf_counter() - t0
                self.calls[key] += 1
                self.depth -= 1
        return timed


def per_call_ms(fn, n: int) -> float:  # noqa: ANN001
    fn()
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n * 1e3


def batch_costs(p: ModelParams, batches: list[int], h_s: float, n: int) -> None:
    """Per-call and per-case cost (ms) of the model calls for ensembles of B copies of ``p``."""
    print(f"\nper-call cost at a fixed state near the start (h = {h_s * 1e3:g} ms), "
          f"ms per call | ms per case")
    print(f"{'B':>4}  {'rhs (3 stages)':>16}  {'jacobian':>16}  {'stage_system':>16}  "
          f"{'stage_solve':>16}")
    rng = np.random.default_rng(0)
    for B in batches:
        chains = [Chain(p) for _ in range(B)]
        ens = ChainEnsemble(chains)
        alg = StageNewton(ens)
        y = np.stack([ch.initial_state() for ch in chains])
        y = y + 1e-3 * rng.standard_normal(y.shape)
        idx = np.arange(B)
        t = np.full(B, 0.3)
        tt = t[:, None] + h_s * C_NODES
        Y = np.repeat(y[:, None, :], 3, axis=1)
        J = alg.jacobian(t, y, idx)
        Ah = np.repeat(A_INV[None] / h_s, B, axis=0)
        hA = np.repeat(h_s * A[None], B, axis=0)
        s = alg.stage_system(J, Ah, hA, tt, Y, idx)
        R = ens.rhs(tt, Y, idx)
        costs = [per_call_ms(lambda: ens.rhs(tt, Y, idx), n),
                 per_call_ms(lambda: alg.jacobian(t, y, idx), max(n // 3, 1)),
                 per_call_ms(lambda: alg.stage_system(J, Ah, hA, tt, Y, idx), max(n // 3, 1)),
                 per_call_ms(lambda: alg.stage_solve(s, R), n)]
        print(f"{B:>4}  " + "  ".join(f"{c:7.3f} | {c / B:6.3f}" for c in costs))


def scipy_steps(p: ModelParams, window_s: float) -> None:
    """Steps over (0, window_s) from rest: this solver against scipy's Radau."""
    from scipy.integrate import solve_ivp

    ch = Chain(p)
    y0, atol = ch.initial_state(), absolute_tolerances(ch, p.atol_scale)
    print(f"\nsteps over (0, {window_s:g} s) from rest, rtol {p.rtol:g}")
    res = simulate_case(p, t_end_s=window_s)
    st = res.stats
    print(f"  eelpipe (stage Newton)          {st['n_steps']:6.0f} steps, "
          f"{st['n_rejected']:.0f} rejected, {st['n_newton_fail']:.0f} Newton failures")
    for name, jac in (("structured Jacobian", ch.jac), ("finite-difference Jacobian", None)):
        t0 = time.perf_counter()
        sol = solve_ivp(ch.rhs, (0.0, window_s), y0, method="Radau", rtol=p.rtol, atol=atol,
                        jac=jac)
        print(f"  scipy Radau, {name:<26} {sol.t.size - 1:6d} steps, {sol.nlu} LU, "
              f"{sol.nfev} RHS ({time.perf_counter() - t0:.1f} s)")


def job_split(job: int, n_cases: int | None) -> None:
    """The layer split of (the first ``n_cases`` cases of) full-study simulate job ``job``."""
    from bench_job_runtime import full_study_jobs

    from eelpipe.model.params import parse_case_id
    from eelpipe.run import integrate

    ids = full_study_jobs()[job][:n_cases]
    params = [ModelParams().replace(**parse_case_id(i)) for i in ids]
    freqs = sorted({p.freq_Hz for p in params})
    # the run protocol's per-step bookkeeping, besides the model layer's entry points
    points = [*ENTRY_POINTS, (integrate._CaseRun, "after_step")]
    with LayerTimer(points) as timer:
        t0 = time.perf_counter()
        results = integrate.simulate_cases(params)
        run_s = time.perf_counter() - t0
    steps = [r.stats["n_steps"] for r in results]
    print(f"\nfull-study job {job}: {len(ids)} cases at f = {freqs} Hz as one ensemble, "
          f"{sum(steps):.0f} steps (longest case {max(steps):.0f}); {run_s:.2f} s "
          f"(calcium tables included)")
    print(f"  {'call':<28} {'calls':>7} {'s':>7} {'share':>6}")
    for key in timer.calls:
        print(f"  {key:<28} {timer.calls[key]:7d} {timer.time_s[key]:7.2f} "
              f"{timer.time_s[key] / run_s:6.1%}")
    rest_s = run_s - sum(timer.time_s.values())
    print(f"  {'the rest (solver, tables)':<28} {'':>7} {rest_s:7.2f} {rest_s / run_s:6.1%}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="a ModelParams change from the defaults (the baseline); repeatable")
    ap.add_argument("--batch", type=int, nargs="*", default=[1, 8, 32])
    ap.add_argument("--repeat", type=int, default=3, help="fresh processes per timing")
    ap.add_argument("--calls", type=int, default=300, help="calls per per-call timing")
    ap.add_argument("--out", default="/tmp/bench_step_parts.nc")
    ap.add_argument("--job", type=int, default=None, metavar="J",
                    help="also split full-study simulate job J (0-11) as one ensemble")
    ap.add_argument("--job-cases", type=int, default=None, metavar="N",
                    help="only the first N cases of that job")
    ap.add_argument("--scipy-window", type=float, default=None, metavar="S",
                    help="also count the steps over (0, S) s against scipy's Radau")
    args = ap.parse_args()
    from eelpipe.commands.simulate import set_changes

    p = ModelParams().replace(**set_changes(args.set))

    start_s = min_of(args.repeat, [PY, "-c", "pass"])[0]
    imports_s = min_of(args.repeat, [PY, "-c", SIM_IMPORTS])[0]
    with threadpool_limits(limits=1, user_api="blas"):
        ch = Chain(p)              # builds (and memoises) the calcium table, warms up the imports
        lags = np.concatenate([ch.lag_L, ch.lag_R])
        t0 = time.perf_counter()
        CalciumTable(lags, p)      # the same table built afresh, as a fresh process does
        table_s = time.perf_counter() - t0
        with LayerTimer() as timer:
            t0 = time.perf_counter()
            res = simulate_case(p)
            integ_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        io.write_case(casedata.build_case(res), args.out)
        write_s = time.perf_counter() - t0
        st = res.stats

    print(f"case: E = {p.E_Pa:g} Pa, D = {p.D:g}, f = {p.freq_Hz:g} Hz, N = {p.n_links}; "
          f"status {res.status}, {st['n_steps']:.0f} steps ({st['n_rejected']:.0f} rejected, "
          f"{st['n_newton_fail']:.0f} Newton failures), {st['nlu']:.0f} LU, "
          f"{st['nfev']:.0f} RHS (stage) evaluations, t_end {res.t[-1]:.3f} s")
    print("\nfresh process, fixed costs (s, min over repeats)")
    print(f"  interpreter start-up                 {start_s:6.3f}")
    print(f"  imports of a simulate job (incl. start-up) {imports_s:6.3f}")
    print(f"  calcium table (Chain(p))             {table_s:6.3f}")
    print(f"  build and write the case file        {write_s:6.3f}")
    layer_s = sum(timer.time_s.values())
    print(f"\nthe integration in this process (calcium table already built): {integ_s:.3f} s")
    print(f"  {'model-layer call':<28} {'calls':>7} {'s':>7} {'ms/call':>8} {'share':>6}")
    for key in timer.calls:
        n, s = timer.calls[key], timer.time_s[key]
        if n:
            print(f"  {key:<28} {n:7d} {s:7.3f} {s / n * 1e3:8.3f} {s / integ_s:6.1%}")
    print(f"  {'model layer, all':<28} {sum(timer.calls.values()):7d} {layer_s:7.3f} "
          f"{'':>8} {layer_s / integ_s:6.1%}")
    print(f"  {'solver and run protocol':<28} {'':>7} {integ_s - layer_s:7.3f} "
          f"{'':>8} {(integ_s - layer_s) / integ_s:6.1%}")
    fixed_s = imports_s + table_s + write_s
    print(f"\na fresh `eelpipe simulate` of this case ~ {fixed_s + integ_s:.2f} s "
          f"(fixed {fixed_s:.2f} + integration {integ_s:.2f}); a 2 s budget leaves "
          f"{2.0 - fixed_s:.2f} s for the integration, "
          f"{(2.0 - fixed_s) / st['n_steps'] * 1e3:.2f} ms per step at this step count "
          f"(now {integ_s / st['n_steps'] * 1e3:.2f})")
    with threadpool_limits(limits=1, user_api="blas"):
        batch_costs(p, args.batch, 0.01, args.calls)
        if args.job is not None:
            job_split(args.job, args.job_cases)
        if args.scipy_window:
            scipy_steps(p, args.scipy_window)


if __name__ == "__main__":
    main()
