"""eelpipe.run.cost: the measured per-case cost and the simulate jobs' time requests."""

from __future__ import annotations

import csv
import itertools
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from eelpipe.model.params import parse_case_id
from eelpipe.run import cost

ROOT = Path(__file__).resolve().parents[1]


def test_case_cost_is_the_measured_mean_interpolated_and_held():
    for f, c in cost.MEASURED_CASE_CORE_S.items():
        assert cost.case_cost_core_s(f) == c
    lo, hi = cost.MEASURED_CASE_CORE_S[1.0], cost.MEASURED_CASE_CORE_S[1.5]
    assert cost.case_cost_core_s(1.25) == pytest.approx((lo + hi) / 2)
    assert cost.case_cost_core_s(0.1) == cost.MEASURED_CASE_CORE_S[0.5]
    assert cost.case_cost_core_s(9.0) == cost.MEASURED_CASE_CORE_S[5.0]
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError, match="freq_Hz"):
            cost.case_cost_core_s(bad)


def test_job_runtime_margin_minimum_and_attempt():
    assert cost.job_cost_core_s([]) == cost.JOB_OVERHEAD_S
    assert cost.job_runtime_min([1.0]) == cost.MIN_RUNTIME_MIN == 1     # tiny job: the floor
    freqs = [0.5] * 100
    per_case = cost.MEASURED_CASE_CORE_S[0.5]
    job_s = cost.JOB_OVERHEAD_S + 100 * per_case
    assert cost.job_cost_core_s(freqs) == pytest.approx(job_s)
    expected = math.ceil(cost.RUNTIME_MARGIN * job_s / 60.0)
    assert expected > cost.MIN_RUNTIME_MIN
    assert cost.job_runtime_min(freqs) == expected
    assert cost.job_runtime_min(freqs, attempt=2) == 2 * expected
    assert cost.job_runtime_min(freqs, margin=3.0, minimum_min=3) == math.ceil(3 * job_s / 60)
    assert cost.job_runtime_min(freqs, margin=3.0, minimum_min=60) == 60
    # with stiffnesses: the same frequencies, each case times its stiffness factor
    stiff = cost.job_cost_core_s(freqs, [1e6] * 100)
    assert stiff == pytest.approx(cost.JOB_OVERHEAD_S
                                  + 100 * per_case * cost.STIFFNESS_COST_FACTOR[6.0])
    assert cost.job_runtime_min(freqs, E_Pa=[1e6] * 100) == math.ceil(
        cost.RUNTIME_MARGIN * stiff / 60.0)
    with pytest.raises(ValueError, match="attempt"):
        cost.job_runtime_min(freqs, attempt=0)


#: the full config's sim_jobs (config/config.yaml; the schema's default)
FULL_STUDY_SIM_JOBS = 12


def _full_study_jobs() -> list[list[str]]:
    """The full study's cases (tests/golden/study_cases.csv, the full config's 1127 ids) dealt
    into the workflow's jobs (cost.deal_cases, as workflow/rules/common.smk from nothing)."""
    with open(ROOT / "tests" / "golden" / "study_cases.csv", newline="") as fh:
        ids = [row["case_id"] for row in csv.DictReader(fh)]
    assert len(ids) > 1000
    return cost.deal_case_ids(ids, FULL_STUDY_SIM_JOBS)


def _freqs(ids):
    return [parse_case_id(c)["freq_Hz"] for c in ids]


def _stiffnesses(ids):
    return [parse_case_id(c)["E_Pa"] for c in ids]


def _request_min(ids, attempt=1):
    minutes = cost.job_runtime_min_of_ids(ids, attempt)
    assert minutes == cost.job_runtime_min(_freqs(ids), attempt, E_Pa=_stiffnesses(ids))
    return minutes


def test_full_config_deals_into_the_configured_number_of_jobs():
    import yaml

    with open(ROOT / "config" / "config.yaml") as fh:
        assert yaml.safe_load(fh)["sim_jobs"] == FULL_STUDY_SIM_JOBS
    assert len(_full_study_jobs()) == FULL_STUDY_SIM_JOBS


def test_full_study_jobs_ask_for_minutes_not_hours():
    """Every full-study job asks for a few minutes (the old fixed request was 225 min) and at
    least its expected cost with the margin."""
    for ids in _full_study_jobs():
        minutes = _request_min(ids)
        assert cost.MIN_RUNTIME_MIN <= minutes <= 5
        assert minutes * 60 >= cost.RUNTIME_MARGIN * cost.job_cost_core_s(_freqs(ids),
                                                                          _stiffnesses(ids))


