"""``eelpipe simulate``: run one (E, D, f) case from rest and write its netCDF case file."""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any


def add_parser(sub: Any) -> None:
    p = sub.add_parser("simulate", help="simulate one swimming case and write a netCDF file",
                       description=__doc__)
    p.add_argument("--E-Pa", type=float, default=None, help="Young's modulus E (Pa), e.g. 1.0e5")
    p.add_argument("--D", type=float, default=None, help="muscle actuation amplitude D (0..1)")
    p.add_argument("--freq-Hz", type=float, default=None, help="activation frequency f (Hz)")
    p.add_argument("--mu-Pa-s", type=float, default=None, help="body viscosity (Pa s), default 3000")
    p.add_argument("--n-links", type=int, default=None, help="number of links N (default 40)")
    p.add_argument("--no-fluid", action="store_true", help="switch the water forces off")
    p.add_argument("--solver", default=None, help="radau (default) | bdf | reference")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="any model parameter (see `eelpipe params`), repeatable")
    p.add_argument("--t-end-s", type=float, default=None,
                   help="fixed end time: no steady-state stop (for tests and benchmarks)")
    p.add_argument("--out", required=True, help="output netCDF path")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    # the case file is closed, fsynced and renamed when run() returns: the process may end
    # without the interpreter's teardown (see eelpipe.cli)
    p.set_defaults(func=run, fast_exit=True)


def params_from_args(args: argparse.Namespace) -> Any:
    from ..params import ModelParams, ParameterError, coerce

    changes: dict[str, Any] = {}
    for item in args.set:
        if "=" not in item:
            raise ParameterError(f"--set expects NAME=VALUE, got {item!r}")
        name, value = item.split("=", 1)
        changes[name.strip()] = coerce(name.strip(), value.strip())
    for attr, name in (("E_Pa", "E_Pa"), ("D", "D"), ("freq_Hz", "freq_Hz"),
                       ("mu_Pa_s", "mu_b_Pa_s"), ("n_links", "n_links"), ("solver", "solver")):
        value = getattr(args, attr)
        if value is not None:
            changes[name] = value
    if args.no_fluid:
        changes["fluid"] = False
    return ModelParams().replace(**changes)


def run(args: argparse.Namespace) -> int:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from threadpoolctl import threadpool_limits

    from ..params import ParameterError

    try:
        p = params_from_args(args)
    except ParameterError as exc:
        print(f"eelpipe simulate: error: {exc}", file=sys.stderr)
        return 2
    from .. import io
    from ..integrate import simulate_case

    show = not args.quiet
    t_wall = time.perf_counter()

    def progress(t: float, U: float, k: int) -> None:
        if show:
            print(f"  cycle {k:3d}  t = {t:7.3f} s  cycle speed = {U / p.length_m:.4f} BL/s  "
                  f"(wall {time.perf_counter() - t_wall:.1f} s)", file=sys.stderr, flush=True)

    if show:
        print(f"eelpipe simulate: E = {p.E_Pa:g} Pa, D = {p.D:g}, f = {p.freq_Hz:g} Hz, "
              f"mu_b = {p.mu_b_Pa_s:g} Pa s, N = {p.n_links}, fluid = {p.fluid}, "
              f"solver = {p.solver}", file=sys.stderr, flush=True)
    with threadpool_limits(limits=1, user_api="blas"):
        res = simulate_case(p, progress=progress, t_end_s=args.t_end_s)
        case = io.build_case(res)  # the Dataset's variables without importing xarray
    io.write_case(case, args.out)
    summary = io.scalar_metrics(case)
    print(f"eelpipe simulate: status {res.status} ({res.message}); U = "
          f"{summary.get('speed_BL_per_s')} BL/s; wall {res.stats['wall_time_s']:.2f} s; "
          f"wrote {args.out}", file=sys.stderr, flush=True)
    return 0
