"""``eelpipe params``: list every model parameter with its unit, default and meaning."""

from __future__ import annotations

import argparse
from typing import Any


def add_parser(sub: Any) -> None:
    p = sub.add_parser("params", help="list the model parameters", description=__doc__)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..params import field_info

    for name, info in field_info().items():
        choices = f" [{'|'.join(info['choices'])}]" if info.get("choices") else ""
        print(f"{name:18s} = {info['default']!s:10s} {info['unit']:10s} {info['doc']}{choices}")
    return 0
