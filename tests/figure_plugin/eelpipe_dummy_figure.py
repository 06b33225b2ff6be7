"""Figures registered from outside the package, for tests/test_workflow_config.py: each is one
registry entry plus one plotting function, and nothing else (docs/adding-a-figure.md).

Loaded with ``EELPIPE_FIGURE_PLUGINS=eelpipe_dummy_figure`` and this directory on
``PYTHONPATH``.

* ``fig99``: speed vs E at one (D, f), from the case table; its own grid ``grids.fig99``.
* ``sketch``: no grid and no data (draws the settings it gets), so the workflow can build it and
  its report without a simulation.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from eelpipe.figures.plans import Plan, PlanContext
from eelpipe.figures.registry import FigureInfo, register


def plan_speed_vs_E(ctx: PlanContext) -> Plan:
    """Every E_Pa of the grid at one (D, freq_Hz), read from the case table."""
    E = ctx.values("E_Pa")
    D, f = ctx.number("D"), ctx.number("freq_Hz")
    return Plan({"E_Pa": E, "D": D, "freq_Hz": f}, ctx.product(E, [D], [f]), [])


def speed_vs_E(out_prefix: Path, *, table: Path | None = None, case_files: Sequence[Path] = (),
               spec: Mapping[str, Any]) -> list[Path]:
    """Speed (BL/s) vs E at the spec's (D, freq_Hz)."""
    from eelpipe.figures import common as c

    df = c.read_table(table)
    sel = c.select_rows(df, ["speed_BL_per_s"], n_links=c.as_int(spec, "n_links", 40),
                        mu_Pa_s=c.as_float(spec, "mu_Pa_s", 3000.0),
                        E_Pa=c.as_float_list(spec, "E_Pa", None),
                        D=c.as_float_list(spec, "D", None),
                        freq_Hz=c.as_float_list(spec, "freq_Hz", None))
    with c.style():
        fig = c.new_figure((3.5, 2.6))
        ax = fig.add_subplot()
        good = sel.good
        ax.plot(good["E_Pa"], good["speed_BL_per_s"], "o-")
        ax.set_xscale("log")
        ax.set_xlabel("E (Pa)")
        ax.set_ylabel("U (BL/s)")
        c.add_note(fig, sel.note())
        data = c.table_frame(sel.rows, {"speed_BL_per_s": "speed_BL_per_s"})
        return c.save_figure(fig, out_prefix, data)


def sketch(out_prefix: Path, *, table: Path | None = None, case_files: Sequence[Path] = (),
           spec: Mapping[str, Any]) -> list[Path]:
    """A text panel listing the spec keys (no data)."""
    import pandas as pd

    from eelpipe.figures import common as c

    with c.style():
        fig = c.new_figure((3.0, 2.0))
        ax = fig.add_subplot()
        ax.set_axis_off()
        ax.text(0.5, 0.5, ", ".join(sorted(spec)), ha="center", va="center", fontsize=6)
        data = pd.DataFrame({"key": sorted(spec)})
        return c.save_figure(fig, out_prefix, data)


register(FigureInfo(
    name="fig99", slug="speed_vs_E", title="Speed vs E at one (D, f)",
    plot="eelpipe_dummy_figure:speed_vs_E", plan=plan_speed_vs_E, needs_table=True,
    grid_schema={
        "description": "speed vs E_Pa at one (D, freq_Hz)",
        "type": "object", "additionalProperties": False,
        "required": ["E_Pa", "D", "freq_Hz"],
        "properties": {"E_Pa": {"$ref": "#/$defs/positive_grid"},
                       "D": {"$ref": "#/$defs/fraction"},
                       "freq_Hz": {"$ref": "#/$defs/positive"}},
    },
    heading="Fig. 99 – speed vs stiffness at one amplitude and frequency",
    caption="Mean forward speed vs Young's modulus E (log axis) at one (D, f).",
))

register(FigureInfo(
    name="sketch", slug="settings", title="The settings a figure gets",
    plot="eelpipe_dummy_figure:sketch", plan=lambda ctx: Plan({}, [], []),
    heading="Sketch – the settings a figure gets",
    caption="A dummy figure of the registry tests: DUMMY-CAPTION-FROM-THE-REGISTRY.",
))
