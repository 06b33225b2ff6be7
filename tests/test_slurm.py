"""The workflow through a real SLURM: Snakemake's slurm executor plugin against a local cluster.

The module fixture starts a one-node SLURM on this machine with ``scripts/local-slurm.sh up``
(root needed; it installs Debian's slurm packages if they are missing) and stops it again with
``scripts/local-slurm.sh down`` afterwards, also when the run fails.

When it runs (``_gate`` below):

* in CI (``CI=true``, as ``.ci/run`` sets it; CI runs as root) it always runs, and anything that
  keeps it from running -- not root, no slurm executor plugin, apt-get failing, daemons that do not
  start -- is a test failure, never a skip;
* elsewhere it is skipped, with the reason in pytest's summary, when not root, when the slurm
  executor plugin is missing, or when the Debian packages are missing and cannot be installed
  (no apt-get, or apt-get fails). A cluster that is installed but does not start still fails.

So ``python -m pytest`` without root runs everything else; ``sudo -E python -m pytest -m slurm
-rA`` (or as root) runs this test.

The smoke config is run twice, each in its own temporary copy of the workflow:

* locally: ``snakemake -j2 --configfile config/smoke.yaml``;
* through SLURM: ``snakemake --workflow-profile workflow/profiles/slurm --configfile
  config/smoke.yaml --directory <copy>``, under ``timeout --foreground`` (so that an interrupted
  Snakemake still scancels its jobs).

It then checks that ``results/tables/cases.csv`` holds the same values in both runs and that the
jobs really went through SLURM: Snakemake's "submitted with SLURM jobid N" lines, the per-job logs
under ``.snakemake/slurm_logs`` and slurmctld's own record of each job (``scontrol show job``,
kept for MinJobAge = 2 h; plus ``sacct`` when the cluster runs with ``--accounting``).

Environment knobs: ``EELPIPE_SLURM_ACCOUNTING=1`` starts the cluster with slurmdbd so that sacct
is checked too; ``EELPIPE_SLURM_TIMEOUT`` (seconds, default 1200) bounds each snakemake run;
``EELPIPE_SLURM_SRC`` points at another workflow tree (Snakefile, workflow/, config/smoke.yaml)
for debugging the test itself.

Run: ``python -m pytest -m slurm -rA`` (as root; takes a few minutes on 2 cores).
"""

from __future__ import annotations

import csv
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "scripts" / "local-slurm.sh"
SRC = Path(os.environ.get("EELPIPE_SLURM_SRC", REPO))
TIMEOUT_S = int(os.environ.get("EELPIPE_SLURM_TIMEOUT", "1200"))
ACCOUNTING = os.environ.get("EELPIPE_SLURM_ACCOUNTING", "0") == "1"
TABLE = Path("results/tables/cases.csv")
#: what the workflow needs next to the installed eelpipe package
WORKFLOW_ITEMS = ("Snakefile", "workflow", "config")
#: columns that may legitimately differ between two runs (wall-clock measurements)
VOLATILE_COLUMNS = re.compile(r"(wall|elapsed|runtime|duration|cpu_time|host|timestamp|created)",
                              re.IGNORECASE)
#: squeue reasons of pending jobs that will not start without a change of the job or cluster
NEVER_STARTS = {"PartitionConfig", "PartitionNodeLimit", "PartitionTimeLimit", "BadConstraints",
                "ReqNodeNotAvail"}
SUBMITTED = re.compile(r"submitted with SLURM jobid (\d+)")
TIMINGS: dict[str, float] = {}
#: what local-slurm.sh prints when it cannot install the packages (its die messages)
INSTALL_FAILED = re.compile(r"apt-get (update|install .*) failed")


def in_ci(env=os.environ) -> bool:
    """CI's own marker: .ci/run (and CI services) set CI=true."""
    return env.get("CI", "").strip().lower() in ("1", "true", "yes")


