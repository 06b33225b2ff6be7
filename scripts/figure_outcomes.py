"""Outcome of every case of every figure: how many swam (ok), did not settle, folded, ...

    python scripts/figure_outcomes.py                       # results/ of this checkout
    python scripts/figure_outcomes.py --results /path/to/results --list-failed

Joins the case ids of each figure's data file (``results/figures/figNN_*.csv``, the exact data
plotted) with the status column of ``results/tables/cases.csv`` and prints one row per figure
(a case shared by several figures is counted in each) and the totals over the unique cases.
With ``--list-failed`` every case whose status is not ``ok`` is named with its message.
Asserts nothing.
"""

from __future__ import annotations

import argparse
import csv
from collections import Counter
from pathlib import Path

STATUSES = ("ok", "not_steady", "buckled", "diverged", "timeout")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--results", default="results", help="results folder (default results)")
    ap.add_argument("--list-failed", action="store_true", help="name every case that is not ok")
    args = ap.parse_args()
    res = Path(args.results)
    with open(res / "tables" / "cases.csv", newline="") as fh:
        cases = {r["case_id"]: r for r in csv.DictReader(fh)}
    print(f"{'figure':<34} {'cases':>6} " + " ".join(f"{s:>10}" for s in STATUSES)
          + f" {'other':>6}")
    for path in sorted((res / "figures").glob("fig*.csv")):
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
        if not rows or "case_id" not in rows[0]:
            continue
        ids = sorted({r["case_id"] for r in rows})
        n = Counter(cases[c]["status"] if c in cases else "missing" for c in ids)
        other = sum(v for k, v in n.items() if k not in STATUSES)
        print(f"{path.stem:<34} {len(ids):>6} " + " ".join(f"{n.get(s, 0):>10}" for s in STATUSES)
              + f" {other:>6}")
    tot = Counter(r["status"] for r in cases.values())
    other = sum(v for k, v in tot.items() if k not in STATUSES)
    print(f"{'all unique cases (cases.csv)':<34} {len(cases):>6} "
          + " ".join(f"{tot.get(s, 0):>10}" for s in STATUSES) + f" {other:>6}")
    if args.list_failed:
        for cid, r in sorted(cases.items()):
            if r["status"] != "ok":
                print(f"{cid}: {r['status']}: {r.get('message', '')}")


if __name__ == "__main__":
    main()
