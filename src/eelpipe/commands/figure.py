"""``eelpipe figure NAME --out-prefix PREFIX [--table T] [--case-files A.nc ...] [--spec S]``."""

from __future__ import annotations

import argparse
import sys
from typing import Any


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    from ..figures.registry import REGISTRY

    names = ", ".join(REGISTRY)
    p = subparsers.add_parser(
        "figure", help="draw one figure of the study (png, pdf and the plotted data as csv)",
        description="Draw one figure: writes PREFIX.png, PREFIX.pdf and PREFIX.csv (the "
                    f"plotted numbers); 'animation' writes PREFIX.gif. Figures: {names}.")
    p.add_argument("name", metavar="NAME", help=f"figure name ({names})")
    p.add_argument("--out-prefix", required=True, metavar="PREFIX",
                   help="output path without extension, e.g. results/figures/fig10_speed_vs_freq")
    p.add_argument("--table", metavar="CASES.csv", default=None,
                   help="aggregated case table (figures 10-17)")
    p.add_argument("--case-files", nargs="+", default=[], metavar="CASE.nc",
                   help="case files (netCDF); found by their attributes, not their names")
    p.add_argument("--spec", metavar="SPEC.json", default=None,
                   help="JSON object with the figure's settings (panel values, grids); a "
                        "block under the figure's own name is used if present")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from ..figures import make_figure
    from ..figures.common import FigureInputError
    from ..figures.registry import REGISTRY

    if args.name not in REGISTRY:
        print(f"eelpipe figure: unknown figure {args.name!r}; known: {', '.join(REGISTRY)}",
              file=sys.stderr)
        return 2
    try:
        written = make_figure(args.name, args.out_prefix, table=args.table,
                              case_files=args.case_files, spec=args.spec)
    except FigureInputError as exc:
        print(f"eelpipe figure: {exc}", file=sys.stderr)
        return 2
    for path in written:
        print(path)
    return 0
