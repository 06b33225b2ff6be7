"""What simulations cost: the measured core-seconds per case, for dealing cases into ensemble
jobs, for the scheduler's time and memory requests and priorities of the simulate jobs
(workflow/rules/simulate.smk) and for the ETA of ``eelpipe progress``.

The numbers are measurements, not a model of the solver, from the MODEL_VERSION 10 full run of
2026-12-23 (``config/config.yaml`` from nothing, 1127 cases in 24 ensemble jobs dealt by
frequency and stiffness, 2 cores, two jobs at a time): each case file's ``wall_time_s`` (its share
of its single-threaded ensemble job's integration time), averaged per activation frequency; the
relative cost of a body of stiffness E against the mean case of its frequency (a fit to those
shares, :func:`fit_case_costs`); and the fixed cost of one job beyond its cases' shares (start-up,
imports, calcium tables, writing the case files). ``python scripts/fit_case_costs.py results``
prints the tables of a finished run (``eelpipe progress`` prints the per-frequency means of any
``results/``).

The full config's 12 jobs (config ``sim_jobs``) dealt with these tables are estimated at 117-119 s
each and took 101-119 s of CPU alone on the 2-core test machine with MODEL_VERSION 10, 74-123 s
with MODEL_VERSION 11, whose one-cycle window makes the 1.5-5 Hz cases 13-39 % cheaper, and
60-86 s with MODEL_VERSION 12 (on a faster hour; 12 % less CPU than MODEL_VERSION 11 side by
side, ``tests/golden/job_times.tsv``). The tables stay MODEL_VERSION 10's: refitted to MODEL_VERSION 11
they would split the stiff 0.5 Hz bodies over two jobs (docs/performance.md). Dealt
into 24 jobs, the same tables split the stiff 0.5 Hz bodies into ensembles of 10-16 cases, which
costs more than it saves (an ensemble pays its per-step overhead until its slowest case ends,
which an additive per-case cost does not see; docs/performance.md, "The 2026-12-23 night
round"); in 12 jobs they are one ensemble of 28 (and the stiffest few, with the soft 1 Hz
bodies, a second).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence

from ..model.params import parse_case_id

#: activation frequency (Hz) -> mean core-seconds per case, MODEL_VERSION 10 full run (24 jobs)
MEASURED_CASE_CORE_S: dict[float, float] = {
    0.5: 2.77, 1.0: 1.18, 1.5: 0.96, 2.0: 0.86, 2.5: 0.85,
    3.0: 0.78, 3.5: 1.05, 4.0: 1.08, 4.5: 1.18, 5.0: 1.01,
}
#: log10(E_Pa) -> cost of a case against the mean of its frequency: least-squares hat-function
#: fit to the same run's per-case shares (R^2 = 0.57). Stiff bodies cost 5x soft ones: the link
#: angular velocities' tolerance floor sets their steps (docs/model-choices.md §12.1).
STIFFNESS_COST_FACTOR: dict[float, float] = {
    3.0: 0.44, 3.5: 0.44, 4.0: 0.48, 4.5: 0.70, 5.0: 0.95, 5.5: 1.29, 6.0: 2.14,
}
#: fixed seconds of one simulate job beyond its cases' shares (measured on MODEL_VERSION 8: 1.7 s
#: + 0.1 s per case, about 11 s for a full-config job of 94 cases)
JOB_OVERHEAD_S = 10.0
#: request = margin x estimate, rounded up to whole minutes. The full config's 12 jobs are
#: estimated at 117-119 s and took 60-86 s of CPU on the 2-core test machine (MODEL_VERSION 12,
#: 2026-12-24; MODEL_VERSION 11: 74-123 s, more than 2 min for the longest);
#: with 1.25 each asks for 3 min, 2.08-3.0x (tests/golden/job_times.tsv,
#: benchmarks/bench_job_runtime.py;
#: tests/test_cost.py keeps every measured job's request within 1.25-3x its time). A job that
#: runs out of time is retried once with twice the time (attempt).
RUNTIME_MARGIN = 1.25
#: no job asks for less (minutes): SLURM's granularity
MIN_RUNTIME_MIN = 1


#: memory request of a simulate job: a base plus a share per case (MB). Measured peak RSS of the
#: MODEL_VERSION 10 full run's 24 jobs: 233 MB + 15.6 MB per case on average, at most 1.44x
#: that (a job holds each case's samples, 1.3 MB per simulated second, until the case is
#: written); the request is about twice the average
JOB_MEMORY_BASE_MB = 300
JOB_MEMORY_PER_CASE_MB = 30


def _interpolate_held(table: dict[float, float], x: float) -> float:
    """``table`` linearly interpolated at ``x``, held constant beyond its first and last keys."""
    xs = sorted(table)
    if x <= xs[0]:
        return table[xs[0]]
    if x >= xs[-1]:
        return table[xs[-1]]
    for lo, hi in itertools.pairwise(xs):
        if lo <= x <= hi:
            w = (x - lo) / (hi - lo)
            return (1 - w) * table[lo] + w * table[hi]
    raise AssertionError("unreachable")  # pragma: no cover


def stiffness_cost_factor(E_Pa: float) -> float:
    """Relative cost of a body of stiffness ``E_Pa`` against the mean case of its frequency
    (:data:`STIFFNESS_COST_FACTOR`, linear in log10 E, held beyond 1 kPa and 1 MPa)."""
    E = float(E_Pa)
    if not math.isfinite(E) or E <= 0:
        raise ValueError(f"E_Pa must be a positive number, got {E_Pa!r}")
    return _interpolate_held(STIFFNESS_COST_FACTOR, math.log10(E))


def case_cost_core_s(freq_Hz: float, E_Pa: float | None = None) -> float:
    """Expected core-seconds of one case at ``freq_Hz``: the measured mean, linearly interpolated
    between the measured frequencies and held constant beyond them; with ``E_Pa``, times the
    body's :func:`stiffness_cost_factor`."""
    f = float(freq_Hz)
    if not math.isfinite(f) or f <= 0:
        raise ValueError(f"freq_Hz must be a positive number, got {freq_Hz!r}")
    mean = _interpolate_held(MEASURED_CASE_CORE_S, f)
    return mean if E_Pa is None else mean * stiffness_cost_factor(E_Pa)