def _gate(*, ci: bool, root: bool, plugin: bool) -> tuple[str, str] | None:
    """What to do before starting the cluster: None (go on), ("skip", why) or ("fail", why)."""
    why = []
    if not root:
        why.append("needs root (scripts/local-slurm.sh installs Debian's slurm packages and "
                   "starts munged/slurmctld/slurmd); run it as root: python -m pytest -m slurm")
    if not plugin:
        why.append("snakemake-executor-plugin-slurm is not installed (pip install -e '.[slurm]')")
    if not why:
        return None
    if ci:
        return "fail", "CI=true, so the SLURM test must run, but it " + "; and ".join(why)
    return "skip", "; ".join(why)


def _unavailable(why: str) -> None:
    """The cluster cannot be had on this machine: a skip outside CI, a failure in CI."""
    if in_ci():
        pytest.fail(f"CI=true, so the SLURM test must run, but: {why}")
    pytest.skip(why)


def _plugin_installed() -> bool:
    import importlib.util

    return importlib.util.find_spec("snakemake_executor_plugin_slurm") is not None


pytestmark = pytest.mark.slurm


def _run(cmd, *, cwd=None, env=None, timeout=None):
    t0 = time.monotonic()
    proc = subprocess.run(cmd, cwd=cwd, env=env, timeout=timeout, text=True,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, check=False)
    return proc, time.monotonic() - t0


def _stuck_jobs() -> str:
    """Pending jobs SLURM will never start (e.g. more CPUs than the node has)."""
    try:
        out = _run(["squeue", "--noheader", "--states=PENDING", "--format=%i %r"],
                   timeout=30)[0].stdout
    except (OSError, subprocess.TimeoutExpired):
        return ""
    return "\n".join(line for line in out.splitlines()
                     if line.split()[-1:] and line.split()[-1] in NEVER_STARTS)


def _run_watching_queue(cmd, *, cwd, env):
    """Like _run, but interrupt Snakemake (which then scancels its jobs) as soon as a job sits
    in the queue for a reason that never clears, instead of waiting for the timeout."""
    t0 = time.monotonic()
    with tempfile.TemporaryFile("w+") as out:
        proc = subprocess.Popen(cmd, cwd=cwd, env=env, text=True, stdout=out,
                                stderr=subprocess.STDOUT)
        stuck = ""
        while proc.poll() is None:
            time.sleep(10)
            if not stuck and (stuck := _stuck_jobs()):
                proc.send_signal(signal.SIGINT)
        proc.wait()
        out.seek(0)
        result = subprocess.CompletedProcess(cmd, proc.returncode, out.read())
    if stuck:
        result.returncode = result.returncode or 1
        result.stuck = f"jobs that can never start (squeue: jobid reason):\n{stuck}"
    return result, time.monotonic() - t0


def _tail(text: str, n: int = 60) -> str:
    return "\n".join(text.splitlines()[-n:])


def _slurm_diagnostics() -> str:
    parts = []
    for cmd in (["sinfo", "-N", "-l"], ["squeue", "--states=all"]):
        try:
            parts.append(f"$ {' '.join(cmd)}\n" + _run(cmd, timeout=30)[0].stdout)
        except (OSError, subprocess.TimeoutExpired) as err:
            parts.append(f"$ {' '.join(cmd)}: {err}")
    log = Path("/var/log/slurm/slurmctld.log")
    if log.exists():
        parts.append("--- slurmctld.log (tail)\n" + _tail(log.read_text(errors="replace"), 30))
    return "\n".join(parts)


def _copy_workflow(dest: Path) -> Path:
    missing = [p for p in (*WORKFLOW_ITEMS, "config/smoke.yaml") if not (SRC / p).exists()]
    if missing:
        pytest.fail(f"workflow tree {SRC} lacks {missing}: cannot run the smoke workflow")
    dest.mkdir(parents=True)
    for item in WORKFLOW_ITEMS:
        src = SRC / item
        if src.is_dir():
            shutil.copytree(src, dest / item, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(src, dest / item)
    return dest


def _job_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("SLURM_", "SBATCH_"))}
    env["HDF5_USE_FILE_LOCKING"] = "FALSE"  # reaches the jobs through sbatch --export=ALL
    return env