def test_stiffness_factor_is_the_measured_fit_interpolated_in_log_E_and_held():
    for lg, fac in cost.STIFFNESS_COST_FACTOR.items():
        assert cost.stiffness_cost_factor(10.0 ** lg) == pytest.approx(fac)
    lo, hi = cost.STIFFNESS_COST_FACTOR[4.0], cost.STIFFNESS_COST_FACTOR[4.5]
    assert cost.stiffness_cost_factor(10.0 ** 4.25) == pytest.approx((lo + hi) / 2)
    assert cost.stiffness_cost_factor(10.0) == cost.STIFFNESS_COST_FACTOR[3.0]
    assert cost.stiffness_cost_factor(1e9) == cost.STIFFNESS_COST_FACTOR[6.0]
    # stiffer bodies cost more, and the factor multiplies the frequency's mean
    facs = [cost.STIFFNESS_COST_FACTOR[k] for k in sorted(cost.STIFFNESS_COST_FACTOR)]
    assert facs == sorted(facs)
    assert cost.case_cost_core_s(2.0, 1e6) == pytest.approx(
        cost.case_cost_core_s(2.0) * cost.STIFFNESS_COST_FACTOR[6.0])
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError, match="E_Pa"):
            cost.case_cost_core_s(2.0, bad)
    with pytest.raises(ValueError, match="stiffnesses"):
        cost.job_cost_core_s([1.0, 2.0], [1e4])


def test_requests_are_within_3x_of_the_measured_job_times():
    """tests/golden/job_times.tsv: the full study's 12 jobs, each run alone on a core
    (benchmarks/bench_job_runtime.py, 2026-12-24). Each job's request (first attempt) is at most
    3x its measured CPU time (its time on a core of its own) and at least 1.25x it; a retry
    (attempt 2, profile `retries: 1`) gets at least 2.5x."""
    jobs = _full_study_jobs()
    with open(ROOT / "tests" / "golden" / "job_times.tsv", newline="") as fh:
        rows = list(csv.DictReader((line for line in fh if not line.startswith("#")),
                                   delimiter="\t"))
    assert len(rows) >= 10
    for row in rows:
        ids = jobs[int(row["job"].removeprefix("sims"))]
        assert len(ids) == int(row["cases"]), row          # the same job as measured
        assert "/".join(f"{f:g}" for f in sorted(set(_freqs(ids)))) == row["freqs_Hz"]
        cpu_s = float(row["cpu_s"])
        request_s = 60 * _request_min(ids)
        assert 1.25 * cpu_s <= request_s <= 3 * cpu_s, (row["job"], request_s, cpu_s)
        assert 60 * _request_min(ids, attempt=2) >= 2.5 * cpu_s


@pytest.mark.workflow
def test_simulate_rules_request_the_cost_and_set_hdf5_locking(tmp_path, workflow_copier):
    """A dry run of the smoke config shows each simulate job's runtime, mem_mb and priority =
    eelpipe.run.cost's request, memory and priority for its cases, and
    HDF5_USE_FILE_LOCKING=FALSE in its command."""
    wf = workflow_copier(tmp_path / "wf")
    res = subprocess.run([sys.executable, "-m", "snakemake", "-n", "-p", "--workflow-profile",
                          "workflow/profiles/default", "--configfile", "config/smoke.yaml"],
                         cwd=wf, capture_output=True, text=True, timeout=300, check=False)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-3000:]
    # ensemble jobs: simulate_sims<NNN>, or simulate_<parameter-set key>_sims<NNN> (the smoke
    # config's sim_overrides make its own parameter set)
    blocks = [b for b in re.split(r"\n\s*rule ", out)
              if re.match(r"simulate_(p[0-9a-f]+_)?sims\d+", b)]
    assert blocks, out[-3000:]
    job_freqs = {}
    for block in blocks:
        runtime = int(block.split("runtime=")[1].split(",")[0].split()[0])
        command = next(line for line in block.splitlines() if "eelpipe simulate-cases" in line)
        command = command.strip().removeprefix("Shell command:").strip()
        assert command.startswith("HDF5_USE_FILE_LOCKING=FALSE eelpipe simulate-cases"), command
        ids = command.split("simulate-cases ")[1].split(" --")[0].split()
        assert runtime == _request_min(ids)
        mem_mb = int(block.split("mem_mb=")[1].split(",")[0].split()[0])
        assert mem_mb == cost.job_memory_mb(len(ids))
        priority = int(block.split("priority:")[1].split()[0])
        assert priority == cost.job_priority(ids) > 0
        job_freqs[block.split(":")[0].strip()] = [parse_case_id(c)["freq_Hz"] for c in ids]
    # the jobs are dealt by frequency (cost.deal_cases): in job order, no two interleave
    ordered = [job_freqs[k] for k in sorted(job_freqs)]
    assert len(ordered) > 1
    for a, b in itertools.pairwise(ordered):
        assert max(a) <= min(b), job_freqs


