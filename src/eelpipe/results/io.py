"""Case files on disk: atomic netCDF writing and the readers.

``write_case`` writes a case (:class:`eelpipe.results.casedata.CaseData`, or its xarray Dataset)
to a temporary file in the target folder and renames it into place, so a reader never sees a
partial file. A CaseData is written with netCDF4-python directly, making the calls xarray's
``to_netcdf`` makes for the Dataset (same file, byte for byte, with the library versions this was
checked with: benchmarks/bench_overhead.py prints the comparison), so a sweep job never imports
xarray. ``read_case`` loads a whole file, ``read_attrs`` its global attributes only (netCDF4
alone), ``scalar_metrics`` the summary that ``eelpipe metrics`` prints.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..util.files import atomic_output
from .casedata import CaseData
from .metrics import METRIC_UNITS

if TYPE_CHECKING:
    import xarray as xr

#: the deflate settings of a compressed variable: zlib level 1 with byte shuffle (docs/case-file.md)
COMPRESSION = {"zlib": True, "complevel": 1, "shuffle": True}


def is_compressed(dtype: np.dtype, ndim: int) -> bool:
    """Whether a data variable is stored deflated: one with a dimension that is not float64.

    The single-precision plot series and the 0/1 stimuli deflate 1.4-5x; the float64 series
    (link angles, curvature, COM and energy series) only 1.0-1.25x, and deflating them took
    about 40 % of a case file's write time (docs/case-file.md), so they are stored plain."""
    return ndim >= 1 and np.dtype(dtype) != np.float64


def write_case(ds: xr.Dataset | CaseData, path: str | os.PathLike[str]) -> Path:
    """Write a case file atomically (:func:`atomic_output`: temp file in the same folder, fsync,
    os.replace).

    An xarray Dataset goes through ``to_netcdf``; a :class:`CaseData` through
    :func:`_write_netcdf4` (no xarray), which gives the same file.
    """
    path = Path(path)
    with atomic_output(path) as tmp:
        if isinstance(ds, CaseData):
            _write_netcdf4(ds, str(tmp))
        else:
            encoding = {name: {"_FillValue": None} for name in ds.coords}
            for name, var in ds.data_vars.items():
                if is_compressed(var.dtype, var.ndim):
                    encoding[name] = dict(COMPRESSION)
            ds.to_netcdf(tmp, engine="netcdf4", format="NETCDF4", encoding=encoding)
    return path


def _write_netcdf4(case: CaseData, path: str) -> None:
    """Write ``case`` the way ``case.to_dataset().to_netcdf(path, engine="netcdf4",
    format="NETCDF4", encoding=...)`` in :func:`write_case` does, call for call (xarray's
    ``NetCDF4DataStore``: global attributes, dimensions in order of first use, then per variable
    createVariable with xarray's default arguments, its attributes, its data). CF details
    reproduced: float data variables get ``_FillValue`` NaN, coordinates none; a data variable
    gets a ``coordinates`` attribute naming the non-dimension coordinates on its dimensions.
    """
    import netCDF4

    variables = case.variables
    non_dim = [k for k, v in case.coords.items() if k not in v.dims]
    coord_attr: dict[str, str] = {}
    written: set[str] = set()
    for name, v in variables.items():
        if name in non_dim or name in v.dims:
            continue
        linked = sorted(c for c in non_dim if set(variables[c].dims) <= set(v.dims))
        if linked:
            coord_attr[name] = " ".join(linked)
            written.update(linked)
    attrs = dict(case.attrs)
    if set(non_dim) - written:
        attrs["coordinates"] = " ".join(sorted(set(non_dim) - written))
    dims: dict[str, int] = {}
    for v in variables.values():
        for d, n in zip(v.dims, v.values.shape, strict=True):
            dims.setdefault(d, n)
    nc = netCDF4.Dataset(path, mode="w", clobber=True, diskless=False, persist=False,
                         format="NETCDF4")
    try:
        for k, a in attrs.items():
            nc.setncattr(k, a)
        for d, n in dims.items():
            nc.createDimension(d, n)
        for name, v in variables.items():
            is_coord = name in case.coords
            data = v.values
            if data.dtype.kind not in "fiu":  # bool, str, datetime: xarray's CF encoding needed
                raise TypeError(f"{name}: dtype {data.dtype} is not written without xarray; "
                                "write case.to_dataset() instead")
            if data.dtype.byteorder not in "=|":
                data = data.astype(data.dtype.newbyteorder("="))
            args: dict[str, Any] = {"zlib": False, "complevel": 4, "shuffle": True}
            if not is_coord and is_compressed(data.dtype, v.ndim):
                args.update(COMPRESSION)
            fill = None if is_coord or data.dtype.kind != "f" else data.dtype.type(np.nan)
            var = nc.createVariable(name, data.dtype, v.dims, fletcher32=False, contiguous=False,
                                    chunksizes=None, endian="native",
                                    least_significant_digit=None, fill_value=fill, **args)
            var_attrs = dict(v.attrs)
            if name in coord_attr:
                var_attrs["coordinates"] = coord_attr[name]
            var.setncatts(var_attrs)
            var.set_auto_maskandscale(False)
            var.set_auto_chartostring(False)
            var[...] = data
    finally:
        nc.close()


def read_case(path: str | os.PathLike[str]) -> xr.Dataset:
    """Load a case file fully into memory; a corrupt/truncated file raises ValueError naming it."""
    import xarray as xr

    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            return ds.load()
    except (OSError, ValueError, RuntimeError, KeyError) as exc:
        raise ValueError(f"cannot read case file {path}: {exc}") from exc


def read_attrs(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The global attributes of a case file as Python values (status, t_end_s, wall_time_s,
    param_*, ...), read with netCDF4 alone: fast, for progress reports over many files.
    A file that cannot be read raises ValueError naming it."""
    import netCDF4

    try:
        with netCDF4.Dataset(path) as nc:
            return {k: (v.item() if hasattr(v, "item") else v)
                    for k, v in ((k, nc.getncattr(k)) for k in nc.ncattrs())}
    except (OSError, ValueError, RuntimeError) as exc:
        raise ValueError(f"cannot read case file {path}: {exc}") from exc


def scalar_metrics(ds: xr.Dataset | CaseData) -> dict[str, Any]:
    """The JSON-able summary printed by ``eelpipe metrics``."""
    out: dict[str, Any] = {"case_id": ds.attrs.get("case_id"), "status": ds.attrs.get("status")}
    for k in METRIC_UNITS:
        if k in ds:
            v = float(ds[k].values)
            out[k] = v if np.isfinite(v) else None
    for k in ("message", "t_end_s", "nfev", "wall_time_s"):
        if k in ds.attrs:
            v = ds.attrs[k]
            out[k] = v.item() if hasattr(v, "item") else v
    return out
