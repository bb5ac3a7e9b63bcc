"""Figures equivalent to Figures 4–13 of Wang (2017), drawn from whatever run matrix the config defines.

Each ``figure_*`` function takes the loaded :class:`~ftmodes.report.data.ReportData` and an output folder,
writes PNG + PDF and returns the paths written (empty when the matrix has none of the runs it needs).
Several seeds of one condition are averaged (line/markers) with their min–max range shaded.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import matplotlib.pyplot as plt
from matplotlib.ticker import MaxNLocator

from . import distributions as dist
from .data import Condition, ReportData
from .style import (DENSITY_LINESTYLES, DRY_COLOUR, MODEL_COLOURS, MODEL_NAMES, QUANTITY_LABELS,
                    QUANTITY_SHORT, STATE_NAMES, condition_label, moisture_label, report_style,
                    save_figure, suction_colours, suction_of)

log = logging.getLogger("ftmodes.report")

MODEL_ORDER = ["hooke", "hertz"]
DENSITY_ORDER = ["dense", "loose"]
STATES = ["initial", "critical"]

FIGURE_NAMES = {
    4: "fig04_dry_stress_strain",
    5: "fig05_dry_overlap_pdf",
    6: "fig06_dry_normal_force_pdf",
    7: "fig07_dry_tangential_force_pdf",
    8: "fig08_dry_critical_force_pdf_eq17",
    9: "fig09_wet_stress_strain",
    10: "fig10_wet_overlap_pdf",
    11: "fig11_wet_force_pdf",
    13: "fig13_principal_directions",
}

MACRO_PANELS = [
    ("stress_ratio", r"stress ratio $q/p$ (–)", 1.0),
    ("volumetric_strain", r"volumetric strain $\varepsilon_v$ (%, compression +)", 100.0),
    ("void_ratio", r"void ratio $e$ (–)", 1.0),
]
AXIAL_STRAIN_LABEL = r"axial strain $\varepsilon_a$ (%)"
PDF_LABEL = "probability density (–)"


# ----------------------------------------------------------------------------------------- helpers


def _ordered(values, order):
    values = list(dict.fromkeys(values))
    return [v for v in order if v in values] + sorted(v for v in values if v not in order)


def _study_psds(data: ReportData, study: str) -> list[str]:
    configured = data.config.get("studies", {}).get(study, {}).get("psds", [])
    present = [c.desc["psd"] for c in data.conditions(study=study)]
    return _ordered(present, list(configured))


def _sort_conditions(conditions: list[Condition]) -> list[Condition]:
    def key(c: Condition):
        d = c.desc
        model = MODEL_ORDER.index(d["contact_model"]) if d["contact_model"] in MODEL_ORDER else 9
        density = DENSITY_ORDER.index(d["density"]) if d["density"] in DENSITY_ORDER else 9
        suction = suction_of(d)
        return (str(d.get("psd")), model, -1.0 if suction is None else suction, density)
    return sorted(conditions, key=key)


def _seeds_note(cond: Condition) -> str:
    return f" ({cond.n_seeds} seeds)" if cond.n_seeds > 1 else ""


def _dry_style(cond: Condition) -> dict[str, Any]:
    d = cond.desc
    return {"color": MODEL_COLOURS.get(d["contact_model"], "0.4"),
            "linestyle": DENSITY_LINESTYLES.get(d["density"], ":")}


def _wet_style(cond: Condition, colours: dict[float, str]) -> dict[str, Any]:
    d = cond.desc
    suction = suction_of(d)
    return {"color": DRY_COLOUR if suction is None else colours[suction],
            "linestyle": DENSITY_LINESTYLES.get(d["density"], ":")}


def _marker_kwargs(style: dict[str, Any], density: str, marker: str = "o") -> dict[str, Any]:
    filled = density != "loose"
    return dict(color=style["color"], marker=marker, markersize=3.6, linewidth=0.7,
                linestyle=style["linestyle"], markerfacecolor=style["color"] if filled else "white",
                markeredgecolor=style["color"], markeredgewidth=0.9)


def _plot_curve(ax, cond: Condition, variable: str, scale: float, style: dict[str, Any], label: str,
                marker: str | None = None):
    curve = cond.mean_curve(variable)
    if curve is None:
        return None
    strain, mean, low, high = curve
    extra = {}
    if marker:  # sparse markers keep coinciding curves (e.g. Hooke under Hertz) distinguishable
        filled = cond.desc["density"] != "loose"
        extra = dict(marker=marker, markevery=0.1, markersize=3.5, markeredgecolor=style["color"],
                     markerfacecolor=style["color"] if filled else "white")
    (line,) = ax.plot(strain * 100.0, mean * scale, label=label, **style, **extra)
    if cond.n_seeds > 1:
        ax.fill_between(strain * 100.0, low * scale, high * scale, color=style["color"], alpha=0.15, lw=0)
    return line


def _plot_pdf(ax, cond: Condition, state: str, quantity: str, style: dict[str, Any], label: str,
              marker: str = "o"):
    pdf = cond.mean_pdf(state, quantity)
    if pdf is None:
        return None
    _, _, centre, mean, low, high = pdf
    (line,) = ax.plot(centre, mean, label=label, **_marker_kwargs(style, cond.desc["density"], marker))
    if cond.n_seeds > 1:
        ax.fill_between(centre, low, high, color=style["color"], alpha=0.12, lw=0)
    return line


def _note_below_range(ax, conds: Sequence[Condition], state: str, quantity: str, styles, labels):
    """Tensile (negative) normal forces lie off the 0–3 axis: list their share in the panel."""
    row = 0
    for cond, style, label in zip(conds, styles, labels):
        below = cond.below_range(state, quantity)
        if below >= 0.0005:
            ax.text(0.98, 0.97 - 0.065 * row, f"{label.split(' (')[0]}: {100 * below:.1f} % below 0",
                    transform=ax.transAxes, ha="right", va="top", fontsize=6.2, color=style["color"],
                    bbox=dict(facecolor="white", alpha=0.8, lw=0, pad=0.6))
            row += 1


def _figure_legend(fig, axes, ncol: int = 4):
    handles, labels = [], []
    for ax in np.ravel(axes):
        for h, l in zip(*ax.get_legend_handles_labels()):
            if l not in labels and not l.startswith("_"):
                handles.append(h)
                labels.append(l)
    if handles:
        fig.legend(handles, labels, loc="lower center", ncol=min(ncol, len(handles)),
                   bbox_to_anchor=(0.5, 1.0), frameon=False)


def _pdf_axes(ax, quantity: str, title: str):
    ax.set_xlim(0, 3)
    ax.set_ylim(bottom=0)
    ax.set_xlabel(QUANTITY_LABELS[quantity])
    ax.set_ylabel(PDF_LABEL)
    ax.set_title(title)


def _stress_text(cond: Condition) -> str:
    d = cond.desc
    if d.get("stress_kind") == "dimensionless":
        return rf"$\sigma^*$ = {d.get('stress_value'):g}"
    if d.get("stress_kind") == "absolute":
        return rf"$\sigma_3$ = {d.get('stress_value'):g} kPa"
    return ""


# ------------------------------------------------------------------------------- Fig 4 (dry macro)


def figure_dry_stress_strain(data: ReportData, out_dir: Path) -> list[Path]:
    """Fig 4: q/p, ε_v and e against ε_a; columns = PSDs; Hooke/Hertz × dense/loose."""
    psds = _study_psds(data, "dry")
    if not psds:
        return []
    with report_style():
        fig, axes = plt.subplots(3, len(psds), figsize=(3.4 * len(psds), 7.2), squeeze=False,
                                 sharex=True)
        for col, psd in enumerate(psds):
            conds = _sort_conditions(data.conditions(study="dry", psd=psd))
            for row, (variable, ylabel, scale) in enumerate(MACRO_PANELS):
                ax = axes[row, col]
                for cond in conds:
                    label = condition_label(cond.desc, omit=("psd", "moisture")) + _seeds_note(cond)
                    _plot_curve(ax, cond, variable, scale, _dry_style(cond), label,
                                marker="o" if cond.desc["contact_model"] == "hooke" else "s")
                ax.set_ylabel(ylabel)
                if row == 0:
                    ax.set_title(f"{psd} PSD, dry, {_stress_text(conds[0])}")
            axes[-1, col].set_xlabel(AXIAL_STRAIN_LABEL)
        _figure_legend(fig, axes)
        fig.tight_layout()
        return save_figure(fig, out_dir, FIGURE_NAMES[4])


# ---------------------------------------------------------------------------- Figs 5–7 (dry PDFs)


def figure_dry_pdf(data: ReportData, out_dir: Path, quantity: str) -> list[Path]:
    """Figs 5 (overlaps), 6 (normal forces), 7 (tangential forces): rows = initial/critical, cols = PSDs."""
    psds = _study_psds(data, "dry")
    if not psds:
        return []
    number = {"overlap": 5, "normal_force": 6, "tangential_force": 7}[quantity]
    with report_style():
        fig, axes = plt.subplots(2, len(psds), figsize=(3.4 * len(psds), 5.4), squeeze=False)
        for col, psd in enumerate(psds):
            conds = _sort_conditions(data.conditions(study="dry", psd=psd))
            for row, state in enumerate(STATES):
                ax = axes[row, col]
                styles = [_dry_style(cond) for cond in conds]
                labels = [condition_label(c.desc, omit=("psd", "moisture")) + _seeds_note(c) for c in conds]
                for cond, style, label in zip(conds, styles, labels):
                    _plot_pdf(ax, cond, state, quantity, style, label,
                              marker="o" if cond.desc["contact_model"] == "hooke" else "s")
                _note_below_range(ax, conds, state, quantity, styles, labels)
                _pdf_axes(ax, quantity, f"{psd} PSD, dry: {STATE_NAMES[state]}")
        _figure_legend(fig, axes)
        fig.tight_layout()
        return save_figure(fig, out_dir, FIGURE_NAMES[number])


# ------------------------------------------------------------------------- Fig 8 (unique + eq 17)


def _k_eq18(data: ReportData, conds: Sequence[Condition], psd: str) -> float:
    values = [c.mean_scalar("K_eq18") for c in conds]
    values = [v for v in values if math.isfinite(v)]
    if values:
        return float(np.mean(values))
    spec = data.config.get("psds", {}).get(psd)
    if spec:  # nominal PSD: d̄ = 1 in units of the mean diameter
        return dist.eq18_k(spec["min_ratio"], spec["max_ratio"], 1.0)
    return math.nan


def figure_critical_eq17(data: ReportData, out_dir: Path) -> list[Path]:
    """Fig 8: critical-state F_n and F_t PDFs of every dry run of a PSD with eq 17 (printed, normalised)."""
    psds = _study_psds(data, "dry")
    if not psds:
        return []
    quantities = [("normal_force", "o", r"$F_n$"), ("tangential_force", "^", r"$F_t$")]
    f = np.linspace(1e-3, 3.0, 400)
    with report_style():
        fig, axes = plt.subplots(1, len(psds), figsize=(4.2 * len(psds), 4.6), squeeze=False)
        for col, psd in enumerate(psds):
            ax = axes[0, col]
            conds = _sort_conditions(data.conditions(study="dry", psd=psd))
            k_gamma, k_printed = [], []
            for cond in conds:
                for quantity, marker, symbol in quantities:
                    kg = cond.mean_state_quantity("K_gamma", "critical", quantity)
                    kp = cond.mean_state_quantity("K_eq17", "critical", quantity)
                    k_gamma.append(kg)
                    k_printed.append(kp)
                    fit = rf" (fitted K$_\gamma$ = {kg:.2f})" if math.isfinite(kg) else ""
                    label = (f"{MODEL_NAMES.get(cond.desc['contact_model'], cond.desc['contact_model'])}, "
                             f"{cond.desc['density']}: {symbol}{fit}{_seeds_note(cond)}")
                    _plot_pdf(ax, cond, "critical", quantity, _dry_style(cond), label, marker=marker)
            k18 = _k_eq18(data, conds, psd)
            if math.isfinite(k18):
                ax.plot(f, dist.eq17_normalised(f, k18), color="0.1", lw=1.6,
                        label=rf"eq 17 / $\Gamma(K)$ (normalised), K$_{{eq18}}$ = {k18:.3f}")
                ax.plot(f, dist.eq17_printed(f, k18), color="0.1", lw=1.2, ls=(0, (5, 2)),
                        label=rf"eq 17 as printed, K$_{{eq18}}$ = {k18:.3f} (area $\Gamma(K)$ = "
                              f"{math.gamma(k18):.3f})")
            kg_mean = np.nanmean(k_gamma) if np.isfinite(k_gamma).any() else math.nan
            kp_mean = np.nanmean(k_printed) if np.isfinite(k_printed).any() else math.nan
            if math.isfinite(kg_mean):
                ax.plot(f, dist.eq17_normalised(f, kg_mean), color="0.55", lw=1.2, ls=":",
                        label=f"normalised eq 17, mean fitted K = {kg_mean:.3f}")
            if math.isfinite(kp_mean):
                ax.plot(f, dist.eq17_printed(f, kp_mean), color="0.55", lw=1.0, ls="-.",
                        label=f"printed eq 17, mean fitted K = {kp_mean:.3f}")
            title = f"({chr(97 + col)}) {psd} PSD, dry, critical state"
            _pdf_axes(ax, "normal_force", title)
            ax.set_xlabel(r"normalised contact force $F/\bar{F}$ (–)")
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.21), ncol=1, fontsize=6.5)
        fig.tight_layout()
        return save_figure(fig, out_dir, FIGURE_NAMES[8])


# ------------------------------------------------------------------------------- Fig 9 (wet macro)


def figure_wet_stress_strain(data: ReportData, out_dir: Path) -> list[Path]:
    """Fig 9: dry vs wet q/p, ε_v, e against ε_a in the wet (10 kPa) study; one colour per suction."""
    psds = _study_psds(data, "wet")
    if not psds:
        return []
    colours = suction_colours(data.suctions())
    with report_style():
        fig, axes = plt.subplots(3, len(psds), figsize=(3.6 * len(psds), 7.2), squeeze=False, sharex=True)
        for col, psd in enumerate(psds):
            conds = _sort_conditions(data.conditions(study="wet", psd=psd))
            for row, (variable, ylabel, scale) in enumerate(MACRO_PANELS):
                ax = axes[row, col]
                for cond in conds:
                    label = condition_label(cond.desc, omit=("psd", "contact_model")) + _seeds_note(cond)
                    _plot_curve(ax, cond, variable, scale, _wet_style(cond, colours), label,
                                marker="o" if suction_of(cond.desc) is None else "D")
                ax.set_ylabel(ylabel)
                if row == 0:
                    model = MODEL_NAMES.get(conds[0].desc["contact_model"], conds[0].desc["contact_model"])
                    ax.set_title(f"({'abc'[row]}) {model}, {psd} PSD, {_stress_text(conds[0])}")
                else:
                    ax.set_title(f"({'abc'[row]})")
            axes[-1, col].set_xlabel(AXIAL_STRAIN_LABEL)
        _figure_legend(fig, axes, ncol=3)
        fig.tight_layout()
        return save_figure(fig, out_dir, FIGURE_NAMES[9])


# -------------------------------------------------------------------------- Figs 10–11 (wet PDFs)


def _wet_pdf_figure(data: ReportData, out_dir: Path, quantities: Sequence[str], number: int) -> list[Path]:
    psds = _study_psds(data, "wet")
    if not psds:
        return []
    colours = suction_colours(data.suctions())
    rows = [(psd, q) for psd in psds for q in quantities]
    with report_style():
        fig, axes = plt.subplots(len(rows), 2, figsize=(7.0, 2.9 * len(rows) + 0.4), squeeze=False)
        for row, (psd, quantity) in enumerate(rows):
            conds = _sort_conditions(data.conditions(study="wet", psd=psd))
            for col, state in enumerate(STATES):
                ax = axes[row, col]
                styles = [_wet_style(cond, colours) for cond in conds]
                labels = [condition_label(c.desc, omit=("psd", "contact_model")) + _seeds_note(c) for c in conds]
                for cond, style, label in zip(conds, styles, labels):
                    _plot_pdf(ax, cond, state, quantity, style, label,
                              marker="o" if suction_of(cond.desc) is None else "D")
                _note_below_range(ax, conds, state, quantity, styles, labels)
                model = MODEL_NAMES.get(conds[0].desc["contact_model"], conds[0].desc["contact_model"])
                _pdf_axes(ax, quantity, f"{model}, {psd}, {_stress_text(conds[0])}: {STATE_NAMES[state]}")
        _figure_legend(fig, axes, ncol=3)
        fig.tight_layout()
        return save_figure(fig, out_dir, FIGURE_NAMES[number])


def figure_wet_overlap_pdf(data: ReportData, out_dir: Path) -> list[Path]:
    """Fig 10: dry vs wet normalised overlaps at the initial and critical states."""
    return _wet_pdf_figure(data, out_dir, ["overlap"], 10)


def figure_wet_force_pdf(data: ReportData, out_dir: Path) -> list[Path]:
    """Fig 11: dry vs wet normalised normal and tangential forces at the initial and critical states."""
    return _wet_pdf_figure(data, out_dir, ["normal_force", "tangential_force"], 11)


# ------------------------------------------------------------------ Fig 13 (principal directions)

SIGN_STYLE = {"compressive": dict(color="#0072B2", lw=1.5, ls="-"),
              "tensile": dict(color="#D55E00", lw=1.5, ls="--")}


def direction_conditions(data: ReportData) -> list[Condition]:
    """Dense samples of the wet study (dry reference and every suction); else dense dry-study samples."""
    conds = [c for c in data.conditions(study="wet", density="dense") if c.directions() is not None]
    if not conds:
        conds = [c for c in data.conditions(study="dry", density="dense") if c.directions() is not None]
    return _sort_conditions(conds)


def pick_direction_strains(available: Sequence[float], peak_strain: float = 0.02) -> list[float]:
    """The initial (smallest), peak (nearest ``peak_strain``) and final (largest) stored strains."""
    available = sorted(float(s) for s in available)
    if not available:
        return []
    wanted = [available[0], min(available, key=lambda s: abs(s - peak_strain)), available[-1]]
    return list(dict.fromkeys(wanted))


def figure_principal_directions(data: ReportData, out_dir: Path) -> list[Path]:
    """Fig 13: polar P(θ) of compressive and tensile major principal directions (θ from the z axis)."""
    conds = direction_conditions(data)
    if not conds:
        return []
    peak = float(data.config.get("analysis", {}).get("peak_strain", 0.02))
    strains = pick_direction_strains(conds[0].directions()[0], peak)
    with report_style():
        fig, axes = plt.subplots(len(conds), len(strains), figsize=(2.7 * len(strains), 3.3 * len(conds)),
                                 squeeze=False, subplot_kw={"projection": "polar"})
        r_max = r_body_max = 0.0
        for row, cond in enumerate(conds):
            direction_strain, theta, p, n, signs = cond.directions()
            for col, strain in enumerate(strains):
                ax = axes[row, col]
                i = int(np.argmin(np.abs(direction_strain - strain)))
                ax.set_theta_zero_location("N")  # z (axial) up
                ax.set_theta_direction(-1)
                notes = []
                for j, sign in enumerate(signs):
                    count = n[i, j]
                    values = p[i, j]
                    if not np.isfinite(values).any() or (np.isfinite(count) and count <= 0):
                        notes.append(f"{sign}: none")
                        continue
                    # P(θ) on θ ∈ [0, π] is drawn on both halves of the x–z plane (axisymmetry)
                    angles = np.concatenate([theta, 2 * np.pi - theta[::-1]])
                    radii = np.concatenate([values, values[::-1]])
                    ax.plot(np.append(angles, angles[0]), np.append(radii, radii[0]),
                            label=f"{sign} principal directions", **SIGN_STYLE.get(sign, {}))
                    r_max = max(r_max, float(np.nanmax(values)))
                    body = values[1:-1] if values.size > 2 else values
                    if np.isfinite(body).any():
                        r_body_max = max(r_body_max, float(np.nanmax(body)))
                    if np.isfinite(count):
                        notes.append(f"{sign}: {int(count)}")
                circle = np.linspace(0, 2 * np.pi, 181)
                ax.plot(circle, np.full_like(circle, 1 / (4 * np.pi)), color="0.5", lw=0.9, ls=":",
                        label=r"isotropic $1/(4\pi)$")
                iso = dist.isotropic_level(p[i, 0], theta)
                if math.isfinite(iso) and abs(iso * 4 * np.pi - 1) > 0.05:
                    ax.plot(circle, np.full_like(circle, iso), color="0.7", lw=0.8, ls="-.",
                            label="isotropic, at the data's normalisation")
                ax.set_xticks(np.radians([0, 45, 90, 135, 180, 225, 270, 315]))
                ax.set_xticklabels(["z", "", "x", "", "", "", "", ""])
                ax.tick_params(labelsize=7)
                ax.set_title(rf"{condition_label(cond.desc, omit=('contact_model',))}{_seeds_note(cond)}"
                             "\n" rf"$\varepsilon_a$ = {100 * direction_strain[i]:.0f} %", fontsize=8)
                ax.text(0.5, -0.08, "particles " + ", ".join(notes), transform=ax.transAxes,
                        ha="center", va="top", fontsize=6.5)
        # the two pole bins hold few directions (solid angle ∝ sin θ) and are noisy: the radius axis is
        # set by the other bins (and the isotropic level); a pole spike beyond it is clipped, and said so
        r_body = max(r_body_max, 1.5 / (4 * np.pi))
        r_top = 1.1 * min(r_max, r_body) if r_max > 0 else 1.1 * r_body
        if r_max > r_top:
            fig.text(0.5, -0.035, f"radius axis capped at {r_top:.3g}; pole bins up to {r_max:.3g} are clipped",
                     ha="center", fontsize=7, color="0.35")
        for ax in axes.ravel():
            ax.set_rmax(r_top)
            ax.yaxis.set_major_locator(MaxNLocator(3))
            ax.set_rlabel_position(135)
            ax.tick_params(axis="y", labelsize=6, labelcolor="0.35")
        fig.text(0.5, -0.01, r"radius: P($\theta$) (–), $\theta$ measured from the axial (z) direction",
                 ha="center", fontsize=8)
        _figure_legend(fig, axes, ncol=4)
        fig.tight_layout()
        return save_figure(fig, out_dir, FIGURE_NAMES[13])


# --------------------------------------------------------------------------------------- all of them


def make_all_figures(data: ReportData, out_dir: str | Path) -> tuple[dict[int, list[Path]], list[str]]:
    """Every figure the matrix supports, and the errors of those that failed (the others are still drawn)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    makers = {
        4: figure_dry_stress_strain,
        5: lambda d, o: figure_dry_pdf(d, o, "overlap"),
        6: lambda d, o: figure_dry_pdf(d, o, "normal_force"),
        7: lambda d, o: figure_dry_pdf(d, o, "tangential_force"),
        8: figure_critical_eq17,
        9: figure_wet_stress_strain,
        10: figure_wet_overlap_pdf,
        11: figure_wet_force_pdf,
        13: figure_principal_directions,
    }
    written: dict[int, list[Path]] = {}
    errors: list[str] = []
    for number, maker in makers.items():
        try:
            written[number] = maker(data, out_dir)
        except Exception as err:  # one broken figure must not hide the rest; the caller raises at the end
            log.exception("figure %d (%s) failed", number, FIGURE_NAMES[number])
            plt.close("all")
            written[number] = []
            errors.append(f"figure {number} ({FIGURE_NAMES[number]}): {type(err).__name__}: {err}")
            continue
        if not written[number]:
            log.warning("figure %d (%s) not drawn: the matrix has none of its runs", number,
                        FIGURE_NAMES[number])
    return written, errors