def test_memory_request_grows_with_the_cases_and_the_attempt():
    assert cost.job_memory_mb(0) == cost.JOB_MEMORY_BASE_MB
    assert cost.job_memory_mb(100) == cost.JOB_MEMORY_BASE_MB + 100 * cost.JOB_MEMORY_PER_CASE_MB
    assert cost.job_memory_mb(100, attempt=2) == 2 * cost.job_memory_mb(100)
    for bad in ({"n_cases": -1}, {"n_cases": 3, "attempt": 0}):
        with pytest.raises(ValueError):
            cost.job_memory_mb(**bad)


def test_full_study_jobs_ask_for_memory_above_the_measured_peaks():
    """The MODEL_VERSION 10 full run's 24 jobs (2026-12-23, results/benchmarks/simulate/*.tsv,
    max_rss in MB): a few (cases, peak) pairs from 18 to 83 cases, the highest peak per case
    among them. Each such job's request is above its peak."""
    measured = [(18, 430), (27, 737), (38, 1052), (48, 1375), (50, 1357), (60, 1685),
                (83, 1674)]
    for n_cases, peak_mb in measured:
        assert cost.job_memory_mb(n_cases) >= 1.2 * peak_mb, (n_cases, peak_mb)
    # the full config's biggest job asks for less than a node's share of a 24 GB machine
    assert max(cost.job_memory_mb(len(j)) for j in _full_study_jobs()) <= 12000


def test_job_priority_is_the_expected_cost():
    ids = ["E1000000_D0.01_f0.5_mu3000_N40_water", "E2000_D0.01_f5_mu3000_N40_water"]
    assert cost.job_priority(ids) == round(cost.job_cost_core_s([0.5, 5.0], [1e6, 2e3]))
    assert cost.job_priority(ids) > cost.job_priority(ids[1:]) > 0


def test_fit_case_costs_recovers_known_tables():
    """Per-case costs made from known tables (a mean per frequency times a factor linear in
    log10 E between knots) are fitted back exactly, R^2 = 1; a frequency with too few cases is
    left out, and a decreasing fit is made non-decreasing."""
    import numpy as np

    rng = np.random.default_rng(0)
    means = {0.5: 3.0, 1.0: 1.2, 5.0: 0.9}
    knots = cost.STIFFNESS_KNOTS_LOG10_E
    true_fac = np.linspace(0.5, 2.0, len(knots))
    f = rng.choice(list(means), size=400)
    lg = rng.uniform(knots[0], knots[-1], size=400)
    fac = np.interp(lg, knots, true_fac)
    # the frequency's mean of the cases must be the table's: scale each frequency's factors
    core = np.empty(400)
    for fv, m in means.items():
        sel = f == fv
        core[sel] = m * fac[sel] / fac[sel].mean()
    f = np.append(f, 2.0)                     # one lonely case at 2 Hz: not in the table
    lg = np.append(lg, 4.0)
    core = np.append(core, 50.0)
    got_means, got_fac, r2 = cost.fit_case_costs(f, 10.0 ** lg, core)
    assert set(got_means) == set(means)
    for fv, m in means.items():
        assert got_means[fv] == pytest.approx(m, abs=0.006)
    assert r2 > 0.99
    ratios = np.array([got_fac[k] for k in knots]) / true_fac
    assert np.allclose(ratios, ratios.mean(), atol=0.02)     # the shape, up to the overall scale
    # a decreasing truth comes out flat, never decreasing
    _m, dec, _r2 = cost.fit_case_costs([1.0] * 50, 10.0 ** np.linspace(3, 6, 50),
                                       np.linspace(2.0, 1.0, 50))
    vals = [dec[k] for k in knots]
    assert vals == sorted(vals)
    with pytest.raises(ValueError, match="cases"):
        cost.fit_case_costs([1.0], [1e4], [1.0])


