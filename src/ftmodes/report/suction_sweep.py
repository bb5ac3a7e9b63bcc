"""The suction sweep: what the suction does to the wet study's critical state, beside the paper's 20 kPa.

Per wet run (either bridge law) the metrics of the bridge-law comparison (``bridge_law.run_metrics``, with
each run's sampling σ, ``bridge_law.run_sigmas``: S_r, Δ(q/p)_cs against the dry run of the same seed, e_cs,
bridges per particle, the weak-force and tensile shares, the tensile particles' principal directions) and
the capillary stress decomposition (``ftmodes.analysis.micromechanics``) over the critical window's
snapshots: the capillary stress's mean p^cap, Bishop's χ = −p^cap/s and the q/p of the capillary and of the
contact stress; and the critical window's drift of q/p and e, flagged where it exceeds the stationarity
tolerance of ``ftmodes.analysis.critical`` (a wet sample may still dilate at 30 %). Where the
water-retention curve has looked at a run's wetted state (``results/retention/<state>.json``), its
pendular-validity share (particles on which two menisci meet) comes with it: beyond a few percent the
isolated-bridge law is an extrapolation there.

Per condition (PSD, density, law, suction): the seed mean and its σ, the larger of the runs' sampling σ
(``distributions.mean_sigma``) and, with two seeds or more, the seeds' standard error.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd

from ftmodes import layout
from ftmodes.analysis.critical import STATIONARITY_TOLERANCES

from . import bridge_law
from . import distributions as dist
from .data import ReportData, RunData
from .style import bridge_law_of, report_style, save_figure, suction_of, write_text_atomic

#: the capillary stress decomposition's per-snapshot variables (analysis.nc) -> (label, unit, scale, digits)
STRESS_METRICS: dict[str, tuple[str, str, float, int]] = {
    # p^cap itself beside χ: a pendular bridge pulls ≈ 2πRγ cos θ at contact whatever the suction, so the
    # capillary stress follows the bridges more than s (χ alone, divided by s, hides that)
    "stress_capillary_p": ("mean capillary stress p^cap, critical (negative: tension)", "kPa", 1e-3, 2),
    "chi_bishop": ("Bishop's χ = −p^cap/s, critical", "–", 1.0, 3),
    "stress_capillary_q_p": ("q/p of the capillary stress, critical", "–", 1.0, 3),
    "stress_contact_q_p": ("q/p of the contact stress σ − σ^cap, critical", "–", 1.0, 3),
}
#: the critical window's relative drift of q/p and e (analysis.nc, ftmodes.analysis.critical): beyond the
#: stationarity tolerance the run had not reached its critical state there (a wet sample still dilating)
DRIFT_METRICS: dict[str, tuple[str, str, float, int]] = {
    "q_p_relative_drift": ("drift of q/p over the critical window", "%", 100.0, 1),
    "e_relative_drift": ("drift of e over the critical window", "%", 100.0, 2),
}
DRIFT_TOLERANCES = {"q_p_relative_drift": STATIONARITY_TOLERANCES["stress_ratio"],
                    "e_relative_drift": STATIONARITY_TOLERANCES["void_ratio"]}
METRICS: dict[str, tuple[str, str, float, int]] = {**bridge_law.METRICS, **STRESS_METRICS, **DRIFT_METRICS}
CONDITION = ["psd", "density", "bridge_law", "suction_kpa"]
#: the figure's panels, in order
FIGURE_METRICS = ("delta_q_p_wet_dry", "e_critical", "degree_of_saturation", "bridges_per_particle",
                  "weak_normal_force_share", "tensile_direction_ratio", "stress_capillary_p", "chi_bishop",
                  "stress_contact_q_p")
#: panels whose axis includes zero: their size against nothing is the point (p^cap barely moves with s, where
#: an autoscaled axis would magnify a 0.4 % change to the panel's height)
ZERO_BASED_METRICS = ("degree_of_saturation", "stress_capillary_p", "chi_bishop")
#: the paper's suction, marked in the figure
PAPER_SUCTION_KPA = 20.0


def _snapshot_window(run: RunData, name: str, window: float) -> tuple[float, float]:
    """Mean of a per-snapshot variable over the snapshots of the critical window, and its standard error
    (NaN with fewer than two snapshots there: the full-size runs keep 0, 2, 5, 10, 20 and 30 %, so their
    critical value is the 30 % snapshot's, without a σ)."""
    ds = run.analysis
    if ds is None or name not in ds or "snapshot_axial_strain" not in ds:
        return math.nan, math.nan
    strain = np.asarray(ds["snapshot_axial_strain"].values, dtype=float)
    values = np.asarray(ds[name].values, dtype=float)
    inside = values[(strain >= np.nanmax(strain) - window) & np.isfinite(values)]
    if inside.size == 0:
        return math.nan, math.nan
    sigma = float(inside.std(ddof=1) / math.sqrt(inside.size)) if inside.size >= 2 else math.nan
    return float(inside.mean()), sigma


def overlap_share(data: ReportData, run: RunData) -> float:
    """The pendular-validity share of the run's wetted state, where the retention curve has looked at it."""
    path = Path(layout.retention_summary(data.results_dir, str(run.desc.get("state_id", ""))))
    try:
        return float(json.loads(path.read_text()).get("overlap_share", math.nan))
    except (FileNotFoundError, json.JSONDecodeError, OSError, TypeError, ValueError):
        return math.nan


def per_run_table(data: ReportData) -> pd.DataFrame:
    """One row per wet run of the wet study: its condition, seed, every metric and its sampling σ."""
    window = bridge_law.critical_window(data)
    dry = {(r.desc.get("psd"), r.desc.get("density"), r.desc.get("seed")): r
           for r in data.select(study="wet", moisture="dry")}
    rows = []
    for run in data.select(study="wet", moisture="wet", bridge_law=(None, *bridge_law.LAWS)):
        if run.analysis is None:
            continue
        desc = run.desc
        reference = dry.get((desc.get("psd"), desc.get("density"), desc.get("seed")))
        metrics = bridge_law.run_metrics(data, run, reference)
        row = {"psd": desc.get("psd"), "density": desc.get("density"), "bridge_law": bridge_law_of(desc),
               "suction_kpa": suction_of(desc), "seed": int(desc.get("seed")), "run_id": run.run_id,
               **metrics, **bridge_law.run_sigmas(data, run, reference, metrics),
               "overlap_share": overlap_share(data, run)}
        for name in STRESS_METRICS:
            row[name], row[f"{name}_sigma"] = _snapshot_window(run, name, window)
        for name in DRIFT_METRICS:
            row[name] = bridge_law._scalar(run, name)  # the run's analysis.nc scalar, NaN where it has none
            row[f"{name}_sigma"] = math.nan
        rows.append(row)
    columns = [*CONDITION, "seed", "run_id", *METRICS, *(f"{m}_sigma" for m in METRICS), "overlap_share"]
    return pd.DataFrame(rows, columns=columns).sort_values([*CONDITION, "seed"], ignore_index=True)


def sweep_table(per_run: pd.DataFrame) -> pd.DataFrame:
    """Per condition and metric: the seed mean, its σ (the larger of the runs' sampling σ and, with two
    seeds or more, the seeds' standard error), the seed count and the pendular-validity share."""
    rows = []
    for condition, group in per_run.groupby(CONDITION, sort=True):
        share = group["overlap_share"].to_numpy(dtype=float)
        for metric in METRICS:
            values = group[metric].to_numpy(dtype=float)
            finite = values[np.isfinite(values)]
            sampling = dist.mean_sigma(group[f"{metric}_sigma"].to_numpy(dtype=float)) if finite.size else math.nan
            spread = float(finite.std(ddof=1) / math.sqrt(finite.size)) if finite.size >= 2 else math.nan
            sigma = np.nanmax([sampling, spread]) if np.isfinite([sampling, spread]).any() else math.nan
            rows.append({**dict(zip(CONDITION, condition)), "metric": metric,
                         "mean": float(finite.mean()) if finite.size else math.nan, "sigma": float(sigma),
                         "n_seeds": int(finite.size),
                         "overlap_share": float(np.nanmean(share)) if np.isfinite(share).any() else math.nan})
    return pd.DataFrame(rows, columns=[*CONDITION, "metric", "mean", "sigma", "n_seeds", "overlap_share"])


def _value_text(metric: str, row: Mapping[str, Any]) -> str:
    _, unit, scale, digits = METRICS[metric]
    if not math.isfinite(row["mean"]):
        return "–"
    if metric in DRIFT_TOLERANCES:
        tolerance = DRIFT_TOLERANCES[metric]
        text = f"{scale * row['mean']:+.{digits}f} {unit}"
        return text + (f" (beyond ±{scale * tolerance:g} {unit}: not stationary)" if abs(row["mean"]) > tolerance
                       else "")
    text = f"{scale * row['mean']:.{digits}f}"
    if math.isfinite(row["sigma"]):
        text += f" ± {scale * row['sigma']:.{digits + 1}f}"
    return f"{text} {unit}" if unit != "–" else text


def to_markdown(table: pd.DataFrame, overlap_limit: float) -> str:
    """One table per (PSD, density, law): the metrics in rows, the suctions in columns."""
    lines = ["# The suction sweep: the wet critical state against the suction", "",
             "Seed means ± σ (the runs' sampling σ: critical-window AR(1) standard errors, binomial for "
             "shares, snapshot standard errors for the capillary stress; the seeds' standard error where "
             f"larger). The paper's suction is {PAPER_SUCTION_KPA:g} kPa. *Pendular share*: particles on which "
             f"two menisci meet (retention curve); above {100 * overlap_limit:g} % the isolated-bridge law is "
             "an extrapolation. Definitions: `ftmodes.report.suction_sweep`.", ""]
    for (psd, density, law), group in table.groupby(["psd", "density", "bridge_law"], sort=True):
        suctions = sorted(group["suction_kpa"].unique())
        head = [f"s = {s:g} kPa" + (" (paper)" if s == PAPER_SUCTION_KPA else "") for s in suctions]
        lines += [f"## {psd}, {density}, {law} meniscus", "", "| quantity | " + " | ".join(head) + " |",
                  "|---|" + "---|" * len(suctions)]
        by_suction = {s: group[group["suction_kpa"] == s].set_index("metric") for s in suctions}
        shares = [by_suction[s]["overlap_share"].iloc[0] for s in suctions]
        lines.append("| pendular share | " + " | ".join(
            f"{100 * v:.1f} %" + (" (beyond)" if v > overlap_limit else "") if math.isfinite(v) else "–"
            for v in shares) + " |")
        seeds = [int(by_suction[s].loc["q_p_critical", "n_seeds"]) for s in suctions]
        lines.append("| seeds | " + " | ".join(str(n) for n in seeds) + " |")
        for metric in METRICS:
            lines.append(f"| {METRICS[metric][0]} | "
                         + " | ".join(_value_text(metric, by_suction[s].loc[metric]) for s in suctions) + " |")
        lines.append("")
    return "\n".join(lines)


def sweep_figure(table: pd.DataFrame, path: str | Path, overlap_limit: float) -> list[Path]:
    """Each of FIGURE_METRICS against the suction (log axis): a line per density and PSD of the toroidal
    law, open markers for the exact law, ±σ bars; the paper's suction dotted, and where the pendular share
    exceeds ``overlap_limit`` the points are grey-ringed."""
    import matplotlib.pyplot as plt

    path = Path(path)
    with report_style():
        columns = 3
        fig, axes = plt.subplots(math.ceil(len(FIGURE_METRICS) / columns), columns, figsize=(10.5, 9.0),
                                 squeeze=False)
        colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        groups = list(table.groupby(["psd", "density"], sort=True))
        for ax, metric in zip(axes.flat, FIGURE_METRICS):
            label, unit, scale, _ = METRICS[metric]
            for k, ((psd, density), group) in enumerate(groups):
                colour = colours[k % len(colours)]
                for law, marker, line in ((bridge_law.LAWS[0], "o", "-"), (bridge_law.LAWS[1], "s", "none")):
                    rows = group[(group["metric"] == metric) & (group["bridge_law"] == law)].sort_values("suction_kpa")
                    if rows.empty:
                        continue
                    x, y = rows["suction_kpa"].to_numpy(float), scale * rows["mean"].to_numpy(float)
                    err = scale * rows["sigma"].to_numpy(float)
                    ax.errorbar(x, y, yerr=np.where(np.isfinite(err), err, 0.0), marker=marker, ls=line,
                                color=colour, ms=4, capsize=2, lw=1.0,
                                mfc=colour if law == bridge_law.LAWS[0] else "white",
                                label=f"{psd}, {density}, {law}" if metric == FIGURE_METRICS[0] else None)
                    beyond = rows["overlap_share"].to_numpy(float) > overlap_limit
                    if beyond.any():
                        ax.plot(x[beyond], y[beyond], "o", ms=9, mfc="none", mec="0.6", mew=0.8)
            ax.axvline(PAPER_SUCTION_KPA, color="0.6", lw=0.8, ls=":")
            ax.set_xscale("log")
            suctions = sorted(table["suction_kpa"].unique())
            ax.set_xticks(suctions, [f"{s:g}" for s in suctions])  # the suctions run, not powers of ten
            ax.minorticks_off()
            ax.set_xlabel("suction s (kPa)")
            ax.set_title(label, fontsize=8)
            ax.set_ylabel(unit if unit != "–" else "")
            if metric in ZERO_BASED_METRICS:
                low, high = ax.get_ylim()
                low, high = min(low, 0.0), max(high, 0.0)
                pad = 0.06 * (high - low)  # off the data's side, flush on zero's
                ax.set_ylim(low - (pad if low < 0 else 0.0), high + (pad if high > 0 else 0.0))
            if metric == "delta_q_p_wet_dry":
                ax.axhline(0.5, color="0.6", lw=0.8, ls="--")  # the paper's +0.5 at 20 kPa
        axes.flat[0].legend(fontsize=6)
        fig.tight_layout()
        return save_figure(fig, path.parent, path.stem)


def build_sweep(data: ReportData, outputs: Mapping[str, Any], overlap_limit: float) -> pd.DataFrame:
    """Write ``outputs``: ``per_run`` and ``table`` (CSV), ``markdown`` and ``figure`` (PNG, a PDF beside it)."""
    per_run = per_run_table(data)
    if per_run["suction_kpa"].nunique() < 2:
        raise ValueError("the suction sweep needs wet runs at two suctions at least; the matrix has "
                         f"{sorted(per_run['suction_kpa'].unique())} (config key 'suctions_kpa')")
    table = sweep_table(per_run)
    for key, frame in (("per_run", per_run), ("table", table)):
        write_text_atomic(outputs[key], frame.to_csv(index=False))
    write_text_atomic(outputs["markdown"], to_markdown(table, overlap_limit))
    sweep_figure(table, outputs["figure"], overlap_limit)
    return table
