"""Fit eelpipe.run.cost's tables to a finished run: prints MEASURED_CASE_CORE_S and
STIFFNESS_COST_FACTOR as Python literals, with the fit's R^2 and the run's job shape.

    python scripts/fit_case_costs.py results            # the case files of results/cases

Each case file's ``wall_time_s`` is its share of its single-threaded ensemble job's time, so the
tables hold the cost at that run's job shape (sim_jobs): remeasure after a MODEL_VERSION change
or a new job shape (eelpipe.run.cost's docstring). Reads only; changes nothing.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from eelpipe.model.params import parse_case_id
from eelpipe.run.cost import fit_case_costs
from eelpipe.study.progress import finished_cases


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("results", nargs="?", default="results", help="a results folder")
    args = ap.parse_args(argv)
    cases_dir = Path(args.results) / "cases"
    done = finished_cases(cases_dir)
    if not done:
        print(f"no case files in {cases_dir}", file=sys.stderr)
        return 2
    E = [parse_case_id(d.case)["E_Pa"] for d in done]
    means, factors, r2 = fit_case_costs([d.freq_Hz for d in done], E, [d.core_s for d in done])
    print(f"# {len(done)} case files in {cases_dir}, {sum(d.core_s for d in done):.0f} core-s")
    print("MEASURED_CASE_CORE_S = {" + ", ".join(f"{k:g}: {v:.2f}" for k, v in means.items())
          + "}")
    print("STIFFNESS_COST_FACTOR = {" + ", ".join(f"{k:.1f}: {v:.2f}"
                                                  for k, v in factors.items()) + "}")
    print(f"# R^2 of the stiffness fit: {r2:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
