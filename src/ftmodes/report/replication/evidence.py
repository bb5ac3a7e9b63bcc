"""The numbers behind the rows: runs of a condition, their summary.csv means, the stationarity flag, weak
fractions, KS distances and window means, each with its σ where sampling noise can be estimated."""

from __future__ import annotations

import itertools
import math
from typing import Iterable, Sequence

import numpy as np

from ftmodes.config import schema_default

from .. import distributions as dist
from ..data import Condition, ReportData, RunData, summary_value
from .tolerances import KS_COLLAPSE, WEAK_FORCE
from .verdicts import Row, check_greater, combine_sigmas, fmt_number, fmt_percent, mean_sigma


def select_runs(data: ReportData, **filters) -> list[RunData]:
    return data.select(**filters)


def summary_mean(data: ReportData, runs: Sequence[RunData], column: str) -> float:
    return summary_value(data, runs, column) if runs else math.nan


def not_stationary(data: ReportData, runs: Iterable[RunData]) -> list[str]:
    """The runs whose critical state was flagged as not stationary (their values are provisional)."""
    flagged = []
    for run in runs:
        flag = summary_value(data, [run], "critical_stationary")
        if math.isfinite(flag) and flag < 0.5:
            flagged.append(run.run_id)
    return flagged


def stationarity_note(data: ReportData, runs: Iterable[RunData]) -> str:
    flagged = not_stationary(data, runs)
    return f"; NOT stationary at the end: {', '.join(flagged)}" if flagged else ""


def require_stationary(row: Row, data: ReportData, runs: Iterable[RunData]) -> Row:
    """A claim about critical-state values cannot be judged on runs that have not reached it: a pass/fail
    on such runs becomes 'inconclusive: not stationary', the end-of-shear verdict kept in brackets."""
    verdict = row.result.split(":")[0]
    if not_stationary(data, runs) and verdict in ("pass", "fail", "inconclusive"):
        row.result = f"inconclusive: not stationary (end of shear: {verdict})"
    return row


def seeds_text(runs: Sequence[RunData]) -> str:
    seeds = sorted({r.desc.get("seed") for r in runs}, key=str)
    return f"{len(seeds)} seed{'s' if len(seeds) != 1 else ''}"


weak_fraction = dist.weak_fraction


def weak_sigma(cond: Condition | None, state: str, quantity: str, threshold: float = WEAK_FORCE) -> float:
    """Binomial σ of :func:`weak_fraction` (NaN when the sample size is not recorded)."""
    if cond is None:
        return math.nan
    return dist.fraction_sigma(weak_fraction(cond, state, quantity, threshold), cond.n_samples(state, quantity))


def weak_mean(conds: Sequence[Condition], state: str, quantity: str) -> tuple[float, float]:
    """Mean weak fraction over conditions and its σ."""
    values = [weak_fraction(c, state, quantity) for c in conds]
    return float(np.mean(values)), mean_sigma([weak_sigma(c, state, quantity) for c in conds])


def other_prep_frictions(data: ReportData, **condition) -> list[float]:
    """The preparation frictions other than the paper's (a ``prep_friction`` in the run's description) that
    runs of ``condition`` were prepared with (``preparation.friction`` per PSD, e.g. config/beyond.yaml)."""
    return sorted({r.desc["prep_friction"] for r in data.runs.values() if r.desc.get("prep_friction") is not None
                   and all(r.desc.get(k) == v for k, v in condition.items())})


def check_more_weak(row: Row, more: Sequence[Condition], fewer: Sequence[Condition], names: tuple[str, str],
                    state: str, quantity: str) -> Row:
    """pass when the conditions ``more`` have a larger mean weak share of ``quantity`` at ``state`` than the
    conditions ``fewer`` (:func:`weak_mean`; σ of the difference from both binomial σ)."""
    (p_more, s_more), (p_fewer, s_fewer) = weak_mean(more, state, quantity), weak_mean(fewer, state, quantity)
    return check_greater(row, p_more, p_fewer, names, fmt=fmt_percent, sigma=combine_sigmas(s_more, s_fewer))


def run_sample_size(run: RunData, state: str, quantity: str) -> float:
    ds = run.analysis
    if ds is None or "n_samples" not in ds:
        return 0.0
    value = float(ds["n_samples"].sel(state=state, quantity=quantity).values)
    return value if math.isfinite(value) else 0.0


def ks_floor(run_a: RunData, run_b: RunData, state: str, quantity: str) -> float:
    return dist.ks_noise_floor(run_sample_size(run_a, state, quantity), run_sample_size(run_b, state, quantity))


