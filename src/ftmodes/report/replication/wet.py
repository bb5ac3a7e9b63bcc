"""Paper section 4: the wet samples against their dry twins (saturation, e on wetting, critical q/p and e,
dilation, weak forces, a unique wet critical state)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ftmodes.config import schema_default

from ..data import Condition, ReportData, RunData
from ..style import suction_of
from .evidence import (CRITICAL_VARIABLE, check_more_weak, critical_sigma, max_ks, require_stationary,
                       same_curve_row, select_runs, stationarity_note, summary_mean, window_mean)
from .tolerances import (CRITICAL_E_ABS, CRITICAL_Q_P_ABS, SR_ABS, SR_PAPER, SR_PAPER_SUCTION_KPA, WEAK_FORCE,
                         WET_Q_P_INCREASE, WET_Q_P_INCREASE_ABS, WETTING_DE_ABS)
from .verdicts import (Row, check_agree, check_greater, check_within, combine_sigmas, fmt_number, fmt_percent,
                       sigma_text)


WET_SECTION = "4 wet"


@dataclass
class _WetDryPair:
    """The runs (and their seed-mean condition) of one PSD, density and suction, wet and its dry reference."""

    tag: str
    dry: list[RunData]
    dry_cond: Condition | None
    wet: list[RunData]
    wet_cond: Condition | None
    at_paper: bool
    note: str


def _wet_dry_pair(data: ReportData, psd: str, density: str, suction_kpa: float, dry: list[RunData],
                    dry_cond: Condition | None) -> _WetDryPair:
    wet = [r for r in select_runs(data, study="wet", psd=psd, density=density, moisture="wet")
           if suction_of(r.desc) == suction_kpa]
    wet_cond = data.condition(study="wet", psd=psd, density=density, moisture="wet", suction_kpa=suction_kpa)
    return _WetDryPair(f"{psd}, {density}, s = {suction_kpa:g} kPa", dry, dry_cond, wet, wet_cond,
                          suction_kpa == SR_PAPER_SUCTION_KPA, stationarity_note(data, dry + wet))


def _saturation_row(data: ReportData, pair: _WetDryPair) -> Row:
    """Degree of saturation after wetting."""
    row = Row(WET_SECTION, f"degree of saturation Sr after wetting ({pair.tag})",
              "≈ 10 %" if pair.at_paper else "–")
    if pair.wet:
        sr = _stage_mean(data, pair.wet, "wetted", "degree_of_saturation")
        row.basis = "states/<state_id>/wetted.json"
        if not math.isfinite(sr):
            sr = summary_mean(data, pair.wet, "degree_of_saturation")
            row.basis = "summary.csv (initial state of the shear)"
        if pair.at_paper:
            check_within(row, sr, SR_PAPER, SR_ABS)
            row.ours = fmt_percent(sr)
            row.tolerance = f"±{100 * SR_ABS:g} %"
            row.basis += "; the paper also quotes Sr = 1.7 % for the wet sample of Fig 13"
        else:
            row.ours, row.result = fmt_percent(sr), "n/a: the paper reports 20 kPa only"
    return row


def _wetting_void_ratio_row(data: ReportData, pair: _WetDryPair) -> Row:
    """Wetting leaves e unchanged."""
    row = Row(WET_SECTION, f"switching the bridges on leaves e unchanged ({pair.tag})", "Δe ≈ 0")
    if pair.wet:
        de = _wetting_void_ratio_change(data, pair.wet)
        row.ours, row.tolerance = f"Δe = {fmt_number(de, 2)}", f"|Δe| ≤ {WETTING_DE_ABS:g}"
        row.basis = "wetted.json vs compressed.json"
        row.result = ("pass" if abs(de) <= WETTING_DE_ABS else "fail") if math.isfinite(de) \
            else "n/a: wetted.json missing"
    return row


def _wet_critical_state_rows(data: ReportData, pair: _WetDryPair) -> list[Row]:
    """Critical q/p rises by 0.5 (at the paper's suction), critical q/p and e higher when wet."""
    rows = []
    wet, dry, tag, basis = pair.wet, pair.dry, pair.tag, "summary.csv" + pair.note
    dq = summary_mean(data, wet, "q_p_critical") - summary_mean(data, dry, "q_p_critical") if wet and dry else math.nan
    sigma_qp = combine_sigmas(critical_sigma(data, wet, "stress_ratio"),
                        critical_sigma(data, dry, "stress_ratio")) if wet and dry else math.nan
    sigma_e = combine_sigmas(critical_sigma(data, wet, "void_ratio"),
                       critical_sigma(data, dry, "void_ratio")) if wet and dry else math.nan
    if pair.at_paper:
        row = Row(WET_SECTION, f"critical q/p rises by about 0.5 when wet ({tag})", "+0.5", basis=basis)
        if wet and dry:
            check_within(row, dq, WET_Q_P_INCREASE, WET_Q_P_INCREASE_ABS, sigma_qp)
            row.ours = f"Δ(q/p) = {fmt_number(dq)}{sigma_text(sigma_qp)}"
            row.tolerance = f"0.5 ± {WET_Q_P_INCREASE_ABS:g}"
            require_stationary(row, data, dry + wet)
        rows.append(row)
    for column, label, sigma in (("q_p_critical", "q/p", sigma_qp), ("e_critical", "e", sigma_e)):
        row = Row(WET_SECTION, f"critical {label} higher when wet ({tag})", "wet > dry", basis=basis)
        if wet and dry:
            check_greater(row, summary_mean(data, wet, column), summary_mean(data, dry, column), ("wet", "dry"), sigma=sigma)
            require_stationary(row, data, dry + wet)
        rows.append(row)
    return rows


def _wet_dilation_row(pair: _WetDryPair, window: float) -> Row:
    row = Row(WET_SECTION, f"wet dilates more: ε_v over the last {100 * window:g} % of ε_a lower "
              f"(compression +) ({pair.tag})", "wet < dry")
    if pair.wet and pair.dry:
        ev_wet, s_wet = window_mean(pair.wet_cond, "volumetric_strain", window)
        ev_dry, s_dry = window_mean(pair.dry_cond, "volumetric_strain", window)
        check_greater(row, -ev_wet, -ev_dry, ("−ε_v wet", "−ε_v dry"), sigma=combine_sigmas(s_wet, s_dry))
        row.basis = "macro.nc"
    return row


def _weak_force_rows(pair: _WetDryPair) -> list[Row]:
    """More weak normal forces wet than dry (initial and critical state), more weak tangential forces
    (critical state)."""
    rows = []
    wet_cond, dry_cond = pair.wet_cond, pair.dry_cond
    for state, quantity in (("initial", "normal_force"), ("critical", "normal_force"),
                            ("critical", "tangential_force")):
        row = Row(WET_SECTION, f"more weak {quantity.replace('_', ' ')}s (F/F̄ < {WEAK_FORCE:g}) "
                  f"wet than dry, {state} state ({pair.tag})", "wet > dry")
        if wet_cond and dry_cond:
            check_more_weak(row, [wet_cond], [dry_cond], ("wet", "dry"), state, quantity)
            row.basis = "analysis.nc pdf"
        rows.append(row)
    return rows


def _unique_critical_state_rows(data: ReportData, psd: str, suction_kpa: float | None) -> list[Row]:
    """Unique critical state of a moisture condition (``suction_kpa`` None: the dry reference): dense =
    loose in q/p and e, and when wet in the critical-state force PDFs."""
    rows = []
    moisture = "dry" if suction_kpa is None else "wet"
    runs_d = [r for r in select_runs(data, study="wet", psd=psd, density="dense", moisture=moisture)
              if suction_of(r.desc) == suction_kpa]
    runs_l = [r for r in select_runs(data, study="wet", psd=psd, density="loose", moisture=moisture)
              if suction_of(r.desc) == suction_kpa]
    tag = f"{psd}, " + ("dry reference" if suction_kpa is None else f"s = {suction_kpa:g} kPa")
    note = stationarity_note(data, runs_d + runs_l)
    for column, label, tol in (("q_p_critical", "q/p", CRITICAL_Q_P_ABS), ("e_critical", "e", CRITICAL_E_ABS)):
        row = Row(WET_SECTION, f"unique critical {label} at 10 kPa: dense = loose ({tag})", "Δ ≈ 0",
                  basis="summary.csv" + note)
        if runs_d and runs_l:
            variable = CRITICAL_VARIABLE[column]
            sigma = combine_sigmas(critical_sigma(data, runs_d, variable), critical_sigma(data, runs_l, variable))
            check_agree(row, summary_mean(data, runs_d, column), summary_mean(data, runs_l, column), tol,
                        ("dense", "loose"), sigma)
            require_stationary(row, data, runs_d + runs_l)
        rows.append(row)
    if suction_kpa is not None:
        for quantity in ("normal_force", "tangential_force"):
            row = Row(WET_SECTION, f"unique critical-state {quantity.replace('_', ' ')} PDF when wet: "
                      f"dense = loose ({tag})", "same curve")
            if runs_d and runs_l:
                same_curve_row(row, *max_ks(data, runs_d + runs_l, "critical", quantity, differ=("density",)))
            rows.append(row)
    return rows


def wet_rows(data: ReportData) -> list[Row]:
    rows = []
    window = float(data.config.get("analysis", {}).get("critical_window_strain", schema_default("analysis.critical_window_strain")))
    suctions = sorted(set(data.suctions()) | {SR_PAPER_SUCTION_KPA})
    psds = list(dict.fromkeys(["narrow"] + [r.desc["psd"] for r in select_runs(data, study="wet")]))
    for psd in psds:
        for density in ["dense", "loose"]:
            dry = select_runs(data, study="wet", psd=psd, density=density, moisture="dry")
            dry_cond = data.condition(study="wet", psd=psd, density=density, moisture="dry")
            for suction_kpa in suctions:
                pair = _wet_dry_pair(data, psd, density, suction_kpa, dry, dry_cond)
                rows += [_saturation_row(data, pair), _wetting_void_ratio_row(data, pair)]
                rows += _wet_critical_state_rows(data, pair)
                rows.append(_wet_dilation_row(pair, window))
                rows += _weak_force_rows(pair)
        # unique critical state of each moisture condition (dense = loose)
        for suction_kpa in [None] + suctions:
            rows += _unique_critical_state_rows(data, psd, suction_kpa)
    return rows


def _stage_mean(data: ReportData, runs: Sequence[RunData], kind: str, key: str) -> float:
    values = []
    for state_id in sorted({r.desc.get("state_id") for r in runs}, key=str):
        doc = data.stage_json(kind, state_id)
        if doc is not None and doc.get(key) is not None:
            values.append(float(doc[key]))
    return float(np.mean(values)) if values else math.nan


def _wetting_void_ratio_change(data: ReportData, runs: Sequence[RunData]) -> float:
    """e(wetted) − e(compressed), from the stage JSON (an explicit change key is used when given)."""
    changes = []
    for run in runs:
        wetted = data.stage_json("wetted", run.desc.get("state_id"))
        if wetted is None:
            continue
        for key in ("void_ratio_change", "delta_void_ratio", "void_ratio_change_on_wetting"):
            if wetted.get(key) is not None:
                changes.append(float(wetted[key]))
                break
        else:
            compressed = data.stage_json("compressed", run.desc.get("compressed_id"))
            if compressed is not None and wetted.get("void_ratio") is not None \
                    and compressed.get("void_ratio") is not None:
                changes.append(float(wetted["void_ratio"]) - float(compressed["void_ratio"]))
    return float(np.mean(changes)) if changes else math.nan
