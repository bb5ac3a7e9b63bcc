"""The bridge-law comparison: what the meniscus law (``capillary.model`` toroidal or exact) does to the material.

A matrix entry that lists both laws wets each compressed state twice, once per law, and shears both from it,
beside the dry run sheared from the same state. Per run this module takes:

- ``degree_of_saturation_wetted``: S_r after wetting (``wetted.json``), ``degree_of_saturation``: over the
  critical window (analysis.nc);
- ``q_p_critical``, ``e_critical`` and ``delta_q_p_wet_dry``: the critical q/p less that of the dry run of
  the same seed (the paper's +0.5 at 20 kPa);
- ``weak_normal_force_share``, ``weak_tangential_force_share``: the share of interior contact forces below
  half their mean at the critical state (tensile normal forces included, paper 4.2);
- ``tensile_contact_share``: the share of negative normal forces at the critical state;
- ``tensile_particle_share``: interior particles whose mean stress (eq 19) is tensile, at the last direction
  snapshot.
- ``bridges_per_particle``: liquid bridges over the critical window (macro ``n_bridges``) per particle;
- ``tensile_direction_ratio``: the axial-to-horizontal ratio of the tensile particles' major principal
  directions (eq 20; below 1 mainly horizontal, paper 4.3) at the last direction snapshot.

Per condition (PSD, density, suction) it gives each law's seed mean with its t interval, and the paired
difference exact − toroidal with its t interval: the two runs of a seed start from the same compressed
state, so the pairing removes the sample-to-sample spread. With two seed pairs or more a difference is
*resolved* when that interval excludes zero. With one pair (a full-size study) the seed-to-seed spread is
unknown and the difference is judged against the sampling noise of the two runs instead (``*_sigma``): the
AR(1) standard error of each critical-window mean (q/p, e, S_r; ``distributions.window_mean_sigma``) and
the binomial error of each share from its sample size; resolved beyond ``distributions.NOISE_SIGMAS`` σ,
as the replication table's verdicts. That σ is the run's own noise about its stationary mean, not the spread
between samples.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from ftmodes import layout
from ftmodes.analysis.aggregate import t_interval
from ftmodes.config import schema_default

from . import distributions as dist
from .data import Condition, ReportData, RunData, condition_key
from .style import atomic_output, bridge_law_of, report_style, save_figure, suction_of, write_text_atomic

LAWS = (layout.DEFAULT_BRIDGE_LAW, "exact")
#: metric -> (label, unit, scale for the Markdown table, digits)
METRICS: dict[str, tuple[str, str, float, int]] = {
    "degree_of_saturation_wetted": ("S_r after wetting", "%", 100.0, 2),
    "degree_of_saturation": ("S_r at the critical state", "%", 100.0, 2),
    "q_p_critical": ("critical q/p", "–", 1.0, 3),
    "delta_q_p_wet_dry": ("Δ(q/p)_cs wet − dry (same seed)", "–", 1.0, 3),
    "e_critical": ("critical e", "–", 1.0, 4),
    "weak_normal_force_share": ("weak normal forces (F/F̄ < 0.5), critical", "%", 100.0, 1),
    "weak_tangential_force_share": ("weak tangential forces (F/F̄ < 0.5), critical", "%", 100.0, 1),
    "tensile_contact_share": ("tensile normal forces, critical", "%", 100.0, 1),
    "tensile_particle_share": ("tensile particles (eq 19), last snapshot", "%", 100.0, 1),
    "bridges_per_particle": ("bridges per particle, critical", "–", 1.0, 3),
    "tensile_direction_ratio": ("tensile directions (eq 20), axial/horizontal P(θ), last snapshot", "–", 1.0, 2),
}
CONDITION = ["psd", "density", "suction_kpa"]
#: the macro series whose critical-window mean a metric is (its σ: that mean's AR(1) standard error)
WINDOW_SERIES = {"degree_of_saturation": "degree_of_saturation", "q_p_critical": "stress_ratio",
                 "e_critical": "void_ratio"}
#: the shares of the critical state and the sample each is a fraction of (``Condition.n_samples``)
SHARE_SAMPLES = {"weak_normal_force_share": "normal_force", "weak_tangential_force_share": "tangential_force",
                 "tensile_contact_share": "normal_force"}


def _scalar(run: RunData, name: str) -> float:
    ds = run.analysis
    if ds is None or name not in ds or ds[name].ndim != 0:
        return math.nan
    return float(ds[name].values)


def _state_scalar(run: RunData, name: str, state: str) -> float:
    ds = run.analysis
    if ds is None or name not in ds:
        return math.nan
    return float(ds[name].sel(state=state).values)


def _interior_particles_last(run: RunData) -> float:
    """Interior particles at the last direction snapshot (signed and unloaded ones)."""
    ds = run.analysis
    if ds is None or "n_particles_sign" not in ds:
        return math.nan
    total = float(ds["n_particles_sign"].isel(direction_strain=-1).sum().values)
    if "n_particles_unloaded" in ds:
        total += float(ds["n_particles_unloaded"].isel(direction_strain=-1).values)
    return total


def tensile_particle_share(run: RunData) -> float:
    """Interior particles with a tensile mean stress over all interior particles, at the last snapshot."""
    total = _interior_particles_last(run)
    if not total > 0:
        return math.nan
    tensile = run.analysis["n_particles_sign"].isel(direction_strain=-1).sel(sign="tensile")
    return float(tensile.values) / total


def _critical_values(run: RunData | None, series: str, window: float) -> np.ndarray | None:
    """The macro ``series`` of ``run`` over the last ``window`` of axial strain (None where it has none)."""
    macro = None if run is None else run.macro
    if macro is None or series not in macro or "axial_strain" not in macro:
        return None
    strain = np.asarray(macro["axial_strain"].values, dtype=float)
    return np.asarray(macro[series].values, dtype=float)[strain >= np.nanmax(strain) - window]


def _window_sigma(run: RunData | None, series: str, window: float) -> float:
    values = _critical_values(run, series, window)
    return math.nan if values is None else dist.window_mean_sigma(values)


def run_sigmas(data: ReportData, run: RunData, dry: RunData | None, metrics: Mapping[str, float]) -> dict[str, float]:
    """Each metric's sampling σ within ``run`` (``metrics``: its run_metrics): the critical-window means'
    AR(1) standard errors, combined with the dry run's for Δ(q/p); the shares' binomial errors. S_r after
    wetting is a state's value, not an estimate: NaN."""
    window = critical_window(data)
    one = Condition(condition_key(run.desc), [run])
    sigmas = {name: _window_sigma(run, series, window) for name, series in WINDOW_SERIES.items()}
    sigmas["degree_of_saturation_wetted"] = math.nan
    dry_q_p = _window_sigma(dry, "stress_ratio", window) if dry is not None else math.nan
    sigmas["delta_q_p_wet_dry"] = dist.combine_sigmas(sigmas["q_p_critical"], dry_q_p)
    for name, quantity in SHARE_SAMPLES.items():
        sigmas[name] = dist.fraction_sigma(metrics[name], one.n_samples("critical", quantity))
    sigmas["tensile_particle_share"] = dist.fraction_sigma(metrics["tensile_particle_share"],
                                                           _interior_particles_last(run))
    wetted = data.stage_json("wetted", run.desc.get("state_id", "")) or {}
    sigmas["bridges_per_particle"] = (_window_sigma(run, "n_bridges", window)
                                      / float(wetted.get("n_particles", math.nan)))
    sigmas["tensile_direction_ratio"] = _tensile_directions(run)[1]
    return {f"{name}_sigma": sigmas[name] for name in METRICS}


