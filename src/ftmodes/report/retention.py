"""The water-retention curve of the pendular regime (studies.retention): degree of saturation, bridges per
particle and mean bridge water against suction, per density and bridge law, with the share of particles on
which two menisci meet (ftmodes.capillary.pendular) marking where the isolated-bridge laws stop being physics.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
import pandas as pd
from matplotlib.lines import Line2D

from .style import DENSITY_LINESTYLES, OKABE_ITO, atomic_output, plt, report_style, save_figure, write_text_atomic

#: the paper's S_r statements (section 4.1: "about 10 %" at 20 kPa; Fig 13's wet specimen: 1.7 %)
PAPER_SATURATIONS = {"section 4.1 at 20 kPa": 0.10, "Fig 13 wet specimen": 0.017}
LAW_COLOURS = {"toroidal": OKABE_ITO["vermilion"], "exact": OKABE_ITO["blue"]}
LAW_NAMES = {"toroidal": "toroidal (eqs 12–13)", "exact": "exact Young–Laplace"}
#: the columns that tell one retention curve from another (its points differ in suction alone)
CURVE_KEYS = ["psd", "density", "bridge_law", "seed"]


def retention_table(state_summaries: Iterable[str | Path], states: Mapping[str, Mapping[str, Any]],
                    overlap_share_limit: float) -> pd.DataFrame:
    """One row per retention state: its description and its retention summary, sorted by density, law and
    suction; ``pendular``: the share of particles with meeting menisci is at most ``overlap_share_limit``."""
    rows = []
    for path in map(Path, state_summaries):
        summary = json.loads(path.read_text())
        state_id = path.stem
        if state_id not in states:
            raise ValueError(f"{path}: state {state_id} is not one of the retention states")
        desc = states[state_id]
        rows.append({**{k: desc[k] for k in ("state_id", "contact_model", "psd", "density", "seed")},
                     **{k: v for k, v in summary.items() if k != "suction_kpa"},
                     "suction_kpa": float(desc["suction_kpa"]), "bridge_law": desc["bridge_law"]})
    table = pd.DataFrame(rows)
    if table.empty:
        return table
    table["pendular"] = table["overlap_share"] <= overlap_share_limit
    return table.sort_values([*CURVE_KEYS, "suction_kpa"]).reset_index(drop=True)


def suction_at_saturation(table: pd.DataFrame, saturation: float) -> pd.DataFrame:
    """Per (psd, density, law, seed), the suction (kPa) at which S_r equals ``saturation``: linear in
    (ln s, ln S_r) between the two retention points around it (NaN where the curve does not reach it)."""
    rows = []
    for key, sub in table.groupby(CURVE_KEYS):
        s = sub["suction_kpa"].to_numpy(float)
        sr = sub["degree_of_saturation"].to_numpy(float)
        order = np.argsort(s)
        ls, lsr = np.log(s[order]), np.log(sr[order])
        found = math.nan
        for k in range(len(ls) - 1):
            lo, hi = sorted((lsr[k], lsr[k + 1]))
            if lo <= math.log(saturation) <= hi and lsr[k] != lsr[k + 1]:
                t = (math.log(saturation) - lsr[k]) / (lsr[k + 1] - lsr[k])
                found = math.exp(ls[k] + t * (ls[k + 1] - ls[k]))
                break
        rows.append(dict(zip(CURVE_KEYS, key), saturation=saturation,
                         suction_kpa=found))
    return pd.DataFrame(rows)


def paper_readings(table: pd.DataFrame, paper_suction_kpa: float) -> pd.DataFrame:
    """Per curve (psd, density, law, seed) and per statement of PAPER_SATURATIONS: the suction at which the
    curve has the statement's S_r (:func:`suction_at_saturation`), its distance from the paper's suction
    (``log_distance``: |ln(s / paper s)|, NaN where the curve does not reach it) and whether that statement is
    the one nearest the paper's suction on this curve (``nearest``): the reading of the paper the curve
    supports, since both statements are made of the paper's one suction."""
    found = pd.concat([suction_at_saturation(table, saturation).assign(statement=name)
                       for name, saturation in PAPER_SATURATIONS.items()], ignore_index=True)
    found["log_distance"] = np.abs(np.log(found["suction_kpa"] / paper_suction_kpa))
    nearest = found.groupby(CURVE_KEYS)["log_distance"].transform(lambda d: d.min() if d.notna().any() else math.nan)
    found["nearest"] = found["log_distance"] == nearest
    return found


