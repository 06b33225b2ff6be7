# Shared helpers of the eelpipe workflow: config validation, the case table and the per-figure
# specs. Everything here runs when Snakemake parses the workflow, i.e. before any job, so a bad
# config stops the run with a message that names the offending key. What a figure is (its grid,
# how its cases are chosen, its files, its caption) is declared once, in eelpipe.figures.registry;
# the grid syntax is resolved by eelpipe.figures.plans.
#
# Data flow: config -> grids (resolved, canonical numbers) -> one case id per unique case
# (eelpipe.model.params.case_id) -> results/cases/<case_id>.nc -> results/tables/* -> results/figures/*

import json
import os
import shlex
import sys
import tempfile

import yaml
from snakemake.exceptions import WorkflowError
from snakemake.utils import min_version, validate

#: None when eelpipe is installed (the normal case); otherwise the source folder next to this
#: workflow (<repository>/src) it was read from, only to parse the workflow: `snakemake --lint`
#: or `-n` with nothing but Snakemake installed (e.g. the workflow catalog's checks). The modules
#: imported here need the standard library only (eelpipe.figures.compare, which needs numpy and
#: pandas, is imported only for two or more readings). A real run stops in `onstart` (below)
#: with the set-up command: its jobs run the `eelpipe` command.
EELPIPE_FROM_SOURCE = None
try:
    import eelpipe
except ImportError:
    _src = os.path.normpath(os.path.join(str(workflow.current_basedir), "..", "..", "src"))
    if not os.path.isfile(os.path.join(_src, "eelpipe", "__init__.py")):
        raise WorkflowError(
            "the eelpipe workflow needs the eelpipe package, which is not installed in the "
            "Python environment that runs Snakemake: pip install -r requirements/lock.txt "
            "-e '.[dev]' in a clone of the repository (README, Set-up)"
        ) from None
    sys.path.insert(0, _src)
    import eelpipe

    EELPIPE_FROM_SOURCE = _src
from eelpipe.figures.plans import PlanContext, PlanError
from eelpipe.figures.registry import OUTPUT_KINDS, REGISTRY, apply_to_schema, figure_stem
from eelpipe.model.params import ModelParams, ParameterError, case_id, fmt_num, parse_case_id
from eelpipe.run.readings import (
    PARAMETERS_FILE,
    ReadingError,
    case_dir,
    case_set_record,
    cases_to_run,
    resolve_readings,
)

min_version("9.11.2")


class ConfigError(WorkflowError):
    """A config value is well-typed but inconsistent (raised while the workflow is parsed)."""


# The schema file with its figure names and grid blocks rebuilt from the registry (the same
# blocks workflow/scripts/sync_config_schema.py writes into the file), so that the run always
# checks against the figures that exist, a plugin's included (EELPIPE_FIGURE_PLUGINS).
with open(workflow.source_path("../schemas/config.schema.yaml")) as _fh:
    _SCHEMA = apply_to_schema(yaml.safe_load(_fh))
with tempfile.TemporaryDirectory(prefix="eelpipe-schema-") as _tmp:
    _schema_path = os.path.join(_tmp, "config.schema.yaml")
    with open(_schema_path, "w") as _fh:
        yaml.safe_dump(_SCHEMA, _fh, sort_keys=False)
    validate(config, _schema_path)

# ---- figure names --------------------------------------------------------------------------------

#: every figure the workflow can build (fig03 ... fig18, the animation, any plugin's), each
#: declared once in eelpipe.figures.registry
KNOWN_TARGETS = list(REGISTRY)

SELECTED = list(config["figures"])
for _name in SELECTED:  # the schema has the same list; this guards against a stale schema
    if _name not in KNOWN_TARGETS:
        raise ConfigError(
            f"config 'figures': unknown figure {_name!r}; known: {', '.join(KNOWN_TARGETS)}"
        )

for _name in SELECTED:
    if REGISTRY[_name].grid is not None and _name not in config["grids"]:
        raise ConfigError(
            f"config 'grids.{_name}' is missing, but {_name} is selected in 'figures' "
            f"(add a grids.{_name} block or remove {_name} from 'figures')"
        )

# ---- cases ---------------------------------------------------------------------------------------

