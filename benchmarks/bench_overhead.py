"""Fixed per-job overhead of ``eelpipe simulate``: prints a table, asserts nothing.

A sweep job is one ``eelpipe simulate ... --out CASE.nc`` process, so besides the integration it
pays for: interpreter start-up, imports, the calcium table (built in ``Chain(p)``), building the
case's variables and writing the netCDF file, and the interpreter's teardown. This script
measures each of these separately:

* fresh processes (minimum over ``--repeat`` runs of the wall time and of the child's CPU time,
  user + sys, which a busy machine disturbs less): ``python -c pass``, ``eelpipe --help``, the
  imports a ``simulate`` job performs (normal exit, and ``os._exit``: the difference is the
  teardown), a whole short job (the buckling case ``--E-Pa 2e3 --D 0.2 --freq-Hz 1``; its
  "overhead" is its wall time minus the integration wall time the job itself reports, which
  includes ``Chain(p)``), the same job with ``EELPIPE_NO_FAST_EXIT=1`` (normal interpreter
  teardown) and ``eelpipe metrics`` on the file written;
* in this process: ``Chain(p)`` (the calcium table) at 1, 2, 5 Hz, and ``casedata.build_dataset`` /
  ``casedata.build_case`` and ``io.write_case`` of either (with the check that both give the same
  bytes) on a full-size result: 1 Hz, a fixed end time of ``--t-end`` s (default 6 s, so the
  analysis window holds the default 5 cycles = 5001 samples, as in the sweep); the integration
  (a few seconds) is done once, or loaded from ``--cache FILE`` (a pickle; delete it after a
  change to the model code).

    python benchmarks/bench_overhead.py                      # everything (~1 min)
    python benchmarks/bench_overhead.py --no-full            # only the cheap parts
    python benchmarks/bench_overhead.py --cache /tmp/eel_full.pkl --repeat 3

Before/after a change: run it on an export of the old commit too (the script copes with
versions without ``build_case`` / ``EELPIPE_NO_FAST_EXIT``), e.g.

    git archive HEAD | tar -x -C /tmp/eel_old
    PYTHONPATH=/tmp/eel_old/src python benchmarks/bench_overhead.py --cache /tmp/eel_full.pkl
    python benchmarks/bench_overhead.py --cache /tmp/eel_full.pkl

BLAS is pinned to one thread, as in the workflow. The machine is shared: compare figures taken
close together (or minima of several runs), not absolute times from different days.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import pickle
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

PY = sys.executable
SHORT_CASE = ["--E-Pa", "2e3", "--D", "0.2", "--freq-Hz", "1"]
# what `eelpipe simulate` imports before integrating (older eelpipe: the full parser)
SIM_IMPORTS = """import eelpipe.cli as c
try:
    c.build_parser("simulate")
except TypeError:
    c.build_parser()
import threadpoolctl, eelpipe.model.params, eelpipe.results.io, eelpipe.run.integrate
"""

Row = tuple[str, float | str, float | None]      # name, value (wall s / MB / text), CPU s


def _cli(*args: str) -> list[str]:
    return [PY, "-c", "import sys; from eelpipe.cli import main; sys.exit(main())", *args]


def _run(cmd: list[str], env: dict[str, str] | None = None) -> tuple[float, float, str]:
    """Wall time, child CPU time (user + sys) and stderr of one run."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode != 0:
        raise SystemExit(f"failed ({r.returncode}): {' '.join(cmd)}\n{r.stderr}")
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return wall, cpu, r.stderr


def min_of(n: int, cmd: list[str], env: dict[str, str] | None = None,
            ) -> tuple[float, float, list[str]]:
    """Minimum wall time and minimum child CPU time over ``n`` runs of ``cmd``, and their stderr."""
    runs = [_run(cmd, env) for _ in range(n)]
    return min(w for w, _, _ in runs), min(c for _, c, _ in runs), [e for _, _, e in runs]


def processes(repeat: int, tmp: Path) -> list[Row]:
    rows: list[Row] = []
    for name, cmd in (("python -c pass", [PY, "-c", "pass"]),
                      ("eelpipe --help", _cli("--help")),
                      ("imports of a simulate job, normal exit", [PY, "-c", SIM_IMPORTS]),
                      ("imports of a simulate job, os._exit",
                       [PY, "-c", SIM_IMPORTS + "import os; os._exit(0)"])):
        wall, cpu, _ = min_of(repeat, cmd)
        rows.append((name, wall, cpu))
    out = tmp / "short.nc"
    job = _cli("simulate", *SHORT_CASE, "--quiet", "--out", str(out))
    wall, cpu, errs = min_of(repeat, job)
    sims = [float(m.group(1)) for e in errs if (m := re.search(r"; wall ([0-9.]+) s;", e))]
    rows.append(("short simulate job, total", wall, cpu))
    if sims:
        rows.append(("  of which integration (incl. Chain)", min(sims), None))
        rows.append(("  -> overhead (total - integration)", wall - min(sims), None))
    wall, cpu, _ = min_of(repeat, job, env={**os.environ, "EELPIPE_NO_FAST_EXIT": "1"})
    rows.append(("same job, EELPIPE_NO_FAST_EXIT=1", wall, cpu))
    wall, cpu, _ = min_of(repeat, _cli("metrics", str(out)))
    rows.append(("eelpipe metrics CASE.nc", wall, cpu))
    return rows


