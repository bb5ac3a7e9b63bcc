"""Rule ``capillary_comparison``: the paper's toroidal bridge (eqs 12–13) against the exact meniscus.

Equal spheres of radius R = d̄/2 (the study's mean particle), the config's suctions plus a few more
(``EXTRA_SUCTIONS_KPA``), gaps from contact to beyond the largest rupture distance. The numbers come from
``ftmodes.capillary.comparison.toroidal_vs_exact``; this module only tabulates and draws them.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
import pandas as pd
import matplotlib.pyplot as plt
from matplotlib.lines import Line2D

from ftmodes.config import schema_default

from .style import atomic_output, report_style, save_figure, suction_colours

#: suctions (kPa) drawn besides the study's own, to show the trend
EXTRA_SUCTIONS_KPA = (5.0, 10.0, 50.0, 100.0)
#: gaps in units of R; the toroidal rupture distance of equal spheres is 0.29 R at 1 kPa, 0.16 R at 20 kPa
GAPS_OVER_R = np.concatenate([[0.0], np.geomspace(1e-3, 0.3, 48)])


def comparison_suctions_kpa(suctions_kpa: Iterable[float]) -> list[float]:
    return sorted({float(s) for s in suctions_kpa} | set(EXTRA_SUCTIONS_KPA))


def capillary_comparison(mean_diameter_m: float, capillary: Mapping[str, Any], suctions_kpa: Iterable[float],
                         out_table: str | Path, out_figure: str | Path) -> pd.DataFrame:
    """Tabulate (CSV) and plot (PNG + PDF next to it) toroidal vs exact force and volume against gap."""
    try:
        from ftmodes.capillary.comparison import toroidal_vs_exact
    except ImportError as err:  # the exact solver is a colleague's module; say so rather than guess
        raise RuntimeError("ftmodes.capillary.comparison.toroidal_vs_exact is not available yet") from err
    radius_m = 0.5 * float(mean_diameter_m)
    surface_tension = float(capillary.get("surface_tension_n_per_m", schema_default("capillary.surface_tension_n_per_m")))
    contact_angle_rad = math.radians(float(capillary.get("contact_angle_deg", schema_default("capillary.contact_angle_deg"))))
    study = [float(s) for s in suctions_kpa]
    suctions = comparison_suctions_kpa(study)
    table = toroidal_vs_exact(radius_m, radius_m, np.array(suctions) * 1e3, GAPS_OVER_R, surface_tension,
                              contact_angle_rad)
    table = pd.DataFrame(table)
    table.insert(0, "in_study", np.isin(np.round(table["suction_pa"].to_numpy(float) / 1e3, 9),
                                        np.round(study, 9)))
    with atomic_output(out_table) as temporary:
        table.to_csv(temporary, index=False)
    plot_capillary_comparison(table, out_figure, radius_m, surface_tension, study)
    return table


def plot_capillary_comparison(table: pd.DataFrame, out_figure: str | Path, radius_m: float,
                              surface_tension: float, study_suctions_kpa: Iterable[float]) -> list[Path]:
    """Force F/(2πTR) and volume V/R³ against D/R (toroidal solid, exact dashed), and their differences."""
    out_figure = Path(out_figure)
    study = {round(float(s), 9) for s in study_suctions_kpa}
    suctions = sorted({float(s) / 1e3 for s in table["suction_pa"]})
    # the study's suctions keep the colours they have in the wet figures; the extra ones are grey
    colours = suction_colours(sorted(study))
    extras = [s for s in suctions if round(s, 9) not in study]
    for i, s in enumerate(extras):
        colours[s] = str(0.15 + 0.6 * i / max(1, len(extras) - 1))
    force_scale = 2 * math.pi * surface_tension * radius_m
    with report_style():
        fig, axes = plt.subplots(2, 2, figsize=(7.6, 6.2), sharex=True)
        for suction in suctions:
            sub = table[np.isclose(table["suction_pa"], suction * 1e3)].sort_values("gap_over_r")
            in_study = round(suction, 9) in study
            lw = 2.0 if in_study else 1.0
            colour = colours.get(round(suction, 9), colours.get(suction, "0.5"))
            label = f"s = {suction:g} kPa" + (" (study)" if in_study else "")
            x = sub["gap_over_r"].to_numpy(float)
            axes[0, 0].plot(x, sub["force_toroidal_n"] / force_scale, color=colour, lw=lw, label=label)
            axes[0, 0].plot(x, sub["force_exact_n"] / force_scale, color=colour, lw=lw, ls="--")
            axes[0, 1].plot(x, sub["volume_toroidal_m3"] / radius_m ** 3, color=colour, lw=lw)
            axes[0, 1].plot(x, sub["volume_exact_m3"] / radius_m ** 3, color=colour, lw=lw, ls="--")
            axes[1, 0].plot(x, 100 * sub["force_rel_diff"], color=colour, lw=lw)
            axes[1, 1].plot(x, 100 * sub["volume_rel_diff"], color=colour, lw=lw)
        axes[0, 0].set_ylabel(r"capillary force $F/(2\pi T R)$ (–)")
        axes[0, 1].set_ylabel(r"bridge volume $V/R^3$ (–)")
        axes[0, 1].set_yscale("log")
        axes[1, 0].set_ylabel("force (toroidal − exact)/exact (%)")
        axes[1, 1].set_ylabel("volume (toroidal − exact)/exact (%)")
        titles = ["(a) force", "(b) volume", "(c) force difference", "(d) volume difference"]
        for ax, title in zip(axes.ravel(), titles):
            ax.set_title(title)
            ax.set_xscale("symlog", linthresh=1e-2)
            ax.set_xlim(0, None)
        for ax in axes[1]:
            ax.set_xlabel(r"gap $D/R$ (–, linear below 0.01)")
            ax.axhline(0, color="0.6", lw=0.8)
        handles, labels = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=len(handles),
                   frameon=False, title="colour: suction")
        # line style = model, in its own legend so that its sample lines are not read as a suction
        axes[0, 0].legend([Line2D([], [], color="k", ls="-"), Line2D([], [], color="k", ls="--")],
                          ["toroidal (eqs 12–13)", "exact Young–Laplace"], loc="lower left",
                          title="line: model", frameon=True, framealpha=0.9)
        fig.text(0.5, -0.02, f"equal spheres, R = {radius_m * 1e6:g} µm, T = {surface_tension:g} N/m; "
                 "curves end at the rupture distance", ha="center", fontsize=7.5)
        fig.tight_layout()
        return save_figure(fig, out_figure.parent, out_figure.stem)
