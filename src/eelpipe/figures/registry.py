"""The figures the workflow regenerates: name -> slug and what each needs (no matplotlib here).

``needs_table``: reads ``results/tables/cases.csv``; ``needs_cases``: reads case files (netCDF),
``spec`` keys: the config block of that figure (grids, panel values) passed as JSON.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FigureInfo:
    slug: str
    title: str
    needs_table: bool
    needs_cases: bool


REGISTRY: dict[str, FigureInfo] = {
    "fig03": FigureInfo("muscle_force_shape", "Muscle force over one activation cycle", False, False),
    "fig04": FigureInfo("activation_curvature_timing", "Activation vs curvature timing", False, True),
    "fig06": FigureInfo("speed_history", "Forward and lateral COM speed from rest", False, True),
    "fig07": FigureInfo("body_shapes", "Body shapes over one cycle, active moment", False, True),
    "fig08": FigureInfo("midline_tracings", "Midline tracings over one period", False, True),
    "fig09": FigureInfo("cod_decomposition", "COD standing/travelling decomposition", False, True),
    "fig10": FigureInfo("speed_vs_freq", "Speed vs frequency, panels E", True, False),
    "fig11": FigureInfo("efficiency_vs_freq", "Efficiency vs frequency, panels E", True, False),
    "fig12": FigureInfo("speed_vs_stiffness", "Speed vs E, panels f", True, False),
    "fig13": FigureInfo("efficiency_vs_stiffness", "Efficiency vs E, panels f", True, False),
    "fig14": FigureInfo("stiffness_sweep", "Speed, efficiency, zeta vs E; envelopes", True, True),
    "fig15": FigureInfo("frequency_sweep", "Zeta, speed, efficiency vs f; envelopes", True, True),
    "fig16": FigureInfo("variable_stiffness_speed", "Speed: fixed soft vs best E", True, False),
    "fig17": FigureInfo("variable_stiffness_efficiency", "Efficiency: fixed soft vs best E",
                        True, False),
    "fig18": FigureInfo("fluid_vs_no_fluid", "Midlines with and without water", False, True),
    # not a figure of the study: a GIF of the baseline case (writes PREFIX.gif only)
    "animation": FigureInfo("baseline_swimming", "Baseline body swimming (GIF)", False, True),
}


def figure_stem(name: str) -> str:
    """``fig10`` -> ``fig10_speed_vs_freq``; raises KeyError naming the known figures."""
    if name not in REGISTRY:
        raise KeyError(f"unknown figure {name!r}; known: {', '.join(REGISTRY)}")
    return f"{name}_{REGISTRY[name].slug}"
