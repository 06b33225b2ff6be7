"""Sweep throughput: a seeded sample of the full config's cases, three ways, side by side.

(a) ``per-process``: one ``eelpipe simulate`` process per case, two at a time (what
    ``snakemake -j2`` runs today: imports, calcium table and integration per job);
(b) ``ensemble``: the same cases split into two processes, each integrating its half with
    :func:`eelpipe.run.integrate.simulate_cases` (one ensemble per structure);
(c) ``from-rest`` (``--from-rest``): one process per case with ``speed_restarts = 0`` and the
    MODEL_VERSION 5 floors (``t_min_s = 12``, ``min_cycles = 20``): the runs that relax from
    rest, to show that the speed restart gives the same numbers. With ``--from-rest-python
    PY`` these runs use another interpreter, e.g. a MODEL_VERSION 5 checkout's venv
    (``git worktree add /tmp/mv5 9200941``, ``python -m venv``, ``pip install -e .``): then (c)
    is the previous code itself with its own defaults, side by side in the same invocation;
    ``--from-rest-src DIR`` does the same with this interpreter and ``PYTHONPATH=DIR/src``
    (a worktree of an older commit, no venv needed);
(e) ``ensemble-prev`` (``--ensemble-src DIR``): (b) with the package in DIR/src (PYTHONPATH), e.g. a
    worktree of the previous MODEL_VERSION, to compare two versions of the fast path side by side;
(d) ``long`` (``--long S``): every case from rest with no speed restart and no stop for S
    simulated seconds (ensembles in two processes): the converged reference the fast path and
    (c) are compared with. S = 60 leaves the slowest relaxing cases (time constants ~8 s)
    within ~1e-3 of their limit.

Prints wall time, core-seconds, cases per minute, the full config extrapolated to 2 cores, the
solver's work summed over the case files (steps, Newton iterations, LU factorisations,
right-hand sides: deterministic, so they compare across runs and machines), and per-case
agreement (max |dU|/U, |d eta|, |d zeta|, status changes) of (b) against (a) and of (a)
against (c). Asserts nothing.

    python benchmarks/bench_sweep.py                      # 48 cases, seed 0
    python benchmarks/bench_sweep.py -n 96 --seed 1 --from-rest
    python benchmarks/bench_sweep.py --long 60 --from-rest-src /tmp/mv5   # the issue's table
    python benchmarks/bench_sweep.py --no-per-process --ensemble-src /tmp/mv7 --long 60
        # against MODEL_VERSION 7 (git worktree add /tmp/mv7 7414def), each with its own model
    python benchmarks/bench_sweep.py --no-per-process --ensemble-src /tmp/mv7 \
        --set force_scaling=absolute --set duty=0.36 --set alpha_m_s_mm=0.4
        # the same, with this package integrating MODEL_VERSION 7's model: the solver alone

BLAS is pinned to one thread per process. The machine is shared: quote ratios measured in the
same run.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ["OMP_NUM_THREADS"] = "1"

import numpy as np

REPO = Path(__file__).resolve().parents[1]
FROM_REST = ["--set", "speed_restarts=0", "--set", "t_min_s=12", "--set", "min_cycles=20"]


def full_config_cases() -> list[str]:
    """Case ids of config/config.yaml, from a Snakemake dry run."""
    out = subprocess.run(["snakemake", "-n", "-p", "--forceall"], cwd=REPO,
                         capture_output=True, text=True, check=True).stdout
    return sorted(set(re.findall(r"results/cases/(E[^ ]+?)\.nc", out)))


def simulate_args(cid: str) -> list[str]:
    from eelpipe.model.params import fmt_num, parse_case_id

    p = parse_case_id(cid)
    args = ["--E-Pa", fmt_num(p["E_Pa"]), "--D", fmt_num(p["D"]), "--freq-Hz",
            fmt_num(p["freq_Hz"]), "--mu-Pa-s", fmt_num(p["mu_b_Pa_s"]), "--n-links",
            str(p["n_links"])]
    return args + ([] if p["fluid"] else ["--no-fluid"])


def per_process(cases: list[str], out: Path, extra: list[str],
                python: str = sys.executable, src: str | None = None) -> tuple[float, float]:
    """Two workers, one ``eelpipe simulate`` process per case; (wall s, core s). ``src``: run
    the package found there (PYTHONPATH) instead of the installed one."""
    env = dict(os.environ, **({"PYTHONPATH": src} if src else {}))

    def one(cid: str) -> float:
        t0 = time.perf_counter()
        subprocess.run([python, "-m", "eelpipe.cli", "simulate", *simulate_args(cid),
                        *extra, "--quiet", "--out", str(out / f"{cid}.nc")], check=True,
                       capture_output=True, env=env)
        return time.perf_counter() - t0

    t0 = time.perf_counter()
    with ThreadPoolExecutor(2) as ex:
        core = sum(ex.map(one, cases))
    return time.perf_counter() - t0, core


ENSEMBLE_SCRIPT = """
import sys, time
from pathlib import Path
from threadpoolctl import threadpool_limits
try:                                   # the package's layout since 2026-12-19
    from eelpipe.results import casedata, io
    from eelpipe.run.integrate import simulate_cases
    from eelpipe.model.params import ModelParams, parse_case_id
    build_case = casedata.build_case
