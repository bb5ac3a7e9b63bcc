"""A row of the replication table and the verdicts: pass / fail / inconclusive, decided beyond
``NOISE_SIGMAS`` standard errors where a σ is known (the package docstring says why), and the formats of
the numbers in the rows."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

# a claim holds only beyond NOISE_SIGMAS standard errors of sampling noise (where one can be estimated);
# closer than that the row is "inconclusive" (see the package docstring). The σ arithmetic lives with the
# other noise estimates (ftmodes.report.distributions), which the bridge-law comparison uses as well.
from ..distributions import NOISE_SIGMAS, combine_sigmas, mean_sigma  # noqa: F401 (the rows' names)

NOT_IN_MATRIX = "n/a: not in this matrix"
COLUMNS = ["section", "claim", "paper", "ours", "tolerance", "result", "basis"]


@dataclass
class Row:
    section: str
    claim: str
    paper: str
    ours: str = ""
    tolerance: str = ""
    result: str = NOT_IN_MATRIX
    basis: str = ""

    def as_dict(self) -> dict[str, str]:
        return {c: getattr(self, c) for c in COLUMNS}


def fmt_number(value: float, digits: int = 3) -> str:
    if value is None or not math.isfinite(value):
        return "–"
    return f"{value:.{digits}g}" if abs(value) >= 1e-3 or value == 0 else f"{value:.2e}"


def fmt_percent(value: float) -> str:
    return "–" if not math.isfinite(value) else f"{100 * value:.1f} %"


def mark_missing(row: Row, what: str) -> Row:
    row.result = f"n/a: {what} missing"
    return row


def sigma_text(sigma: float, fmt: Callable = None) -> str:
    fmt = fmt or fmt_number
    return f"; σ = {fmt(sigma)}" if sigma is not None and math.isfinite(sigma) and sigma > 0 else ""


def has_noise(sigma: float | None) -> bool:
    return sigma is not None and math.isfinite(sigma) and sigma > 0


def verdict_greater(delta: float, sigma: float | None = None) -> str:
    """The paper's sign (Δ > 0): pass/fail beyond NOISE_SIGMAS·σ, else inconclusive (no σ: the plain sign)."""
    if not has_noise(sigma):
        return "pass" if delta > 0 else "fail"
    if delta - NOISE_SIGMAS * sigma > 0:
        return "pass"
    if delta + NOISE_SIGMAS * sigma < 0:
        return "fail"
    return f"inconclusive: |Δ| < {NOISE_SIGMAS:g}σ"


def verdict_within(distance: float, tol: float, sigma: float | None = None) -> str:
    """|Δ| ≤ tol as an equivalence test: pass when |Δ| + NOISE_SIGMAS·σ ≤ tol, fail when |Δ| − NOISE_SIGMAS·σ
    > tol, inconclusive in between (the noise cannot tell). Without σ: the plain comparison."""
    distance = abs(distance)
    if not has_noise(sigma):
        return "pass" if distance <= tol else "fail"
    if distance + NOISE_SIGMAS * sigma <= tol:
        return "pass"
    if distance - NOISE_SIGMAS * sigma > tol:
        return "fail"
    return f"inconclusive: |Δ| ± {NOISE_SIGMAS:g}σ straddles the tolerance"


def verdict_range(value: float, low: float, high: float, sigma: float | None = None) -> str:
    """low ≤ value ≤ high, with the same noise logic as :func:`verdict_within`."""
    margin = NOISE_SIGMAS * sigma if has_noise(sigma) else 0.0
    if low <= value - margin and value + margin <= high:
        return "pass"
    if value + margin < low or value - margin > high:
        return "fail"
    return f"inconclusive: ± {NOISE_SIGMAS:g}σ straddles the range"


def check_within(row: Row, ours: float, paper: float, tol: float, sigma: float | None = None) -> Row:
    """pass when |ours − paper| ≤ tol (beyond the noise σ when one is known)."""
    row.ours, row.tolerance = fmt_number(ours) + sigma_text(sigma), f"±{tol:g}"
    if not math.isfinite(ours):
        return mark_missing(row, "value")
    row.result = verdict_within(ours - paper, tol, sigma)
    return row


def check_agree(row: Row, a: float, b: float, tol: float, names: tuple[str, str],
                sigma: float | None = None) -> Row:
    """pass when |a − b| ≤ tol (two conditions agree); ``sigma``: noise of a − b."""
    row.ours = f"{names[0]} {fmt_number(a)}, {names[1]} {fmt_number(b)} (Δ = {fmt_number(a - b, 2)}{sigma_text(sigma)})"
    row.tolerance = f"|Δ| ≤ {tol:g}"
    if not (math.isfinite(a) and math.isfinite(b)):
        return mark_missing(row, "value")
    row.result = verdict_within(a - b, tol, sigma)
    return row


def check_greater(row: Row, a: float, b: float, names: tuple[str, str], fmt: Callable = fmt_number,
                  sigma: float | None = None) -> Row:
    """pass when a > b (the paper's sign); ``sigma``: noise of a − b."""
    delta = a - b
    shown = fmt(delta) if fmt is fmt_percent else fmt_number(delta, 2)
    row.ours = f"{names[0]} {fmt(a)}, {names[1]} {fmt(b)} (Δ = {shown}{sigma_text(sigma, fmt)})"
    row.tolerance = "Δ > 0"
    if not (math.isfinite(a) and math.isfinite(b)):
        return mark_missing(row, "value")
    row.result = verdict_greater(delta, sigma)
    return row


def verdict_interval(low: float, high: float, tol: float) -> str:
    """|Δ| ≤ tol judged with a confidence interval [low, high] of Δ: pass when all of it lies within ±tol,
    fail when none of it does, inconclusive when it straddles a bound."""
    if low >= -tol and high <= tol:
        return "pass"
    if high < -tol or low > tol:
        return "fail"
    return "inconclusive: the K interval straddles the tolerance"
