"""Aggregate the scalar metrics of many case files into tables.

Reads each ``results/cases/<case-id>.nc`` (layout: ``docs/case-file.md``) with
``xr.open_dataset(path, engine="netcdf4")`` inside a ``with`` block (:func:`read_row`) and keeps
only the 0-d variables and the global attributes, so thousands of files aggregate quickly and no
file stays open.

Outputs
-------
* :func:`write_csv` – one row per case, sorted by ``case_id``, floats as ``%.10g``, ``NaN`` for
  missing values: the same inputs give a byte-identical file.
* :func:`hypercube` – an ``xarray.Dataset`` on ``(E_Pa, D, freq_Hz)`` for the water cases at one
  body viscosity and link count (NaN / ``"missing"`` where a grid point was not simulated).
* :func:`optimal_stiffness` – for each ``(freq_Hz, D)`` the ``E_Pa`` of the grid with the highest
  speed and the one with the highest efficiency.

A file that cannot be read (missing, truncated, not netCDF, lacking the case attributes) raises
:class:`AggregateError` naming the file: a broken case is never silently left out.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..model.params import (
    STUDY_MU_B_PA_S,
    STUDY_N_LINKS,
    ParameterError,
    case_id,
    parse_case_id,
)
from ..run.status import WITH_METRICS
from ..util.files import atomic_output
from .casedata import REFERENCES
from .metrics import METRIC_UNITS

#: metrics every table has (NaN when a file lacks one), in this order
REQUIRED_METRICS = (
    "speed_BL_per_s",
    "wave_speed_BL_per_s",
    "wave_speed_disp_BL_per_s",
    "wave_speed_curv_BL_per_s",
    "efficiency",
    "traveling_index",
)

#: case axes: CSV column -> (global attribute, parse_case_id key)
PARAM_COLUMNS = {
    "E_Pa": ("param_E_Pa", "E_Pa"),
    "D": ("param_D", "D"),
    "freq_Hz": ("param_freq_Hz", "freq_Hz"),
    "mu_Pa_s": ("param_mu_b_Pa_s", "mu_b_Pa_s"),
    "n_links": ("param_n_links", "n_links"),
    "fluid": ("param_fluid", "fluid"),
}

#: run information copied from the global attributes (after the metrics). The case file's
#: ``wall_time_s`` is left out on purpose: it differs between reruns, and the tables must be
#: byte-identical for the same config. Timings: each case file's ``wall_time_s`` attribute (its
#: share of its ensemble job's integration time) and Snakemake's per-job benchmark files,
#: results/benchmarks/simulate/sims<NNN>.tsv for an ensemble job (rule simulate_sims<NNN>) or
#: <case-id>.tsv for a one-case job (rule simulate).
INFO_COLUMNS = ("status", "message", "nfev", "njev", "nlu", "n_steps", "t_end_s", "model_version")

FLOAT_FORMAT = "%.10g"

COORD_ATTRS = {
    "E_Pa": {"units": "Pa", "long_name": "Young's modulus of the body"},
    "D": {"units": "1", "long_name": "muscle actuation amplitude (fraction of sigma_ref)"},
    "freq_Hz": {"units": "Hz", "long_name": "activation (tail-beat) frequency"},
}


class AggregateError(RuntimeError):
    """A case file cannot be aggregated; the message names the file."""


# ---- reading ---------------------------------------------------------------------------------------

def _scalar(value: Any) -> Any:
    """A 0-d array / numpy scalar as a plain Python value."""
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, bytes):
        value = value.decode()
    return value


def _as_float(value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _read_scalars(path: Path) -> tuple[dict[str, Any], dict[str, Any],
                                        dict[str, dict[str, str]]]:
    """The global attributes, the 0-d data variables and their ``units``/``long_name`` of one
    case file, as xarray's ``open_dataset`` gives them (decode_times off), read with netCDF4
    alone (a few ms a file instead of ~20 ms): variables named in a ``coordinates`` attribute
    are coordinates, not data; the global ``coordinates`` attribute is not an attribute; a value
    equal to its ``_FillValue`` is NaN."""
    import netCDF4

    with netCDF4.Dataset(path) as nc:
        attrs = {k: _scalar(nc.getncattr(k)) for k in nc.ncattrs() if k != "coordinates"}
        coords = set(str(nc.getncattr("coordinates")).split()) \
            if "coordinates" in nc.ncattrs() else set()
        for var in nc.variables.values():
            if "coordinates" in var.ncattrs():
                coords.update(str(var.getncattr("coordinates")).split())
        scalars: dict[str, Any] = {}
        meta: dict[str, dict[str, str]] = {}
        for name, var in nc.variables.items():
            if var.ndim != 0 or name in coords or name in nc.dimensions:
                continue
            value = var[...]
            scalars[name] = math.nan if np.ma.is_masked(value) else _scalar(np.asarray(value))
            names = var.ncattrs()
            meta[name] = {k: str(var.getncattr(k)) for k in ("units", "long_name") if k in names}
    return attrs, scalars, meta


def read_row(path: str | os.PathLike[str], expect: Mapping[str, Any] | None = None
             ) -> tuple[dict[str, Any], dict[str, dict[str, str]]]:
    """One table row (params, scalar metrics, run info) and the ``units``/``long_name`` of the
    scalar variables of one case file (only its 0-d variables and global attributes are read;
    :func:`eelpipe.results.io.read_case` loads a whole file, :func:`eelpipe.results.io.read_attrs`
    only the attributes).

    ``expect`` (``{"model_version": N, "overrides": {...}}``, :func:`read_expect`): the file must
    have been made by that MODEL_VERSION with those parameters
    (:func:`eelpipe.run.readings.check_case_attrs`), else :class:`AggregateError` names it."""
    path = Path(path)
    if not path.is_file():
        raise AggregateError(f"case file {path}: no such file")
    try:
        attrs, scalars, meta = _read_scalars(path)
    except AggregateError:
        raise
    except Exception as exc:  # netCDF4/HDF5 raise OSError, ValueError, RuntimeError, ...
        raise AggregateError(f"case file {path}: cannot be read as netCDF "
                             f"(truncated or corrupt?): {type(exc).__name__}: {exc}. Delete it "
                             f"and rerun to re-simulate that case.") from exc

    cid = attrs.get("case_id")
    if not isinstance(cid, str) or not cid:
        raise AggregateError(f"case file {path}: global attribute 'case_id' is missing")
    status = attrs.get("status")
    if not isinstance(status, str) or not status:
        raise AggregateError(f"case file {path}: global attribute 'status' is missing")

    try:
        from_id = parse_case_id(cid)
    except ParameterError as exc:
        raise AggregateError(f"case file {path}: {exc}") from None
    if expect is not None:
        from ..run.readings import check_case_attrs

        why = check_case_attrs(attrs, expect.get("overrides", {}), expect["model_version"])
        if why is not None:
            raise AggregateError(f"case file {path}: not a case of this parameter set and model "
                                 f"({why}). Delete it and rerun to re-simulate that case.")
    row: dict[str, Any] = {"case_id": cid}
    for column, (attr, key) in PARAM_COLUMNS.items():
        value = attrs.get(attr, from_id[key])
        if key == "fluid":
            row[column] = bool(int(value))
        elif key == "n_links":
            row[column] = int(value)
        else:
            row[column] = float(value)
    expected = case_id(row["E_Pa"], row["D"], row["freq_Hz"], row["mu_Pa_s"], row["n_links"],
                       row["fluid"])
    if expected != cid:
        raise AggregateError(f"case file {path}: attribute case_id {cid!r} does not match its "
                             f"parameters (which give {expected!r})")

    valid = status in WITH_METRICS
    for name in REQUIRED_METRICS:
        row[name] = _as_float(scalars.get(name, math.nan)) if valid else math.nan
    for name in sorted(set(scalars) - set(REQUIRED_METRICS)):
        value = scalars[name]
        if isinstance(value, str):
            row[name] = value
        else:
            row[name] = _as_float(value) if valid else math.nan
    for name in INFO_COLUMNS:
        value = attrs.get(name)
        if name == "message":
            value = " ".join(str(value or "").split())  # one line in the CSV
        row[name] = value
    return row, meta


def read_manifest(path: str | os.PathLike[str]) -> list[str]:
    """Paths listed one per line (blank lines and ``#`` comments ignored)."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise AggregateError(f"manifest {path}: {exc.strerror or exc}") from None
    out = []
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            out.append(line)
    return out


def read_expect(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The JSON file of :func:`read_row`'s ``expect``: ``{"model_version": N, "overrides":
    {NAME: VALUE, ...}}``."""
    import json

    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise AggregateError(f"expected-parameters file {path}: {exc}") from None
    if not isinstance(data, dict) or "model_version" not in data:
        raise AggregateError(f"expected-parameters file {path}: needs a 'model_version' key")
    return data


def _read_rows(paths: list[str | os.PathLike[str]], expect: Mapping[str, Any] | None,
               jobs: int) -> Iterator[tuple[dict[str, Any], dict[str, dict[str, str]]]]:
    """:func:`read_row` of each path, in the order of ``paths``; with ``jobs`` > 1 in that many
    worker processes (the rows are the same; an unreadable file raises the same error, for the
    first such file in order)."""
    if jobs <= 1 or len(paths) < 2 * jobs:
        for p in paths:
            yield read_row(p, expect)
        return
    from concurrent.futures import ProcessPoolExecutor
    from functools import partial

    chunk = max(1, len(paths) // (8 * jobs))
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        yield from pool.map(partial(read_row, expect=expect), paths, chunksize=chunk)


def collect(paths: Iterable[str | os.PathLike[str]], expect: Mapping[str, Any] | None = None,
            jobs: int = 1):
    """All case files as a ``pandas.DataFrame`` sorted by ``case_id`` (plus the variable
    metadata); ``expect``: see :func:`read_row`; ``jobs``: files read in that many processes
    (the same table)."""
    import pandas as pd

    paths = list(paths)
    rows: list[dict[str, Any]] = []
    meta: dict[str, dict[str, str]] = {}
    seen: dict[str, str] = {}
    for p, (row, m) in zip(paths, _read_rows(paths, expect, jobs), strict=True):
        if row["case_id"] in seen:
            raise AggregateError(f"case file {p}: case {row['case_id']!r} is also in "
                                 f"{seen[row['case_id']]}")
        seen[row["case_id"]] = str(p)
        rows.append(row)
        for k, v in m.items():
            meta.setdefault(k, v)
    if not rows:
        raise AggregateError("no case files given")

    extra = sorted({k for r in rows for k in r} - set(_fixed_columns()))
    columns = ["case_id", *PARAM_COLUMNS, *REQUIRED_METRICS, *extra, *INFO_COLUMNS]
    df = pd.DataFrame.from_records(rows, columns=columns)
    for name in (*REQUIRED_METRICS, *extra):
        if not all(isinstance(v, str) for v in df[name].dropna()):
            df[name] = df[name].astype("float64")
    for name in ("nfev", "njev", "nlu", "n_steps"):
        df[name] = pd.to_numeric(df[name], errors="coerce").astype("Int64")
    for name in ("t_end_s",):
        df[name] = pd.to_numeric(df[name], errors="coerce").astype("float64")
    df = df.sort_values("case_id", kind="stable").reset_index(drop=True)
    df.attrs["variable_meta"] = meta
    return df


def _fixed_columns() -> list[str]:
    return ["case_id", *PARAM_COLUMNS, *REQUIRED_METRICS, *INFO_COLUMNS]


def metric_columns(df) -> list[str]:
    """The numeric metric columns (REQUIRED_METRICS + the other scalar variables)."""
    fixed = {"case_id", *PARAM_COLUMNS, *INFO_COLUMNS}
    return [c for c in df.columns if c not in fixed and df[c].dtype.kind == "f"]


# ---- writing ---------------------------------------------------------------------------------------

def write_csv(df, path: str | os.PathLike[str]) -> None:
    """Deterministic CSV (``%.10g`` floats, ``NaN``, ``\\n`` line ends), written atomically."""
    with atomic_output(path) as tmp:
        df.to_csv(tmp, index=False, float_format=FLOAT_FORMAT, na_rep="NaN", lineterminator="\n")


def hypercube(df, mu_Pa_s: float = STUDY_MU_B_PA_S, n_links: int = STUDY_N_LINKS):
    """``(E_Pa, D, freq_Hz)`` Dataset of the water cases with this body viscosity and N."""
    import numpy as np
    import xarray as xr

    from .. import __version__

    sel = df[(df["fluid"]) & (df["n_links"] == int(n_links))
             & np.isclose(df["mu_Pa_s"], float(mu_Pa_s), rtol=1e-9, atol=0.0)]
    dims = ("E_Pa", "D", "freq_Hz")
    coords = {d: np.array(sorted(set(sel[d].astype(float))), dtype="float64") for d in dims}
    shape = tuple(len(coords[d]) for d in dims)
    index = {d: {v: i for i, v in enumerate(coords[d])} for d in dims}
    positions = [tuple(index[d][float(r[d])] for d in dims) for _, r in sel.iterrows()]

    # units and long names of the metrics as the package defines them now (a results folder may
    # hold case files written before a unit was corrected), else as the case files carry them
    meta = {**df.attrs.get("variable_meta", {}),
            **{k: {"units": u, "long_name": ln} for k, (u, ln) in METRIC_UNITS.items()}}
    data_vars = {}
    for name in metric_columns(df):
        arr = np.full(shape, np.nan)
        for pos, value in zip(positions, sel[name].to_numpy(dtype="float64"), strict=True):
            arr[pos] = value
        data_vars[name] = (dims, arr, dict(meta.get(name, {})))
    for name, fill, long_name in (("status", "missing", "run status (docs/case-file.md)"),
                                  ("case_id", "", "canonical case id")):
        arr = np.full(shape, fill, dtype=object)
        for pos, value in zip(positions, sel[name], strict=True):
            arr[pos] = str(value)
        data_vars[name] = (dims, arr, {"long_name": long_name})

    ds = xr.Dataset(
        data_vars,
        coords={d: (d, coords[d], COORD_ATTRS[d]) for d in dims},
        attrs={
            "title": "eelpipe case metrics on the (E_Pa, D, freq_Hz) grid",
            "Conventions": "CF-1.12",
            "source": f"eelpipe {__version__} (eelpipe aggregate)",
            "history": "collected from the case files by eelpipe aggregate",
            "references": REFERENCES,
            "mu_b_Pa_s": float(mu_Pa_s),
            "n_links": int(n_links),
            "fluid": 1,
            "n_cases": len(sel),
            "comment": "NaN and status 'missing' where a grid point was not simulated; NaN "
                       "metrics for statuses other than ok/not_steady",
        },
    )
    return ds


def write_nc(ds, path: str | os.PathLike[str]) -> None:
    """netCDF-4 via the netcdf4 engine, no fill value on coordinates, written atomically."""
    encoding = {name: {"_FillValue": None} for name in ds.coords}
    for name, var in ds.data_vars.items():
        if var.dtype.kind == "f":
            encoding[name] = {"_FillValue": float("nan")}
    with atomic_output(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4", format="NETCDF4", encoding=encoding)


def optimal_stiffness(df, case_ids: Sequence[str] | None = None):
    """Best E per (freq_Hz, D): ``E_best_speed_Pa`` maximises ``speed_BL_per_s``,
    ``E_best_efficiency_Pa`` maximises ``efficiency`` (NaN metrics ignored; ties -> lowest E).

    ``case_ids`` restricts to one grid (the workflow passes the fig16/fig17 cases); by default
    all water cases are used. Groups are also split by mu and N so different bodies never mix.
    """
    import pandas as pd

    if case_ids is None:
        sel = df[df["fluid"]]
    else:
        wanted = list(dict.fromkeys(case_ids))
        missing = sorted(set(wanted) - set(df["case_id"]))
        if missing:
            shown = ", ".join(missing[:5]) + (" ..." if len(missing) > 5 else "")
            raise AggregateError(f"optimal stiffness: {len(missing)} case(s) of the grid are not "
                                 f"among the case files: {shown}")
        sel = df[df["case_id"].isin(wanted)]
    keys = ["freq_Hz", "D", "mu_Pa_s", "n_links", "fluid"]
    columns = [*keys, "n_E", "E_min_Pa", "E_max_Pa",
               "E_best_speed_Pa", "speed_BL_per_s_best", "n_valid_speed",
               "E_best_efficiency_Pa", "efficiency_best", "n_valid_efficiency"]
    rows = []
    for key, group in sel.sort_values([*keys, "E_Pa"]).groupby(keys, sort=True):
        row = dict(zip(keys, key, strict=True))
        row.update(n_E=len(group), E_min_Pa=group["E_Pa"].min(), E_max_Pa=group["E_Pa"].max())
        for metric, label in (("speed_BL_per_s", "speed"), ("efficiency", "efficiency")):
            valid = group.dropna(subset=[metric])
            row[f"n_valid_{label}"] = len(valid)
            if len(valid):
                best = valid.loc[valid[metric].idxmax()]
                row[f"E_best_{label}_Pa"] = float(best["E_Pa"])
                row[f"{metric}_best"] = float(best[metric])
            else:
                row[f"E_best_{label}_Pa"] = math.nan
                row[f"{metric}_best"] = math.nan
        rows.append(row)
    out = pd.DataFrame.from_records(rows, columns=columns)
    for name in ("n_links", "n_E", "n_valid_speed", "n_valid_efficiency"):
        out[name] = out[name].astype("int64")
    return out.reset_index(drop=True)
