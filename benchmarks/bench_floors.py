"""Velocity tolerance floors: Newton iterations against the error they leave, side by side.

The integrator's absolute tolerance floors on the first link's velocity and on the link angular
velocities (``eelpipe.run.integrate.absolute_tolerances``) set most of the step sizes. This
benchmark runs the same seeded sample of the full config's cases from rest to a fixed end time
(no speed restart, no steady stop, so that every variant integrates exactly the same problem)
with several floor settings and with a tight reference (``rtol`` 2e-4, ``atol_scale`` 0.2), and
prints per variant the Newton iterations and solver steps summed over the sample (the cost:
a Newton iteration is one right-hand side at three stages and, mostly, one stage system) and
the largest and median |U / U_tight - 1| of the last cycle's speed, per variant and per
frequency band. Asserts nothing.

Variants (``--variants``, any of):

* ``package``: the installed package's own floors (1.5e-4 m/s and 1.5e-3 rad/s at every
  frequency, MODEL_VERSION 8);
* ``x3``, ``x10``: those times 3 or 10 at every frequency;
* ``per_hz_1``: 1.5e-4 m/s and 1.5e-3 rad/s per Hz of the tail-beat frequency f (the package's
  floors at 1 Hz, half of them at 0.5 Hz, five times them at 5 Hz);
* ``per_hz_05``: 3e-4 m/s and 3e-3 rad/s per Hz (the package's floors at 0.5 Hz, ten times them
  at 5 Hz).

What these variants did is in docs/model-choices.md §11: the floors set most of the steps, and
``per_hz_1`` as the default moved the soft bodies at 3.5-5 Hz of the full config low by about 3 %
against tight runs.

    python benchmarks/bench_floors.py                          # 24 cases, seed 0, 6 s
    python benchmarks/bench_floors.py -n 48 --seed 1 --t-end 4 --variants package per_hz_1

Each variant runs as two ensemble processes, one per core, BLAS single-threaded. The machine is
shared: compare the iteration counts (deterministic) rather than the printed core seconds.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
import subprocess
import sys
import time
from pathlib import Path

os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ["OMP_NUM_THREADS"] = "1"

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sweep import full_config_cases

TIGHT = {"rtol": 2e-4, "atol_scale": 0.2}
#: (velocity floor m/s, angular velocity floor rad/s, per Hz?) of each variant; None = package
VARIANTS = {
    "package": None,
    "x3": (4.5e-4, 4.5e-3, False),
    "x10": (1.5e-3, 1.5e-2, False),
    "per_hz_1": (1.5e-4, 1.5e-3, True),
    "per_hz_05": (3.0e-4, 3.0e-3, True),
}

WORKER = """
import csv, json, sys, time
from eelpipe.model.params import ModelParams, parse_case_id
from eelpipe.results import casedata, io
from eelpipe.run import integrate
floors, t_end, extra = sys.argv[1], float(sys.argv[2]), json.loads(sys.argv[3])
cases = sys.argv[4:]
if floors != "package":
    v, w, per_hz = floors.split(",")
    v, w, per_hz = float(v), float(w), per_hz == "1"
    package_floors = integrate.absolute_tolerances
    def absolute_tolerances(chain, scale=1.0):
        atol = package_floors(chain, scale)
        nq, f = chain.nq, (chain.p.freq_Hz if per_hz else 1.0)
        atol[nq:nq + 2] = v * f * scale
        atol[nq + 2:2 * nq] = w * f * scale
        return atol
    integrate.absolute_tolerances = absolute_tolerances
params = [ModelParams(**parse_case_id(c), **extra) for c in cases]
t0 = time.process_time()
res = integrate.simulate_cases(params, t_end_s=t_end)
core = time.process_time() - t0
out = csv.writer(sys.stdout)
for c, r in zip(cases, res):
    m = io.scalar_metrics(casedata.build_case(r))
    out.writerow([c, r.status, m.get("speed_BL_per_s"), r.stats["n_newton_iter"],
                  r.stats["n_steps"]])
