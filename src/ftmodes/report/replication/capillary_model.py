"""Information rows, not claims: the paper's toroidal bridge against the exact meniscus (pair law and, where
the matrix runs both laws, the samples)."""

from __future__ import annotations

import math

import numpy as np

from .. import bridge_law
from .. import distributions as dist
from ..data import ReportData
from .verdicts import Row, fmt_percent


def capillary_rows(data: ReportData) -> list[Row]:
    """Not a paper claim: how far the paper's toroidal bridge is from the exact meniscus (information)."""
    rows = []
    table = data.capillary
    if table is None or "force_rel_diff" not in table:
        return rows
    for suction in [float(s) for s in data.config.get("suctions_kpa", [])]:
        sub = table[np.isclose(table["suction_pa"], suction * 1e3)]
        if sub.empty:
            continue
        force = np.nanmax(np.abs(sub["force_rel_diff"].to_numpy(dtype=float)))
        volume = np.nanmax(np.abs(sub["volume_rel_diff"].to_numpy(dtype=float))) \
            if "volume_rel_diff" in sub else math.nan
        rows.append(Row("2.4 capillary model", f"toroidal vs exact meniscus, s = {suction:g} kPa",
                        "toroidal (paper's model)", f"max |ΔF/F| = {fmt_percent(force)}, max |ΔV/V| = {fmt_percent(volume)}",
                        "–", "info", "report/capillary_toroidal_vs_exact.csv, gaps up to rupture"))
    return rows


#: the bridge-law quantities the replication table shows side by side (all of them: report/bridge_law/)
BRIDGE_LAW_ROWS = ("degree_of_saturation_wetted", "delta_q_p_wet_dry", "weak_normal_force_share",
                   "tensile_particle_share")


#: the tolerance column: what judged the paired difference (bridge_law._resolved)
RESOLVED_BY = {"t interval": "95 % t interval of the paired difference",
               f"{dist.NOISE_SIGMAS:g} σ": f"{dist.NOISE_SIGMAS:g} σ of the two runs' sampling noise (one seed pair)"}


def bridge_law_rows(data: ReportData) -> list[Row]:
    """Not a paper claim: the paper's toroidal bridge against the exact meniscus on the same states, where
    the matrix runs both laws (information; ``ftmodes.report.bridge_law``)."""
    per_seed = bridge_law.per_seed_table(data)
    if set(per_seed["bridge_law"]) != set(bridge_law.LAWS):
        return []
    rows = []
    for _, r in bridge_law.comparison_table(per_seed).iterrows():
        if r["metric"] not in BRIDGE_LAW_ROWS:
            continue
        label = bridge_law.METRICS[r["metric"]][0]
        rows.append(Row("beyond the paper: bridge law", f"{label}, exact vs toroidal meniscus "
                        f"({r['psd']}, {r['density']}, s = {r['suction_kpa']:g} kPa)", "toroidal (paper's model)",
                        f"toroidal {bridge_law.cell(r, 'toroidal')}; exact {bridge_law.cell(r, 'exact')}; "
                        f"exact − toroidal {bridge_law.cell(r, 'difference')} ({int(r['n_pairs'])} seed pairs)",
                        RESOLVED_BY.get(r["resolved_by"], "–"),
                        f"info: difference {'resolved' if r['resolved'] == 'yes' else 'not resolved'}"
                        if r["resolved"] != "n/a" else "info: fewer than 2 seed pairs and no sampling σ",
                        "report/bridge_law/comparison.csv"))
    return rows
