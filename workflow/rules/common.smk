# Shared helpers of the eelpipe workflow: config validation, grid expansion, the case table and the
# per-figure specs. Everything here runs when Snakemake parses the workflow, i.e. before any job,
# so a bad config stops the run with a message that names the offending key.
#
# Data flow: config -> grids (resolved, canonical numbers) -> one case id per unique case
# (eelpipe.params.case_id) -> results/cases/<case_id>.nc -> results/tables/* -> results/figures/*

import json
import hashlib
import math
import os
import shlex
import sys

from snakemake.exceptions import WorkflowError
from snakemake.utils import min_version, validate

import eelpipe
from eelpipe.figures.registry import REGISTRY
from eelpipe.params import ModelParams, ParameterError, case_id, fmt_num, parse_case_id

min_version("9.11.2")


class ConfigError(WorkflowError):
    """A config value is well-typed but inconsistent (raised while the workflow is parsed)."""


validate(config, "../schemas/config.schema.yaml")

# ---- software environment (used only with `snakemake --sdm conda`; docs/cluster.md) ------------

#: `conda:` of every rule that runs a shell command; relative to the .smk file of the rule, so
#: for the rules in workflow/rules/ this is workflow/envs/eelpipe.yaml
EELPIPE_ENV = "../envs/eelpipe.yaml"


def _eelpipe_source_tree():
    """The folder with pyproject.toml of the eelpipe that this workflow imports (an editable
    install or PYTHONPATH=src), else the workflow's own folder if it is one; None otherwise."""
    for root in (os.path.dirname(os.path.dirname(os.path.dirname(eelpipe.__file__))),
                 workflow.basedir):
        try:
            with open(os.path.join(root, "pyproject.toml")) as fh:
                if 'name = "eelpipe"' in fh.read():
                    return os.path.abspath(root)
        except OSError:
            pass
    return None


# what workflow/envs/eelpipe.post-deploy.sh installs into the conda environment (a value the
# user exported wins)
if _eelpipe_source_tree():
    os.environ.setdefault("EELPIPE_SRC", _eelpipe_source_tree())

# ---- figure names --------------------------------------------------------------------------------

ANIMATION = "animation"
#: fig03 ... fig18 and the animation, from eelpipe.figures.registry
FIGURE_NAMES = [n for n in REGISTRY if n != ANIMATION]
KNOWN_TARGETS = FIGURE_NAMES + [ANIMATION]

SELECTED = list(config["figures"])
for _name in SELECTED:  # the schema has the same list; this guards against a stale schema
    if _name not in KNOWN_TARGETS:
        raise ConfigError(
            f"config 'figures': unknown figure {_name!r}; known: {', '.join(KNOWN_TARGETS)}"
        )

#: figures whose cases come from config['grids'][name]; the others use config['baseline']
GRID_FIGURES = ("fig03", "fig10", "fig11", "fig12", "fig13", "fig14", "fig15", "fig16", "fig17",
                "fig18")
BASELINE_FIGURES = ("fig04", "fig06", "fig07", "fig08", "fig09", ANIMATION)

for _name in SELECTED:
    if _name in GRID_FIGURES and _name not in config["grids"]:
        raise ConfigError(
            f"config 'grids.{_name}' is missing, but {_name} is selected in 'figures' "
            f"(add a grids.{_name} block or remove {_name} from 'figures')"
        )

# ---- grids ---------------------------------------------------------------------------------------


def canon(x):
    """The number as the case id spells it (6 significant digits): 0.1 + 0.2 -> 0.3."""
    return float(fmt_num(x))


def _expand_range(obj, where):
    (kind, r), = obj.items()
    start, stop = float(r["start"]), float(r["stop"])
    if stop < start:
        raise ConfigError(f"config '{where}.{kind}': stop ({stop:g}) is smaller than start "
                          f"({start:g})")
    if kind == "log":
        num = int(r["num"])
        if num == 1:
            if start != stop:
                raise ConfigError(f"config '{where}.log': num = 1 needs start == stop")
            return [start]
        a, b = math.log10(start), math.log10(stop)
        values = [10.0 ** (a + (b - a) * i / (num - 1)) for i in range(num)]
        values[0], values[-1] = start, stop
        return values
    step = float(r["step"])
    count = int(math.floor((stop - start) / step + 1e-9)) + 1
    return [start + i * step for i in range(count)]