print("core", core)
"""


def run_variant(floors: str, cases: list[str], t_end: float, tight: bool = False,
                ) -> tuple[dict[str, dict], float]:
    """The cases in two processes; per case {U, iters, steps}, and the summed core seconds."""
    halves = [cases[0::2], cases[1::2]]
    procs = [subprocess.Popen([sys.executable, "-c", WORKER, floors, str(t_end),
                               json.dumps(TIGHT if tight else {}), *h],
                              stdout=subprocess.PIPE, text=True)
             for h in halves if h]
    rows: dict[str, dict] = {}
    core = 0.0
    for pr in procs:
        stdout, _ = pr.communicate()
        if pr.returncode:
            raise SystemExit(f"worker for {floors} failed")
        for line in stdout.splitlines():
            if line.startswith("core "):
                core += float(line.split()[1])
                continue
            c, status, U, iters, steps = next(csv.reader(io.StringIO(line)))
            rows[c] = {"status": status, "U": float(U) if U not in ("", "None") else np.nan,
                       "iters": float(iters), "steps": float(steps)}
    return rows, core


def floors_arg(name: str) -> str:
    spec = VARIANTS[name]
    return "package" if spec is None else f"{spec[0]},{spec[1]},{int(spec[2])}"


def main(argv: list[str] | None = None) -> int:
    from eelpipe.model.params import parse_case_id

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-n", type=int, default=24, help="cases in the sample (default 24)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--t-end", type=float, default=6.0, help="simulated seconds from rest")
    ap.add_argument("--variants", nargs="+", default=["package", "per_hz_1", "per_hz_05"],
                    choices=sorted(VARIANTS))
    args = ap.parse_args(argv)
    everything = full_config_cases()
    rng = np.random.default_rng(args.seed)
    sample = sorted(rng.choice(everything, size=min(args.n, len(everything)), replace=False))
    print(f"sample: {len(sample)} of the full config's {len(everything)} cases (seed "
          f"{args.seed}), {args.t_end:g} s from rest; reference rtol {TIGHT['rtol']}, "
          f"atol_scale {TIGHT['atol_scale']} with the package's floors")
    t0 = time.perf_counter()
    ref, ref_core = run_variant("package", sample, args.t_end, tight=True)
    print(f"reference: {time.perf_counter() - t0:.1f} s wall, {ref_core:.1f} core s")
    freq = {c: parse_case_id(c)["freq_Hz"] for c in sample}
    bands = [("f <= 1 Hz", 0.0, 1.0), ("1 < f <= 3 Hz", 1.0, 3.0), ("f > 3 Hz", 3.0, 99.0)]
    print(f"{'variant':<10} {'iterations':>10} {'steps':>7} {'core s':>7} "
          f"{'max|dU|/U':>10} {'median':>8}   " + "   ".join(f"{b[0]}: max" for b in bands))
    for name in args.variants:
        rows, core = run_variant(floors_arg(name), sample, args.t_end)
        err = {c: abs(rows[c]["U"] / ref[c]["U"] - 1.0) for c in sample
               if np.isfinite(rows[c]["U"]) and np.isfinite(ref[c]["U"]) and ref[c]["U"] > 0}
        e = np.array(list(err.values()))
        per_band = []
        for _, lo, hi in bands:
            eb = [err[c] for c in err if lo < freq[c] <= hi]
            per_band.append(f"{max(eb):.1e}" if eb else "-")
        print(f"{name:<10} {sum(r['iters'] for r in rows.values()):10.0f} "
              f"{sum(r['steps'] for r in rows.values()):7.0f} {core:7.1f} {e.max():10.2e} "
              f"{np.median(e):8.1e}   " + "   ".join(f"{x:>14}" for x in per_band))
        changed = [c for c in sample if rows[c]["status"] != ref[c]["status"]]
        if changed:
            print(f"    status differs from the reference: {', '.join(changed)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