def pendular_limits(table: pd.DataFrame) -> pd.DataFrame:
    """Per curve: the largest suction beyond the pendular limit (``funicular_below_kpa``, NaN if none) and the
    smallest pendular one above it (``pendular_from_kpa``): the curve is physics from there on."""
    rows = []
    for key, sub in table.groupby(CURVE_KEYS):
        beyond = sub.loc[~sub["pendular"], "suction_kpa"]
        last = beyond.max() if len(beyond) else math.nan
        valid = sub.loc[sub["pendular"] & ~(sub["suction_kpa"] <= last), "suction_kpa"]
        rows.append(dict(zip(CURVE_KEYS, key), funicular_below_kpa=last,
                         pendular_from_kpa=valid.min() if len(valid) else math.nan))
    return pd.DataFrame(rows)


def _percent(value: float, digits: int = 2) -> str:
    return f"{100 * value:.{digits}f} %" if math.isfinite(value) else "–"


def to_markdown(table: pd.DataFrame, overlap_share_limit: float, paper_suction_kpa: float) -> str:
    """The curve's numbers per density and law, where the pendular laws hold, and the suctions at the paper's
    two S_r statements with the reading of the paper each curve supports."""
    lines = ["# The water-retention curve of the pendular regime", "",
             "Each compressed state wetted at each suction, the wetting stage alone (`studies.retention`). "
             "*Meeting menisci*: particles on which the wetted caps of two of its bridges intersect; above "
             f"{100 * overlap_share_limit:g} % the isolated-bridge laws are an extrapolation into the funicular "
             "regime. Definitions: `ftmodes.report.retention`, `ftmodes.capillary.pendular`.", ""]
    for (psd, density, law, seed), sub in table.groupby(CURVE_KEYS):
        lines += [f"## {sub['contact_model'].iloc[0]}, {psd}, {density}, {LAW_NAMES.get(law, law)} (seed {seed})", "",
                  "| s (kPa) | S_r | bridges per particle | mean bridge water (µm³) | meeting menisci | pendular |",
                  "|---|---|---|---|---|---|"]
        for row in sub.sort_values("suction_kpa").to_dict("records"):
            mark = " (paper)" if row["suction_kpa"] == paper_suction_kpa else ""
            lines.append(f"| {row['suction_kpa']:g}{mark} | {_percent(row['degree_of_saturation'])} | "
                         f"{row['bridges_per_particle']:.2f} | {1e18 * row['mean_bridge_volume_m3']:.4g} | "
                         f"{_percent(row['overlap_share'], 1)} | {'yes' if row['pendular'] else 'no'} |")
        lines.append("")
    limits = pendular_limits(table)
    lines += ["## Where the pendular laws hold", ""]
    for row in limits.to_dict("records"):
        curve = f"{row['psd']} {row['density']}, {row['bridge_law']}"
        if not math.isfinite(row["funicular_below_kpa"]):
            lines.append(f"- {curve}: pendular at every suction of the curve.")
        else:
            tail = (f"; pendular from {row['pendular_from_kpa']:g} kPa" if math.isfinite(row["pendular_from_kpa"])
                    else "; at no larger suction of the curve either")
            lines.append(f"- {curve}: meeting menisci on more than {100 * overlap_share_limit:g} % of the "
                         f"particles up to {row['funicular_below_kpa']:g} kPa{tail}.")
    at_paper = table[table["suction_kpa"] == paper_suction_kpa]
    if not at_paper.empty:
        shares = ", ".join(f"{r['density']} {r['bridge_law']} {_percent(r['overlap_share'], 1)}"
                           for r in at_paper.to_dict("records"))
        lines.append(f"- At the paper's s = {paper_suction_kpa:g} kPa: {shares} of the particles.")
    readings = paper_readings(table, paper_suction_kpa)
    lines += ["", "## The paper's degree of saturation", "",
              f"The paper states two values of S_r, both of its one suction ({paper_suction_kpa:g} kPa). The suction "
              "at which each curve has each value (log-log between the points around it); the value nearest "
              f"{paper_suction_kpa:g} kPa is the reading of the paper the curve supports.", "",
              "| curve | " + " | ".join(f"{name} (S_r {100 * v:g} %)" for name, v in PAPER_SATURATIONS.items())
              + f" | S_r at {paper_suction_kpa:g} kPa |",
              "|---|" + "---|" * (len(PAPER_SATURATIONS) + 1)]
    at_paper = table[table["suction_kpa"] == paper_suction_kpa].set_index(CURVE_KEYS)["degree_of_saturation"]
    for key, sub in readings.groupby(CURVE_KEYS):
        psd, density, law, _seed = key
        cells = []
        for name in PAPER_SATURATIONS:
            row = sub[sub["statement"] == name].iloc[0]
            cells.append("not reached" if not math.isfinite(row["suction_kpa"]) else
                         f"{row['suction_kpa']:.3g} kPa (×{row['suction_kpa'] / paper_suction_kpa:.2f})"
                         + (" **nearest**" if row["nearest"] else ""))
        cells.append(_percent(at_paper[key]) if key in at_paper.index else "–")
        lines.append(f"| {psd} {density}, {law} | " + " | ".join(cells) + " |")
    supported = readings[readings["nearest"]].groupby("statement").size()
    curves = readings.groupby(CURVE_KEYS).ngroups
    lines.append("")
    for name in PAPER_SATURATIONS:
        lines.append(f"- *{name}*: nearest the paper's suction on {int(supported.get(name, 0))} of {curves} curves.")
    return "\n".join(lines) + "\n"