def resolve_grid(value, where):
    """A grid from the config (list of numbers and/or range objects, or one range object) as a
    sorted list of unique canonical floats."""
    items = value if isinstance(value, list) else [value]
    out = set()
    for k, item in enumerate(items):
        if isinstance(item, dict):
            out.update(canon(v) for v in _expand_range(item, f"{where}[{k}]"))
        else:
            out.add(canon(item))
    return sorted(out)


# ---- cases ---------------------------------------------------------------------------------------

MU_B_PA_S = float(config["case_defaults"]["mu_b_Pa_s"])
N_LINKS = int(config["case_defaults"]["n_links"])
SIM_OVERRIDES = dict(sorted(config["sim_overrides"].items()))
BASE = config["baseline"]

# One construction of the parameter object catches what the schema cannot (e.g. t_max_s < t_min_s).
try:
    _BASE_PARAMS = ModelParams(E_Pa=float(BASE["E_Pa"]), D=float(BASE["D"]),
                               freq_Hz=float(BASE["freq_Hz"]), mu_b_Pa_s=MU_B_PA_S,
                               n_links=N_LINKS).replace(**SIM_OVERRIDES)
except ParameterError as exc:
    raise ConfigError(f"config 'sim_overrides' / 'baseline' / 'case_defaults': {exc}") from None


def cid(E_Pa, D, freq_Hz, fluid=True):
    return case_id(canon(E_Pa), canon(D), canon(freq_Hz), MU_B_PA_S, N_LINKS, fluid)


def product_ids(E_list, D_list, f_list, fluid=True):
    return [cid(E, D, f, fluid) for E in E_list for D in D_list for f in f_list]


def _figure_plan(name):
    """(spec, table_cases, file_cases) of one figure; spec is what `eelpipe figure --spec` gets."""
    spec = {"figure": name, "mu_Pa_s": MU_B_PA_S, "n_links": N_LINKS}
    table_cases, file_cases = [], []
    if name in BASELINE_FIGURES:
        spec.update(E_Pa=canon(BASE["E_Pa"]), D=canon(BASE["D"]), freq_Hz=canon(BASE["freq_Hz"]),
                    fluid=True)
        file_cases = [cid(BASE["E_Pa"], BASE["D"], BASE["freq_Hz"])]
    else:
        g = config["grids"][name]
        where = f"grids.{name}"
        if name == "fig03":
            spec.update(freq_Hz=resolve_grid(g["freq_Hz"], f"{where}.freq_Hz"),
                        params=SIM_OVERRIDES)
        elif name in ("fig10", "fig11", "fig12", "fig13"):
            E = resolve_grid(g["E_Pa"], f"{where}.E_Pa")
            D = resolve_grid(g["D"], f"{where}.D")
            f = resolve_grid(g["freq_Hz"], f"{where}.freq_Hz")
            spec.update(E_Pa=E, D=D, freq_Hz=f)
            table_cases = product_ids(E, D, f)
        elif name == "fig14":
            E = resolve_grid(g["E_Pa"], f"{where}.E_Pa")
            env = resolve_grid(g["envelope_E_Pa"], f"{where}.envelope_E_Pa")
            D, f = canon(g["D"]), canon(g["freq_Hz"])
            spec.update(E_Pa=E, D=D, freq_Hz=f, envelope_E_Pa=env)
            table_cases = product_ids(E, [D], [f])
            file_cases = product_ids(env, [D], [f])
        elif name == "fig15":
            f = resolve_grid(g["freq_Hz"], f"{where}.freq_Hz")
            env = resolve_grid(g["envelope_freq_Hz"], f"{where}.envelope_freq_Hz")
            E, D = canon(g["E_Pa"]), canon(g["D"])
            spec.update(freq_Hz=f, E_Pa=E, D=D, envelope_freq_Hz=env)
            table_cases = product_ids([E], [D], f)
            file_cases = product_ids([E], [D], env)
        elif name in ("fig16", "fig17"):
            soft = canon(g["E_soft_Pa"])
            E = sorted(set(resolve_grid(g["E_Pa"], f"{where}.E_Pa")) | {soft})
            D = resolve_grid(g["D"], f"{where}.D")
            f = resolve_grid(g["freq_Hz"], f"{where}.freq_Hz")
            # the figure searches the best E among the table rows within E_range_Pa
            spec.update(E_Pa=E, E_soft_Pa=soft, E_range_Pa=[E[0], E[-1]], D=D, freq_Hz=f)
            table_cases = product_ids(E, D, f)
        elif name == "fig18":
            E = resolve_grid(g["E_Pa"], f"{where}.E_Pa")
            D, f = canon(g["D"]), canon(g["freq_Hz"])
            spec.update(E_Pa=E, D=D, freq_Hz=f, fluid=[True, False])
            file_cases = [cid(e, D, f, fluid) for e in E for fluid in (True, False)]
        else:  # pragma: no cover - GRID_FIGURES and this function disagree
            raise ConfigError(f"no grid handler for {name}")
    spec["table_cases"] = table_cases
    spec["cases"] = file_cases
    spec["case_files"] = [case_path(c) for c in file_cases]
    return spec, table_cases, file_cases


