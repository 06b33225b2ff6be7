"""The Snakemake workflow: config schema, case ids, case counts (dry runs through the CLI).

Snakemake is only ever called as ``python -m snakemake`` in a subprocess, in a temporary copy of
``workflow/`` and ``config/`` so that no ``.snakemake/`` or results appear in the repository.
Tests that execute jobs for real are marked ``workflow``.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from eelpipe.figures.registry import REGISTRY
from eelpipe.model.params import CASE_KEYS, case_id, field_info, fmt_num, parse_case_id
from eelpipe.run.readings import case_dir

REPO = Path(__file__).resolve().parents[1]
#: what the workflow can build: the registry figures (the animation last)
TARGETS = list(REGISTRY)
SCHEMA = REPO / "workflow" / "schemas" / "config.schema.yaml"


# ---- helpers ---------------------------------------------------------------------------------------

@pytest.fixture
def wf(tmp_path, workflow_copier):
    """A scratch copy of the workflow and its configs; returns its directory."""
    return workflow_copier(tmp_path)


def snakemake(cwd: Path, *args: str, timeout: float = 300,
              env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """``python -m snakemake`` with the default workflow profile (cores 2, greedy scheduler)."""
    profile = ["--workflow-profile", "workflow/profiles/default"]
    return subprocess.run([sys.executable, "-m", "snakemake", *profile, *args], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout, check=False, env=env)


def job_counts(output: str) -> dict[str, int]:
    """Parse the 'Job stats' table of a dry run."""
    counts: dict[str, int] = {}
    block = output.split("Job stats:", 1)[1]
    for line in block.splitlines()[3:]:
        m = re.fullmatch(r"(\w+)\s+(\d+)", line.strip())
        if not m:
            break
        counts[m.group(1)] = int(m.group(2))
    return counts


def simulated_cases(output: str) -> list[str]:
    """Case ids in the simulate jobs' shell commands of a dry run with -p (one entry per
    simulation: `eelpipe simulate-cases ID ... --out-dir` or `eelpipe simulate ... --out`)."""
    ids = []
    for line in output.splitlines():
        if "eelpipe simulate-cases " in line:
            words = line.split("eelpipe simulate-cases ", 1)[1].split()
            ids += [w for w in words if re.fullmatch(r"E\S+_(water|dry)", w)]
        elif "eelpipe simulate " in line:
            ids += re.findall(r"--out results/cases/(?:p[0-9a-f]+/)?(\S+)\.nc", line)
    return ids


def simulate_jobs(counts: dict[str, int]) -> int:
    return sum(v for k, v in counts.items() if k == "simulate" or k.startswith("simulate_"))


SMOKE_TEXT = (REPO / "config" / "smoke.yaml").read_text()


def smoke_with(old: str, new: str) -> str:
    assert old in SMOKE_TEXT, old
    return SMOKE_TEXT.replace(old, new, 1)


# ---- schema rejections -----------------------------------------------------------------------------

BAD_CONFIGS = {
    "typo_top_level_key": (SMOKE_TEXT + "\nsim_overide: {t_max_s: 3.0}\n", ["sim_overide"]),
    "typo_grid_key": (smoke_with("  fig18:\n    E_Pa:", "  fig18:\n    E_pa:"), ["E_pa"]),
    "typo_sim_override": (smoke_with("  t_max_s: 3.0", "  t_max: 3.0"), ["t_max"]),
    "yaml_1e5_is_a_string": (smoke_with("baseline:\n  E_Pa: 1.0e+5", "baseline:\n  E_Pa: 1e5"),
                             ["'1e5' is not of type 'number'", "['baseline']['E_Pa']"]),
    "yaml_1e5_in_a_grid": (smoke_with("    E_Pa: [1.0e+4, 1.0e+5]", "    E_Pa: [1.0e+4, 1e5]"),
                           ["'1e5' is not of type 'number'", "['fig18']['E_Pa'][1]"]),
    "negative_E": (smoke_with("baseline:\n  E_Pa: 1.0e+5", "baseline:\n  E_Pa: -1.0e+5"),
                   ["['baseline']['E_Pa']", "minimum"]),
    "D_above_one": (smoke_with("    D: &D_lines [0.05, 0.11]", "    D: &D_lines [0.05, 1.1]"),
                    ["['D'][1]", "maximum"]),
    "empty_grid": (smoke_with("    E_Pa: [1.0e+4, 1.0e+5]", "    E_Pa: []"),
                   ["['fig18']['E_Pa']", "non-empty"]),
    "unknown_figure": (smoke_with("fig18, animation]", "fig18, fig99, animation]"),
                       ["fig99", "['figures']"]),
    "range_without_num": (smoke_with("num: 3}}]", "nm: 3}}]"), ["nm"]),
    "range_stop_below_start": (smoke_with("{start: 1.0e+3, stop: 1.0e+5, num: 3}",
                                          "{start: 1.0e+5, stop: 1.0e+3, num: 3}"),
                               ["grids.fig14.E_Pa[0].log", "smaller than start"]),
    "t_max_below_t_min": (smoke_with("  t_max_s: 3.0", "  t_max_s: 1.0"), ["t_max_s"]),
    "n_links_not_integer": (smoke_with("  n_links: 40", "  n_links: 40.5"), ["n_links"]),
}


@pytest.mark.parametrize("name", sorted(BAD_CONFIGS))
def test_bad_config_is_rejected_naming_the_key(wf, name):
    text, expected = BAD_CONFIGS[name]
    bad = wf / "bad.yaml"
    bad.write_text(text)
    res = snakemake(wf, "-n", "--configfile", str(bad))
    out = res.stdout + res.stderr
    assert res.returncode != 0, out
    for fragment in expected:
        assert fragment in out, f"{fragment!r} not in:\n{out}"
    assert simulate_jobs(job_stats_or_empty(out)) == 0


def job_stats_or_empty(out: str) -> dict[str, int]:
    return job_counts(out) if "Job stats:" in out else {}


def test_schema_lists_exactly_the_registry_figures():
    schema = yaml.safe_load(SCHEMA.read_text())
    names = schema["properties"]["figures"]["items"]["enum"]
    assert names == TARGETS
    assert schema["properties"]["figures"]["default"] == names
    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    assert config["figures"] == names


def test_schema_figure_blocks_match_the_registry():
    """The schema file's figure names and grid blocks are those of the registry (generated by
    workflow/scripts/sync_config_schema.py, which the previous test runs with --check)."""
    from eelpipe.figures.registry import apply_to_schema

    schema = yaml.safe_load(SCHEMA.read_text())
    assert apply_to_schema(yaml.safe_load(SCHEMA.read_text())) == schema
    grids = schema["properties"]["grids"]["properties"]
    assert sorted(grids) == sorted(n for n, info in REGISTRY.items() if info.grid is not None)
    smoke = yaml.safe_load(SMOKE_TEXT)
    assert sorted(smoke["grids"]) == sorted(grids)   # the smoke study sets every grid


def test_schema_sim_overrides_match_model_params():
    """The generated sim_overrides block lists every ModelParams field except the case axes
    (on failure run: python workflow/scripts/sync_config_schema.py)."""
    res = subprocess.run([sys.executable, "workflow/scripts/sync_config_schema.py", "--check"],
                         cwd=REPO, capture_output=True, text=True, check=False)
    assert res.returncode == 0, res.stdout + res.stderr
    props = yaml.safe_load(SCHEMA.read_text())["properties"]["sim_overrides"]["properties"]
    info = {k: v for k, v in field_info().items() if k not in CASE_KEYS}
    assert sorted(props) == sorted(info)
    for name, meta in info.items():
        default = meta["default"]
        if isinstance(default, bool):
            assert props[name]["type"] == "boolean", name
        elif meta.get("choices"):
            assert props[name]["enum"] == list(meta["choices"]), name
        elif isinstance(default, int):
            assert props[name]["type"] == "integer", name
        else:
            assert props[name]["type"] == "number", name


def test_every_number_in_the_schema_is_typed():
    """Closed mappings everywhere (a mapping of named entries, `readings`, checks its names with
    propertyNames and each entry against a closed mapping); every leaf value type-checked."""
    schema = yaml.safe_load(SCHEMA.read_text())

    def resolve(ref):
        node = schema
        for part in ref.removeprefix("#/").split("/"):
            node = node[part]
        return node

    def walk(node, where):
        if isinstance(node, dict) and "if" in node:
            node = {k: v for k, v in node.items() if k != "if"}  # `if: {type: object}` tests
        if isinstance(node, dict):
            named = node.get("additionalProperties")
            if isinstance(named, dict) and "propertyNames" in node:
                entry = resolve(named["$ref"]) if "$ref" in named else named
                assert entry.get("additionalProperties") is False, where
            elif node.get("type") == "object" or "properties" in node:
                assert node.get("additionalProperties") is False, where
            for k, v in node.items():
                walk(v, f"{where}/{k}")
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, f"{where}[{i}]")

    walk(schema, "#")


# ---- case ids --------------------------------------------------------------------------------------

@pytest.mark.parametrize("params", [
    (1.0e5, 0.01, 1.0, 3000.0, 40, True),
    (1.0e6, 0.18, 5.0, 3000.0, 40, True),
    (17782.794100389228, 0.05, 0.5, 3000.0, 40, False),
    (2.0e3, 0.1 + 0.2, 0.1 + 0.2, 0.0, 20, True),
    (1.0e-3, 1.0, 4.75, 1.5e4, 4, False),
])
def test_case_id_round_trip(params):
    cid = case_id(*params)
    back = parse_case_id(cid)
    assert list(back) == list(CASE_KEYS)
    assert case_id(**back) == cid
    for key, value in zip(CASE_KEYS, params, strict=True):
        if isinstance(value, float):
            assert back[key] == float(fmt_num(value))
            assert math.isclose(back[key], value, rel_tol=1e-5)
        else:
            assert back[key] == value


def test_case_id_float_noise_and_spelling():
    assert case_id(1.0e5, 0.1 + 0.2, 1.0) == case_id(100000, 0.3, 1) \
        == "E100000_D0.3_f1_mu3000_N40_water"
    assert case_id(1.0e6, 0.01, 2.5, fluid=False) == "E1e+06_D0.01_f2.5_mu3000_N40_dry"


# ---- dry runs ----------------------------------------------------------------------------------------

def _expand(value):
    """Independent re-implementation of the grid syntax (numpy), for the count check."""
    import numpy as np

    items = value if isinstance(value, list) else [value]
    out = set()
    for item in items:
        if isinstance(item, dict) and "log" in item:
            r = item["log"]
            vals = np.logspace(np.log10(r["start"]), np.log10(r["stop"]), r["num"])
        elif isinstance(item, dict):
            r = item["linear"]
            vals = np.arange(r["start"], r["stop"] + r["step"] / 2, r["step"])
        else:
            vals = [item]
        out.update(float(fmt_num(v)) for v in vals)
    return sorted(out)


def expected_cases(config: dict) -> set[str]:
    g = config["grids"]
    b = config["baseline"]
    cd = config.get("case_defaults", {})
    mu, n = cd.get("mu_b_Pa_s", 3000.0), cd.get("n_links", 40)

    def ids(E, D, f, fluid=True):
        return {case_id(e, d, ff, mu, n, fluid) for e in E for d in D for ff in f}

    cases = ids([b["E_Pa"]], [b["D"]], [b["freq_Hz"]])
    for fig in ("fig10", "fig11", "fig12", "fig13"):
        cases |= ids(_expand(g[fig]["E_Pa"]), _expand(g[fig]["D"]), _expand(g[fig]["freq_Hz"]))
    f14 = g["fig14"]
    cases |= ids(_expand(f14["E_Pa"]) + _expand(f14["envelope_E_Pa"]), [f14["D"]],
                 [f14["freq_Hz"]])
    f15 = g["fig15"]
    cases |= ids([f15["E_Pa"]], [f15["D"]],
                 _expand(f15["freq_Hz"]) + _expand(f15["envelope_freq_Hz"]))
    for fig in ("fig16", "fig17"):
        cases |= ids([*_expand(g[fig]["E_Pa"]), g[fig]["E_soft_Pa"]], _expand(g[fig]["D"]),
                     _expand(g[fig]["freq_Hz"]))
    f18 = g["fig18"]
    for fluid in (True, False):
        cases |= ids(_expand(f18["E_Pa"]), [f18["D"]], [f18["freq_Hz"]], fluid)
    return cases


def test_full_config_dry_run_counts_unique_cases(wf):
    res = snakemake(wf, "-n", "-p")
    out = res.stdout + res.stderr
    assert res.returncode == 0, out
    counts = job_counts(out)
    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    n_expected = len(expected_cases(config))
    cases = simulated_cases(out)
    assert len(cases) == len(set(cases)) == n_expected        # every case once
    assert set(cases) == expected_cases(config)
    # dealt into at most sim_jobs ensemble jobs
    assert "simulate" not in counts and simulate_jobs(counts) <= config["sim_jobs"]
    assert 1000 <= n_expected <= 1500
    assert counts["aggregate"] == 1 and counts["all"] == 1 and counts["claims"] == 1
    for name in TARGETS:
        assert counts[name] == 1, name
    assert counts["figure_spec"] == len(TARGETS)
    # the number quoted in config/config.yaml stays true
    assert f"has {n_expected} unique cases" in (REPO / "config" / "config.yaml").read_text()


def test_smoke_config_dry_run_runs_every_rule(wf):
    res = snakemake(wf, "-n", "-p", "--configfile", "config/smoke.yaml")
    out = res.stdout + res.stderr
    assert res.returncode == 0, out
    counts = job_counts(out)
    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    config.update(yaml.safe_load(SMOKE_TEXT))
    cases = simulated_cases(out)
    assert len(cases) == len(set(cases)) == len(expected_cases(config)) <= 30
    assert 1 < simulate_jobs(counts) <= config["sim_jobs"] < len(cases)
    assert {"aggregate", "all", "figure_spec", "claims", *TARGETS} <= set(counts)
    assert f"{len(cases)} unique cases" in SMOKE_TEXT


def test_dry_run_shell_commands(wf):
    res = snakemake(wf, "-n", "-p", "--configfile", "config/smoke.yaml")
    out = res.stdout + res.stderr
    assert res.returncode == 0, out
    job = [line.split("eelpipe simulate-cases ", 1)[1] for line in out.splitlines()
           if "eelpipe simulate-cases " in line
           and " E10000_D0.01_f1_mu3000_N40_dry " in f"{line} "]
    assert len(job) == 1, out
    # the smoke's sim_overrides are not the defaults: its cases have their own folder
    folder = case_dir(yaml.safe_load(SMOKE_TEXT)["sim_overrides"])
    assert folder.startswith("results/cases/p")
    assert job[0].endswith("--set avg_cycles=1 --set min_cycles=2 --set t_max_s=3.0 "
                           f"--set t_min_s=2.0 --out-dir {folder} > logs/simulate/"
                           f"{job[0].split('logs/simulate/')[1]}")
    # one case by hand: rule simulate, the same command for one case
    res = snakemake(wf, "-n", "-p", "--configfile", "config/smoke.yaml", "--forceall",
                    f"{folder}/E20000_D0.07_f1.5_mu3000_N40_water.nc")
    hand = res.stdout + res.stderr
    assert res.returncode == 0, hand
    assert ("eelpipe simulate-cases E20000_D0.07_f1.5_mu3000_N40_water "
            "--set avg_cycles=1 --set min_cycles=2 --set t_max_s=3.0 --set t_min_s=2.0 "
            f"--out-dir {folder} > logs/simulate/") in hand
    assert ("eelpipe figure fig10 --out-prefix results/figures/fig10_speed_vs_freq "
            "--table results/tables/cases.csv --spec results/figures/specs/fig10.json") in out
    assert "eelpipe figure fig03 --out-prefix results/figures/fig03_muscle_force_shape  --spec" \
        in out


def test_non_canonical_case_id_is_refused(wf):
    res = snakemake(wf, "-n", "results/cases/E1e5_D0.01_f1_mu3000_N40_water.nc")
    out = res.stdout + res.stderr
    assert res.returncode != 0
    assert "not canonical" in out and "E100000_D0.01_f1_mu3000_N40_water" in out


def test_unselected_figure_target_is_explained(wf):
    cfg = wf / "only3.yaml"
    cfg.write_text("figures: [fig03]\n")
    res = snakemake(wf, "-n", "--configfile", str(cfg))
    assert res.returncode == 0, res.stdout + res.stderr
    counts = job_counts(res.stdout + res.stderr)
    assert simulate_jobs(counts) == 0 and "aggregate" not in counts and counts["fig03"] == 1
    res = snakemake(wf, "-n", "fig10", "--configfile", str(cfg))  # --configfile takes nargs
    out = res.stdout + res.stderr
    assert res.returncode != 0 and "not selected" in out


@pytest.mark.workflow
def test_figure_specs_resolve_grids(wf):
    """Runs only the (in-process) figure_spec rule for real: ranges, rounding, dedup, cases."""
    cfg = wf / "grids.yaml"
    cfg.write_text(
        "grids:\n"
        "  fig12:\n"
        "    E_Pa: [1.0e+5, {log: {start: 1.0e+4, stop: 1.0e+6, num: 5}}]\n"
        "    D: [0.3, 0.1]\n"
        "    freq_Hz: [{linear: {start: 0.5, stop: 1.5, step: 0.5}}]\n"
    )
    targets = ["results/figures/specs/fig12.json", "results/figures/specs/fig18.json"]
    res = snakemake(wf, *targets, "--cores", "1", "--configfile", str(cfg))  # targets first
    assert res.returncode == 0, res.stdout + res.stderr
    spec = json.loads((wf / targets[0]).read_text())
    assert spec["E_Pa"] == [1.0e4, 31622.8, 1.0e5, 316228.0, 1.0e6]
    assert spec["D"] == [0.1, 0.3]
    assert spec["freq_Hz"] == [0.5, 1.0, 1.5]
    assert spec["mu_Pa_s"] == 3000.0 and spec["n_links"] == 40
    assert len(spec["table_cases"]) == 5 * 2 * 3 and spec["cases"] == []
    assert "E31622.8_D0.1_f0.5_mu3000_N40_water" in spec["table_cases"]
    spec18 = json.loads((wf / targets[1]).read_text())
    assert spec18["cases"] == [case_id(e, 0.01, 1.0, fluid=w) for e in (1.0e4, 5.0e4, 9.0e4)
                               for w in (True, False)]
    assert spec18["case_files"] == [f"results/cases/{c}.nc" for c in spec18["cases"]]


def steady_stops(cases_csv: Path) -> list[str]:
    """Case ids of a cases.csv that ended on the steady criterion (status ok, the steady stop's
    message; a fixed end time also gives ok, with another message)."""
    import csv

    with open(cases_csv, newline="") as fh:
        return [r["case_id"] for r in csv.DictReader(fh)
                if r["status"] == "ok" and r["message"].startswith("steady after")]


def test_smoke_goldens_hold_a_steady_stop():
    """The smoke study must keep at least one case that stops on the steady criterion, so that the
    smoke goldens (and the regression check below, which compares statuses exactly) see the
    steady stop and not only runs that end at t_max_s. MODEL_VERSION 8 (t_max_s = 3 s): the
    three 1 Hz cases at D = 0.11 (E = 60 kPa, 0.1 MPa, 1 MPa) stop steady after 3 cycles, with
    the speeds the full study gets (0.2028, 0.1992, 0.1926 BL/s); 16 end not_steady, 3
    stationary."""
    assert len(steady_stops(REPO / "tests" / "golden" / "smoke_cases.csv")) >= 1


@pytest.mark.workflow
@pytest.mark.slow
def test_smoke_workflow_end_to_end(smoke_run, smoke_report):
    """The smoke study for real (the session's smoke_run fixture, a few minutes on 2 cores):
    every rule and figure, then the output check, an up-to-date dry run, a deterministic
    re-aggregation and the HTML report (smoke_report; tests/test_report_browser.py opens it)."""
    wf = smoke_run
    check = subprocess.run([sys.executable, "scripts/check_smoke_outputs.py"], cwd=wf,
                           capture_output=True, text=True, check=False)
    assert check.returncode == 0, check.stdout + check.stderr
    assert steady_stops(wf / "results" / "tables" / "cases.csv"), "no smoke case stopped steady"

    res = snakemake(wf, "-n", "--configfile", "config/smoke.yaml")
    assert "Nothing to be done" in res.stdout + res.stderr

    # regression check against the committed goldens (eelpipe check; tolerances in check.py)
    golden = REPO / "tests" / "golden"
    pairs = [("results/tables/cases.csv", golden / "smoke_cases.csv")] + [
        (f"results/figures/{g.name}", g) for g in sorted(golden.glob("fig*.csv"))]
    for result, gold in pairs:
        out = subprocess.run([sys.executable, "-m", "eelpipe.cli", "check", str(wf / result),
                              "--against", str(gold)], capture_output=True, text=True,
                             check=False)
        assert out.returncode == 0, f"{result} moved against {gold.name}:\n{out.stdout}{out.stderr}"

    tables = [wf / "results" / "tables" / name for name in ("cases.csv", "figure_outcomes.csv",
                                                            "model_parameters.csv", "claims.csv")]
    before = [t.read_bytes() for t in tables]
    res = snakemake(wf, "results/tables/cases.csv", "results/tables/figure_outcomes.csv",
                    "results/tables/model_parameters.csv", "results/tables/claims.csv",
                    "--forcerun", "aggregate", "figure_outcomes", "model_parameters", "claims",
                    "--allowed-rules", "aggregate", "figure_outcomes", "model_parameters",
                    "claims", "--configfile", "config/smoke.yaml")
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert [t.read_bytes() for t in tables] == before   # deterministic

    assert smoke_report.stat().st_size > 10_000


# ---- a figure added with one registry entry and one plotting function -------------------------------

PLUGIN_DIR = REPO / "tests" / "figure_plugin"   # eelpipe_dummy_figure.py: fig99 and sketch


def plugin_env() -> dict[str, str]:
    env = dict(os.environ)
    env["EELPIPE_FIGURE_PLUGINS"] = "eelpipe_dummy_figure"
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(PLUGIN_DIR), env.get("PYTHONPATH"))
                                        if p)
    return env


FIG99_GRID = "  fig99:\n    E_Pa: [3.0e+5, 1.0e+5]\n    D: 0.01\n    freq_Hz: 1.0\n"
WITH_FIG99 = smoke_with("fig18, animation]", "fig18, animation, fig99]") + FIG99_GRID


def test_registered_figure_gets_its_rule_grid_and_cases(wf):
    """A figure declared only by a registry entry (from a plugin module, so nothing in the
    repository names it) validates, gets a rule, its outputs, its spec and its cases."""
    cfg = wf / "fig99.yaml"
    cfg.write_text(WITH_FIG99)
    res = snakemake(wf, "-n", "-p", "--configfile", str(cfg), env=plugin_env())
    out = res.stdout + res.stderr
    assert res.returncode == 0, out
    counts = job_counts(out)
    assert counts["fig99"] == 1 and counts["figure_spec"] == len(TARGETS) + 1
    assert "sketch" not in counts                     # registered, not selected: no job
    prefix = "results/figures/fig99_speed_vs_E"
    for ext in ("png", "pdf", "csv"):
        assert f"{prefix}.{ext}" in out
    assert (f"eelpipe figure fig99 --out-prefix {prefix} --table results/tables/cases.csv "
            f"--spec results/figures/specs/fig99.json") in out
    # its new case (E = 0.3 MPa) is simulated once, with the smoke study's cases
    cases = simulated_cases(out)
    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    config.update(yaml.safe_load(SMOKE_TEXT))
    new = case_id(3.0e5, 0.01, 1.0)
    assert new not in expected_cases(config)
    assert sorted(cases) == sorted(expected_cases(config) | {new})

    # its grid block is checked by the schema like any other ...
    bad = wf / "bad99.yaml"
    bad.write_text(WITH_FIG99.replace("  fig99:\n    E_Pa:", "  fig99:\n    E_pa:"))
    res = snakemake(wf, "-n", "--configfile", str(bad), env=plugin_env())
    assert res.returncode != 0 and "E_pa" in res.stdout + res.stderr
    # ... and without the entry the name is unknown, the error naming the key and the figures
    res = snakemake(wf, "-n", "--configfile", str(cfg))
    out = res.stdout + res.stderr
    assert res.returncode != 0
    assert "fig99" in out and "['figures']" in out and "animation" in out


@pytest.mark.workflow
def test_registered_figure_builds_and_has_its_caption(wf):
    """The data-free plugin figure for real: its rule runs `eelpipe figure sketch`, which finds
    the plotting function through the registry, and the report shows the registry's caption."""
    cfg = wf / "sketch.yaml"
    cfg.write_text("figures: [sketch]\n")
    res = snakemake(wf, "--cores", "1", "--configfile", str(cfg), env=plugin_env())
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    for ext in ("png", "pdf", "csv"):
        assert (wf / f"results/figures/sketch_settings.{ext}").stat().st_size > 0
    assert "figure" in (wf / "results/figures/sketch_settings.csv").read_text()
    res = snakemake(wf, "--report", "results/report.html", "--configfile", str(cfg),
                    env=plugin_env())
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    html = (wf / "results" / "report.html").read_text()
    assert "DUMMY-CAPTION-FROM-THE-REGISTRY" in html
