"""What a simulate job's time is made of: a regression over finished workflow runs. Prints, asserts
nothing.

    python benchmarks/bench_job_shape.py RUN_DIR [RUN_DIR ...]

Each RUN_DIR is a clone in which ``snakemake -j2`` ran from nothing (its
``results/benchmarks/simulate/simsNNN.tsv`` and ``logs/simulate/simsNNN.log``), with any job
shape (``sim_jobs``, cost tables). A job's time (the benchmark's ``s``) is fitted by least squares
as

    T = c0 + c1 * (right-hand sides of its cases, thousands) + c2 * (LU factorisations, thousands)
          + c3 * (steps of its longest case, thousands) + an offset per run after the first,

with each case's counters (``nfev``, ``nlu``, ``n_steps`` of ``results/tables/cases.csv``, which
do not depend on the job a case ran in). ``c3`` is the ensemble's per-step overhead, paid until its
slowest case ends; ``c0`` a job's fixed cost; the run offsets absorb the machine's run-to-run
variation. Then, per run: the measured sum of job times and the model's without the offset, i.e.
what that job shape costs on the first run's machine.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_job_runtime import finished_run_jobs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", type=Path, help="clones with a finished full run")
    args = ap.parse_args(argv)
    counters: dict[str, tuple[float, float, float]] = {}
    jobs: list[tuple[int, list[str], float]] = []
    for r, run in enumerate(args.runs):
        with open(run / "results" / "tables" / "cases.csv", newline="") as fh:
            for row in csv.DictReader(fh):
                counters.setdefault(row["case_id"], (float(row["nfev"]), float(row["nlu"]),
                                                     float(row["n_steps"])))
        found = [(ids, t) for ids, t in finished_run_jobs(run).values() if ids]
        if not found:
            print(f"{run}: no simulate job benchmarks", file=sys.stderr)
            return 2
        jobs += [(r, ids, t) for ids, t in found]
    n_runs = len(args.runs)
    X, y = [], []
    for r, ids, t in jobs:
        c = np.array([counters[i] for i in ids])
        X.append([1.0, c[:, 0].sum() / 1e3, c[:, 1].sum() / 1e3, c[:, 2].max() / 1e3]
                 + [1.0 if r == k else 0.0 for k in range(1, n_runs)])
        y.append(t)
    A, b = np.array(X), np.array(y)
    coef, *_ = np.linalg.lstsq(A, b, rcond=None)
    resid = b - A @ coef
    r2 = 1.0 - float(resid @ resid) / float(((b - b.mean()) ** 2).sum())
    names = ["c0 per job (s)", "c1 per 1000 rhs (s)", "c2 per 1000 LU (s)",
             "c3 per 1000 steps of the longest case (s)"] + [
        f"offset of run {k + 1} per job (s)" for k in range(1, n_runs)]
    print(f"{len(jobs)} jobs from {n_runs} run(s): R^2 {r2:.3f}, largest residual "
          f"{np.abs(resid).max():.1f} s")
    for name, value in zip(names, coef, strict=True):
        print(f"  {name:44s} {value:8.3f}")
    print("run\tjobs\tmeasured_s\tmodel_without_offset_s\tlongest_case_part_s\tfixed_part_s")
    for r, run in enumerate(args.runs):
        sel = np.array([jr == r for jr, _i, _t in jobs])
        model = A[sel][:, :4] @ coef[:4]
        print(f"{run}\t{sel.sum()}\t{b[sel].sum():.0f}\t{model.sum():.0f}\t"
              f"{(A[sel][:, 3] * coef[3]).sum():.0f}\t{sel.sum() * coef[0]:.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