def _case_costs(freqs_Hz: Iterable[float], E_Pa: Iterable[float] | None) -> list[float]:
    freqs = list(freqs_Hz)
    if E_Pa is None:
        return [case_cost_core_s(f) for f in freqs]
    Es = list(E_Pa)
    if len(Es) != len(freqs):
        raise ValueError(f"{len(freqs)} frequencies but {len(Es)} stiffnesses")
    return [case_cost_core_s(f, E) for f, E in zip(freqs, Es, strict=True)]


def job_cost_core_s(freqs_Hz: Iterable[float], E_Pa: Iterable[float] | None = None) -> float:
    """Expected core-seconds of one simulate job with one case per frequency in ``freqs_Hz``
    (and, if given, per stiffness in ``E_Pa``, in the same order), its fixed cost included."""
    return JOB_OVERHEAD_S + sum(_case_costs(freqs_Hz, E_Pa))


def job_runtime_min(freqs_Hz: Iterable[float], attempt: int = 1, *,
                    E_Pa: Iterable[float] | None = None, margin: float = RUNTIME_MARGIN,
                    minimum_min: int = MIN_RUNTIME_MIN) -> int:
    """The time limit (whole minutes) to request for one simulate job: ``margin`` x its expected
    cost (:func:`job_cost_core_s`; the job is single-threaded, so core-seconds are seconds), at
    least ``minimum_min``, times ``attempt`` (a retried job gets twice the time, and so on)."""
    if attempt < 1:
        raise ValueError(f"attempt must be >= 1, got {attempt}")
    estimate_min = margin * job_cost_core_s(freqs_Hz, E_Pa) / 60.0
    return max(minimum_min, math.ceil(estimate_min)) * int(attempt)


def _freqs_and_stiffnesses(case_ids: Sequence[str]) -> tuple[list[float], list[float]]:
    """freq_Hz and E_Pa of each canonical case id (:func:`eelpipe.model.params.parse_case_id`)."""
    axes = [parse_case_id(c) for c in case_ids]
    return [a["freq_Hz"] for a in axes], [a["E_Pa"] for a in axes]


def job_memory_mb(n_cases: int, attempt: int = 1) -> int:
    """The memory (MB) to request for one simulate job of ``n_cases`` cases, times ``attempt``."""
    if attempt < 1:
        raise ValueError(f"attempt must be >= 1, got {attempt}")
    if n_cases < 0:
        raise ValueError(f"n_cases must be >= 0, got {n_cases}")
    return (JOB_MEMORY_BASE_MB + JOB_MEMORY_PER_CASE_MB * int(n_cases)) * int(attempt)


def job_priority(case_ids: Sequence[str]) -> int:
    """The scheduler priority of the simulate job holding these canonical case ids: its expected
    core-seconds (:func:`job_cost_core_s`), rounded. Snakemake starts the highest priority first,
    so the longest jobs run first and the last ones to start are the shortest (the tail of a run
    on few cores is short: longest processing time first)."""
    return round(job_cost_core_s(*_freqs_and_stiffnesses(case_ids)))


