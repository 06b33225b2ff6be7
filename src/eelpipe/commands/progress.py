"""``eelpipe progress [RESULTS_DIR]``: cases done / expected and the time the rest will take.

The expected cases are the workflow's own case list for the config (``--config``, default
``config/config.yaml`` when it exists; more files are merged over the first, as ``snakemake
--configfile`` does): :func:`eelpipe.study.progress.planned_cases`. The finished cases are the case
files under ``RESULTS_DIR/cases`` (default ``results``), in the folder of the config's
``sim_overrides`` (``RESULTS_DIR/cases/p<key>`` when they differ from the package defaults,
:func:`eelpipe.run.readings.case_dir`; of a config with ``readings``, that folder only; without a
config every folder under ``RESULTS_DIR/cases``). Prints the cases done by status and by
frequency (count, median, mean and max core-seconds per case), then the cases to go with their
expected cost (each the measured cost of its frequency and stiffness, :mod:`eelpipe.run.cost`,
scaled by the finished cases of its frequency against their own estimate) and an ETA on
``--cores`` cores. Changes nothing. Exit 2 when a config
file cannot be read or names an unknown figure.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

NAME = "progress"


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = subparsers.add_parser(NAME, help="cases done / expected and the ETA of a sweep",
                              description=__doc__)
    p.add_argument("results", nargs="?", default="results", metavar="RESULTS_DIR",
                   help="a results folder (default: results)")
    p.add_argument("--config", nargs="+", metavar="FILE", default=None,
                   help="the workflow's config and override files, merged in order (default: "
                        "config/config.yaml if it exists; without a config only the finished "
                        "cases are reported)")
    p.add_argument("--cores", type=int, default=2, help="cores for the ETA (default 2)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from ..study import progress

    paths = args.config
    if paths is None and Path("config/config.yaml").is_file():
        paths = ["config/config.yaml"]
    expected = None
    cases_dir = Path(args.results) / "cases"
    if paths:
        try:
            config = progress.load_config(paths)
            expected = progress.planned_cases(config)
            # the case folder of the config's parameter set (eelpipe.run.readings.case_dir)
            from ..run.readings import case_set_key

            cases_dir = cases_dir / case_set_key(config.get("sim_overrides", {}))
        except (OSError, ValueError, KeyError) as exc:
            print(f"eelpipe {NAME}: error: config {' '.join(paths)}: {exc}", file=sys.stderr)
            return 2
    done = progress.finished_cases(cases_dir, recursive=not paths)
    print(progress.report(progress.progress(done, expected), args.cores))
    return 0