def critical_window(data: ReportData) -> float:
    """The critical window's width in axial strain (config ``analysis.critical_window_strain``)."""
    return float(data.config.get("analysis", {}).get("critical_window_strain",
                                                     schema_default("analysis.critical_window_strain")))


def _window_mean(run: RunData, series: str, window: float) -> float:
    values = _critical_values(run, series, window)
    return math.nan if values is None else float(np.nanmean(values))


def _tensile_directions(run: RunData) -> tuple[float, float]:
    """The axial-to-horizontal ratio of the tensile particles' major principal directions (eq 20; < 1:
    mainly horizontal, as the paper finds) at the last direction snapshot, and its Poisson σ."""
    directions = Condition(condition_key(run.desc), [run]).directions()
    if directions is None or "tensile" not in directions[4]:
        return math.nan, math.nan
    _, theta, p_theta, counts, signs = directions
    j = signs.index("tensile")
    count = float(counts[-1, j])
    if not count > 0:
        return math.nan, math.nan
    return (dist.axial_to_horizontal_ratio(p_theta[-1, j], theta),
            dist.axial_to_horizontal_ratio_sigma(p_theta[-1, j], theta, count))


def run_metrics(data: ReportData, run: RunData, dry: RunData | None) -> dict[str, float]:
    one = Condition(condition_key(run.desc), [run])
    wetted = data.stage_json("wetted", run.desc.get("state_id", "")) or {}
    q_p = _scalar(run, "q_p_critical")
    particles = float(wetted.get("n_particles", math.nan))
    return {
        "degree_of_saturation_wetted": float(wetted.get("degree_of_saturation", math.nan)),
        "degree_of_saturation": _scalar(run, "degree_of_saturation"),
        "q_p_critical": q_p,
        "delta_q_p_wet_dry": q_p - _scalar(dry, "q_p_critical") if dry is not None else math.nan,
        "e_critical": _scalar(run, "e_critical"),
        "weak_normal_force_share": dist.weak_fraction(one, "critical", "normal_force"),
        "weak_tangential_force_share": dist.weak_fraction(one, "critical", "tangential_force"),
        "tensile_contact_share": _state_scalar(run, "tensile_fraction", "critical"),
        "tensile_particle_share": tensile_particle_share(run),
        "bridges_per_particle": _window_mean(run, "n_bridges", critical_window(data)) / particles,
        "tensile_direction_ratio": _tensile_directions(run)[0],
    }