def case_path(cid_):
    return f"results/cases/{cid_}.nc"


PLANS = {name: _figure_plan(name) for name in SELECTED}

#: every unique case the selected figures need, simulated once
ALL_CASES = sorted({c for _s, table, files in PLANS.values() for c in table + files})
ALL_CASE_FILES = [case_path(c) for c in ALL_CASES]

#: the grid that defines results/tables/optimal_stiffness.csv (union of fig16 and fig17)
OPTIMAL_CASES = sorted({c for n in ("fig16", "fig17") if n in PLANS for c in PLANS[n][1]})

#: paths of the aggregate tables
TABLES = {
    "csv": "results/tables/cases.csv",
    "nc": "results/tables/cases.nc",
    "optimal": "results/tables/optimal_stiffness.csv",
}

# ---- per-rule helpers ----------------------------------------------------------------------------


def check_canonical_case(wildcards):
    """The wildcard must be a canonical case id (so 1e5 and 100000 cannot give two files)."""
    try:
        p = parse_case_id(wildcards.case)
    except ParameterError as exc:
        raise WorkflowError(str(exc)) from None
    canonical = case_id(**p)
    if canonical != wildcards.case:
        raise WorkflowError(f"case id {wildcards.case!r} is not canonical; use {canonical!r}")
    return p


def simulate_case_args(wildcards):
    p = check_canonical_case(wildcards)
    args = ["--E-Pa", fmt_num(p["E_Pa"]), "--D", fmt_num(p["D"]), "--freq-Hz",
            fmt_num(p["freq_Hz"]), "--mu-Pa-s", fmt_num(p["mu_b_Pa_s"]), "--n-links",
            str(p["n_links"])]
    if not p["fluid"]:
        args.append("--no-fluid")
    return " ".join(shlex.quote(a) for a in args)