MU_B_PA_S = float(config["case_defaults"]["mu_b_Pa_s"])
N_LINKS = int(config["case_defaults"]["n_links"])
SIM_OVERRIDES = dict(sorted(config["sim_overrides"].items()))
BASE = config["baseline"]

# ---- readings: named sets of model-parameter overrides (config `readings`) ------------------------
#
# No `readings` in the config: one implicit reading, named "" (the model defaults with
# `sim_overrides`), whose tables and figures are under results/ (results/tables, results/figures)
# and whose rules have today's names (aggregate, fig10, ...). Named readings: each has its tables
# and figures under results/readings/<name>/ and its rules end in _<name> ('-' written '_');
# with two or more, rule `compare_*` draws them side by side under results/comparison/.

#: reading name -> its model-parameter overrides (sim_overrides, then the reading's own)
try:
    READING_OVERRIDES = resolve_readings(config["readings"] or {}, SIM_OVERRIDES)
except ReadingError as exc:
    raise ConfigError(str(exc)) from None
READINGS = list(READING_OVERRIDES)
NAMED_READINGS = READINGS != [""]


def reading_root(reading):
    """results (the implicit reading) or results/readings/<name>"""
    return f"results/readings/{reading}" if reading else "results"


def rule_suffix(reading):
    """'' (the implicit reading) or _<name> with '-' as '_' (rule names are identifiers)"""
    return f"_{reading.replace('-', '_')}" if reading else ""


def reading_where(reading):
    return f"readings.{reading}" if reading else "sim_overrides"


# One construction of the parameter object catches what the schema cannot (e.g. t_max_s < t_min_s).
for _r in READINGS:
    try:
        _BASE_PARAMS = ModelParams(
            E_Pa=float(BASE["E_Pa"]),
            D=float(BASE["D"]),
            freq_Hz=float(BASE["freq_Hz"]),
            mu_b_Pa_s=MU_B_PA_S,
            n_links=N_LINKS,
        ).replace(**READING_OVERRIDES[_r])
    except ParameterError as exc:
        raise ConfigError(
            f"config '{reading_where(_r)}' / 'baseline' / 'case_defaults': " f"{exc}"
        ) from None

#: reading -> the folder of its case files: results/cases (the package defaults) or
#: results/cases/p<hash of the non-default parameters> (eelpipe.run.readings.case_dir); readings with
#: the same parameters share the folder, so their common cases run once
CASE_DIRS = {r: case_dir(READING_OVERRIDES[r]) for r in READINGS}


def case_path(cid_, reading=""):
    return f"{CASE_DIRS[reading]}/{cid_}.nc"


def _figure_plan(reading, name):
    """(spec, table_cases, file_cases) of one figure of one reading; spec is what `eelpipe
    figure --spec` gets. The cases come from the plan function of the figure's registry entry
    (eelpipe.figures.plans)."""
    info = REGISTRY[name]
    ctx = PlanContext(
        name=name,
        grid=None if info.grid is None else config["grids"][name],
        baseline=BASE,
        mu_b_Pa_s=MU_B_PA_S,
        n_links=N_LINKS,
        sim_overrides=dict(sorted(READING_OVERRIDES[reading].items())),
    )
    try:
        plan = info.plan(ctx)
    except PlanError as exc:
        raise ConfigError(str(exc)) from None
    spec = {"figure": name, "mu_Pa_s": MU_B_PA_S, "n_links": N_LINKS, **plan.spec}
    if reading:
        spec["reading"] = reading
    table_cases, file_cases = list(plan.table_cases), list(plan.file_cases)
    spec["table_cases"] = table_cases
    spec["cases"] = file_cases
    spec["case_files"] = [case_path(c, reading) for c in file_cases]
    return spec, table_cases, file_cases


#: reading -> figure -> (spec, table_cases, file_cases)
PLANS = {r: {name: _figure_plan(r, name) for name in SELECTED} for r in READINGS}

#: reading -> every unique case its selected figures need, simulated once
ALL_CASES = {
    r: sorted({c for _s, table, files in PLANS[r].values() for c in table + files})
    for r in READINGS
}
ALL_CASE_FILES = {r: [case_path(c, r) for c in ALL_CASES[r]] for r in READINGS}