def per_seed_table(data: ReportData) -> pd.DataFrame:
    """One row per wet run of the wet study (either law): its condition, seed, law and every metric."""
    every_law = (None, *LAWS)
    dry = {(r.desc.get("psd"), r.desc.get("density"), r.desc.get("seed")): r
           for r in data.select(study="wet", moisture="dry")}
    rows = []
    for run in data.select(study="wet", moisture="wet", bridge_law=every_law):
        if run.analysis is None:
            continue
        desc = run.desc
        reference = dry.get((desc.get("psd"), desc.get("density"), desc.get("seed")))
        metrics = run_metrics(data, run, reference)
        rows.append({"psd": desc.get("psd"), "density": desc.get("density"), "suction_kpa": suction_of(desc),
                     "seed": int(desc.get("seed")), "bridge_law": bridge_law_of(desc), "run_id": run.run_id,
                     "dry_run_id": reference.run_id if reference is not None else "",
                     **metrics, **run_sigmas(data, run, reference, metrics)})
    columns = [*CONDITION, "seed", "bridge_law", "run_id", "dry_run_id", *METRICS, *(f"{m}_sigma" for m in METRICS)]
    return pd.DataFrame(rows, columns=columns).sort_values([*CONDITION, "bridge_law", "seed"], ignore_index=True)


def _resolved(mean: float, low: float, high: float, n: int, sigma: float) -> tuple[str, str]:
    """Whether a paired difference is resolved, and by what: its t interval (two pairs or more), else the
    runs' sampling σ (one pair), else not at all ("n/a")."""
    if n >= 2 and math.isfinite(low):
        return ("yes" if low > 0 or high < 0 else "no"), "t interval"
    if n == 1 and math.isfinite(mean) and math.isfinite(sigma) and sigma > 0:
        return ("yes" if abs(mean) > dist.NOISE_SIGMAS * sigma else "no"), f"{dist.NOISE_SIGMAS:g} σ"
    return "n/a", ""