def plot_retention(table: pd.DataFrame, out_figure: str | Path, overlap_share_limit: float,
                   paper_suction_kpa: float) -> list[Path]:
    """(a) S_r(s), (b) bridges per particle, (c) mean bridge volume, (d) meniscus-overlap share; colour =
    law, line = density; open markers: beyond the pendular limit."""
    out_figure = Path(out_figure)
    with report_style():
        fig, axes = plt.subplots(2, 2, figsize=(7.6, 6.2))
        suctions = table["suction_kpa"].to_numpy(float)
        xlim = (suctions.min() / 1.5, suctions.max() * 1.5)
        panels = [("degree_of_saturation", 100.0, "degree of saturation $S_r$ (%)"),
                  ("bridges_per_particle", 1.0, "bridges per particle (–)"),
                  ("mean_bridge_volume_m3", 1e18, r"mean bridge volume (µm$^3$)"),
                  ("overlap_share", 100.0, "particles with meeting menisci (%)")]
        for (column, scale, label), ax, title in zip(panels, axes.ravel(), "abcd"):
            for (density, law, seed), sub in table.groupby(["density", "bridge_law", "seed"]):
                x, y = sub["suction_kpa"].to_numpy(float), scale * sub[column].to_numpy(float)
                colour = LAW_COLOURS.get(law, "0.4")
                ax.plot(x, y, color=colour, ls=DENSITY_LINESTYLES.get(density, "-"), lw=1.2)
                pendular = sub["pendular"].to_numpy(bool)
                ax.plot(x[pendular], y[pendular], "o", color=colour, ms=4)
                ax.plot(x[~pendular], y[~pendular], "o", mfc="white", mec=colour, ms=4)
            ax.axvline(paper_suction_kpa, color="0.5", lw=0.8, ls=":")
            ax.set_xscale("log")
            ax.set_xlim(*xlim)
            ax.set_ylabel(label)
            ax.set_title(f"({title})")
        for name, value in PAPER_SATURATIONS.items():
            axes[0, 0].axhline(100 * value, color="0.35", lw=0.7, ls="-.")
            # at the right, where the curves have fallen below both statements
            axes[0, 0].annotate(f"paper, {name}: {100 * value:g} %", (xlim[1], 100 * value), xytext=(-3, 2),
                                textcoords="offset points", ha="right", fontsize=6.5, color="0.3")
        axes[0, 0].set_yscale("log")
        axes[1, 0].set_yscale("log")  # the water per bridge spans three decades
        axes[1, 1].axhline(100 * overlap_share_limit, color="0.35", lw=0.7, ls="-.")
        axes[1, 1].set_ylim(0, 102)
        for ax in axes[1]:
            ax.set_xlabel("suction s (kPa)")
        handles = ([Line2D([], [], color=c, lw=1.2, label=LAW_NAMES.get(law, law)) for law, c in LAW_COLOURS.items()
                    if law in set(table["bridge_law"])]
                   + [Line2D([], [], color="k", ls=ls, lw=1.2, label=density)
                      for density, ls in DENSITY_LINESTYLES.items() if density in set(table["density"])]
                   + [Line2D([], [], marker="o", ls="", color="k", label="pendular"),
                      Line2D([], [], marker="o", ls="", mfc="white", mec="k",
                             label=f"> {100 * overlap_share_limit:g} % of particles with meeting menisci"),
                      Line2D([], [], color="0.5", ls=":", label=f"the paper's s = {paper_suction_kpa:g} kPa")])
        fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3, frameon=False)
        fig.tight_layout()
        return save_figure(fig, out_figure.parent, out_figure.stem)


def retention_curve(state_summaries: Iterable[str | Path], states: Mapping[str, Mapping[str, Any]],
                    overlap_share_limit: float, paper_suction_kpa: float, out_table: str | Path,
                    out_figure: str | Path, out_markdown: str | Path) -> pd.DataFrame:
    """The retention table (CSV), its Markdown summary (:func:`to_markdown`) and its figure."""
    table = retention_table(state_summaries, states, overlap_share_limit)
    with atomic_output(out_table) as temporary:
        table.to_csv(temporary, index=False)
    write_text_atomic(out_markdown, to_markdown(table, overlap_share_limit, paper_suction_kpa))
    plot_retention(table, out_figure, overlap_share_limit, paper_suction_kpa)
    return table
