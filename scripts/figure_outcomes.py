"""Outcome of every case of every figure: how many swam (ok), folded, did not settle, ...

    python scripts/figure_outcomes.py                       # results/ of this checkout
    python scripts/figure_outcomes.py --results /path/to/results --list-failed

Prints the table the workflow writes to ``results/tables/figure_outcomes.csv`` (rule
``figure_outcomes``, shown in the HTML report), computed by :mod:`eelpipe.outcomes` from the
figures' specs (``results/figures/specs/*.json``: every case each figure's data comes from) and
the status column of ``results/tables/cases.csv``: one row per figure (a case shared by several
figures is counted in each) and the totals over the unique cases. With ``--list-failed`` every
case of ``cases.csv`` whose status is not ``ok`` is named with its message. Asserts nothing.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from eelpipe import outcomes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--results", default="results", help="results folder (default results)")
    ap.add_argument("--list-failed", action="store_true", help="name every case that is not ok")
    args = ap.parse_args()
    res = Path(args.results)
    statuses = outcomes.read_statuses(res / "tables" / "cases.csv")
    specs = sorted((res / "figures" / "specs").glob("*.json"))
    rows = outcomes.outcome_rows(outcomes.read_spec_cases(specs), statuses)
    print(outcomes.format_table(rows))
    if args.list_failed:
        for cid, status, message in outcomes.failed_cases(statuses):
            print(f"{cid}: {status}: {message}")


if __name__ == "__main__":
    main()