#: reading -> the grid that defines its optimal_stiffness.csv (union of fig16 and fig17)
OPTIMAL_CASES = {
    r: sorted({c for n in ("fig16", "fig17") if n in PLANS[r] for c in PLANS[r][n][1]})
    for r in READINGS
}


def tables_of(reading):
    """paths of the aggregate tables of one reading"""
    root = reading_root(reading)
    return {
        "csv": f"{root}/tables/cases.csv",
        "nc": f"{root}/tables/cases.nc",
        "optimal": f"{root}/tables/optimal_stiffness.csv",
    }


#: reading -> paths of its aggregate tables
TABLES = {r: tables_of(r) for r in READINGS}

#: case folder -> (its overrides, the sorted case ids any reading needs there)
CASE_SETS = {}
for _r in READINGS:
    _dir = CASE_DIRS[_r]
    _overrides, _ids = CASE_SETS.setdefault(_dir, (READING_OVERRIDES[_r], set()))
    _ids.update(ALL_CASES[_r])
CASE_SETS = {d: (o, sorted(ids)) for d, (o, ids) in sorted(CASE_SETS.items())}
N_UNIQUE_SIMULATIONS = sum(len(ids) for _o, ids in CASE_SETS.values())

# ---- per-rule helpers ----------------------------------------------------------------------------