# ---- dealing cases into ensemble jobs -----------------------------------------------------------
def _study_like_cases(n=300, seed=3):
    import random

    rng = random.Random(seed)
    freqs = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0]
    return [(f"E{rng.randint(1000, 10**6)}_D0.0{i % 9 + 1}_f{f:g}_case{i}", f)
            for i, f in enumerate(rng.choice(freqs) for _ in range(n))]


def test_deal_cases_puts_every_case_in_exactly_one_job_and_is_deterministic():
    from eelpipe.run.cost import deal_cases

    cases = _study_like_cases()
    jobs = deal_cases(cases, 16)
    assert 1 <= len(jobs) <= 16 and all(jobs)
    dealt = [c for j in jobs for c in j]
    assert sorted(dealt) == sorted(c for c, _f in cases) and len(set(dealt)) == len(dealt)
    assert deal_cases(list(reversed(cases)), 16) == jobs        # input order does not matter


def test_deal_cases_keeps_frequencies_together_and_balances_the_cost():
    from eelpipe.run.cost import case_cost_core_s, deal_cases

    cases = _study_like_cases()
    freq = dict(cases)
    jobs = deal_cases(cases, 16)
    # contiguous in frequency: a job's highest frequency is at most the next job's lowest
    for a, b in itertools.pairwise(jobs):
        assert max(freq[c] for c in a) <= min(freq[c] for c in b)
    # calcium tables built (one per frequency of a job): at most n_freq + n_jobs - 1, against
    # about one per frequency per job when cases are dealt without regard to frequency
    n_freq = len(set(freq.values()))
    assert sum(len({freq[c] for c in j}) for j in jobs) <= n_freq + len(jobs) - 1
    cost = [sum(case_cost_core_s(freq[c]) for c in j) for j in jobs]
    share = sum(cost) / len(jobs)
    biggest_case = max(case_cost_core_s(f) for _c, f in cases)
    assert max(cost) <= share + biggest_case
    assert min(cost) >= share - biggest_case


def test_deal_cases_groups_stiffnesses_within_a_frequency():
    """With stiffnesses, a frequency's cases are cut in order of E: the jobs of one frequency
    hold disjoint, increasing ranges of E, and each job's expected cost (E included) is within
    one case of the share."""
    import random

    from eelpipe.run.cost import case_cost_core_s, deal_cases

    rng = random.Random(5)
    cases = [(f"E{E}_D0.0{i % 9 + 1}_f{f:g}_c{i}", f, float(E))
             for i, (f, E) in enumerate((rng.choice([1.0, 3.0]), rng.choice([1e3, 1e4, 1e5, 1e6]))
                                        for _ in range(200))]
    axes = {c: (f, E) for c, f, E in cases}
    jobs = deal_cases(cases, 8)
    for a, b in itertools.pairwise(jobs):
        fa, fb = max(axes[c][0] for c in a), min(axes[c][0] for c in b)
        assert fa <= fb
        if {axes[c][0] for c in a} == {axes[c][0] for c in b} == {fa}:
            assert max(axes[c][1] for c in a) <= min(axes[c][1] for c in b)
    costs = [sum(case_cost_core_s(*axes[c]) for c in j) for j in jobs]
    share = sum(costs) / len(jobs)
    biggest = max(case_cost_core_s(f, E) for _c, f, E in cases)
    assert max(costs) <= share + biggest and min(costs) >= share - biggest
    # the stiff jobs hold fewer cases than the soft ones of the same frequency
    first_f = [j for j in jobs if {axes[c][0] for c in j} == {1.0}]
    assert len(first_f) >= 2 and len(first_f[0]) > len(first_f[-1])


def test_deal_cases_small_inputs_and_bad_job_counts():
    from eelpipe.run.cost import deal_cases

    assert deal_cases([], 4) == []
    assert deal_cases([("a", 1.0), ("b", 5.0)], 8) == [["a"], ["b"]]
    assert deal_cases([("a", 1.0), ("b", 5.0)], 1) == [["a", "b"]]
    with pytest.raises(ValueError, match="n_jobs"):
        deal_cases([("a", 1.0)], 0)
