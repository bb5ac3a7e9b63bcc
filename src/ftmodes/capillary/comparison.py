"""Toroidal approximation vs exact Young-Laplace bridges (for the report).

Run ``python -m ftmodes.capillary.comparison [out.csv]`` for the paper's parameters
(R = 1e-5 m, T = 0.073 N/m, theta = 0; suctions 5, 20, 50, 200 kPa; gaps 0 .. near rupture).
"""

from __future__ import annotations

import sys

import numpy as np
import pandas as pd

from ftmodes import paper

from . import toroidal, young_laplace

__all__ = ["toroidal_vs_exact", "PAPER_RADIUS_M", "PAPER_SURFACE_TENSION", "PAPER_SUCTIONS_PA"]

PAPER_RADIUS_M = paper.PARTICLE_RADIUS_M
PAPER_SURFACE_TENSION = paper.SURFACE_TENSION_N_PER_M
PAPER_SUCTIONS_PA = paper.SUCTIONS_PA


def _rel(a, b):
    return (a - b) / b


def toroidal_vs_exact(r1, r2, suctions_pa, gaps_over_r, surface_tension=PAPER_SURFACE_TENSION,
                      contact_angle_rad=0.0) -> pd.DataFrame:
    """One row per (suction, gap). ``gap_over_r`` is gap / r1. Quantities of a model beyond its own
    rupture distance are NaN. ``*_rel_diff`` = (toroidal - exact) / exact."""
    rows = []
    for suction in suctions_pa:
        rupture_t = toroidal.rupture_distance(r1, r2, suction, surface_tension, contact_angle_rad)
        rupture_e = young_laplace.exact_rupture_distance(r1, r2, suction, surface_tension, contact_angle_rad)
        for gap_over_r in gaps_over_r:
            gap = float(gap_over_r) * r1
            tor = toroidal.solve_bridge(r1, r2, gap, suction, surface_tension, contact_angle_rad)
            exa = young_laplace.solve_exact_bridge(r1, r2, gap, suction, surface_tension, contact_angle_rad)
            row = dict(suction_pa=float(suction), gap_m=gap, gap_over_r=float(gap_over_r),
                       rupture_toroidal_m=rupture_t, rupture_exact_m=rupture_e)
            for name, attr in (("force", "force"), ("volume", "volume"), ("r_int", "r_int"), ("phi1", "phi1"),
                               ("phi2", "phi2")):
                unit = {"force": "_n", "volume": "_m3", "r_int": "_m", "phi1": "_rad", "phi2": "_rad"}[name]
                value_t = getattr(tor, attr) if tor is not None else np.nan
                value_e = getattr(exa, attr) if exa is not None else np.nan
                row[f"{name}_toroidal{unit}"] = value_t
                row[f"{name}_exact{unit}"] = value_e
                row[f"{name}_rel_diff"] = _rel(value_t, value_e)
            row["r_ext_toroidal_m"] = tor.r_ext if tor is not None else np.nan
            rows.append(row)
    frame = pd.DataFrame(rows)
    frame["rupture_rel_diff"] = _rel(frame["rupture_toroidal_m"], frame["rupture_exact_m"])
    return frame


def paper_table(n_gaps: int = 6) -> pd.DataFrame:
    """Paper parameters; gaps from contact to 95 % of the (smaller) toroidal rupture distance at 200 kPa
    and, separately per suction, fractions of that suction's toroidal rupture distance."""
    frames = []
    for suction in PAPER_SUCTIONS_PA:
        rupture = toroidal.rupture_distance(PAPER_RADIUS_M, PAPER_RADIUS_M, suction, PAPER_SURFACE_TENSION)
        fractions = np.linspace(0.0, 0.95, n_gaps)
        frame = toroidal_vs_exact(PAPER_RADIUS_M, PAPER_RADIUS_M, [suction], fractions * rupture / PAPER_RADIUS_M)
        frame.insert(3, "gap_over_rupture_toroidal", fractions)
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    table = paper_table()
    columns = ["suction_pa", "gap_over_r", "gap_over_rupture_toroidal", "force_toroidal_n", "force_exact_n",
               "force_rel_diff", "volume_rel_diff", "r_int_rel_diff", "rupture_rel_diff"]
    with pd.option_context("display.width", 200, "display.max_columns", 20, "display.float_format", "{:.4g}".format):
        print(table[columns].to_string(index=False))
    if argv:
        table.to_csv(argv[0], index=False)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