def _best(n: int, fn: Callable[[], object]) -> float:
    best = float("inf")
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def in_process(repeat: int, tmp: Path, full: bool, t_end: float, cache: str | None,
               ) -> list[Row]:
    from threadpoolctl import threadpool_limits

    from eelpipe.model.chain import Chain
    from eelpipe.model.params import ModelParams
    from eelpipe.results import casedata, io
    from eelpipe.run.integrate import simulate_case

    rows: list[Row] = []
    with threadpool_limits(limits=1, user_api="blas"):
        for f in (1.0, 2.0, 5.0):
            p = ModelParams(freq_Hz=f)
            rows.append((f"Chain(p) (calcium table) at {f:g} Hz",
                         _best(repeat, lambda p=p: Chain(p)), None))
        if not full:
            return rows
        res = None
        if cache and Path(cache).exists():
            with open(cache, "rb") as fh:
                res = pickle.load(fh)
        if res is None:
            t0 = time.perf_counter()
            res = simulate_case(ModelParams(freq_Hz=1.0), t_end_s=t_end)
            print(f"(full-size run: {time.perf_counter() - t0:.1f} s, status {res.status})",
                  file=sys.stderr)
            if cache:
                with open(cache, "wb") as fh:
                    pickle.dump(res, fh)
        ds = casedata.build_dataset(res)
        shape = f"1 Hz, {ds.sizes['time']} x {ds.sizes['point']} window"
        rows.append((f"build_dataset (xarray), {shape}",
                     _best(repeat, lambda: casedata.build_dataset(res)), None))
        has_case = hasattr(io, "build_case")       # eelpipe simulate's path (no xarray)
        if has_case:
            case = casedata.build_case(res)
            rows.append((f"build_case (no xarray), {shape}",
                         _best(repeat, lambda: casedata.build_case(res)), None))
    a, b, c = tmp / "a.nc", tmp / "b.nc", tmp / "c.nc"
    rows.append(("write_case(Dataset)", _best(repeat, lambda: io.write_case(ds, a)), None))
    io.write_case(ds, b)
    rows.append(("  file size (MB)", a.stat().st_size / 1e6, None))
    rows.append(("  rewrite byte-identical",
                 "yes" if a.read_bytes() == b.read_bytes() else "NO", None))
    if has_case:
        rows.append(("write_case(CaseData)", _best(repeat, lambda: io.write_case(case, c)), None))
        rows.append(("  same bytes as write_case(Dataset)",
                     "yes" if c.read_bytes() == a.read_bytes() else "NO", None))
    rows.append(("read_case", _best(repeat, lambda: io.read_case(a)), None))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per figure (minimum is shown)")
    ap.add_argument("--no-full", action="store_true", help="skip the full-size dataset part")
    ap.add_argument("--no-processes", action="store_true", help="skip the fresh-process part")
    ap.add_argument("--t-end", type=float, default=6.0,
                    help="simulated seconds of the full-size 1 Hz result (default 6)")
    ap.add_argument("--cache", metavar="FILE", help="pickle of the full-size result (reused)")
    args = ap.parse_args()
    import eelpipe

    print(f"eelpipe from {Path(eelpipe.__file__).parent}", file=sys.stderr)
    tmp = Path(tempfile.mkdtemp(prefix="eel_overhead_"))
    try:
        rows: list[Row] = []
        if not args.no_processes:
            rows += processes(args.repeat, tmp)
        rows += in_process(args.repeat, tmp, not args.no_full, args.t_end, args.cache)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"\n{'phase (best of ' + str(args.repeat) + ')':50s} {'wall':>9s} {'CPU':>9s}")
    for name, v, cpu in rows:
        cpu_s = f"{cpu:7.3f} s" if cpu is not None else ""
        if isinstance(v, str):
            print(f"{name:50s} {v:>9s}")
        elif "MB" in name:
            print(f"{name:50s} {v:9.2f}")
        else:
            print(f"{name:50s} {v:7.3f} s {cpu_s:>9s}")


if __name__ == "__main__":
    main()
