"""eelpipe aggregate: hand-made case files (the scalar variables and attributes of
docs/case-file.md) -> cases.csv / cases.nc / optimal_stiffness.csv."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from eelpipe.cli import main as cli_main
from eelpipe.model.params import case_id
from eelpipe.results import aggregate as agg

METRICS = {
    "speed_BL_per_s": ("L s-1", "mean forward speed"),
    "speed_m_per_s": ("m s-1", "mean forward speed"),
    "wave_speed_BL_per_s": ("L s-1", "body wave speed"),
    "wave_speed_disp_BL_per_s": ("L s-1", "displacement wave speed"),
    "wave_speed_curv_BL_per_s": ("L s-1", "curvature wave speed"),
    "efficiency": ("1", "Lighthill efficiency"),
    "traveling_index": ("1", "COD traveling index"),
    "tail_amplitude_m": ("m", "tail amplitude"),
}


def make_case(directory: Path, E_Pa: float, D: float, freq_Hz: float, *, fluid: bool = True,
              status: str = "ok", speed: float = 0.5, efficiency: float = 0.3,
              mu: float = 3000.0, n_links: int = 40) -> Path:
    """A minimal case file: a short time series plus the scalar metrics and global attrs."""
    cid = case_id(E_Pa, D, freq_Hz, mu, n_links, fluid)
    values = {
        "speed_BL_per_s": speed, "speed_m_per_s": speed * 0.2, "wave_speed_BL_per_s": 1.1,
        "wave_speed_disp_BL_per_s": 1.1, "wave_speed_curv_BL_per_s": 0.9,
        "efficiency": efficiency, "traveling_index": 0.8, "tail_amplitude_m": 0.01,
    }
    data_vars = {name: ((), np.float64(values[name]), {"units": u, "long_name": ln})
                 for name, (u, ln) in METRICS.items()}
    data_vars["com_x"] = (("time",), np.linspace(0.0, 0.1, 5), {"units": "m"})
    ds = xr.Dataset(
        data_vars,
        coords={"time": ("time", np.linspace(0.0, 0.004, 5), {"units": "s", "long_name": "t"})},
        attrs={
            "case_id": cid, "status": status, "message": f"finished: {status}\nsecond line",
            "nfev": 1234, "njev": 3, "nlu": 45, "n_steps": 678, "wall_time_s": 1.5,
            "t_end_s": 12.0, "eelpipe_version": "0.1.0", "model_version": "1",
            "Conventions": "CF-1.12", "title": "test case", "param_E_Pa": float(E_Pa),
            "param_D": float(D), "param_freq_Hz": float(freq_Hz), "param_mu_b_Pa_s": mu,
            "param_n_links": n_links, "param_fluid": int(fluid),
        },
    )
    path = directory / f"{cid}.nc"
    ds.to_netcdf(path, engine="netcdf4")
    return path


@pytest.fixture
def two_cases(tmp_path):
    ok = make_case(tmp_path, 1.0e5, 0.01, 1.0, speed=0.5, efficiency=0.3)
    bad = make_case(tmp_path, 2.0e4, 0.01, 1.0, status="diverged", speed=99.0, efficiency=9.0)
    return ok, bad


def test_rows_sorted_with_expected_values(two_cases):
    ok, bad = two_cases
    df = agg.collect([ok, bad])
    assert list(df["case_id"]) == sorted([ok.stem, bad.stem])
    for col in ("case_id", "E_Pa", "D", "freq_Hz", "mu_Pa_s", "n_links", "fluid",
                "speed_BL_per_s", "wave_speed_BL_per_s", "wave_speed_disp_BL_per_s",
                "wave_speed_curv_BL_per_s", "efficiency", "traveling_index", "status",
                "speed_m_per_s", "tail_amplitude_m"):
        assert col in df.columns, col
    row = df.set_index("case_id").loc[ok.stem]
    assert row["E_Pa"] == 1.0e5 and row["D"] == 0.01 and row["freq_Hz"] == 1.0
    assert row["mu_Pa_s"] == 3000.0 and row["n_links"] == 40 and bool(row["fluid"]) is True
    assert row["speed_BL_per_s"] == 0.5 and row["efficiency"] == 0.3
    assert row["status"] == "ok" and row["message"] == "finished: ok second line"


def test_diverged_case_has_nan_metrics_and_status(two_cases):
    df = agg.collect(two_cases).set_index("case_id")
    row = df.loc[two_cases[1].stem]
    assert row["status"] == "diverged"
    for col in agg.metric_columns(df.reset_index()):
        assert math.isnan(row[col]), col
    assert not math.isnan(df.loc[two_cases[0].stem, "speed_BL_per_s"])


def test_cli_writes_deterministic_csv_nc_and_optimal(tmp_path, two_cases):
    cases = [*two_cases, make_case(tmp_path, 5.0e4, 0.01, 1.0, speed=0.7, efficiency=0.2)]
    manifest = tmp_path / "manifest.txt"
    manifest.write_text("# case files\n" + "\n".join(str(p) for p in cases[1:]) + "\n\n")
    outs = []
    for k in (1, 2):
        out = tmp_path / f"run{k}"
        argv = ["aggregate", str(cases[0]), "--manifest", str(manifest),
                "--out-csv", str(out / "cases.csv"), "--out-nc", str(out / "cases.nc"),
                "--optimal-csv", str(out / "optimal.csv")]
        assert cli_main(argv) == 0
        outs.append(out)
    for name in ("cases.csv", "optimal.csv"):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name

    text = (outs[0] / "cases.csv").read_text()
    assert "\r" not in text and "NaN" in text
    df = pd.read_csv(outs[0] / "cases.csv")
    assert list(df["case_id"]) == sorted(p.stem for p in cases)
    assert df["fluid"].dtype == bool

    with xr.open_dataset(outs[0] / "cases.nc", engine="netcdf4") as ds:
        assert ds["speed_BL_per_s"].dims == ("E_Pa", "D", "freq_Hz")
        assert list(ds["E_Pa"].values) == [2.0e4, 5.0e4, 1.0e5]
        assert ds["E_Pa"].attrs["units"] == "Pa" and ds["freq_Hz"].attrs["units"] == "Hz"
        assert "long_name" in ds["D"].attrs
        # the files here carry the old "L s-1" (litres per second to UDUNITS): the table takes
        # the package's units (eelpipe.results.metrics.METRIC_UNITS), body lengths per second as s-1
        assert ds["speed_BL_per_s"].attrs["units"] == "s-1"
        assert "body lengths per second" in ds["speed_BL_per_s"].attrs["long_name"]
        speed = ds["speed_BL_per_s"].sel(D=0.01, freq_Hz=1.0).values
        assert math.isnan(speed[0]) and speed[1] == 0.7 and speed[2] == 0.5
        assert ds["status"].sel(E_Pa=2.0e4, D=0.01, freq_Hz=1.0).item() == "diverged"

    opt = pd.read_csv(outs[0] / "optimal.csv")
    assert len(opt) == 1
    assert opt.loc[0, "E_best_speed_Pa"] == 5.0e4 and opt.loc[0, "speed_BL_per_s_best"] == 0.7
    assert opt.loc[0, "E_best_efficiency_Pa"] == 1.0e5
    assert opt.loc[0, "n_E"] == 3 and opt.loc[0, "n_valid_speed"] == 2


def test_reading_in_two_processes_gives_the_same_tables_and_names_the_first_bad_file(
        tmp_path, capsys):
    paths = [make_case(tmp_path, E, D, 1.0, speed=0.1 * k, efficiency=0.01 * k)
             for k, (E, D) in enumerate([(E, D) for E in (1e4, 3e4, 1e5) for D in (0.01, 0.05)])]
    outs = []
    for jobs in (1, 2):
        out = tmp_path / f"jobs{jobs}"
        argv = ["aggregate", *map(str, paths), "--out-csv", str(out / "cases.csv"),
                "--out-nc", str(out / "cases.nc"), "--jobs", str(jobs)]
        assert cli_main(argv) == 0
        outs.append(out)
    for name in ("cases.csv", "cases.nc"):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name
    assert len(pd.read_csv(outs[1] / "cases.csv")) == len(paths)

    broken = []
    for k in (4, 2):  # the second file in order is broken too
        bad = tmp_path / f"broken{k}.nc"
        bad.write_bytes(paths[k].read_bytes()[:500])
        broken.append(bad)
    order = [*paths[:2], broken[1], *paths[2:4], broken[0], *paths[4:]]
    with pytest.raises(agg.AggregateError, match=f"case file {broken[1]}: cannot be read"):
        agg.collect(order, jobs=2)
    assert cli_main(["aggregate", str(paths[0]), "--out-csv", str(tmp_path / "x.csv"),
                     "--jobs", "0"]) == 2
    assert "--jobs 0" in capsys.readouterr().err


def test_hypercube_marks_missing_grid_points(tmp_path):
    paths = [make_case(tmp_path, 1.0e4, 0.03, 1.0), make_case(tmp_path, 1.0e5, 0.05, 2.0),
             make_case(tmp_path, 1.0e5, 0.05, 2.0, fluid=False),
             make_case(tmp_path, 1.0e5, 0.05, 2.0, n_links=20)]
    ds = agg.hypercube(agg.collect(paths), 3000.0, 40)
    assert ds.sizes == {"E_Pa": 2, "D": 2, "freq_Hz": 2}
    assert ds.attrs["n_cases"] == 2
    assert ds["status"].sel(E_Pa=1.0e4, D=0.05, freq_Hz=2.0).item() == "missing"
    assert int(np.isfinite(ds["speed_BL_per_s"].values).sum()) == 2


def test_optimal_stiffness_restricted_to_grid(tmp_path):
    paths = [make_case(tmp_path, E, D, f, speed=s, efficiency=e)
             for E, D, f, s, e in [(2.0e3, 0.03, 1.0, 0.1, 0.5), (1.0e4, 0.03, 1.0, 0.4, 0.2),
                                   (2.0e3, 0.03, 2.0, 0.6, 0.1), (1.0e4, 0.03, 2.0, 0.3, 0.4),
                                   (1.0e6, 0.01, 3.0, 9.9, 0.9)]]
    df = agg.collect(paths)
    grid = [p.stem for p in paths[:4]]
    opt = agg.optimal_stiffness(df, grid)
    assert list(opt["freq_Hz"]) == [1.0, 2.0]
    assert list(opt["E_best_speed_Pa"]) == [1.0e4, 2.0e3]
    assert list(opt["E_best_efficiency_Pa"]) == [2.0e3, 1.0e4]
    with pytest.raises(agg.AggregateError, match="not among the case files"):
        agg.optimal_stiffness(df, [*grid, case_id(5.0e5, 0.03, 1.0)])


def test_truncated_file_is_an_error_naming_it(tmp_path, two_cases, capsys):
    ok, _bad = two_cases
    data = ok.read_bytes()
    broken = tmp_path / "E3e+06_D0.01_f1_mu3000_N40_water.nc"
    broken.write_bytes(data[: len(data) // 2])
    with pytest.raises(agg.AggregateError, match=str(broken).replace("+", r"\+")):
        agg.collect([ok, broken])
    out_csv = tmp_path / "out" / "cases.csv"
    assert cli_main(["aggregate", str(ok), str(broken), "--out-csv", str(out_csv)]) == 1
    err = capsys.readouterr().err
    assert str(broken) in err and "truncated or corrupt" in err
    assert not out_csv.exists()


def test_missing_file_and_duplicates_are_errors(tmp_path, two_cases):
    ok, _bad = two_cases
    with pytest.raises(agg.AggregateError, match="no such file"):
        agg.collect([ok, tmp_path / "nope.nc"])
    with pytest.raises(agg.AggregateError, match="also in"):
        agg.collect([ok, ok])
    with pytest.raises(agg.AggregateError, match="no case files"):
        agg.collect([])


def test_case_id_attribute_must_match_parameters(tmp_path):
    path = make_case(tmp_path, 1.0e5, 0.01, 1.0)
    with xr.open_dataset(path, engine="netcdf4") as ds:
        ds = ds.load()
    ds.attrs["param_E_Pa"] = 2.0e5
    other = tmp_path / "renamed.nc"
    ds.to_netcdf(other, engine="netcdf4")
    with pytest.raises(agg.AggregateError, match="does not match"):
        agg.collect([other])


def test_cli_without_files_is_usage_error(tmp_path, capsys):
    assert cli_main(["aggregate", "--out-csv", str(tmp_path / "x.csv")]) == 2
    assert "no case files" in capsys.readouterr().err


def _read_scalars_with_xarray(path):
    """What read_row read with xarray before it read with netCDF4 alone: the reference."""
    with xr.open_dataset(path, engine="netcdf4", decode_times=False,
                         decode_timedelta=False) as ds:
        attrs = {k: agg._scalar(v) for k, v in ds.attrs.items()}
        scalars, meta = {}, {}
        for name, var in ds.data_vars.items():
            if var.ndim == 0:
                scalars[str(name)] = agg._scalar(var.values)
                meta[str(name)] = {k: str(var.attrs[k]) for k in ("units", "long_name")
                                   if k in var.attrs}
    return attrs, scalars, meta


def _same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, float) and math.isnan(x):
            assert isinstance(y, float) and math.isnan(y), k
        else:
            assert x == y and type(x) is type(y), (k, x, y)


def test_netcdf4_reader_matches_xarray_on_scalars_coordinates_and_fill_values(tmp_path):
    """_read_scalars (netCDF4 alone) gives what xarray's open_dataset gives: 0-d coordinates
    (named in a coordinates attribute) are not data, NaN and a value equal to a non-NaN
    _FillValue read as NaN, ints stay ints, the global attributes are the same."""
    path = make_case(tmp_path, 1.0e5, 0.01, 1.0)
    ds = xr.open_dataset(path).load()
    ds.close()
    ds["nan_metric"] = ((), np.nan, {"units": "1"})
    ds["count_metric"] = ((), np.int64(7), {"long_name": "a count"})
    ds["filled_metric"] = ((), np.float64(-999.0), {"units": "J"})
    ds = ds.assign_coords(ref_length_m=((), 0.2, {"units": "m"}))
    ds["com_x"] = ds["com_x"].assign_coords(probe_s=((), 0.5))
    out = tmp_path / "edge.nc"
    ds.to_netcdf(out, engine="netcdf4", encoding={"filled_metric": {"_FillValue": -999.0}})
    want = _read_scalars_with_xarray(out)
    got = agg._read_scalars(out)
    assert "ref_length_m" not in got[1] and "probe_s" not in got[1]
    assert math.isnan(got[1]["filled_metric"]) and got[1]["count_metric"] == 7
    for w, g in zip(want, got, strict=True):
        _same(w, g)