def deal_cases(cases: Iterable[tuple[str, float] | tuple[str, float, float]], n_jobs: int,
               ) -> list[list[str]]:
    """Deal cases into at most ``n_jobs`` ensemble jobs of about equal expected cost, each holding
    neighbouring frequencies and, within a frequency, neighbouring stiffnesses.

    ``cases`` are (case id, freq_Hz) or (case id, freq_Hz, E_Pa) tuples. They are sorted by
    frequency, stiffness (when given), then id, and cut into contiguous runs, a new job starting
    once the current one holds its share of the total expected cost (:func:`case_cost_core_s`).
    A job of one or two frequencies builds one or two calcium tables instead of one per
    frequency of the study, and cases of similar frequency and stiffness take similar numbers
    of steps, so the ensemble does not run on with a few stragglers (the per-step cost of an
    ensemble falls with the number of cases it still holds). Which job a case lands in does not
    change its numbers (an ensemble member's numbers are those it gets alone) and, with the
    workflow planning only the cases still to run, does not make a finished case rerun.
    Deterministic: the same cases give the same jobs. Returns the jobs' case ids (none empty)."""
    if n_jobs < 1:
        raise ValueError(f"n_jobs must be >= 1, got {n_jobs}")
    # (frequency, has a stiffness, stiffness, id): cases without E sort before those with it
    order = sorted((float(c[1]), len(c) > 2, float(c[2]) if len(c) > 2 else 0.0, str(c[0]))
                   for c in cases)
    if not order:
        return []
    costs = [case_cost_core_s(f, E if has_E else None) for f, has_E, E, _c in order]
    share = sum(costs) / n_jobs
    jobs: list[list[str]] = [[]]
    acc = 0.0
    for (_f, _has_E, _E, cid), cost in zip(order, costs, strict=True):
        if jobs[-1] and acc + 0.5 * cost > share * len(jobs) and len(jobs) < n_jobs:
            jobs.append([])
        jobs[-1].append(cid)
        acc += cost
    return jobs


def deal_case_ids(case_ids: Iterable[str], n_jobs: int) -> list[list[str]]:
    """:func:`deal_cases` for canonical case ids: each id's frequency and stiffness are read
    from the id (:func:`eelpipe.model.params.parse_case_id`)."""
    axes = {c: parse_case_id(c) for c in case_ids}
    return deal_cases([(c, a["freq_Hz"], a["E_Pa"]) for c, a in axes.items()], n_jobs)


def job_runtime_min_of_ids(case_ids: Sequence[str], attempt: int = 1) -> int:
    """:func:`job_runtime_min` of the job holding these canonical case ids (frequency and
    stiffness read from each id)."""
    freqs, Es = _freqs_and_stiffnesses(case_ids)
    return job_runtime_min(freqs, attempt, E_Pa=Es)


#: knots (log10 E_Pa) of the stiffness factor's hat functions
STIFFNESS_KNOTS_LOG10_E: tuple[float, ...] = (3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0)


def fit_case_costs(freqs_Hz: Sequence[float], E_Pa: Sequence[float], core_s: Sequence[float],
                   min_cases: int = 5, knots: Sequence[float] = STIFFNESS_KNOTS_LOG10_E,
                   ) -> tuple[dict[float, float], dict[float, float], float]:
    """The cost tables from measured per-case core-seconds (e.g. the case files' ``wall_time_s``
    of a full run): the mean per frequency (:data:`MEASURED_CASE_CORE_S`, frequencies with at
    least ``min_cases`` cases), the stiffness factor (:data:`STIFFNESS_COST_FACTOR`: least squares
    of each case's cost over its frequency's mean by hat functions in log10 E on ``knots``), and
    the fit's R^2 over those cases (before the factors are made non-decreasing in E). Values
    rounded to 2 decimals, as the tables hold them."""
    import numpy as np  # here: the workflow imports this module to parse itself without numpy

    f = np.asarray(freqs_Hz, dtype=float)
    lg = np.log10(np.asarray(E_Pa, dtype=float))
    c = np.asarray(core_s, dtype=float)
    if not (f.shape == lg.shape == c.shape) or f.size == 0:
        raise ValueError("freqs_Hz, E_Pa and core_s must be non-empty and of one length")
    means: dict[float, float] = {}
    use = np.zeros(f.size, dtype=bool)
    for fv in np.unique(f):
        sel = f == fv
        if sel.sum() >= min_cases:
            means[float(fv)] = float(c[sel].mean())
            use |= sel
    if not means:
        raise ValueError(f"no frequency has {min_cases} cases")
    rel = c[use] / np.array([means[float(fv)] for fv in f[use]])
    x = np.clip(lg[use], knots[0], knots[-1])
    basis = np.stack([np.interp(x, knots, np.eye(len(knots))[j]) for j in range(len(knots))],
                     axis=1)                                            # hat functions
    coef, *_ = np.linalg.lstsq(basis, rel, rcond=None)
    resid = rel - basis @ coef
    coef = np.maximum.accumulate(coef)      # non-decreasing in E (the soft end is noise)
    r2 = 1.0 - float(resid @ resid) / float(((rel - rel.mean()) ** 2).sum())
    return ({k: round(v, 2) for k, v in means.items()},
            {float(k): round(float(v), 2) for k, v in zip(knots, coef, strict=True)}, r2)