def comparison_table(per_seed: pd.DataFrame, confidence: float = 0.95) -> pd.DataFrame:
    """Per condition and metric: each law's seed mean, t interval and sampling σ, the paired difference
    exact − toroidal (seeds run with both laws) with its t interval and σ, and whether it is resolved
    (``_resolved``: the interval excludes zero, or with one pair |difference| > NOISE_SIGMAS σ)."""
    rows = []
    for condition, group in per_seed.groupby(CONDITION, sort=True):
        by_law = {law: group[group["bridge_law"] == law].set_index("seed") for law in LAWS}
        if any(frame.empty for frame in by_law.values()):
            continue  # a condition with one law only has nothing to compare
        paired = sorted(set(by_law[LAWS[0]].index) & set(by_law[LAWS[1]].index))
        for metric in METRICS:
            row: dict[str, Any] = dict(zip(CONDITION, condition), metric=metric)
            sigma = f"{metric}_sigma"
            for law, frame in by_law.items():
                mean, low, high, n = t_interval(frame[metric].to_numpy(dtype=float), confidence)
                row.update({f"{law}_mean": mean, f"{law}_ci_low": low, f"{law}_ci_high": high, f"{law}_n": n,
                            f"{law}_sigma": dist.mean_sigma(frame[sigma]) if sigma in frame else math.nan})
            diff = (by_law[LAWS[1]].loc[paired, metric] - by_law[LAWS[0]].loc[paired, metric]).to_numpy(float)
            mean, low, high, n = t_interval(diff, confidence)
            diff_sigma = (dist.mean_sigma([dist.combine_sigmas(by_law[LAWS[0]].loc[seed, sigma],
                                                               by_law[LAWS[1]].loc[seed, sigma]) for seed in paired])
                          if sigma in group and paired else math.nan)
            resolved, basis = _resolved(mean, low, high, n, diff_sigma)
            row.update(difference_mean=mean, difference_ci_low=low, difference_ci_high=high,
                       difference_sigma=diff_sigma, n_pairs=n, resolved=resolved, resolved_by=basis)
            rows.append(row)
    return pd.DataFrame(rows)


def _interval_text(mean: float, low: float, high: float, scale: float, digits: int, sigma: float = math.nan) -> str:
    if not math.isfinite(mean):
        return "–"
    text = f"{scale * mean:.{digits}f}"
    if math.isfinite(low) and math.isfinite(high):
        text += f" [{scale * low:.{digits}f}, {scale * high:.{digits}f}]"
    elif math.isfinite(sigma):  # one seed: its sampling σ (one more digit: it is often below the last one)
        text += f" ± {scale * sigma:.{digits + 1}f}"
    return text


def cell(row: Mapping[str, Any], prefix: str) -> str:
    """``mean [low, high]`` (the t interval over seeds) of one law (``prefix`` toroidal/exact) or of the
    difference, in the metric's unit; ``mean ± σ`` (sampling σ) where one seed leaves no interval."""
    _, unit, scale, digits = METRICS[row["metric"]]
    text = _interval_text(row[f"{prefix}_mean"], row[f"{prefix}_ci_low"], row[f"{prefix}_ci_high"], scale, digits,
                          row.get(f"{prefix}_sigma", math.nan))
    return f"{text} {unit}" if unit != "–" and text != "–" else text


