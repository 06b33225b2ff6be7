"""Accept a full run's case table as the study reference of tests/test_study_reference.py.

Run the full study first (``snakemake -j2``), then::

    python scripts/update_study_reference.py [results/tables/cases.csv]

It refuses a table that is not complete (fewer cases than the full config plans, checked by
the caller's eye in the printed counts) or that mixes MODEL_VERSIONs, and prints how the cases
ended. The copy is byte for byte (the table is already deterministic).
"""

from __future__ import annotations

import argparse
import csv
import shutil
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEST = ROOT / "tests" / "golden" / "study_cases.csv"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("table", nargs="?", default=str(ROOT / "results/tables/cases.csv"))
    ap.add_argument("--min-cases", type=int, default=1127,
                    help="refuse a table with fewer rows (default 1127, the full config)")
    args = ap.parse_args(argv)
    src = Path(args.table)
    if not src.is_file():
        print(f"update_study_reference: {src} not found (run snakemake -j2 first)",
              file=sys.stderr)
        return 2
    with open(src, newline="") as fh:
        rows = list(csv.DictReader(fh))
    versions = {r.get("model_version") for r in rows}
    if len(versions) != 1:
        print(f"update_study_reference: {src} mixes model versions {sorted(versions)}",
              file=sys.stderr)
        return 2
    if len(rows) < args.min_cases:
        print(f"update_study_reference: {src} has {len(rows)} cases < {args.min_cases}",
              file=sys.stderr)
        return 2
    shutil.copyfile(src, DEST)
    counts = Counter(r["status"] for r in rows)
    print(f"wrote {DEST}: {len(rows)} cases, MODEL_VERSION {versions.pop()}, "
          + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
