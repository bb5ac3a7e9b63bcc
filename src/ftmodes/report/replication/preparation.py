"""Paper section 2.5: the void ratio after radius expansion."""

from __future__ import annotations

import numpy as np

from ..data import ReportData
from ..style import MODEL_NAMES
from .evidence import other_prep_frictions, select_runs
from .tolerances import PAPER_PREP_VOID_RATIO, PREP_VOID_RATIO_ABS
from .verdicts import Row, check_within, fmt_number, mark_missing


def preparation_rows(data: ReportData) -> list[Row]:
    """One row per PSD, density and law from the samples of the paper's preparation friction, and one more
    per other friction its samples were prepared with (the paper's recipe and a recalibrated one side by side)."""
    rows = []
    for (psd, density), paper_void_ratio in PAPER_PREP_VOID_RATIO.items():
        for model in ["hooke", "hertz"]:
            condition = dict(psd=psd, density=density, contact_model=model)
            frictions = [None] + other_prep_frictions(data, **condition)
            for friction in frictions:
                rows.append(_preparation_row(data, condition, friction, paper_void_ratio))
    return rows


def _preparation_row(data: ReportData, condition: dict, friction: float | None, paper_void_ratio: float) -> Row:
    psd, density, model = condition["psd"], condition["density"], condition["contact_model"]
    claim = f"void ratio after radius expansion, {psd} {density}, {MODEL_NAMES[model]}"
    if friction is not None:
        claim += f", preparation friction {friction:g} (not the paper's)"
    row = Row("2.5 preparation", claim, f"{paper_void_ratio:.2f}")
    runs = select_runs(data, **condition, prep_friction=friction)  # None: the paper's friction
    if not runs:
        return row
    interior, cell = [], []
    for sample_id in sorted({r.desc.get("sample_id") for r in runs}, key=str):
        prepared = data.stage_json("prepared", sample_id)
        if prepared is not None and prepared.get("void_ratio_interior") is not None:
            interior.append(float(prepared["void_ratio_interior"]))
            cell.append(float(prepared["void_ratio"]))
    row.basis = (f"samples/<sample_id>/prepared.json, {len(interior)} sample(s): void_ratio_interior, "
                 "the box shrunk by 2 d̄ on every side (the paper does not say where it measures e; "
                 "the whole cell's e includes the looser wall layers)")
    if not interior:
        return mark_missing(row, "void_ratio_interior in prepared.json")
    check_within(row, float(np.mean(interior)), paper_void_ratio, PREP_VOID_RATIO_ABS)
    row.ours += f" (whole cell {fmt_number(float(np.mean(cell)))})"
    return row