def to_markdown(table: pd.DataFrame, per_seed: pd.DataFrame, confidence: float = 0.95) -> str:
    lines = ["# Bridge law: toroidal (the paper's) against the exact Young–Laplace meniscus", "",
             f"Seed means with {100 * confidence:g} % t intervals; the difference is exact − toroidal, paired "
             "by seed (both laws wet the same compressed state), with its t interval; *resolved* when that "
             "interval excludes zero. With one seed: value ± its sampling σ (critical-window AR(1) standard "
             f"error; binomial for shares), resolved beyond {dist.NOISE_SIGMAS:g} σ. Definitions: "
             "`ftmodes.report.bridge_law`.", ""]
    for condition, group in table.groupby(CONDITION, sort=True):
        psd, density, suction = condition
        seeds = per_seed[(per_seed["psd"] == psd) & (per_seed["density"] == density)
                         & (per_seed["suction_kpa"] == suction)]
        lines += [f"## {psd}, {density}, s = {suction:g} kPa "
                  f"(seeds: {' '.join(str(s) for s in sorted(seeds['seed'].unique()))})", "",
                  "| quantity | toroidal | exact | exact − toroidal | pairs | resolved |",
                  "|---|---|---|---|---|---|"]
        for _, row in group.iterrows():
            by = f" ({row['resolved_by']})" if row.get("resolved_by") else ""
            lines.append(f"| {METRICS[row['metric']][0]} | {cell(row, LAWS[0])} | {cell(row, LAWS[1])} | "
                         f"{cell(row, 'difference')} | {int(row['n_pairs'])} | {row['resolved']}{by} |")
        lines.append("")
    return "\n".join(lines)


def pair_classes(psd: Mapping[str, float], mean_diameter_m: float) -> list[tuple[str, float, float]]:
    """(label, r1, r2) of the smallest, mean and largest sphere pairs of a PSD (``min_ratio``/``max_ratio`` of d̄)."""
    r_min, r_max = psd["min_ratio"] * mean_diameter_m / 2, psd["max_ratio"] * mean_diameter_m / 2
    r_mean = mean_diameter_m / 2
    return [("smallest pair", r_min, r_min), ("smallest–largest", r_min, r_max), ("mean pair", r_mean, r_mean),
            ("largest pair", r_max, r_max)]


def force_curves(pairs: Sequence[tuple[str, float, float]], suction_kpa: float, surface_tension: float,
                 contact_angle_rad: float, n_gaps: int = 40) -> pd.DataFrame:
    """F(D) of both laws per pair class, from contact to the longer (exact) rupture distance."""
    from ftmodes.capillary import toroidal, young_laplace
    from ftmodes.capillary.comparison import toroidal_vs_exact

    frames = []
    for label, r1, r2 in pairs:
        rupture = max(toroidal.rupture_distance(r1, r2, suction_kpa * 1e3, surface_tension, contact_angle_rad),
                      young_laplace.exact_rupture_distance(r1, r2, suction_kpa * 1e3, surface_tension,
                                                           contact_angle_rad))
        gaps_over_r = np.linspace(0.0, 0.999 * rupture / r1, n_gaps)
        frame = toroidal_vs_exact(r1, r2, [suction_kpa * 1e3], gaps_over_r, surface_tension, contact_angle_rad)
        frames.append(frame.assign(pair=label, r1_m=r1, r2_m=r2))
    return pd.concat(frames, ignore_index=True)


FIGURE_METRICS = ("degree_of_saturation", "delta_q_p_wet_dry", "weak_normal_force_share", "tensile_particle_share",
                  "e_critical")


