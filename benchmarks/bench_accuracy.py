"""How accurate the package's speeds are across the full config, and what a tolerance change
buys: steady runs side by side with tight runs, per stiffness band. Prints tables, asserts
nothing.

Each case of a seeded sample of ``config/config.yaml`` (``-k`` cases from each stiffness band:
E <= 21 kPa "soft", <= 110 kPa "mid", above "stiff"; plus any ``--cases``) runs as the workflow
runs it, from rest through the speed restarts to the steady stop, once per variant and once
tight (``rtol`` 2e-4, ``atol_scale`` 0.2: five times tighter). Per variant and band it prints
the mean and largest |U / U_tight - 1| of the steady speed, the solver steps, the Newton
iterations and the summed core seconds of the integrations, and how many statuses differ from
the tight runs.

Variants (``--variants``, any of):

* ``package``: the installed package as it is;
* ``omega_x3``, ``omega_x10``: the angular-velocity floor of the absolute tolerances
  (``eelpipe.run.integrate.ATOL_ANGULAR_VELOCITY_RAD_S``, 1.5e-3 rad/s) times 3 or 10;
* ``rtol_5e-4``: ``rtol`` 5e-4 instead of 1e-3;
* ``rtol_5e-4_omega_x10``: both.

What it showed on 2026-12-20 (docs/model-choices.md §12): MODEL_VERSION 8 spends its tolerance
unevenly, stiff bodies within 0.04 % of the tight runs on average and soft ones 0.6 % (up to 3 %);
``omega_x10`` takes 0.64x the steps and 0.70x the Newton iterations, and the soft bodies' errors
grow. A sample can mislead both ways: on the full config, ``rtol`` 3e-4 with a looser floor took
0.68x the steps but 1.01x the job time, and biased some stiff 5 Hz bodies by ~1 % (§12.5).

    python benchmarks/bench_accuracy.py                      # 12 per band, seed 0 (~12 min)
    python benchmarks/bench_accuracy.py -k 4 --variants package omega_x10
    python benchmarks/bench_accuracy.py -k 0 --cases E6000_D0.03_f4.5_mu3000_N40_water

Two worker processes, one case at a time each, BLAS single-threaded. The machine is shared:
compare steps and iterations (deterministic) more than the core seconds.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from multiprocessing import Pool
from pathlib import Path
from unittest import mock

os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ["OMP_NUM_THREADS"] = "1"

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sweep import full_config_cases

TIGHT = {"rtol": 2e-4, "atol_scale": 0.2}
#: per variant: (module constants of eelpipe.run.integrate it multiplies, name -> factor;
#: ModelParams it sets, name -> value)
VARIANTS: dict[str, tuple[dict[str, float], dict[str, float]]] = {
    "package": ({}, {}),
    "omega_x3": ({"ATOL_ANGULAR_VELOCITY_RAD_S": 3.0}, {}),
    "omega_x10": ({"ATOL_ANGULAR_VELOCITY_RAD_S": 10.0}, {}),
    "rtol_5e-4": ({}, {"rtol": 5e-4}),
    "rtol_5e-4_omega_x10": ({"ATOL_ANGULAR_VELOCITY_RAD_S": 10.0}, {"rtol": 5e-4}),
}
#: stiffness bands (upper E bound in Pa, name)
BANDS = ((2.1e4, "soft"), (1.1e5, "mid"), (np.inf, "stiff"))


def scaled_constants(module, factors: dict[str, float]):
    """The module constants ``factors`` names multiplied by their factors while the context is
    open, restored after (``unittest.mock.patch.multiple``; nothing for no factors)."""
    if not factors:
        return contextlib.nullcontext()
    return mock.patch.multiple(module, **{n: getattr(module, n) * f for n, f in factors.items()})


def band_of(E_Pa: float) -> str:
    return next(name for top, name in BANDS if E_Pa <= top)


def run_case(job: tuple[str, str, bool]) -> dict:
    """One steady run of a case in this worker: (case id, variant, tight?) -> its figures."""
    cid, variant, tight = job
    from eelpipe.model.params import ModelParams, parse_case_id
    from eelpipe.results import casedata, io
    from eelpipe.run import integrate

    factors, settings = VARIANTS[variant]
    p = ModelParams().replace(**parse_case_id(cid)).replace(**settings)
    if tight:
        p = p.replace(**TIGHT)
    with scaled_constants(integrate, factors):
        t0 = time.process_time()
        res = integrate.simulate_case(p)
        core_s = time.process_time() - t0
    m = io.scalar_metrics(casedata.build_case(res))
    return {"case": cid, "status": res.status, "U": m.get("speed_BL_per_s", np.nan),
            "steps": res.stats["n_steps"], "iters": res.stats["n_newton_iter"],
            "t_end_s": res.stats["t_end_s"], "core_s": core_s}


def sample(k: int, seed: int, extra: list[str]) -> list[str]:
    from eelpipe.model.params import parse_case_id

    cases = full_config_cases()
    rng = np.random.default_rng(seed)
    out: list[str] = []
    for _, name in BANDS:
        pool = [c for c in cases if band_of(parse_case_id(c)["E_Pa"]) == name]
        out += [pool[i] for i in sorted(rng.choice(len(pool), min(k, len(pool)), replace=False))]
    return list(dict.fromkeys(out + extra))


def main(argv: list[str] | None = None) -> int:
    from eelpipe.model.params import parse_case_id

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-k", type=int, default=12, help="cases per stiffness band (default 12)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cases", nargs="*", default=[], metavar="CASE_ID",
                    help="further case ids to include")
    ap.add_argument("--variants", nargs="+", default=["package", "omega_x10"],
                    choices=sorted(VARIANTS))
    args = ap.parse_args(argv)
    cases = sample(args.k, args.seed, args.cases)
    if not cases:
        ap.error("no cases: give -k > 0 or --cases")
    print(f"{len(cases)} cases (seed {args.seed}); tight = {TIGHT}", flush=True)
    with Pool(2) as pool:
        tight = {r["case"]: r for r in pool.map(run_case, [(c, "package", True) for c in cases],
                                                chunksize=1)}
        runs = {v: {r["case"]: r for r in pool.map(run_case, [(c, v, False) for c in cases],
                                                   chunksize=1)} for v in args.variants}

    band = {c: band_of(parse_case_id(c)["E_Pa"]) for c in cases}
    print(f"\n{'variant':10s} {'band':6s} {'n':>3s} {'mean|err|%':>10s} {'max|err|%':>9s} "
          f"{'steps':>8s} {'iters':>8s} {'core_s':>8s} {'status!=':>8s}")
    for v in ["tight", *args.variants]:
        res = tight if v == "tight" else runs[v]
        for _, name in (*BANDS, (None, "all")):
            sel = [c for c in cases if name in ("all", band[c])]
            if not sel:
                continue
            ok = [c for c in sel if tight[c]["status"] == "ok" and res[c]["status"] == "ok"]
            err = np.array([abs(res[c]["U"] / tight[c]["U"] - 1.0) * 100 for c in ok])
            print(f"{v:10s} {name:6s} {len(sel):3d} "
                  f"{(err.mean() if err.size else np.nan):10.3f} "
                  f"{(err.max() if err.size else np.nan):9.3f} "
                  f"{sum(res[c]['steps'] for c in sel):8.0f} "
                  f"{sum(res[c]['iters'] for c in sel):8.0f} "
                  f"{sum(res[c]['core_s'] for c in sel):8.1f} "
                  f"{sum(res[c]['status'] != tight[c]['status'] for c in sel):8d}")
    print("\nper case: U_tight (BL/s), then per variant U / U_tight - 1 (%) and steps")
    for c in cases:
        cells = " ".join(f"{(runs[v][c]['U'] / tight[c]['U'] - 1) * 100:+7.3f} "
                         f"{runs[v][c]['steps']:6.0f}" for v in args.variants)
        print(f"  {c:40s} {tight[c]['U']:8.5f} {cells}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
