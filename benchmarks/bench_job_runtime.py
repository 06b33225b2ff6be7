"""How long the full study's simulate jobs take against the time they request (SLURM `runtime`).

Deals the full study's cases (tests/golden/study_cases.csv, the same 1127 ids as the workflow's
full config) into the workflow's 12 ensemble jobs (eelpipe.run.cost.deal_cases, exactly the jobs of
`snakemake -n` on config/config.yaml from nothing), runs some of them one at a time with
`eelpipe simulate-cases` into a scratch folder and prints, per job: its cases, frequencies, wall
and CPU seconds (the job is single-threaded: on a node of its own its wall time is about its CPU
time; on a loaded machine the wall time is longer), the cost estimate (eelpipe.run.cost.job_cost_core_s)
and the request (eelpipe.run.cost.job_runtime_min) with its ratio to the measured CPU and wall time.
Printed, never asserted (docs/cluster.md quotes a run).

``--from-run DIR`` runs nothing: it tabulates the simulate jobs of a finished full workflow run in
the clone ``DIR`` (``snakemake -j2`` from nothing, two jobs at a time): each job's wall time from
its benchmark file (results/benchmarks/simulate/simsNNN.tsv) against its request, after checking
that the job's cases (its log) are the ones dealt today. Two at a time a job takes a little
longer than alone, so the ratios are conservative.

``--against DIR`` runs each job twice at the same time, side by side on the two cores: with this
package and with the checkout ``DIR`` (e.g. ``git worktree add /tmp/base HEAD~1``; its ``src`` on
PYTHONPATH), and prints both times and their ratio; the cases' tables can then be compared with
``--keep DIR``: the case files stay in ``DIR/simsNNN/this`` and ``.../against``.

    python benchmarks/bench_job_runtime.py --jobs 0 2 4 6 8 11 [--tsv out.tsv]
    python benchmarks/bench_job_runtime.py --jobs 0 4 8 11 --against /tmp/base
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from eelpipe.model.params import parse_case_id
from eelpipe.run import cost

ROOT = Path(__file__).resolve().parents[1]
N_JOBS = 12  # config sim_jobs


def full_study_jobs(n_jobs: int = N_JOBS) -> list[list[str]]:
    with open(ROOT / "tests" / "golden" / "study_cases.csv", newline="") as fh:
        ids = [row["case_id"] for row in csv.DictReader(fh)]
    return cost.deal_case_ids(ids, n_jobs)


def _start_job(ids: list[str], out_dir: Path, src: Path | None = None,
               quiet: bool = False) -> subprocess.Popen:
    """Start one `eelpipe simulate-cases` job (with the package under ``src`` if given)."""
    env = dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    if src is not None:
        env["PYTHONPATH"] = str(src)
    code = "import sys; from eelpipe.cli import main; sys.exit(main())"
    return subprocess.Popen([sys.executable, "-c", code, "simulate-cases", *ids, "--out-dir",
                             str(out_dir), *(["--quiet"] if quiet else [])], env=env,
                            stdout=subprocess.DEVNULL)


def _wait_jobs(procs: list[subprocess.Popen], t0: float) -> list[tuple[float, float]]:
    """(wall s since t0, CPU s) of each started job, as each one ends (an error stops the
    run)."""
    out: dict[int, tuple[float, float]] = {}
    while len(out) < len(procs):
        pid, status, usage = os.wait4(-1, 0)
        wall = time.perf_counter() - t0
        code = os.waitstatus_to_exitcode(status)
        if code != 0:
            raise SystemExit(f"a simulate-cases job failed (exit {code})")
        out[pid] = (wall, usage.ru_utime + usage.ru_stime)
    for p in procs:
        p.returncode = 0
    return [out[p.pid] for p in procs]


def run_job(ids: list[str], out_dir: Path) -> tuple[float, float]:
    """(wall s, CPU s of the child) of one `eelpipe simulate-cases` job."""
    t0 = time.perf_counter()
    return _wait_jobs([_start_job(ids, out_dir)], t0)[0]


def run_pair(ids: list[str], out_dir: Path, against: Path) -> list[tuple[float, float]]:
    """The job with this package and with ``against``'s, started together: [(wall, CPU) of
    this, (wall, CPU) of the other]."""
    t0 = time.perf_counter()
    procs = [_start_job(ids, out_dir / "this", quiet=True),
             _start_job(ids, out_dir / "against", against / "src", quiet=True)]
    return _wait_jobs(procs, t0)


def run_against(args: argparse.Namespace, jobs: list[list[str]], tmp: Path) -> int:
    cols = ["job", "cases", "freqs_Hz", "wall_s", "cpu_s", "against_wall_s", "against_cpu_s",
            "cpu_ratio"]
    print("\t".join(cols), flush=True)
    total = [0.0, 0.0]
    for j in args.jobs:
        ids = jobs[j]
        freqs = sorted({parse_case_id(c)["freq_Hz"] for c in ids})
        (wall, cpu), (wall_b, cpu_b) = run_pair(ids, tmp / f"sims{j:03d}", args.against)
        total[0] += cpu
        total[1] += cpu_b
        print("\t".join(map(str, [f"sims{j:03d}", len(ids), "/".join(f"{f:g}" for f in freqs),
                                   f"{wall:.1f}", f"{cpu:.1f}", f"{wall_b:.1f}", f"{cpu_b:.1f}",
                                   f"{cpu / cpu_b:.3f}"])), flush=True)
    print(f"all\t\t\t\t{total[0]:.1f}\t\t{total[1]:.1f}\t{total[0] / total[1]:.3f}")
    return 0


def run_alone(args: argparse.Namespace, jobs: list[list[str]], folder: Path) -> list[list]:
    """Each job alone against its request; prints and returns the rows (header first)."""
    cols = ["job", "cases", "freqs_Hz", "wall_s", "cpu_s", "estimate_s", "request_min",
            "request_over_cpu", "request_over_wall"]
    print("\t".join(cols), flush=True)
    rows: list[list] = [cols]
    for j in args.jobs:
        ids = jobs[j]
        freqs = [parse_case_id(c)["freq_Hz"] for c in ids]
        Es = [parse_case_id(c)["E_Pa"] for c in ids]
        wall, cpu = run_job(ids, folder / f"sims{j:03d}")
        req = cost.job_runtime_min_of_ids(ids)
        row = [f"sims{j:03d}", len(ids), "/".join(f"{f:g}" for f in sorted(set(freqs))),
               f"{wall:.1f}", f"{cpu:.1f}", f"{cost.job_cost_core_s(freqs, Es):.1f}", req,
               f"{req * 60 / cpu:.2f}", f"{req * 60 / wall:.2f}"]
        rows.append(row)
        print("\t".join(map(str, row)), flush=True)
    return rows


def finished_run_jobs(run_dir: Path) -> dict[str, tuple[list[str], float]]:
    """Job name (simsNNN) -> (the case ids its log says it wrote, its benchmark's wall ``s``) of
    every simulate job with both a log and a benchmark in a finished workflow run's clone."""
    out = {}
    for log in sorted((run_dir / "logs" / "simulate").glob("sims*.log")):
        bench = run_dir / "results" / "benchmarks" / "simulate" / f"{log.stem}.tsv"
        if not bench.is_file():
            continue
        with open(bench, newline="") as fh:
            wall = float(next(csv.DictReader(fh, delimiter="\t"))["s"])
        ids = [Path(line.rsplit("wrote ", 1)[1].strip()).stem
               for line in log.read_text().splitlines() if " wrote " in line]
        out[log.stem] = (ids, wall)
    return out


def from_run(run_dir: Path, jobs: list[list[str]]) -> list[list]:
    """The rows of a finished workflow run's simulate jobs (header first); see the docstring."""
    cols = ["job", "cases", "freqs_Hz", "wall_s", "estimate_s", "request_min",
            "request_over_wall"]
    print("\t".join(cols), flush=True)
    rows: list[list] = [cols]
    finished = finished_run_jobs(run_dir)
    for j, ids in enumerate(jobs):
        name = f"sims{j:03d}"
        if name not in finished:
            raise SystemExit(f"{run_dir}: no benchmark or log of job {name} (a full run from "
                             "nothing has them all)")
        written, wall = finished[name]
        if sorted(written) != sorted(ids):
            raise SystemExit(f"{name}: the run's cases are not the ones dealt today "
                             "(another cost table or config?)")
        freqs = [parse_case_id(c)["freq_Hz"] for c in ids]
        Es = [parse_case_id(c)["E_Pa"] for c in ids]
        req = cost.job_runtime_min_of_ids(ids)
        row = [name, len(ids), "/".join(f"{f:g}" for f in sorted(set(freqs))), f"{wall:.1f}",
               f"{cost.job_cost_core_s(freqs, Es):.1f}", req, f"{req * 60 / wall:.2f}"]
        rows.append(row)
        print("\t".join(map(str, row)), flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--jobs", type=int, nargs="+",
                    help=f"job numbers (0-{N_JOBS - 1}, or of the --sim-jobs dealing) to run; "
                         "default: the first, the last and three spread between them")
    ap.add_argument("--tsv", type=Path, help="also write the rows to this TSV")
    ap.add_argument("--sim-jobs", type=int, default=N_JOBS, metavar="N",
                    help=f"deal the study into N jobs instead of the config's {N_JOBS} (another "
                         "job shape, e.g. two shapes side by side, one per core)")
    ap.add_argument("--against", type=Path, metavar="DIR",
                    help="a checkout whose package runs each job beside this one")
    ap.add_argument("--from-run", type=Path, metavar="DIR",
                    help="tabulate the jobs of a finished full workflow run in the clone DIR "
                         "(runs nothing)")
    ap.add_argument("--keep", type=Path, metavar="DIR",
                    help="write the case files here (DIR/simsNNN, with --against "
                         "DIR/simsNNN/this and .../against) instead of a temporary folder")
    args = ap.parse_args(argv)
    if args.against is not None and not (args.against / "src" / "eelpipe").is_dir():
        ap.error(f"--against {args.against}: no src/eelpipe there")
    jobs = full_study_jobs(args.sim_jobs)
    if args.jobs is None:
        n = len(jobs)
        args.jobs = sorted({0, n // 4, n // 2, 3 * n // 4, n - 1})
    if args.from_run is None and any(not 0 <= j < len(jobs) for j in args.jobs):
        ap.error(f"--jobs: the study has jobs 0-{len(jobs) - 1}")
    if args.from_run is not None:
        rows = from_run(args.from_run, jobs)
        if args.tsv:
            with open(args.tsv, "w", newline="") as fh:
                csv.writer(fh, delimiter="\t").writerows(rows)
        return 0
    with contextlib.ExitStack() as stack:
        folder = args.keep if args.keep is not None else Path(stack.enter_context(
            tempfile.TemporaryDirectory(prefix="eelpipe-jobs-")))
        if args.against is not None:
            return run_against(args, jobs, folder)
        rows = run_alone(args, jobs, folder)
    if args.tsv:
        with open(args.tsv, "w", newline="") as fh:
            csv.writer(fh, delimiter="\t").writerows(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
