"""The study's figures: :func:`make_figure` draws one by name.

Every figure is declared once, in :mod:`.registry` (its entry names the plotting function and
what the figure reads and writes). Importing this package does not import matplotlib; the
plotting modules are loaded on demand.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from .registry import REGISTRY, FigureInfo, figure_info, figure_stem, plot_function, register

__all__ = ["REGISTRY", "FigureInfo", "figure_info", "figure_stem", "load_spec", "make_figure",
           "plot_function", "register"]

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
    """Draw figure ``name`` and write ``out_prefix`` + each extension of its registry entry's
    ``outputs`` (``.png``, ``.pdf``, ``.csv``; ``.gif`` only for ``animation``); returns the
    written paths.

    Raises ``KeyError`` for an unknown name and
    :class:`eelpipe.figures.common.FigureInputError` (a ``ValueError``) for a missing or unusable
    input (the message names it).
    """
    info = figure_info(name)
    from .common import FigureInputError

    case_files = [Path(p) for p in case_files]
    if info.needs_table and table is None:
        raise FigureInputError(f"figure {name} needs the case table (--table cases.csv)")
    if info.needs_cases and not case_files:
        raise FigureInputError(f"figure {name} needs case files (--case-files A.nc ...)")
    spec_d = load_spec(spec, name)
    func = plot_function(name)
    return func(Path(out_prefix), table=None if table is None else Path(table),
                case_files=case_files, spec=spec_d)
