"""``eelpipe aggregate``: case files -> cases.csv, cases.nc and the optimal-stiffness table."""

from __future__ import annotations

import argparse
import sys

NAME = "aggregate"


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    from ..model.params import STUDY_MU_B_PA_S, STUDY_N_LINKS

    p = subparsers.add_parser(
        NAME,
        help="collect the scalar metrics of case files into tables",
        description=(
            "Read the scalar metrics and run attributes of each case file (results/cases/*.nc) "
            "and write one table row per case, sorted by case id. Metrics are NaN for a status "
            "other than ok/not_steady. A file that cannot be read is an error (exit 1) naming it."
        ),
    )
    p.add_argument("case_files", nargs="*", metavar="CASE.nc", help="case files")
    p.add_argument("--manifest", metavar="FILE",
                   help="text file listing case files, one per line (for long lists; combined "
                        "with any CASE.nc arguments)")
    p.add_argument("--out-csv", required=True, metavar="PATH",
                   help="CSV table, one row per case (e.g. results/tables/cases.csv)")
    p.add_argument("--out-nc", metavar="PATH",
                   help="netCDF hypercube on (E_Pa, D, freq_Hz) of the water cases at "
                        "--nc-mu-Pa-s / --nc-n-links (e.g. results/tables/cases.nc)")
    p.add_argument("--nc-mu-Pa-s", type=float, default=STUDY_MU_B_PA_S, metavar="PA_S",
                   help="body viscosity of the cases in --out-nc (default: %(default)g)")
    p.add_argument("--nc-n-links", type=int, default=STUDY_N_LINKS, metavar="N",
                   help="number of links of the cases in --out-nc (default: %(default)d)")
    p.add_argument("--optimal-csv", metavar="PATH",
                   help="best E per (freq_Hz, D) for speed and efficiency "
                        "(e.g. results/tables/optimal_stiffness.csv)")
    p.add_argument("--optimal-cases", metavar="FILE",
                   help="case ids (one per line) of the grid for --optimal-csv; default: all "
                        "water cases")
    p.add_argument("--expect", metavar="FILE.json",
                   help="JSON {\"model_version\": N, \"overrides\": {NAME: VALUE}}: every case "
                        "file must have been made by that MODEL_VERSION with these model "
                        "parameters (the others at their defaults), else exit 1 naming it")
    p.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="read the case files in N processes (default: %(default)s; the same "
                        "tables)")
    p.set_defaults(func=run)
    return p


def _error(message: str) -> None:
    print(f"eelpipe {NAME}: error: {message}", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    from ..results import aggregate as agg

    try:
        paths = list(args.case_files)
        if args.manifest:
            paths += agg.read_manifest(args.manifest)
        if not paths:
            _error("no case files given (pass CASE.nc arguments or --manifest FILE)")
            return 2
        optimal_ids = None
        if args.optimal_cases:
            if not args.optimal_csv:
                _error("--optimal-cases needs --optimal-csv")
                return 2
            optimal_ids = agg.read_manifest(args.optimal_cases)

        if args.jobs < 1:
            _error(f"--jobs {args.jobs}: needs at least 1")
            return 2
        expect = agg.read_expect(args.expect) if args.expect else None
        df = agg.collect(paths, expect, jobs=args.jobs)
        agg.write_csv(df, args.out_csv)
        if args.out_nc:
            agg.write_nc(agg.hypercube(df, args.nc_mu_Pa_s, args.nc_n_links), args.out_nc)
        if args.optimal_csv:
            agg.write_csv(agg.optimal_stiffness(df, optimal_ids), args.optimal_csv)
    except agg.AggregateError as exc:
        _error(str(exc))
        return 1

    counts = df["status"].value_counts().sort_index()
    summary = ", ".join(f"{k} {v}" for k, v in counts.items())
    print(f"eelpipe {NAME}: {len(df)} case(s) ({summary}) -> {args.out_csv}", file=sys.stderr)
    return 0
