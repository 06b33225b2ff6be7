"""CF conventions of the case file and the tables: every unit parses with UDUNITS-2 (cf-units)
and means what the variable's name says, the time coordinates and the stimulus flags carry their
CF attributes, the global attributes have source / history / references without dates, and
docs/case-file.md lists every variable of the file."""

from __future__ import annotations

import re
from pathlib import Path

import netCDF4
import numpy as np
import pytest

cf_units = pytest.importorskip("cf_units", reason="cf-units (dev extra) parses UDUNITS units")

from eelpipe.model.params import ModelParams, parameter_table
from eelpipe.results import aggregate, casedata, io
from eelpipe.run.integrate import simulate_case
from eelpipe.run.status import WITH_METRICS

ROOT = Path(__file__).resolve().parents[1]

#: unit a variable's name promises by its suffix -> the UDUNITS unit it must be convertible to
#: (the longest matching suffix decides)
SUFFIX_UNITS = {"_BL_per_s": "s-1", "_m_per_s": "m s-1", "_J": "J", "_Hz": "Hz", "_m": "m",
                "_rad": "rad", "_N_m2": "N m2", "_s": "s", "_Pa": "Pa", "_Pa_s": "Pa s",
                "_mm": "mm", "_s_mm": "s mm-1", "_kg_m3": "kg m-3", "_m_s": "m s-1"}
#: a date or a clock time anywhere in a global attribute
TIMESTAMP = re.compile(r"\d{4}-\d\d-\d\d|\d\d:\d\d:\d\d")


@pytest.fixture(scope="module")
def case_file(tmp_path_factory) -> Path:
    """A short 2 Hz run (two cycles, status with metrics) written the way `eelpipe simulate`
    writes it (build_case / write_case, no xarray)."""
    p = ModelParams(freq_Hz=2.0, t_min_s=0.0, min_cycles=1, avg_cycles=1, t_max_s=1.0)
    res = simulate_case(p, t_end_s=1.0)
    assert res.status in WITH_METRICS
    path = tmp_path_factory.mktemp("cf") / f"{res.params.E_Pa:g}.nc"
    io.write_case(casedata.build_case(res), path)
    return path


def _variables(path: Path) -> dict[str, dict]:
    with netCDF4.Dataset(path) as nc:
        return {name: {"attrs": {k: v.getncattr(k) for k in v.ncattrs()}, "dims": v.dimensions,
                       "values": v[...]} for name, v in nc.variables.items()}


def _check_units(name: str, units: str) -> None:
    unit = cf_units.Unit(units)          # raises ValueError for a string UDUNITS cannot parse
    assert not unit.is_unknown(), f"{name}: unknown unit {units!r}"
    assert not unit.is_convertible(cf_units.Unit("m3 s-1")), (
        f"{name}: {units!r} is a volume flow (litres per second?)")
    for suffix, want in sorted(SUFFIX_UNITS.items(), key=lambda kv: -len(kv[0])):
        if name.endswith(suffix):
            assert unit.is_convertible(cf_units.Unit(want)), (
                f"{name}: units {units!r}, its name promises {want!r}")
            break


def test_every_variable_has_parseable_units_matching_its_name(case_file):
    variables = _variables(case_file)
    assert len(variables) > 40
    for name, v in variables.items():
        assert "units" in v["attrs"], f"{name} has no units"
        assert v["attrs"].get("long_name"), f"{name} has no long_name"
        _check_units(name, str(v["attrs"]["units"]))
    for name in ("speed_BL_per_s", "wave_speed_BL_per_s", "wave_speed_curv_BL_per_s"):
        assert variables[name]["attrs"]["units"] == "s-1"
        assert "body lengths per second" in variables[name]["attrs"]["long_name"]


def test_time_coordinates_and_stimulus_flags(case_file):
    variables = _variables(case_file)
    for name in ("time", "time_full"):
        attrs = variables[name]["attrs"]
        assert (attrs["standard_name"], attrs["axis"], attrs["units"]) == ("time", "T", "s")
    for name in ("stimulus_left", "stimulus_right"):
        v = variables[name]
        flags = np.asarray(v["attrs"]["flag_values"])
        meanings = v["attrs"]["flag_meanings"].split()
        assert flags.tolist() == [0, 1] and meanings == ["off", "on"]
        assert flags.dtype == v["values"].dtype
        assert set(np.unique(v["values"]).tolist()) <= set(flags.tolist())


def test_global_attributes_source_history_references_without_dates(case_file):
    attrs = io.read_attrs(case_file)
    assert attrs["Conventions"].startswith("CF-")
    for key in ("title", "source", "history", "references"):
        assert attrs.get(key), f"global attribute {key!r} missing"
    assert "10.3390/biomimetics8020263" in attrs["references"]
    for key, value in attrs.items():
        if isinstance(value, str):
            assert not TIMESTAMP.search(value), f"global attribute {key!r} has a date: {value!r}"


def test_cases_table_units_parse(case_file, tmp_path):
    df = aggregate.collect([case_file])
    ds = aggregate.hypercube(df)
    for name, var in {**ds.coords, **ds.data_vars}.items():
        if "units" in var.attrs:
            _check_units(str(name), str(var.attrs["units"]))
        elif var.dtype.kind == "f":
            pytest.fail(f"cases.nc: float variable {name} has no units")
    for key in ("source", "history", "references"):
        assert ds.attrs.get(key)


def test_model_parameter_units_parse():
    for row in parameter_table({}, {}):
        if row["unit"]:
            _check_units(row["name"], row["unit"])


def test_case_file_doc_lists_every_variable(case_file):
    doc = (ROOT / "docs" / "case-file.md").read_text(encoding="utf-8")
    named = set(re.findall(r"`([A-Za-z_][A-Za-z0-9_]*)`", doc))
    missing = sorted(set(_variables(case_file)) - named)
    assert not missing, f"docs/case-file.md does not list {missing}"
    attrs = set(io.read_attrs(case_file))
    missing_attrs = sorted(a for a in attrs - named if not a.startswith("param_"))
    assert not missing_attrs, f"docs/case-file.md does not list the global attributes {missing_attrs}"


def test_single_precision_and_integer_series_are_deflated_float64_stored_plain(case_file):
    """docs/case-file.md: the float32 plot series and the int8 stimuli are deflated (zlib level
    1, byte shuffle); the float64 series, the 0-d metrics and the coordinates are stored plain;
    every value reads back as written."""
    with netCDF4.Dataset(case_file) as nc:
        kinds = {}
        for name, var in nc.variables.items():
            filters = var.filters()
            compressed = bool(filters and filters.get("zlib"))
            kinds.setdefault((var.dtype.str, var.ndim >= 1 and name not in nc.dimensions),
                             set()).add(compressed)
            if compressed:
                assert filters["complevel"] == 1 and filters["shuffle"], name
            assert io.is_compressed(var.dtype, var.ndim) == compressed or name in nc.dimensions
    assert kinds[("<f4", True)] == {True} and kinds[("|i1", True)] == {True}
    assert kinds[("<f8", True)] == {False} and kinds[("<f8", False)] == {False}
