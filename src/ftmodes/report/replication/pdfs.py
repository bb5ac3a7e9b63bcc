"""Paper sections 3.2–3.3: the dry PDFs of overlaps and forces (one critical-state curve, the initial
Hooke/Hertz difference, weak overlaps and forces)."""

from __future__ import annotations

import math

from ..data import ReportData
from .evidence import check_more_weak, ks_distance, ks_floor, max_ks, same_curve_row, select_runs
from .tolerances import WEAK_FORCE
from .verdicts import Row, check_greater, fmt_number


def dry_pdf_rows(data: ReportData) -> list[Row]:
    rows = []
    section = "3.2–3.3 dry PDFs"
    psds = list(dict.fromkeys(["narrow", "wide"] + [r.desc["psd"] for r in select_runs(data, study="dry")]))
    for psd in psds:
        runs = select_runs(data, study="dry", psd=psd)
        for quantity in ("normal_force", "tangential_force"):
            row = Row(section, f"unique critical-state {quantity.replace('_', ' ')} PDF across contact "
                      f"models and densities ({psd})", "same curve")
            if len({(r.desc["contact_model"], r.desc["density"]) for r in runs}) >= 2:
                same_curve_row(row, *max_ks(data, runs, "critical", quantity))
            rows.append(row)
        # the collapse is not trivial: initially Hooke and Hertz normal forces differ (Fig 6)
        hooke = data.condition(study="dry", psd=psd, contact_model="hooke", density="dense")
        hertz = data.condition(study="dry", psd=psd, contact_model="hertz", density="dense")
        row = Row(section, f"initial normal-force PDFs differ between Hooke and Hertz more than any "
                  f"critical-state pair ({psd}, dense)", "initial differ, critical same")
        if hooke and hertz:
            ks_initial = ks_distance(data, hooke.runs[0], hertz.runs[0], "initial", "normal_force")
            floor = ks_floor(hooke.runs[0], hertz.runs[0], "initial", "normal_force")
            ks_critical, _, _ = max_ks(data, runs, "critical", "normal_force")
            check_greater(row, ks_initial, ks_critical, ("KS initial", "max KS critical"))
            row.basis = "seed of the first run of each condition"
            if math.isfinite(floor):
                row.ours += f"; 5 % sampling floor of the initial pair: {fmt_number(floor)}"
                if math.isfinite(ks_initial) and ks_initial <= floor:
                    row.result = "inconclusive: initial KS within the sampling floor"
        rows.append(row)
        row = Row(section, f"Hertz gives fewer small critical-state overlaps than Hooke, "
                  rf"P(δ/δ̄ < {WEAK_FORCE:g}) ({psd})", "Hertz < Hooke")
        hooke_runs = [c for c in data.conditions(study="dry", psd=psd, contact_model="hooke")]
        hertz_runs = [c for c in data.conditions(study="dry", psd=psd, contact_model="hertz")]
        if hooke_runs and hertz_runs:
            check_more_weak(row, hooke_runs, hertz_runs, ("Hooke", "Hertz"), "critical", "overlap")
            row.basis = "mean over densities"
        rows.append(row)
        row = Row(section, f"Hertz has more weak normal forces than Hooke at the initial state, "
                  f"P(F/F̄ < {WEAK_FORCE:g}) ({psd}, dense)", "Hertz > Hooke (flatter)")
        if hooke and hertz:
            check_more_weak(row, [hertz], [hooke], ("Hertz", "Hooke"), "initial", "normal_force")
        rows.append(row)
    narrow = data.conditions(study="dry", psd="narrow")
    wide = data.conditions(study="dry", psd="wide")
    row = Row(section, f"wide PSD has more weak critical-state normal forces than narrow, "
              f"P(F/F̄ < {WEAK_FORCE:g})", "wide > narrow")
    if narrow and wide:
        check_more_weak(row, wide, narrow, ("wide", "narrow"), "critical", "normal_force")
        row.basis = "mean over contact models and densities"
    rows.append(row)
    return rows