def _override_text(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def set_args_of(overrides):
    """ "--set NAME=VALUE ..." for every override (sorted by name; empty when there are none)"""
    return " ".join(
        f"--set {shlex.quote(f'{k}={_override_text(v)}')}" for k, v in sorted(overrides.items())
    )


#: case folder -> the `--set` arguments of its simulations
SIM_SET_ARGS = {d: set_args_of(o) for d, (o, _ids) in CASE_SETS.items()}


def _case_dir_of_wildcard(case):
    """'p0123456789/E..._water' -> results/cases/p0123456789; 'E..._water' -> results/cases"""
    folder = os.path.dirname(case)
    path = f"results/cases/{folder}" if folder else "results/cases"
    if path not in CASE_SETS:
        known = ", ".join(CASE_SETS) or "(none)"
        raise WorkflowError(
            f"case folder {path!r} is not the folder of a parameter set of this "
            f"config (readings / sim_overrides); its folders: {known}"
        )
    return path


def check_canonical_case(wildcards):
    """The wildcard must be a canonical case id (so 1e5 and 100000 cannot give two files)."""
    cid_ = os.path.basename(wildcards.case)
    try:
        p = parse_case_id(cid_)
    except ParameterError as exc:
        raise WorkflowError(str(exc)) from None
    canonical = case_id(**p)
    if canonical != cid_:
        raise WorkflowError(f"case id {cid_!r} is not canonical; use {canonical!r}")
    return p


def case_id_of_file(path):
    """The case id of a case file path (results/cases[/p<key>]/<id>.nc), or of an id itself."""
    return os.path.basename(path).removesuffix(".nc")


def case_ids_of_output(wildcards, output):
    """The case ids of a simulate job: the names of its output files. A param derived from the
    outputs, so Snakemake does not record it: a case's freshness never depends on which other
    cases share its job."""
    return " ".join(case_id_of_file(f) for f in output)


def simulate_one_case_ids(wildcards, output):
    check_canonical_case(wildcards)
    return case_ids_of_output(wildcards, output)


def simulate_one_set_args(wildcards):
    check_canonical_case(wildcards)
    return SIM_SET_ARGS[_case_dir_of_wildcard(wildcards.case)]


def out_dir_of_output(wildcards, output):
    """The case folder of a simulate job (derived from its outputs, all in one folder)."""
    return os.path.dirname(output[0])


def figure_log_dir(reading):
    """logs/figures/ (the implicit reading) or logs/figures/<name>/"""
    return os.path.join("logs", "figures", reading, "")


#: set in the simulate rules' shell: HDF5's file locks fail on many parallel file systems, which
#: breaks writing the case files on a cluster (docs/cluster.md)
SIM_SHELL_ENV = "HDF5_USE_FILE_LOCKING=FALSE"


def sim_runtime_min(cases):
    """``resources: runtime`` (minutes, `sbatch -t`) of a simulate job with these case ids: the
    measured per-case cost at each case's frequency and stiffness, in whole minutes
    (eelpipe.run.cost.job_runtime_min),
    times the attempt. ``cases`` is a list of ids (or of case paths, results/cases[/p<key>]/<id>.nc)
    or a function of the wildcards."""

    def _runtime(wildcards, attempt):
        from eelpipe.run.cost import job_runtime_min_of_ids

        ids = cases(wildcards) if callable(cases) else cases
        ids = [case_id_of_file(c) for c in ids]
        return job_runtime_min_of_ids(ids, attempt)

    return _runtime


# ---- simulate jobs: the cases still to run dealt into config["sim_jobs"] ensemble jobs ----------
# (the schema sets its default: validate() above fills in every absent key that has one)
SIM_JOBS = int(config["sim_jobs"])


def sim_jobs_of(ids):
    """Case id -> its ensemble job number: the set's cases dealt by frequency, then stiffness,
    into sim_jobs jobs of about equal expected cost (eelpipe.run.cost.deal_case_ids; one or two
    frequencies per job, so a job builds few calcium tables, and neighbouring stiffnesses, so its
    cases take similar numbers of steps and finish together). Dealt over ALL the set's cases,
    not only those still to run, so that a job is the same whenever the workflow is parsed again
    (e.g. inside a cluster job) while other cases finish."""
    from eelpipe.run.cost import deal_case_ids

    jobs = deal_case_ids(ids, SIM_JOBS)
    return {c: j for j, chunk in enumerate(jobs) for c in chunk}


#: cache of the model_version of existing case files (eelpipe.run.readings.cases_to_run)
CASE_VERSION_CACHE = ".snakemake/eelpipe/case_versions.json"

#: ensemble job name (sims<NNN>, or <folder key>_sims<NNN>) -> its case files. Only the cases
#: still to run are dealt into jobs: those without a file, or whose file is from another
#: MODEL_VERSION (eelpipe.run.readings.cases_to_run). A finished case belongs to no ensemble job (rule
#: `simulate` could remake it alone), so adding, removing or re-dealing cases never reruns it.
SIM_CHUNKS = {}
#: ensemble job name -> its case folder
SIM_CHUNK_DIRS = {}
if SIM_JOBS > 0:
    for _dir, (_o, _ids) in CASE_SETS.items():
        _key = os.path.relpath(_dir, "results/cases")
        _prefix = "" if _key == "." else f"{_key}_"
        _todo = set(
            cases_to_run(
                [f"{_dir}/{c}.nc" for c in _ids], eelpipe.MODEL_VERSION, CASE_VERSION_CACHE
            )
        )
        _job_of = sim_jobs_of(_ids)
        for _c in _ids:
            if f"{_dir}/{_c}.nc" in _todo:
                _name = f"{_prefix}sims{_job_of[_c]:03d}"
                SIM_CHUNKS.setdefault(_name, []).append(f"{_dir}/{_c}.nc")
                SIM_CHUNK_DIRS[_name] = _dir
    SIM_CHUNKS = dict(sorted(SIM_CHUNKS.items()))


def simulate_mem_mb(wildcards, attempt):
    """``resources: mem_mb`` of a one-case simulate job (eelpipe.run.cost.job_memory_mb)."""
    from eelpipe.run.cost import job_memory_mb

    return job_memory_mb(1, attempt)


def sim_mem_mb(cases):
    """``resources: mem_mb`` of the simulate job of these case files: a base plus a share per
    case (eelpipe.run.cost.job_memory_mb; a job holds each case's samples until it is written),
    times the attempt."""
    from eelpipe.run.cost import job_memory_mb

    n_cases = len(cases)
    return lambda wildcards, attempt: job_memory_mb(n_cases, attempt)


def sim_priority(cases):
    """``priority`` of the simulate job of these case files: its expected core-seconds
    (eelpipe.run.cost.job_priority), so that the longest jobs start first."""
    from eelpipe.run.cost import job_priority

    return job_priority([case_id_of_file(c) for c in cases])


def figure_plan(name, reading=""):
    if name not in PLANS[reading]:
        raise WorkflowError(
            f"figure {name!r} is not selected in config 'figures'; add it there "
            f"to build it (its cases must be part of the aggregate table)"
        )
    return PLANS[reading][name]


def figure_spec(name, reading=""):
    return figure_plan(name, reading)[0]


def figure_prefix(name, reading=""):
    return f"{reading_root(reading)}/figures/{figure_stem(name)}"


def spec_path(name, reading=""):
    return f"{reading_root(reading)}/figures/specs/{name}.json"


def figure_inputs(name, reading=""):
    """Input function (for `unpack`) of the rule of one figure of one reading."""

    def _inputs(wildcards):
        spec, _table, files = figure_plan(name, reading)
        inputs = {"spec": spec_path(name, reading)}
        if REGISTRY[name].needs_table:
            inputs["table"] = TABLES[reading]["csv"]
        if files:
            inputs["cases"] = [case_path(c, reading) for c in files]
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


def figure_summary(name, reading=""):
    """One line for the report caption: the resolved grid of the figure."""

    def _summary(wildcards):
        spec = figure_spec(name, reading)
        keys = [
            k
            for k in ("E_Pa", "E_soft_Pa", "envelope_E_Pa", "D", "freq_Hz", "envelope_freq_Hz")
            if k in spec
        ]
        parts = [f"{k} = {_fmt_list(spec[k])}" for k in keys]
        parts.append(f"mu_b_Pa_s = {fmt_num(MU_B_PA_S)}, n_links = {N_LINKS}")
        n = len(set(spec["table_cases"]) | set(spec["cases"]))
        if n:
            parts.append(f"{n} simulated case{'s' if n != 1 else ''}")
        if reading:
            over = READING_OVERRIDES[reading]
            parts.append(
                f"reading {reading}: "
                + (
                    ", ".join(f"{k} = {_override_text(v)}" for k, v in sorted(over.items()))
                    or "defaults"
                )
            )
        return "; ".join(parts)

    return _summary


#: the report caption of every figure: the registry's heading and caption, rendered by Snakemake
#: (Jinja2) with the rule's params (the caption text, the resolved grid summary)
FIGURE_CAPTION = "../report/figure.rst"


def figure_caption(name):
    """The caption text of the report (reStructuredText), from the registry entry."""
    info = REGISTRY[name]
    return f"{info.heading}\n\n{info.caption}"


def report_category(kind, reading=""):
    """(category, subcategory) of a report item: the kind (Figures, Tables, ...) for the implicit
    reading; 'Reading <name>' with the kind as subcategory for a named one."""
    if reading:
        return f"Reading {reading}", kind
    return kind, None


def figure_outputs(name, reading=""):
    """The named outputs (png, pdf, csv; the animation only gif) of the rule of one figure, those
    of the report flagged for it under the category of eelpipe.figures.registry.OUTPUT_KINDS
    (a named reading: under 'Reading <name>', the kind as subcategory)."""
    info = REGISTRY[name]
    prefix = figure_prefix(name, reading)
    outputs = {}
    for ext in info.outputs:
        kind = OUTPUT_KINDS[ext]
        path = f"{prefix}.{ext}"
        if kind is not None:
            category, subcategory = report_category(kind, reading)
            labels = {"figure": name, "title": info.title, "file": ext}
            if reading:
                labels = {"reading": reading, **labels}
            path = report(
                path,
                caption=FIGURE_CAPTION,
                category=category,
                subcategory=subcategory,
                labels=labels,
            )
        outputs[ext] = path
    return outputs


# ---- the HTML report's tables (workflow/rules/report.smk) -----------------------------------------


def report_tables_of(reading):
    """What the report shows besides the figures: the study's claims checked on the case table
    (rule claims), the status counts per figure (rule figure_outcomes) and every parameter of
    the simulations (rule model_parameters); the optimal-stiffness table is the aggregate
    rule's."""
    root = reading_root(reading)
    return {
        "claims": f"{root}/tables/claims.csv",
        "outcomes": f"{root}/tables/figure_outcomes.csv",
        "parameters": f"{root}/tables/model_parameters.csv",
    }


#: reading -> its report tables
REPORT_TABLES = {r: report_tables_of(r) for r in READINGS}

#: report category of the tables (the figures': eelpipe.figures.registry.OUTPUT_KINDS)
TABLE_CATEGORY = "Tables"


def report_table(path, caption, table, reading=""):
    """``path`` flagged for the report under TABLE_CATEGORY (a named reading: under 'Reading
    <name>') with the caption workflow/report/<caption> (which also renders the CSV as a
    table)."""
    category, subcategory = report_category(TABLE_CATEGORY, reading)
    labels = {"table": table, "file": os.path.basename(path)}
    if reading:
        labels = {"reading": reading, **labels}
    return report(
        path,
        caption=f"../report/{caption}",
        category=category,
        subcategory=subcategory,
        labels=labels,
    )


#: case axes common to every case (config case_defaults), for the parameter table
CASE_DEFAULTS = {"mu_b_Pa_s": MU_B_PA_S, "n_links": N_LINKS}


def write_figure_outcomes(specs, table, out_csv, log_path):
    """Rule figure_outcomes: eelpipe.study.outcomes.figure_outcomes, and a line in the log."""
    from eelpipe.study.outcomes import figure_outcomes

    rows = figure_outcomes(specs, table, out_csv)
    write_lines(log_path, [f"wrote {out_csv}: {len(rows) - 1} figure(s)"])


def claims_fingerprint():
    """The claims of eelpipe.results.claims.CLAIMS (id and target), a param of the claims rule, so that
    a new or changed claim rebuilds claims.csv (rerun trigger "params"). eelpipe.results.claims needs
    numpy: parsed from the source alone (EELPIPE_FROM_SOURCE, never a run), a placeholder."""
    if EELPIPE_FROM_SOURCE:
        return "(claims not read: eelpipe is not installed)"
    from eelpipe.results.claims import CLAIMS

    return "; ".join(f"{c.id}: {c.target}" for c in CLAIMS)


def write_claims(table, out_csv, log_path):
    """Rule claims: eelpipe.results.claims.evaluate on the case table to CSV, and the summary in the
    log."""
    from eelpipe.results.claims import evaluate, read_cases_table, summary, write_claims_csv

    results = evaluate(read_cases_table(table))
    write_claims_csv(results, out_csv)
    write_lines(log_path, [f"wrote {out_csv}: {summary(results)}"])


def write_model_parameters(out_csv, params, log_path):
    """Rule model_parameters: eelpipe.model.params.parameter_table (defaults, params.overrides =
    config sim_overrides and the reading's overrides, params.common = case_defaults) to CSV,
    and a line in the log."""
    from eelpipe.model.params import parameter_table, write_parameter_table

    rows = parameter_table(
        params.overrides,
        params.common,
        override_source=params.source,
        common_source="config case_defaults",
    )
    write_parameter_table(out_csv, rows)
    write_lines(
        log_path,
        [
            f"wrote {out_csv}: MODEL_VERSION {params.model_version}, eelpipe "
            f"{params.version}, {len(rows) - 2} parameters"
        ],
    )


def parameters_source(reading):
    return f"config readings.{reading} / sim_overrides" if reading else "config sim_overrides"


def case_set_parameters_path(folder):
    return f"{folder}/{PARAMETERS_FILE}"


def write_case_set_record(folder, out_json, log_path):
    """Rule case_set_parameters: the key and non-default parameters of a case folder."""
    record = case_set_record(CASE_SETS[folder][0])
    write_json(out_json, record, log_path)


# The report's global description (workflow/report/workflow.rst, a Jinja2 template) sees only
# `snakemake.config`, so the versions it shows are put there, after validation, under a key the
# schema refuses in a config file (additionalProperties: false): it cannot come from a user.
# With them the git commit of the workflow's folder (none outside a git work tree) and the
# versions of numpy, scipy, netCDF4, xarray and snakemake (eelpipe.results.provenance).
from eelpipe.results.provenance import provenance as _provenance

config["_eelpipe"] = {
    "model_version": str(eelpipe.MODEL_VERSION),
    "version": str(eelpipe.__version__),
    **_provenance(workflow.basedir),
    "readings": {r: dict(sorted(o.items())) for r, o in READING_OVERRIDES.items() if r},
}


def reading_targets(reading):
    targets = [
        f"{figure_prefix(name, reading)}.{ext}"
        for name in SELECTED
        for ext in REGISTRY[name].outputs
    ]
    tables = REPORT_TABLES[reading]
    if ALL_CASES[reading]:
        targets += list(TABLES[reading].values()) + [tables["claims"], tables["outcomes"]]
    targets.append(tables["parameters"])
    return targets


def all_targets():
    targets = [t for r in READINGS for t in reading_targets(r)]
    targets += [case_set_parameters_path(d) for d in CASE_SETS if d != "results/cases"]
    targets += comparison_targets()
    return targets


#: the comparison of the readings (two or more named readings; workflow/rules/compare.smk)
COMPARISON_ROOT = "results/comparison"
#: the selected figures that get a comparison figure (eelpipe.figures.compare.LAYOUTS)
if len(READINGS) >= 2:
    try:
        from eelpipe.figures.compare import comparable_figures
    except ImportError as exc:
        if not EELPIPE_FROM_SOURCE:
            raise
        raise WorkflowError(
            f"two or more readings need eelpipe installed, also to parse the workflow (the "
            f"comparison's figures come from eelpipe.figures.compare, which needs {exc.name}): "
            f"pip install -r requirements/lock.txt -e '.[dev]' (README)"
        ) from None

    COMPARED_FIGURES = [n for n in comparable_figures() if n in SELECTED]
else:
    COMPARED_FIGURES = []
#: report category of the comparison outputs
COMPARISON_CATEGORY = "Comparison of readings"


def comparison_prefix(name):
    return f"{COMPARISON_ROOT}/figures/{figure_stem(name)}_readings"


def comparison_headline(name):
    return f"{COMPARISON_ROOT}/tables/{name}_headline.csv"


#: the readings' claims side by side (rule compare_claims)
COMPARISON_CLAIMS = f"{COMPARISON_ROOT}/tables/claims.csv"


def comparison_inputs(name):
    """reading -> its CSV of figure ``name`` (the input of rule compare_<name>)"""
    return {r.replace("-", "_"): f"{figure_prefix(name, r)}.csv" for r in READINGS}


def comparison_reading_args(wildcards, input):
    return " ".join(
        shlex.quote(f"--reading={r}={getattr(input, r.replace('-', '_'))}") for r in READINGS
    )


def comparison_targets():
    """The comparison outputs of two or more named readings; none otherwise."""
    if len(READINGS) < 2:
        return []
    targets = [
        f"{comparison_prefix(n)}.{ext}" for n in COMPARED_FIGURES for ext in ("png", "pdf", "csv")
    ]
    targets += [comparison_headline(n) for n in COMPARED_FIGURES]
    if any(ALL_CASES.values()):
        targets.append(COMPARISON_CLAIMS)
    return targets


def write_comparison_claims(tables, out_csv, log_path):
    """Rule compare_claims: eelpipe.results.claims.write_comparison_csv on the readings' case tables."""
    from eelpipe.results.claims import read_cases_table, write_comparison_csv

    df = write_comparison_csv({r: read_cases_table(t) for r, t in tables.items()}, out_csv)
    write_lines(log_path, [f"wrote {out_csv}: {len(df)} claims x {len(tables)} readings"])


wildcard_constraints:
    case=r"(?:p[0-9a-f]{10}/)?E[-+.0-9e]+_D[-+.0-9e]+_f[-+.0-9e]+_mu[-+.0-9e]+_N[0-9]+_(?:water|dry)",
    fig="|".join(KNOWN_TARGETS),


onstart:
    if EELPIPE_FROM_SOURCE:
        raise WorkflowError(
            f"eelpipe is not installed in the Python environment that runs Snakemake (the "
            f"workflow was parsed with the source in {EELPIPE_FROM_SOURCE}, which is enough for "
            f"--lint and --dry-run, not for a run: the jobs run the `eelpipe` command). Set up "
            f"as in the README: pip install -r requirements/lock.txt -e '.[dev]'"
        )
    print(
        f"eelpipe workflow: model_version {eelpipe.MODEL_VERSION}, {len(SELECTED)} figure "
        f"target(s), {len(READINGS) if NAMED_READINGS else 'no named'} reading(s), "
        f"{N_UNIQUE_SIMULATIONS} unique simulation(s), "
        f"{sum(len(v) for v in SIM_CHUNKS.values())} to run in ensemble jobs",
        file=sys.stderr,
    )
