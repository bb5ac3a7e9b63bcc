"""Paper section 3.1: the dry critical state (unique q/p and e whatever the density and contact law, dense
peaks above loose, the wide PSD's Hooke e above Hertz)."""

from __future__ import annotations

from ..data import ReportData
from ..style import MODEL_NAMES
from .evidence import (CRITICAL_VARIABLE, critical_sigma, other_prep_frictions, peak_stress_ratio, require_stationary,
                       seeds_text, select_runs, stationarity_note, summary_mean)
from .tolerances import CRITICAL_E_ABS, CRITICAL_Q_P_ABS
from .verdicts import Row, check_agree, check_greater, combine_sigmas


def dry_critical_rows(data: ReportData) -> list[Row]:
    rows = []
    psds = list(dict.fromkeys(["narrow", "wide"] + [r.desc["psd"] for r in select_runs(data, study="dry")]))
    section = "3.1 dry critical state"

    def agree(row, runs_a, runs_b, column, tol, names):
        variable = CRITICAL_VARIABLE[column]
        sigma = combine_sigmas(critical_sigma(data, runs_a, variable), critical_sigma(data, runs_b, variable))
        check_agree(row, summary_mean(data, runs_a, column), summary_mean(data, runs_b, column), tol, names, sigma)
        return require_stationary(row, data, runs_a + runs_b)

    for psd in psds:
        for model in ["hooke", "hertz"]:
            dense = select_runs(data, study="dry", psd=psd, contact_model=model, density="dense")
            condition = dict(study="dry", psd=psd, contact_model=model, density="loose")
            # the paper's loose sample, then one per other preparation friction (a recalibrated density)
            for friction in [None] + other_prep_frictions(data, **condition):
                loose = select_runs(data, **condition, **({} if friction is None else {"prep_friction": friction}))
                name = f"{psd}, {MODEL_NAMES[model]}"
                if friction is not None:
                    name += f"; loose prepared with friction {friction:g}, not the paper's"
                basis = f"summary.csv, {seeds_text(dense + loose)}" + stationarity_note(data, dense + loose)
                for column, label, tol in (("q_p_critical", "q/p", CRITICAL_Q_P_ABS),
                                           ("e_critical", "e", CRITICAL_E_ABS)):
                    row = Row(section, f"unique critical {label}: dense = loose ({name})", "Δ ≈ 0", basis=basis)
                    if dense and loose:
                        agree(row, dense, loose, column, tol, ("dense", "loose"))
                    rows.append(row)
                row = Row(section, f"dense peak q/p above loose ({name})", "dense > loose", basis=basis)
                if dense and loose:
                    (peak_dense, source), (peak_loose, _) = (peak_stress_ratio(data, dense),
                                                             peak_stress_ratio(data, loose))
                    check_greater(row, peak_dense, peak_loose, ("dense", "loose"))
                    row.basis = f"summary.csv {source}, {seeds_text(dense + loose)}"
                rows.append(row)
        for density in ["dense", "loose"]:
            hooke = select_runs(data, study="dry", psd=psd, contact_model="hooke", density=density)
            hertz = select_runs(data, study="dry", psd=psd, contact_model="hertz", density=density)
            basis = f"summary.csv, {seeds_text(hooke + hertz)}" + stationarity_note(data, hooke + hertz)
            row = Row(section, f"critical q/p independent of contact model ({psd}, {density})", "Δ ≈ 0",
                      basis=basis)
            if hooke and hertz:
                agree(row, hooke, hertz, "q_p_critical", CRITICAL_Q_P_ABS, ("Hooke", "Hertz"))
            rows.append(row)
            if psd == "wide":
                row = Row(section, f"wide PSD: Hooke critical e above Hertz ({density})", "Hooke > Hertz",
                          basis=basis)
                if hooke and hertz:
                    sigma = combine_sigmas(critical_sigma(data, hooke, "void_ratio"),
                                     critical_sigma(data, hertz, "void_ratio"))
                    check_greater(row, summary_mean(data, hooke, "e_critical"), summary_mean(data, hertz, "e_critical"),
                                  ("Hooke", "Hertz"), sigma=sigma)
                    require_stationary(row, data, hooke + hertz)
            else:
                row = Row(section, f"critical e independent of contact model ({psd}, {density})", "Δ ≈ 0",
                          basis=basis)
                if hooke and hertz:
                    agree(row, hooke, hertz, "e_critical", CRITICAL_E_ABS, ("Hooke", "Hertz"))
            rows.append(row)
    return rows
