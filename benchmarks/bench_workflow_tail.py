"""The workflow's own overhead: the rules that are not simulations, with `run:` jobs run in
threads of the Snakemake process or spawned as Snakemake processes. Prints a table, asserts
nothing.

A rule with a `run:` block (the figure specs, the report tables, the aggregate's manifest) is
either run in a thread of the Snakemake process (`force-use-threads: true`, the default profile
since 2026-12-20) or spawned as a new Snakemake process, which re-imports Snakemake and its
plugins and re-parses the workflow for each job. This script copies the repository (tracked
files of HEAD's tree as checked out) to a scratch folder, runs the smoke config once to make its
case files, then rebuilds everything after the simulations (figures, tables, report tables)
``--repeat`` times each way, alternating, and prints the wall times. It also checks that both
ways write byte-identical figures and tables, and times `scontrol show config` when the SLURM
client is installed: the SLURM executor plugin runs it when it is imported (in every Snakemake
process) and waits for its timeout when no controller answers.

    python benchmarks/bench_workflow_tail.py                 # ~4 min plus the smoke run
    python benchmarks/bench_workflow_tail.py --repeat 1 --keep /tmp/eel_tail

BLAS is pinned to one thread per process. The machine is shared: quote the ratio of the two
ways measured in the same run.
"""

from __future__ import annotations

import argparse
import filecmp
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ["OMP_NUM_THREADS"] = "1"

REPO = Path(__file__).resolve().parents[1]
CONFIG = "config/smoke.yaml"
#: what the rules after the simulations write (the case files are kept)
REBUILT = ("results/figures", "results/tables")


def copy_repo(dst: Path) -> None:
    """The tracked files of the working tree (no results, no .snakemake) into ``dst``."""
    files = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True,
                           check=True).stdout.decode().split("\0")
    for rel in filter(None, files):
        src = REPO / rel
        if src.is_symlink():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            os.symlink(os.readlink(src), dst / rel)
        elif src.is_file():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / rel)


def profile(wf: Path, threads: bool) -> Path:
    """A copy of the default workflow profile with ``force-use-threads`` set either way."""
    src = wf / "workflow/profiles/default/config.yaml"
    lines = [ln for ln in src.read_text("utf-8").splitlines()
             if not ln.startswith("force-use-threads:")]
    out = wf / f".bench_profile_{'threads' if threads else 'processes'}"
    out.mkdir(exist_ok=True)
    text = "\n".join(lines) + f"\nforce-use-threads: {'true' if threads else 'false'}\n"
    (out / "config.yaml").write_text(text, "utf-8")
    return out


def snakemake(wf: Path, prof: Path | None, *args: str) -> tuple[float, int]:
    cmd = [sys.executable, "-m", "snakemake", "-j2", "--configfile", CONFIG, *args]
    if prof is not None:
        cmd[3:3] = ["--workflow-profile", str(prof)]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, check=False, cwd=wf, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        sys.exit(f"snakemake failed (exit {res.returncode}):\n{res.stderr[-3000:]}")
    jobs = sum(1 for ln in res.stderr.splitlines() if ln.startswith(("rule ", "localrule ")))
    return wall, jobs


def same_tree(a: Path, b: Path) -> bool:
    cmp = filecmp.dircmp(a, b)
    if cmp.left_only or cmp.right_only or cmp.funny_files:
        return False
    _, mismatch, errors = filecmp.cmpfiles(a, b, cmp.common_files, shallow=False)
    return not mismatch and not errors and all(
        same_tree(a / d, b / d) for d in cmp.common_dirs)


def scontrol_wait_s() -> float | None:
    if shutil.which("scontrol") is None:
        return None
    t0 = time.perf_counter()
    subprocess.run(["scontrol", "show", "config"], check=False, capture_output=True, timeout=60)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=2, help="rebuilds each way (default 2)")
    ap.add_argument("--keep", metavar="DIR", help="work in DIR and keep it (its case files "
                    "are reused by the next run)")
    args = ap.parse_args()

    wf = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="eel_tail_"))
    if not (wf / "Snakefile").exists():
        wf.mkdir(parents=True, exist_ok=True)
        copy_repo(wf)
    wait = scontrol_wait_s()
    print("scontrol show config: " + ("not installed" if wait is None else f"{wait:.1f} s"))
    first, jobs = snakemake(wf, profile(wf, True))
    print(f"smoke config, first run (simulations included): {first:.1f} s, {jobs} jobs")

    times: dict[str, list[float]] = {"threads": [], "processes": []}
    ref: Path | None = None
    identical = True
    for _ in range(args.repeat):
        for way in ("processes", "threads"):
            for rel in REBUILT:
                shutil.rmtree(wf / rel, ignore_errors=True)
            wall, jobs = snakemake(wf, profile(wf, way == "threads"))
            times[way].append(wall)
            if ref is None:
                ref = wf / ".bench_ref"
                shutil.rmtree(ref, ignore_errors=True)
                for rel in REBUILT:
                    shutil.copytree(wf / rel, ref / rel)
            else:
                identical &= all(same_tree(ref / rel, wf / rel) for rel in REBUILT)
            print(f"  {way:9s}: {wall:6.1f} s wall, {jobs} jobs", flush=True)

    best = {w: min(v) for w, v in times.items()}
    print(f"\nrules after the simulations ({jobs} jobs), best of {args.repeat}:")
    print(f"  run: jobs spawned as processes  {best['processes']:6.1f} s")
    print(f"  run: jobs in threads            {best['threads']:6.1f} s")
    print(f"  ratio processes / threads       {best['processes'] / best['threads']:6.2f}")
    print("  figures and tables byte-identical both ways: " + ("yes" if identical else "NO"))
    if not args.keep:
        shutil.rmtree(wf, ignore_errors=True)


if __name__ == "__main__":
    main()
