"""Convergence of the steady metrics in the solver tolerances and in the number of links N.

Prints one JSON line per run (case, settings, status, end time, steps, wall s, U, V_disp, eta,
zeta) and, at the end, each run's U relative to the case's reference run. Asserts nothing; the
results are quoted in docs/model-choices.md (§4, items 3 and 6).

    python scripts/convergence_study.py tolerance               # baseline, f = 0.5, 2, 5 Hz, ...
    python scripts/convergence_study.py tolerance --cases baseline
    python scripts/convergence_study.py resolution --n-links 40 55 70 100
    python scripts/convergence_study.py resolution --n-links 20 40 100 --set inertia=slice
    python scripts/convergence_study.py sample results/tables/cases.csv --n 16

``sample`` reruns a seeded random sample of the ``ok`` and ``buckled`` rows of a ``cases.csv``
written by an earlier sweep (for instance by an older MODEL_VERSION) with the current code, and compares the
steps and U row by row (the reference is the old row).

``tolerance`` runs every case with (a) the default tolerances, (b) the velocity atol floors of
MODEL_VERSION <= 3 (1e-7 m/s and rad/s) and (c) a tight reference, rtol = 1e-5 with every atol
100x smaller than the defaults (``atol_scale`` = 0.01). ``resolution`` runs the baseline to its
steady state at each N (properties re-sampled at the new link centres and joints); the reference
is the largest N. Runs from rest to the steady state; a tight f = 0.5 Hz run takes ~4 min.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import json
import os
import random
import time
from unittest import mock

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from eelpipe.model.params import ModelParams
from eelpipe.results import casedata
from eelpipe.run import integrate

CASES = {
    "baseline": {},
    "f0.5": {"freq_Hz": 0.5},
    "f2": {"freq_Hz": 2.0},
    "f5": {"freq_Hz": 5.0},
    "E1MPa_D0.1": {"E_Pa": 1.0e6, "D": 0.1},
}
OLD_FLOORS = {"ATOL_VELOCITY_M_S": 1e-7, "ATOL_ANGULAR_VELOCITY_RAD_S": 1e-7}


def run(case: str, label: str, floors: dict[str, float] | None = None, **kw) -> dict:
    p = ModelParams().replace(**CASES.get(case, {}), **kw)
    with mock.patch.multiple(integrate, **floors) if floors else contextlib.nullcontext():
        t0 = time.perf_counter()
        res = integrate.simulate_case(p)
        wall = time.perf_counter() - t0
    ds = casedata.build_dataset(res)
    row = {"case": case, "run": label, "status": res.status, "t_end_s": res.stats["t_end_s"],
           "steps": int(res.stats["n_steps"]), "wall_s": round(wall, 1),
           "U": float(ds.speed_BL_per_s), "V_disp": float(ds.wave_speed_disp_BL_per_s),
           "eta": float(ds.efficiency), "zeta": float(ds.traveling_index)}
    print(json.dumps(row), flush=True)
    return row


def sample(cases_csv: str, n_ok: int, n_buckled: int, seed: int) -> None:
    with open(cases_csv, newline="") as fh:
        old = list(csv.DictReader(fh))
    rng = random.Random(seed)
    ok = [r for r in old if r["status"] == "ok"]
    buckled = [r for r in old if r["status"] == "buckled"]
    picked = rng.sample(ok, min(n_ok, len(ok))) + rng.sample(buckled, min(n_buckled, len(buckled)))
    print("case                                  status old -> new  steps old -> new  "
          "t_end old / new s   U old -> new (BL/s)   new/old - 1")
    for r in picked:
        kw = {"E_Pa": float(r["E_Pa"]), "D": float(r["D"]), "freq_Hz": float(r["freq_Hz"]),
              "mu_b_Pa_s": float(r["mu_Pa_s"]), "n_links": int(r["n_links"]),
              "fluid": r["fluid"] == "True"}
        res = integrate.simulate_case(ModelParams().replace(**kw))
        U = float(casedata.build_dataset(res).speed_BL_per_s)
        U0 = float(r["speed_BL_per_s"] or "nan")
        print(f"{r['case_id']:<37} {r['status']:>8} -> {res.status:<8} "
              f"{int(float(r['n_steps'])):>6} -> {int(res.stats['n_steps']):<6} "
              f"{float(r['t_end_s']):>7.2f} / {res.stats['t_end_s']:<7.2f} "
              f"{U0:.5f} -> {U:.5f}   {U / U0 - 1:+.1e}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="what", required=True)
    t = sub.add_parser("tolerance")
    t.add_argument("--cases", nargs="*", default=list(CASES), choices=list(CASES))
    r = sub.add_parser("resolution")
    r.add_argument("--n-links", nargs="*", type=int, default=[40, 55, 70, 100])
    r.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a model parameter for every run (e.g. inertia=slice), repeatable")
    sm = sub.add_parser("sample")
    sm.add_argument("cases_csv")
    sm.add_argument("--n", type=int, default=16, help="ok cases to rerun")
    sm.add_argument("--n-buckled", type=int, default=6, help="buckled cases to rerun")
    sm.add_argument("--seed", type=int, default=20261213)
    args = ap.parse_args()
    rows = []
    if args.what == "sample":
        return sample(args.cases_csv, args.n, args.n_buckled, args.seed)
    if args.what == "tolerance":
        for case in args.cases:
            ref = run(case, "tight", rtol=1e-5, atol_scale=1e-2)
            rows += [ref, run(case, "default"), run(case, "old_floors", OLD_FLOORS)]
    else:
        from eelpipe.model.params import coerce

        extra = {}
        for item in args.set:
            name, _, text = item.partition("=")
            extra[name] = coerce(name, text)
        for n in sorted(args.n_links):
            rows.append(run("baseline", f"N={n}", n_links=n, **extra))
    print("\ncase        run          steps   wall s   U (BL/s)    U / U_ref - 1")
    for row in rows:
        if args.what == "tolerance":
            ref = next(x for x in rows if x["case"] == row["case"] and x["run"] == "tight")
        else:
            ref = rows[-1]
        print(f"{row['case']:<11} {row['run']:<12} {row['steps']:>6} {row['wall_s']:>8} "
              f"{row['U']:.6f}  {row['U'] / ref['U'] - 1:+.2e}")


if __name__ == "__main__":
    main()