def _override_text(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


#: "--set NAME=VALUE ..." for every sim override (sorted by name; empty when there are none)
SIM_SET_ARGS = " ".join(f"--set {shlex.quote(f'{k}={_override_text(v)}')}"
                        for k, v in SIM_OVERRIDES.items())

#: per-job wall limit of the simulator (its 'timeout' status) -> scheduler runtime in minutes
_WALL_LIMIT_MIN = math.ceil(_BASE_PARAMS.wall_limit_s / 60.0)


def simulate_runtime_min(wildcards, attempt):
    return (_WALL_LIMIT_MIN + 5) * attempt


# ---- simulate jobs: cases dealt into config["sim_jobs"] ensemble jobs by a hash of the id ------
SIM_JOBS = int(config.get("sim_jobs", 64))


def sim_job_of(case):
    """The job a case belongs to: sha256 of its id modulo sim_jobs (stable: adding a case
    changes only its own job's list)."""
    return int(hashlib.sha256(case.encode()).hexdigest()[:12], 16) % SIM_JOBS


SIM_CHUNKS = {}
if SIM_JOBS > 0:
    for _c in ALL_CASES:
        SIM_CHUNKS.setdefault(f"sims{sim_job_of(_c):03d}", []).append(_c)
    SIM_CHUNKS = dict(sorted(SIM_CHUNKS.items()))


def simulate_mem_mb(wildcards, attempt):
    return 1000 * attempt


def figure_plan(name):
    if name not in PLANS:
        raise WorkflowError(f"figure {name!r} is not selected in config 'figures'; add it there "
                            f"to build it (its cases must be part of the aggregate table)")
    return PLANS[name]


def figure_spec(name):
    return figure_plan(name)[0]


def figure_stem(name):
    return "baseline_swimming" if name == ANIMATION else f"{name}_{REGISTRY[name].slug}"


def figure_prefix(name):
    return f"results/figures/{figure_stem(name)}"


def figure_inputs(name):
    """Input function (for `unpack`) of the rule of one figure."""

    def _inputs(wildcards):
        spec, _table, files = figure_plan(name)
        inputs = {"spec": f"results/figures/specs/{name}.json"}
        if REGISTRY[name].needs_table:
            inputs["table"] = TABLES["csv"]
        if files:
            inputs["cases"] = [case_path(c) for c in files]
        return inputs

    return _inputs


def prefix_of_output(wildcards, output):
    """results/figures/fig10_speed_vs_freq.png -> results/figures/fig10_speed_vs_freq"""
    return os.path.splitext(output[0])[0]


def write_lines(path, items):
    with open(path, "w") as fh:
        fh.writelines(f"{item}\n" for item in items)


def write_json(path, obj, log_path):
    """Deterministic JSON (sorted keys), for the figure specs."""
    with open(path, "w") as fh:
        json.dump(obj, fh, indent=1, sort_keys=True)
        fh.write("\n")
    with open(log_path, "w") as fh:
        fh.write(f"wrote {path}\n")


def figure_data_args(wildcards, input):
    args = []
    if "table" in input.keys():
        args += ["--table", input.table]
    if "cases" in input.keys():
        args += ["--case-files", *input.cases]
    return " ".join(shlex.quote(a) for a in args)


def _fmt_list(values):
    if isinstance(values, list):
        return ", ".join(fmt_num(v) for v in values) if values else "(none)"
    return fmt_num(values)


def figure_summary(name):
    """One line for the report caption: the resolved grid of the figure."""

    def _summary(wildcards):
        spec = figure_spec(name)
        keys = [k for k in ("E_Pa", "E_soft_Pa", "envelope_E_Pa", "D", "freq_Hz",
                            "envelope_freq_Hz") if k in spec]
        parts = [f"{k} = {_fmt_list(spec[k])}" for k in keys]
        parts.append(f"mu_b_Pa_s = {fmt_num(MU_B_PA_S)}, n_links = {N_LINKS}")
        n = len(set(spec["table_cases"]) | set(spec["cases"]))
        if n:
            parts.append(f"{n} simulated case{'s' if n != 1 else ''}")
        return "; ".join(parts)

    return _summary


def figure_outputs(name):
    prefix = figure_prefix(name)
    labels = {"figure": name, "title": REGISTRY[name].title}
    caption = f"../report/{name}.rst"
    return {
        "png": report(f"{prefix}.png", caption=caption, category="Figures",
                      labels={**labels, "file": "png"}),
        "pdf": f"{prefix}.pdf",
        "csv": report(f"{prefix}.csv", caption=caption, category="Figure data",
                      labels={**labels, "file": "csv"}),
    }


def all_targets():
    targets = []
    for name in SELECTED:
        if name == ANIMATION:
            targets.append(f"{figure_prefix(name)}.gif")
        else:
            targets += [f"{figure_prefix(name)}.{ext}" for ext in ("png", "pdf", "csv")]
    if ALL_CASES:
        targets += list(TABLES.values())
    return targets


wildcard_constraints:
    case=r"E[-+.0-9e]+_D[-+.0-9e]+_f[-+.0-9e]+_mu[-+.0-9e]+_N[0-9]+_(?:water|dry)",
    fig="|".join(KNOWN_TARGETS),


onstart:
    print(f"eelpipe workflow: model_version {eelpipe.MODEL_VERSION}, {len(SELECTED)} figure "
          f"target(s), {len(ALL_CASES)} unique case(s)", file=sys.stderr)
