"""How long the full study's simulate jobs take against the time they request (SLURM `runtime`).

Deals the full study's cases (tests/golden/study_cases.csv, the same 1127 ids as the workflow's
full config) into the workflow's 24 ensemble jobs (eelpipe.run.cost.deal_cases, exactly the jobs of
`snakemake -n` on config/config.yaml from nothing), runs some of them one at a time with
`eelpipe simulate-cases` into a scratch folder and prints, per job: its cases, frequencies, wall
and CPU seconds (the job is single-threaded: on a node of its own its wall time is about its CPU
time; on a loaded machine the wall time is longer), the cost estimate (eelpipe.run.cost.job_cost_core_s)
and the request (eelpipe.run.cost.job_runtime_min) with its ratio to the measured CPU and wall time.
Printed, never asserted (docs/cluster.md quotes a run).

    python benchmarks/bench_job_runtime.py --jobs 0 3 6 9 12 15 18 21 23 [--tsv out.tsv]
"""

from __future__ import annotations

import argparse
import csv
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from eelpipe.model.params import parse_case_id
from eelpipe.run import cost

ROOT = Path(__file__).resolve().parents[1]
N_JOBS = 24  # config sim_jobs


def full_study_jobs() -> list[list[str]]:
    with open(ROOT / "tests" / "golden" / "study_cases.csv", newline="") as fh:
        ids = [row["case_id"] for row in csv.DictReader(fh)]
    return cost.deal_case_ids(ids, N_JOBS)


def run_job(ids: list[str], out_dir: Path) -> tuple[float, float]:
    """(wall s, CPU s of the child) of one `eelpipe simulate-cases` job."""
    env = dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    code = "import sys; from eelpipe.cli import main; sys.exit(main())"
    subprocess.run([sys.executable, "-c", code, "simulate-cases", *ids, "--out-dir",
                    str(out_dir)], env=env, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--jobs", type=int, nargs="+", default=[0, 6, 12, 18, 23],
                    help=f"job numbers (0-{N_JOBS - 1}) to run")
    ap.add_argument("--tsv", type=Path, help="also write the rows to this TSV")
    args = ap.parse_args(argv)
    jobs = full_study_jobs()
    cols = ["job", "cases", "freqs_Hz", "wall_s", "cpu_s", "estimate_s", "request_min",
            "request_over_cpu", "request_over_wall"]
    print("\t".join(cols), flush=True)
    rows = []
    with tempfile.TemporaryDirectory(prefix="eelpipe-jobs-") as tmp:
        for j in args.jobs:
            ids = jobs[j]
            freqs = [parse_case_id(c)["freq_Hz"] for c in ids]
            Es = [parse_case_id(c)["E_Pa"] for c in ids]
            wall, cpu = run_job(ids, Path(tmp) / f"sims{j:03d}")
            req = cost.job_runtime_min_of_ids(ids)
            row = [f"sims{j:03d}", len(ids), "/".join(f"{f:g}" for f in sorted(set(freqs))),
                   f"{wall:.1f}", f"{cpu:.1f}", f"{cost.job_cost_core_s(freqs, Es):.1f}", req,
                   f"{req * 60 / cpu:.2f}", f"{req * 60 / wall:.2f}"]
            rows.append(row)
            print("\t".join(map(str, row)), flush=True)
    if args.tsv:
        with open(args.tsv, "w", newline="") as fh:
            w = csv.writer(fh, delimiter="\t")
            w.writerow(cols)
            w.writerows(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