def _packages_missing() -> list[str]:
    want = ["slurmctld", "slurmd", "slurm-client", "munge"]
    if ACCOUNTING:
        want += ["slurmdbd", "mariadb-server"]
    missing = []
    for pkg in want:
        try:
            out = subprocess.run(["dpkg-query", "-W", "-f=${Status}", pkg], capture_output=True,
                                 text=True, timeout=60, check=False).stdout
        except (OSError, subprocess.TimeoutExpired):
            out = ""
        if "install ok installed" not in out:
            missing.append(pkg)
    return missing


@pytest.fixture(scope="module")
def slurm_cluster():
    gate = _gate(ci=in_ci(), root=os.geteuid() == 0, plugin=_plugin_installed())
    if gate is not None:
        kind, why = gate
        (pytest.skip if kind == "skip" else pytest.fail)(why)
    if not SCRIPT.exists():
        pytest.fail(f"{SCRIPT} is missing")
    missing = _packages_missing()
    if missing and not (shutil.which("apt-get") and shutil.which("dpkg-query")):
        _unavailable(f"Debian packages {missing} are missing and there is no apt-get/dpkg to "
                     "install them")
    up = [str(SCRIPT), "up", *(["--accounting"] if ACCOUNTING else [])]
    proc, dt = _run(up, timeout=900)
    TIMINGS["cluster up (s)"] = dt
    print(proc.stdout)
    if proc.returncode != 0 and INSTALL_FAILED.search(proc.stdout) and _packages_missing():
        _run([str(SCRIPT), "down"], timeout=300)
        _unavailable(f"could not install the slurm packages ({' '.join(up)} exited "
                     f"{proc.returncode}):\n{_tail(proc.stdout, 20)}")
    try:
        if proc.returncode != 0:
            pytest.fail(f"local SLURM did not start ({' '.join(up)} exited "
                        f"{proc.returncode}):\n{_tail(proc.stdout)}\n{_slurm_diagnostics()}")
        yield
    finally:
        proc, dt = _run([str(SCRIPT), "down"], timeout=300)
        TIMINGS["cluster down (s)"] = dt
        print(proc.stdout)
        print("timings: " + ", ".join(f"{k} {v:.1f}" for k, v in TIMINGS.items()))
        if proc.returncode != 0:
            pytest.fail(f"local SLURM did not stop cleanly:\n{_tail(proc.stdout)}")


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    """Reference: the smoke config run by plain local Snakemake."""
    work = _copy_workflow(tmp_path_factory.mktemp("local") / "wf")
    cmd = ["timeout", "--foreground", "-s", "INT", "-k", "60", str(TIMEOUT_S),
           sys.executable, "-m", "snakemake", "-j2", "--configfile", "config/smoke.yaml"]
    proc, dt = _run(cmd, cwd=work, env=_job_env())
    TIMINGS["smoke local (s)"] = dt
    assert proc.returncode == 0, f"local smoke run failed ({proc.returncode}):\n{_tail(proc.stdout)}"
    return work


@pytest.fixture(scope="module")
def slurm_run(slurm_cluster, local_run, tmp_path_factory):
    """The smoke config through the SLURM profile; returns (workdir, snakemake output)."""
    work = _copy_workflow(tmp_path_factory.mktemp("slurm") / "wf")
    cmd = ["timeout", "--foreground", "-s", "INT", "-k", "60", str(TIMEOUT_S),
           sys.executable, "-m", "snakemake", "--workflow-profile", "workflow/profiles/slurm",
           "--configfile", "config/smoke.yaml", "--directory", str(work),
           "--slurm-keep-successful-logs"]
    proc, dt = _run_watching_queue(cmd, cwd=work, env=_job_env())
    TIMINGS["smoke via SLURM (s)"] = dt
    print(_tail(proc.stdout, 15))
    if proc.returncode != 0:
        why = "timed out" if proc.returncode == 124 else f"exited {proc.returncode}"
        pytest.fail(f"SLURM smoke run {why} after {dt:.0f} s:\n{_tail(proc.stdout, 80)}\n"
                    f"{getattr(proc, 'stuck', '')}\n{_slurm_diagnostics()}")
    return work, proc.stdout


