"""Where a sweep stands and what the rest will cost (``eelpipe progress``).

The expected cases are the workflow's own case list: :func:`planned_cases` resolves a config the
way ``workflow/rules/common.smk`` does (each selected figure's plan function of
:mod:`eelpipe.figures.registry` on its ``grids`` block, the baseline and the case defaults; the
union of every figure's table and file cases), from ``config/config.yaml`` with any override
files merged over it as Snakemake's ``--configfile`` merges them (:func:`load_config`).
``tests/test_progress.py`` checks it against the smoke and full studies' case tables.

The finished cases are the case files under ``results/cases``: their ``status`` and
``wall_time_s`` (the case's share of its ensemble job's wall time, single-threaded, so
core-seconds). A missing case is expected to cost what :func:`eelpipe.run.cost.case_cost_core_s`
gives for its frequency and stiffness, scaled by how the finished cases at its frequency compare
with that estimate (their measured core-seconds over their estimated ones: a machine slower or
faster than the one the costs were measured on, or a different body model), or all finished
cases where none of its frequency is done. The workflow deals its jobs by frequency and then
stiffness, so the finished cases of a frequency are often its softest: the scale, not their
mean, carries over to the stiff ones.
"""

from __future__ import annotations

import copy
import os
import statistics
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..model.params import STUDY_MU_B_PA_S, STUDY_N_LINKS, parse_case_id
from ..run.cost import case_cost_core_s

#: the schema's defaults of the keys the plans read (workflow/schemas/config.schema.yaml)
CASE_DEFAULTS = {"mu_b_Pa_s": STUDY_MU_B_PA_S, "n_links": STUDY_N_LINKS}