def comparison_figure(curves: pd.DataFrame, per_seed: pd.DataFrame, table: pd.DataFrame, path: str | Path,
                      suction_kpa: float) -> None:
    """F(D) per pair class for both laws beside the system-level metrics of each law (seeds as points,
    seed mean with its t interval as a bar), per density."""
    import matplotlib.pyplot as plt

    with report_style():
        fig, axes = plt.subplots(2, 3, figsize=(12, 7.2), constrained_layout=True)
        ax = axes[0, 0]
        colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        pairs = list(curves.groupby("pair", sort=False))
        for k, (label, sub) in enumerate(pairs):
            colour = plt.cm.viridis(0.85 * k / max(1, len(pairs) - 1))  # the laws' colours are the other panels' 
            ax.plot(sub["gap_m"] * 1e9, sub["force_toroidal_n"] * 1e6, color=colour, label=label)
            ax.plot(sub["gap_m"] * 1e9, sub["force_exact_n"] * 1e6, color=colour, ls="--")
        ax.set_xlabel("separation D (nm)")
        ax.set_ylabel("bridge force F (µN)")
        ax.set_title(f"pair law, s = {suction_kpa:g} kPa (solid toroidal, dashed exact)", fontsize=9)
        ax.legend(fontsize=7)
        markers = {LAWS[0]: "o", LAWS[1]: "s"}
        densities = sorted(per_seed["density"].unique())
        for ax, metric in zip(axes.flat[1:], FIGURE_METRICS):
            label, unit, scale, _ = METRICS[metric]
            for i, density in enumerate(densities):
                for j, law in enumerate(LAWS):
                    x = i + (j - 0.5) * 0.3
                    seeds = per_seed[(per_seed["density"] == density) & (per_seed["bridge_law"] == law)
                                     & (per_seed["suction_kpa"] == suction_kpa)]
                    ax.plot(np.full(len(seeds), x), scale * seeds[metric], markers[law], color=colours[j],
                            alpha=0.5, ms=4, label=law if i == 0 else None)
                    row = table[(table["density"] == density) & (table["metric"] == metric)
                                & (table["suction_kpa"] == suction_kpa)]
                    if not row.empty:
                        r = row.iloc[0]
                        mean, low, high, sigma = (scale * r.get(f"{law}_{k}", math.nan)
                                                  for k in ("mean", "ci_low", "ci_high", "sigma"))
                        # the t interval over seeds; with one seed, ± its sampling σ
                        err = ([[mean - low], [high - mean]] if math.isfinite(low)
                               else sigma if math.isfinite(sigma) else None)
                        ax.errorbar([x + 0.08], [mean], yerr=err, fmt="_", color=colours[j], capsize=3, ms=10)
                row = table[(table["density"] == density) & (table["metric"] == metric)
                            & (table["suction_kpa"] == suction_kpa)]
                if not row.empty:  # the paired difference is what resolves a law's effect
                    ax.annotate(f"exact − tor.\n{cell(row.iloc[0], 'difference')}", (i, 0.02),
                                xycoords=("data", "axes fraction"), ha="center", va="bottom", fontsize=6.5)
            ax.set_xticks(range(len(densities)), densities)
            ax.set_xlim(-0.6, len(densities) - 0.4)
            ax.set_title(label, fontsize=9)
            ax.set_ylabel(unit if unit != "–" else "")
            if metric == "delta_q_p_wet_dry":
                ax.axhline(0.5, color="0.6", lw=0.8, ls=":")  # the paper's +0.5 at 20 kPa
        axes.flat[1].legend(fontsize=7)
        save_figure(fig, Path(path).parent, Path(path).stem)  # the PNG and a PDF beside it


def build_comparison(data: ReportData, outputs: Mapping[str, Any], config: Mapping[str, Any]) -> pd.DataFrame:
    """Write ``outputs``: ``per_seed`` and ``table`` (CSV), ``markdown`` and ``figure`` (PNG, a PDF beside it)."""
    per_seed = per_seed_table(data)
    if set(per_seed["bridge_law"]) != set(LAWS):
        raise ValueError(f"bridge-law comparison: the matrix has wet runs with {sorted(set(per_seed['bridge_law']))} "
                         f"only (capillary.model must list both {list(LAWS)} and their runs must be analysed)")
    table = comparison_table(per_seed)
    for key, frame in (("per_seed", per_seed), ("table", table)):
        with atomic_output(outputs[key]) as temporary:
            frame.to_csv(temporary, index=False)
    write_text_atomic(outputs["markdown"], to_markdown(table, per_seed))
    capillary = config["capillary"]
    psd = config["psds"][sorted(per_seed["psd"].unique())[0]]
    suction = float(sorted(per_seed["suction_kpa"].unique())[0])
    curves = force_curves(pair_classes(psd, config["material"]["mean_diameter_m"]), suction,
                          capillary["surface_tension_n_per_m"], math.radians(capillary["contact_angle_deg"]))
    comparison_figure(curves, per_seed, table, outputs["figure"], suction)
    return table