def _read_table(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    assert path.exists(), f"{path} was not produced"
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
        return list(reader.fieldnames or []), rows


def _same_value(a: str, b: str) -> bool:
    if a == b:
        return True
    try:
        x, y = float(a), float(b)
    except ValueError:
        return False
    if math.isnan(x) and math.isnan(y):
        return True
    return math.isclose(x, y, rel_tol=1e-12, abs_tol=1e-12)


def test_cases_table_matches_local_run(slurm_run, local_run):
    work, _ = slurm_run
    cols_l, rows_l = _read_table(local_run / TABLE)
    cols_s, rows_s = _read_table(work / TABLE)
    assert cols_s == cols_l
    assert rows_l, "the local run's cases table is empty"
    assert len(rows_s) == len(rows_l)
    key = cols_l[0]  # case id
    by_case = {r[key]: r for r in rows_s}
    assert set(by_case) == {r[key] for r in rows_l}
    compared = [c for c in cols_l if not VOLATILE_COLUMNS.search(c)]
    diffs = [(r[key], c, r[c], by_case[r[key]][c]) for r in rows_l for c in compared
             if not _same_value(r[c], by_case[r[key]][c])]
    assert not diffs, "SLURM run differs from the local run (case, column, local, slurm):\n" + \
        "\n".join(map(str, diffs[:20]))


def _scontrol_job(jobid: str) -> dict[str, str]:
    proc, _ = _run(["scontrol", "show", "job", "-o", jobid], timeout=30)
    assert proc.returncode == 0, f"slurmctld has no record of job {jobid}: {proc.stdout}"
    return dict(re.findall(r"(\w+)=(\S*)", proc.stdout))


def test_jobs_went_through_slurm(slurm_run):
    work, out = slurm_run
    jobids = SUBMITTED.findall(out)
    assert jobids, "Snakemake did not report any SLURM submission"
    logs = {p.stem: p for p in (work / ".snakemake" / "slurm_logs").rglob("*.log")}
    assert set(jobids) <= set(logs), f"no slurm log for jobs {set(jobids) - set(logs)}"
    # simulate jobs are grouped (profile: groups simulate=sims)
    assert any(p.parent.name.startswith("group_sims") for p in logs.values()), sorted(logs)
    names = set()
    for jobid in jobids:
        job = _scontrol_job(jobid)
        assert job.get("JobState") == "COMPLETED", (jobid, job.get("JobState"))
        assert Path(job["WorkDir"]).resolve() == work.resolve(), (jobid, job["WorkDir"])
        names.add(job["JobName"])
    assert len(names) == 1, f"one Snakemake run, one job name expected: {names}"
    proc, _ = _run(["squeue", "--states=all", "--noheader", "--format=%i|%T",
                    "--name", names.pop()], timeout=30)
    listed = dict(line.split("|") for line in proc.stdout.split())
    assert set(jobids) <= set(listed), (jobids, listed)
    if ACCOUNTING:
        proc, _ = _run(["sacct", "-X", "--parsable2", "--noheader", "--format=JobIdRaw,State",
                        "-j", ",".join(jobids)], timeout=30)
        states = dict(line.split("|") for line in proc.stdout.split())
        assert states == dict.fromkeys(jobids, "COMPLETED"), states


@pytest.mark.parametrize(("ci", "root", "plugin", "expected"), [
    (True, True, True, None),
    (False, True, True, None),
    (False, False, True, "skip"),
    (False, True, False, "skip"),
    (True, False, True, "fail"),
    (True, True, False, "fail"),
])
def test_gate_skips_only_outside_ci(ci, root, plugin, expected):
    """Without root a contributor's `python -m pytest` skips the SLURM test with the reason;
    in CI the same situation is a failure, never a silent skip."""
    gate = _gate(ci=ci, root=root, plugin=plugin)
    assert (gate and gate[0]) == expected
    if not root:
        assert "needs root" in gate[1]
    if not plugin:
        assert "snakemake-executor-plugin-slurm" in gate[1]


@pytest.mark.parametrize(("value", "expected"), [
    ("true", True), ("True", True), ("1", True), ("", False), ("false", False), (None, False)])
def test_in_ci_reads_the_ci_variable(value, expected):
    assert in_ci({} if value is None else {"CI": value}) is expected