def merge_config(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """``override`` merged over ``base`` as Snakemake merges ``--configfile`` files: mappings key
    by key (recursively), every other value (lists, numbers) replaced."""
    out = copy.deepcopy(dict(base))
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge_config(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def load_config(paths: Sequence[str | os.PathLike[str]]) -> dict[str, Any]:
    """The config of ``snakemake --configfile paths[1:]`` run with ``paths[0]`` as the
    workflow's own config file (normally config/config.yaml)."""
    config: dict[str, Any] = {}
    for path in paths:
        with open(path) as fh:
            config = merge_config(config, yaml.safe_load(fh) or {})
    return config


def planned_cases(config: Mapping[str, Any]) -> list[str]:
    """Sorted unique case ids that the workflow simulates for ``config`` (common.smk's
    ``ALL_CASES``)."""
    from ..figures.plans import PlanContext
    from ..figures.registry import REGISTRY

    defaults = {**CASE_DEFAULTS, **config.get("case_defaults", {})}
    cases: set[str] = set()
    for name in config.get("figures", list(REGISTRY)):
        if name not in REGISTRY:
            raise ValueError(f"config 'figures': unknown figure {name!r}")
        info = REGISTRY[name]
        grid = None if info.grid is None else config["grids"][name]
        ctx = PlanContext(name=name, grid=grid, baseline=config["baseline"],
                          mu_b_Pa_s=float(defaults["mu_b_Pa_s"]),
                          n_links=int(defaults["n_links"]),
                          sim_overrides=dict(sorted(config.get("sim_overrides", {}).items())))
        plan = info.plan(ctx)
        cases.update(plan.table_cases, plan.file_cases)
    return sorted(cases)


@dataclass
class Done:
    """One finished case file."""

    case: str
    freq_Hz: float
    status: str
    core_s: float


def finished_cases(cases_dir: str | os.PathLike[str], recursive: bool = False) -> list[Done]:
    """The case files in ``cases_dir`` (their global attributes only); ``recursive``: also those
    of its sub-folders (every parameter set's folder, results/cases/p<key>)."""
    from ..results.io import read_attrs

    out = []
    for nc in sorted(Path(cases_dir).glob("**/*.nc" if recursive else "*.nc")):
        attrs = read_attrs(nc)
        out.append(Done(nc.stem, parse_case_id(nc.stem)["freq_Hz"], str(attrs["status"]),
                        float(attrs["wall_time_s"])))
    return out


@dataclass
class Progress:
    """What :func:`progress` found: the finished expected cases, those to go, and the extra
    files (case files the config does not ask for, e.g. from another config)."""

    done: list[Done]
    missing: list[str]
    extra: list[Done]
    expected: int | None
    mean_core_s: dict[float, float] = field(default_factory=dict)
    #: per frequency: the finished cases' core-seconds over their estimate (case_cost_core_s
    #: of their frequency and stiffness)
    cost_scale: dict[float, float] = field(default_factory=dict)
    #: the same over every finished case (1 when none is done)
    cost_scale_all: float = 1.0

    @property
    def remaining_core_s(self) -> float:
        """Expected core-seconds of the missing cases (:meth:`case_cost` of each)."""
        total = 0.0
        for c in self.missing:
            axes = parse_case_id(c)
            total += self.case_cost(axes["freq_Hz"], axes["E_Pa"])
        return total

    def case_cost(self, freq_Hz: float, E_Pa: float | None = None) -> float:
        """Expected core-seconds of a case: with ``E_Pa``, ``case_cost_core_s(freq_Hz, E_Pa)``
        times :attr:`cost_scale` at ``freq_Hz`` (:attr:`cost_scale_all` where no case of that
        frequency is done); without, the mean of the finished cases at ``freq_Hz``, else the
        measured mean."""
        if E_Pa is None:
            return self.mean_core_s.get(freq_Hz, case_cost_core_s(freq_Hz))
        return case_cost_core_s(freq_Hz, E_Pa) * self.cost_scale.get(freq_Hz,
                                                                      self.cost_scale_all)

    def eta_min(self, cores: int) -> float:
        """Wall minutes the missing cases take on ``cores`` cores (perfectly shared)."""
        return self.remaining_core_s / max(int(cores), 1) / 60.0


def progress(finished: Iterable[Done], expected: Sequence[str] | None) -> Progress:
    """Finished vs expected (``expected`` None: every finished file counts, nothing is known to
    be missing). The per-frequency means come from the finished expected cases."""
    finished = list(finished)
    want = None if expected is None else set(expected)
    done = [d for d in finished if want is None or d.case in want]
    by_f: dict[float, list[float]] = defaultdict(list)
    estimate_by_f: dict[float, float] = defaultdict(float)
    for d in done:                       # the means of the config's own cases only
        by_f[d.freq_Hz].append(d.core_s)
        estimate_by_f[d.freq_Hz] += case_cost_core_s(d.freq_Hz, parse_case_id(d.case)["E_Pa"])
    means = {f: statistics.fmean(v) for f, v in by_f.items()}
    scale = {f: sum(v) / estimate_by_f[f] for f, v in by_f.items()}
    scale_all = sum(map(sum, by_f.values())) / sum(estimate_by_f.values()) if done else 1.0
    if want is None:
        return Progress(done, [], [], None, means, scale, scale_all)
    have = {d.case for d in done}
    return Progress(done, sorted(want - have), [d for d in finished if d.case not in want],
                    len(want), means, scale, scale_all)


def _stats(values: list[float]) -> str:
    if not values:
        return f"{0:5d}"
    return (f"{len(values):5d} {statistics.median(values):8.1f} {statistics.fmean(values):8.1f} "
            f"{max(values):8.1f}")


def report(p: Progress, cores: int) -> str:
    """The plain-text report of ``eelpipe progress``."""
    lines = []
    total = sum(d.core_s for d in p.done)
    if p.expected is None:
        lines.append(f"{len(p.done)} cases done (no config: nothing known about the rest), "
                     f"{total / 3600:.2f} core-hours")
    else:
        pct = 100.0 * len(p.done) / p.expected if p.expected else 100.0
        lines.append(f"{len(p.done)} of {p.expected} expected cases done ({pct:.1f} %), "
                     f"{total / 3600:.2f} core-hours")
    if p.extra:
        lines.append(f"{len(p.extra)} other case file(s) not in the config's case list")
    by_status: dict[str, list[float]] = defaultdict(list)
    by_f: dict[float, list[Done]] = defaultdict(list)
    for d in p.done:
        by_status[d.status].append(d.core_s)
        by_f[d.freq_Hz].append(d)
    if p.done:
        lines += ["", f"{'status':12s} {'n':>5s} {'median s':>8s} {'mean s':>8s} {'max s':>8s}"]
        lines += [f"{s:12s} {_stats(v)}" for s, v in sorted(by_status.items())]
        head = f"{'f (Hz)':>6s} {'n':>5s} {'median s':>8s} {'mean s':>8s} {'max s':>8s}"
        lines += ["", f"{head}  statuses"]
        for f in sorted(by_f):
            counts: dict[str, int] = defaultdict(int)
            for d in by_f[f]:
                counts[d.status] += 1
            lines.append(f"{f:6g} {_stats([d.core_s for d in by_f[f]])}  "
                         + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    if p.expected is not None:
        lines.append("")
        if p.missing:
            lines.append(f"{len(p.missing)} cases to go: about {p.remaining_core_s / 3600:.2f} "
                         f"core-hours, ETA {p.eta_min(cores):.0f} min on {cores} core(s) "
                         "(simulations only)")
        else:
            lines.append("nothing to go: every expected case has its file")
    return "\n".join(lines)
