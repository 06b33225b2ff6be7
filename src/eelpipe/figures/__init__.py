"""The study's figures: :func:`make_figure` draws one by name (see :mod:`.registry`).

Importing this package does not import matplotlib; the plotting modules are loaded on demand.
"""

from __future__ import annotations

import importlib
import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from .registry import REGISTRY, FigureInfo, figure_stem

__all__ = ["REGISTRY", "FigureInfo", "figure_stem", "load_spec", "make_figure"]

#: figure name -> (module, function) drawing it
_DISPATCH: dict[str, tuple[str, str]] = {
    "fig03": ("muscle", "fig03"),
    "fig04": ("baseline", "fig04"),
    "fig06": ("baseline", "fig06"),
    "fig07": ("baseline", "fig07"),
    "fig08": ("baseline", "fig08"),
    "fig09": ("baseline", "fig09"),
    "fig10": ("sweeps", "fig10"),
    "fig11": ("sweeps", "fig11"),
    "fig12": ("sweeps", "fig12"),
    "fig13": ("sweeps", "fig13"),
    "fig14": ("sweeps", "fig14"),
    "fig15": ("sweeps", "fig15"),
    "fig16": ("sweeps", "fig16"),
    "fig17": ("sweeps", "fig17"),
    "fig18": ("fluid", "fig18"),
    "animation": ("baseline", "animation"),
}


def load_spec(spec: str | os.PathLike[str] | Mapping[str, Any] | None,
              name: str | None = None) -> dict[str, Any]:
    """A figure spec from a dict or a JSON file. A spec holding a block under the figure's own
    name (``{"fig10": {...}, ...}``) is reduced to that block."""
    from .common import FigureInputError

    if spec is None:
        return {}
    if isinstance(spec, Mapping):
        data: Any = dict(spec)
    else:
        path = Path(spec)
        try:
            data = json.loads(path.read_text())
        except (FileNotFoundError, IsADirectoryError):
            raise FigureInputError(f"spec file not found: {path}") from None
        except json.JSONDecodeError as exc:
            raise FigureInputError(f"spec file {path} is not valid JSON: {exc}") from None
    if not isinstance(data, dict):
        raise FigureInputError("the figure spec must be a JSON object")
    if name is not None and isinstance(data.get(name), Mapping):
        data = dict(data[name])
    return data


def make_figure(name: str, out_prefix: str | os.PathLike[str],
                table: str | os.PathLike[str] | None = None,
                case_files: Iterable[str | os.PathLike[str]] = (),
                spec: str | os.PathLike[str] | Mapping[str, Any] | None = None) -> list[Path]:
    """Draw figure ``name`` and write ``out_prefix`` + ``.png``, ``.pdf``, ``.csv`` (``.gif`` for
    ``animation``); returns the written paths.

    Raises ``KeyError`` for an unknown name and
    :class:`eelpipe.figures.common.FigureInputError` (a ``ValueError``) for a missing or unusable
    input (the message names it).
    """
    if name not in REGISTRY or name not in _DISPATCH:
        known = [n for n in REGISTRY if n in _DISPATCH]
        raise KeyError(f"unknown figure {name!r}; known: {', '.join(known)}")
    from .common import FigureInputError

    info = REGISTRY[name]
    case_files = [Path(p) for p in case_files]
    if info.needs_table and table is None:
        raise FigureInputError(f"figure {name} needs the case table (--table cases.csv)")
    if info.needs_cases and not case_files:
        raise FigureInputError(f"figure {name} needs case files (--case-files A.nc ...)")
    spec_d = load_spec(spec, name)
    module_name, func_name = _DISPATCH[name]
    module = importlib.import_module(f"{__name__}.{module_name}")
    func = getattr(module, func_name)
    return func(Path(out_prefix), table=None if table is None else Path(table),
                case_files=case_files, spec=spec_d)
