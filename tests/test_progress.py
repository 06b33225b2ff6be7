"""eelpipe.study.progress and ``eelpipe progress``: the workflow's case list from a config, cases
done / to go, the ETA."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import netCDF4
import pytest
import yaml

from eelpipe.model.params import parse_case_id
from eelpipe.run import cost
from eelpipe.run.readings import case_dir
from eelpipe.study import progress

ROOT = Path(__file__).resolve().parents[1]
FULL = [ROOT / "config" / "config.yaml"]
SMOKE = [*FULL, ROOT / "config" / "smoke.yaml"]


def _golden_ids(name: str) -> list[str]:
    with open(ROOT / "tests" / "golden" / name, newline="") as fh:
        return sorted(r["case_id"] for r in csv.DictReader(fh))


@pytest.mark.parametrize(("paths", "golden"), [(FULL, "study_cases.csv"),
                                               (SMOKE, "smoke_cases.csv")],
                         ids=["full", "smoke"])
def test_planned_cases_are_the_workflows(paths, golden):
    """The goldens are the cases.csv of the full and smoke runs: every case the workflow ran."""
    assert progress.planned_cases(progress.load_config(paths)) == _golden_ids(golden)


def test_merge_config_like_snakemake():
    base = {"a": {"x": 1, "y": [1, 2]}, "b": 1, "figures": ["fig10", "fig12"]}
    over = {"a": {"y": [3]}, "figures": ["fig12"]}
    assert progress.merge_config(base, over) == {"a": {"x": 1, "y": [3]}, "b": 1,
                                                 "figures": ["fig12"]}
    assert base["a"]["y"] == [1, 2]                      # the base is not changed


def test_planned_cases_refuses_an_unknown_figure():
    config = progress.load_config(FULL) | {"figures": ["fig99"]}
    with pytest.raises(ValueError, match="fig99"):
        progress.planned_cases(config)


def _case_file(folder: Path, cid: str, status: str, wall_s: float) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    with netCDF4.Dataset(folder / f"{cid}.nc", "w") as nc:
        nc.setncatts({"case_id": cid, "status": status, "wall_time_s": wall_s})


def test_progress_counts_and_eta(tmp_path):
    ids = _golden_ids("smoke_cases.csv")
    f1 = [c for c in ids if parse_case_id(c)["freq_Hz"] == 1.0]
    other = [c for c in ids if parse_case_id(c)["freq_Hz"] != 1.0]
    assert len(f1) >= 3 and other
    cases = tmp_path / "results" / "cases"
    _case_file(cases, f1[0], "ok", 10.0)
    _case_file(cases, f1[1], "buckled", 20.0)
    _case_file(cases, "E1_D0_f1_mu3000_N40_water", "ok", 99.0)       # not in the config
    p = progress.progress(progress.finished_cases(cases), progress.planned_cases(
        progress.load_config(SMOKE)))
    assert (len(p.done), p.expected, len(p.missing), len(p.extra)) == (2, len(ids), len(ids) - 2,
                                                                      1)
    # a missing case costs the measured cost of its frequency and stiffness, scaled by the two
    # finished 1 Hz cases' 30 s over their estimate (the only finished cases: at every frequency)
    def estimate(c):
        return cost.case_cost_core_s(parse_case_id(c)["freq_Hz"], parse_case_id(c)["E_Pa"])

    scale = 30.0 / (estimate(f1[0]) + estimate(f1[1]))
    want = scale * (sum(estimate(c) for c in f1[2:]) + sum(estimate(c) for c in other))
    assert p.cost_scale == {1.0: pytest.approx(scale)} and p.mean_core_s == {1.0: 15.0}
    assert p.cost_scale_all == pytest.approx(scale)
    assert p.remaining_core_s == pytest.approx(want)
    assert p.eta_min(2) == pytest.approx(want / 2 / 60)
    # the stiffness factor carries over: a 1 MPa body at 1 Hz costs 2.04 / 0.42 times a 1 kPa one
    assert p.case_cost(1.0, 1.0e6) / p.case_cost(1.0, 1.0e3) == pytest.approx(
        cost.stiffness_cost_factor(1.0e6) / cost.stiffness_cost_factor(1.0e3))
    assert p.case_cost(1.0) == 15.0
    text = progress.report(p, 2)
    assert f"2 of {len(ids)} expected cases done" in text
    assert "1 other case file(s)" in text and f"{len(ids) - 2} cases to go" in text


def test_command(tmp_path):
    ids = _golden_ids("smoke_cases.csv")
    # the smoke's sim_overrides are not the defaults: its cases have their own folder
    smoke = yaml.safe_load(SMOKE[-1].read_text())["sim_overrides"]
    cases = tmp_path / case_dir(smoke)
    assert cases.parent.name == "cases"
    for cid in ids:
        _case_file(cases, cid, "ok", 1.0)
    run = [sys.executable, "-m", "eelpipe.cli", "progress", str(tmp_path / "results")]
    res = subprocess.run([*run, "--config", *map(str, SMOKE)], capture_output=True, text=True,
                         check=True)
    assert f"{len(ids)} of {len(ids)} expected cases done (100.0 %)" in res.stdout
    assert "nothing to go" in res.stdout
    res = subprocess.run([*run, "--config", str(tmp_path / "nope.yaml")], capture_output=True,
                         text=True, check=False)
    assert res.returncode == 2 and "nope.yaml" in res.stderr
    res = subprocess.run(run, capture_output=True, text=True, check=True, cwd=tmp_path)
    assert f"{len(ids)} cases done (no config" in res.stdout


def test_missing_cost_scales_per_frequency_else_over_all_finished():
    """A missing case costs its measured-cost estimate times its frequency's measured/estimated
    ratio, or the ratio over all finished cases where none of its frequency is done."""
    def cid(E, f):
        return f"E{E:g}_D0.05_f{f:g}_mu3000_N40_water"

    def est(E, f):
        return cost.case_cost_core_s(f, E)

    done = [progress.Done(cid(1e4, 1.0), 1.0, "ok", 2.0 * est(1e4, 1.0)),
            progress.Done(cid(1e4, 3.0), 3.0, "ok", 0.5 * est(1e4, 3.0))]
    missing = [cid(1e6, 1.0), cid(1e6, 3.0), cid(1e6, 5.0)]
    p = progress.progress(done, [d.case for d in done] + missing)
    assert p.missing == sorted(missing)
    scale_all = (2.0 * est(1e4, 1.0) + 0.5 * est(1e4, 3.0)) / (est(1e4, 1.0) + est(1e4, 3.0))
    assert p.cost_scale == {1.0: pytest.approx(2.0), 3.0: pytest.approx(0.5)}
    assert p.cost_scale_all == pytest.approx(scale_all)
    assert p.remaining_core_s == pytest.approx(2.0 * est(1e6, 1.0) + 0.5 * est(1e6, 3.0)
                                               + scale_all * est(1e6, 5.0))