def ks_distance(data: ReportData, run_a: RunData, run_b: RunData, state: str, quantity: str) -> float:
    """KS distance of two runs: aggregate/pdfs.nc's ``ks_distance`` (critical state) if present, else binned."""
    if state == "critical" and data.pdfs is not None and "ks_distance" in data.pdfs:
        ks = data.pdfs["ks_distance"]
        try:
            value = float(ks.sel(quantity=quantity, run_a=run_a.run_id, run_b=run_b.run_id).values)
            if math.isfinite(value):
                return value
        except (KeyError, ValueError):
            pass
    if run_a.analysis is None or run_b.analysis is None:
        return math.nan
    a, b = run_a.analysis, run_b.analysis

    def below(ds):
        if "fraction_below_range" not in ds:
            return 0.0
        return float(ds["fraction_below_range"].sel(state=state, quantity=quantity).values)
    return dist.ks_distance_binned(a["pdf"].sel(state=state, quantity=quantity).values,
                                   b["pdf"].sel(state=state, quantity=quantity).values,
                                   a["bin_lower"].values, a["bin_upper"].values, below(a), below(b))


def max_ks(data: ReportData, runs: Sequence[RunData], state: str, quantity: str,
            differ: Sequence[str] = ("contact_model", "density")) -> tuple[float, str, float]:
    """Largest KS distance over pairs of runs that differ in one of ``differ``: (KS, pair, its noise floor)."""
    best, pair, floor = math.nan, "", math.nan
    for a, b in itertools.combinations(runs, 2):
        if not any(a.desc.get(k) != b.desc.get(k) for k in differ):
            continue
        value = ks_distance(data, a, b, state, quantity)
        if math.isfinite(value) and not (value <= best):
            best, pair, floor = value, f"{a.run_id} vs {b.run_id}", ks_floor(a, b, state, quantity)
    return best, pair, floor


def same_curve_row(row: Row, ks: float, pair: str, floor: float) -> Row:
    """'Same curve' as KS ≤ KS_COLLAPSE. The KS distance of two samples of ONE distribution reaches the
    sampling floor c(0.05)·sqrt((n+m)/(nm)) 5 % of the time: a floor above the tolerance cannot confirm
    sameness, and a distance above the tolerance but within the floor cannot refute it."""
    floor_text = f" (5 % sampling floor at these N: {fmt_number(floor)})" if math.isfinite(floor) else ""
    row.ours, row.tolerance = f"max KS = {fmt_number(ks)}{floor_text}", f"KS ≤ {KS_COLLAPSE:g}"
    row.basis = f"largest pair: {pair}" if pair else ""
    if not math.isfinite(ks):
        row.result = "n/a: PDFs missing"
    elif ks <= KS_COLLAPSE:
        row.result = ("inconclusive: sampling floor above the tolerance" if math.isfinite(floor)
                      and floor > KS_COLLAPSE else "pass")
    else:
        row.result = ("inconclusive: KS within the sampling floor" if math.isfinite(floor) and ks <= floor
                      else "fail")
    return row


def window_mean(cond: Condition | None, variable: str, window: float) -> tuple[float, float]:
    """Seed-mean of a macro variable over the last ``window`` of axial strain, and its σ (AR(1) standard
    error of each seed's window mean, combined over seeds)."""
    if cond is None:
        return math.nan, math.nan
    curve = cond.mean_curve(variable)
    if curve is None:
        return math.nan, math.nan
    strain, mean, _, _ = curve
    mask = strain >= strain[-1] - window
    sigmas = []
    for macro in cond.macros():
        if variable in macro and "axial_strain" in macro:
            s = np.asarray(macro["axial_strain"].values, dtype=float)
            v = np.asarray(macro[variable].values, dtype=float)
            sigmas.append(dist.window_mean_sigma(v[s >= np.nanmax(s) - window]))
    return float(np.mean(mean[mask])), mean_sigma(sigmas)


def critical_sigma(data: ReportData, runs: Sequence[RunData], variable: str) -> float:
    """σ of the seed-mean critical-window value of ``variable`` over ``runs``."""
    window = float(data.config.get("analysis", {}).get("critical_window_strain", schema_default("analysis.critical_window_strain")))
    sigmas = []
    for run in runs:
        if run.macro is None or variable not in run.macro or "axial_strain" not in run.macro:
            return math.nan
        s = np.asarray(run.macro["axial_strain"].values, dtype=float)
        v = np.asarray(run.macro[variable].values, dtype=float)
        sigmas.append(dist.window_mean_sigma(v[s >= np.nanmax(s) - window]))
    return mean_sigma(sigmas)


CRITICAL_VARIABLE = {"q_p_critical": "stress_ratio", "e_critical": "void_ratio"}


def peak_stress_ratio(data: ReportData, runs: Sequence[RunData]) -> tuple[float, str]:
    """Peak q/p of ``runs``: the running-mean peak of summary.csv (q_p_peak_smoothed) when there, else q_p_peak."""
    value = summary_mean(data, runs, "q_p_peak_smoothed")
    if math.isfinite(value):
        return value, "q_p_peak_smoothed (running mean over 0.5 % of ε_a)"
    return summary_mean(data, runs, "q_p_peak"), "q_p_peak"