except ImportError:                    # the flat layout before it (MODEL_VERSION 7, early 8)
    from eelpipe import io
    from eelpipe.integrate import simulate_cases
    from eelpipe.params import ModelParams, parse_case_id
    build_case = io.build_case
import json
out = Path(sys.argv[1]); t_end = float(sys.argv[2]) or None; changes = json.loads(sys.argv[3])
cases = sys.argv[4:]
extra = dict(changes, **({"speed_restarts": 0} if t_end else {}))
t0 = time.perf_counter()
with threadpool_limits(limits=1, user_api="blas"):
    res = simulate_cases([ModelParams(**parse_case_id(c), **extra) for c in cases], t_end_s=t_end)
    for c, r in zip(cases, res):
        io.write_case(build_case(r), out / f"{c}.nc")
print(time.perf_counter() - t0)
"""


def ensemble(cases: list[str], out: Path, t_end_s: float = 0.0,
             src: str | None = None, changes: dict | None = None) -> tuple[float, float]:
    """The cases in two processes of one ensemble run each; (wall s, core s). ``t_end_s`` > 0:
    from rest to that fixed end time, no speed restart (the long reference (d)); ``src``: the
    package found there (PYTHONPATH) instead of the installed one; ``changes``: parameter
    changes of every case (``--set``)."""
    env = dict(os.environ, **({"PYTHONPATH": src} if src else {}))
    halves = [cases[0::2], cases[1::2]]
    t0 = time.perf_counter()
    procs = [subprocess.Popen([sys.executable, "-c", ENSEMBLE_SCRIPT, str(out), str(t_end_s),
                               json.dumps(changes or {}), *h],
                              stdout=subprocess.PIPE, text=True, env=env) for h in halves if h]
    core = 0.0
    for pr in procs:
        stdout, _ = pr.communicate()
        if pr.returncode:
            raise SystemExit("ensemble process failed")
        core += float(stdout.split()[-1])
    return time.perf_counter() - t0, core


#: the solver's work counters of a case file (deterministic, unlike the times)
WORK_COUNTERS = ("n_steps", "n_newton_iter", "nlu", "nfev")


def metrics(folder: Path, cases: list[str]) -> dict[str, dict]:
    from eelpipe.results import io

    rows = {}
    for c in cases:
        ds = io.read_case(folder / f"{c}.nc")
        m = io.scalar_metrics(ds)
        rows[c] = {"status": ds.attrs["status"], "U": m.get("speed_BL_per_s"),
                   "eta": m.get("efficiency"), "zeta": m.get("traveling_index"),
                   "t_end": float(ds.attrs["t_end_s"])}
        for k in WORK_COUNTERS:
            rows[c][k] = float(ds.attrs.get(k, np.nan))
    return rows


def agreement(a: dict, b: dict, label: str) -> None:
    dU, de, dz, changed = [], [], [], []
    for c in a:
        if a[c]["status"] != b[c]["status"]:
            changed.append(f"{c}: {b[c]['status']} -> {a[c]['status']}")
            continue
        if a[c]["U"] is None or b[c]["U"] is None or not np.isfinite(a[c]["U"]):
            continue
        dU.append(abs(a[c]["U"] - b[c]["U"]) / max(abs(b[c]["U"]), 1e-4))
        de.append(abs(a[c]["eta"] - b[c]["eta"]))
        dz.append(abs(a[c]["zeta"] - b[c]["zeta"]))
    print(f"  {label}: {len(dU)} cases with metrics; max |dU|/U = {max(dU, default=0):.2e}, "
          f"max |d eta| = {max(de, default=0):.2e}, max |d zeta| = {max(dz, default=0):.2e}; "
          f"status changes: {len(changed)}")
    for line in changed:
        print("    " + line)
    worst = sorted((c for c in a if c not in [x.split(":")[0] for x in changed]
                    and a[c]["U"] is not None and b[c]["U"] is not None
                    and np.isfinite(a[c]["U"]) and abs(a[c]["U"] - b[c]["U"])
                    > 5e-3 * max(abs(b[c]["U"]), 1e-4)),
                   key=lambda c: -abs(a[c]["U"] / b[c]["U"] - 1))
    for c in worst:
        print(f"    |dU|/U > 5e-3: {c}: U {a[c]['U']:.5f} (t_end {a[c]['t_end']:.1f} s) vs "
              f"{b[c]['U']:.5f} (t_end {b[c]['t_end']:.1f} s)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-n", type=int, default=48, help="cases in the sample (default 48)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--from-rest", action="store_true", help="also run (c), the slow baseline")
    ap.add_argument("--from-rest-python", metavar="PY",
                    help="run (c) with this interpreter and its own defaults (e.g. a "
                    "MODEL_VERSION 5 checkout's venv)")
    ap.add_argument("--from-rest-src", metavar="DIR",
                    help="run (c) with this interpreter and the package in DIR/src (e.g. a "
                    "worktree of the MODEL_VERSION 5 commit 9200941) with its own defaults")
    ap.add_argument("--ensemble-src", metavar="DIR",
                    help="also run (e): the ensembles with the package in DIR/src (e.g. a "
                    "worktree of the previous MODEL_VERSION)")
    ap.add_argument("--long", type=float, default=0.0, metavar="S",
                    help="also run (d): every case S simulated seconds from rest, no restart, "
                    "no stop (the converged reference)")
    ap.add_argument("--no-per-process", action="store_true",
                    help="skip (a) (then (b) is compared with (c))")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="a parameter change for this package's ensembles (b) and the long "
                    "reference (d), repeatable: e.g. another MODEL_VERSION's model, so that (b) "
                    "and (e) integrate the same equations")
    args = ap.parse_args()
    from eelpipe.commands.simulate import set_changes
    from eelpipe.model.params import ParameterError

    try:
        changes = set_changes(args.set)
    except ParameterError as exc:
        ap.error(str(exc))
    if changes and not args.no_per_process:
        ap.error("--set applies to the ensembles only; add --no-per-process")
    everything = full_config_cases()
    rng = np.random.default_rng(args.seed)
    sample = sorted(rng.choice(everything, size=min(args.n, len(everything)), replace=False))
    n_full = len(everything)
    print(f"sample: {len(sample)} of the full config's {n_full} cases (seed {args.seed})")
    with tempfile.TemporaryDirectory() as tmp:
        dirs = {k: Path(tmp) / k for k in ("per-process", "ensemble", "ensemble-prev",
                                           "from-rest", "long")}
        for d in dirs.values():
            d.mkdir()
        timing = {}
        if not args.no_per_process:
            timing["per-process"] = per_process(sample, dirs["per-process"], [])
        timing["ensemble"] = ensemble(sample, dirs["ensemble"], changes=changes)
        if args.ensemble_src:
            timing["ensemble-prev"] = ensemble(sample, dirs["ensemble-prev"],
                                               src=str(Path(args.ensemble_src) / "src"))
        if args.from_rest_python:
            timing["from-rest"] = per_process(sample, dirs["from-rest"], [],
                                              python=args.from_rest_python)
        elif args.from_rest_src:
            timing["from-rest"] = per_process(sample, dirs["from-rest"], [],
                                              src=str(Path(args.from_rest_src) / "src"))
        elif args.from_rest:
            timing["from-rest"] = per_process(sample, dirs["from-rest"], FROM_REST)
        if args.long > 0:
            timing["long"] = ensemble(sample, dirs["long"], args.long, changes=changes)
        rows = {k: metrics(dirs[k], sample) for k in timing}
    print(f"{'path':<12} {'wall s':>8} {'core s':>8} {'cases/min':>10} {'full config, 2 cores':>22}"
          f" {'mean t_end s':>13}")
    for k, (wall, core) in timing.items():
        t_end = np.mean([r["t_end"] for r in rows[k].values()])
        print(f"{k:<12} {wall:8.1f} {core:8.1f} {60 * len(sample) / wall:10.1f} "
              f"{wall * n_full / len(sample) / 60:19.1f} min {t_end:13.2f}")
    print(f"{'path':<12} " + " ".join(f"{k:>14}" for k in WORK_COUNTERS)
          + "   (sums over the sample's case files)")
    for k in timing:
        sums = [sum(r[c] for r in rows[k].values()) for c in WORK_COUNTERS]
        print(f"{k:<12} " + " ".join(f"{v:14.0f}" for v in sums))
    for k, (wall, core) in timing.items():
        if k not in ("ensemble", "long"):
            print(f"  ensemble is {wall / timing['ensemble'][0]:.2f}x faster than {k} in wall "
                  f"time ({core / timing['ensemble'][1]:.2f}x in core-seconds)")
    print("agreement:")
    if "ensemble-prev" in rows:
        agreement(rows["ensemble"], rows["ensemble-prev"], "ensemble vs ensemble-prev")
    if "per-process" in rows:
        agreement(rows["ensemble"], rows["per-process"], "ensemble vs per-process")
    if "from-rest" in rows:
        agreement(rows["ensemble"], rows["from-rest"], "ensemble (speed restart) vs from rest")
    if "long" in rows:
        agreement(rows["ensemble"], rows["long"], f"ensemble vs {args.long:g} s from rest")
        if "ensemble-prev" in rows:
            agreement(rows["ensemble-prev"], rows["long"],
                      f"ensemble-prev vs {args.long:g} s from rest")
        if "from-rest" in rows:
            agreement(rows["from-rest"], rows["long"], f"from rest vs {args.long:g} s from rest")


if __name__ == "__main__":
    main()
