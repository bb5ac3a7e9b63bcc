"""The replication table: every quantitative and qualitative claim of Wang (2017) against this run matrix.

Each row: claim, paper value, ours, tolerance, result (``pass`` / ``fail`` / ``n/a: ...``), basis (which
runs, which strain, caveats). Tolerances are fixed here, before any result exists, from what the paper's
wording and figures support — never adjusted to make a row pass:

- ``PREP_VOID_RATIO_ABS`` ±0.03: the paper quotes void ratios to two decimals ("about 0.63");
  0.03 is the spacing the paper itself calls "similar" (Hooke/Hertz loose samples, both "around 0.73").
- ``CRITICAL_Q_P_ABS`` 0.05 in q/p: curves the paper calls converged (Fig 4, Fig 9) lie within about
  ±0.05 of each other; the wet increase it reports (0.5) is ten times that.
- ``CRITICAL_E_ABS`` 0.02 in e: a unique critical void ratio (Fig 4c, 9c) to the plot's resolution;
  the dense/loose preparation gap is 0.09–0.10, five times larger.
- ``SR_ABS`` ±0.03 around Sr = 0.10 ("around 10 %" at 20 kPa; note the paper also quotes Sr = 1.7 %
  for the wet specimen of Fig 13).
- ``WETTING_DE_ABS`` 0.01: "the void ratio is not obviously altered" by switching the bridges on.
- ``WET_Q_P_INCREASE`` 0.5 ± 0.15 ("increased the critical state stress ratio by 0.5").
- ``K_REL`` 25 % between the fitted K and eq 18 ("good agreement" in Fig 8), judged with the bootstrap
  interval of the fitted K (analysis.nc ``K_*_ci_low/high``): pass when the whole interval is within 25 %.
- ``KS_COLLAPSE`` 0.10: largest Kolmogorov–Smirnov distance between critical-state PDFs that the paper
  calls "the same curve"; the initial-state Hooke/Hertz difference it calls "different" is checked
  to exceed it.
- ``ISOTROPY_RATIO`` 0.8–1.25: axial/horizontal P(θ) ratio at ε_a = 0 that counts as "almost isotropic".
- Qualitative claims (more, higher, larger) are sign tests: the difference must have the paper's sign.

Noise. A small RVE (a few hundred particles) makes sampling noise comparable to the effects the paper
reports, so where a standard error σ can be estimated a row is decided only beyond ``NOISE_SIGMAS`` = 2σ:
a sign test passes if Δ > 2σ and fails if Δ < −2σ; an agreement |Δ| ≤ tol is an equivalence test (pass if
|Δ| + 2σ ≤ tol, fail if |Δ| − 2σ > tol); in between the row is ``inconclusive``. The σ: binomial errors of
fractions (N interactions from analysis.nc), the maximum-likelihood standard error of K, Poisson errors of
the direction counts behind P(θ), AR(1) errors of macro window means, and for "same curve" claims the 5 %
KS sampling floor of the two sample sizes. Where no σ is known (one sample, one seed) the plain comparison
decides. Critical-state q/p and e of runs flagged not stationary are ``inconclusive: not stationary``.
"""

from __future__ import annotations

import itertools
import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np
import pandas as pd

from ftmodes import paper
from ftmodes.config import schema_default

from . import bridge_law
from . import distributions as dist
from .data import Condition, ReportData, RunData, summary_value
from .figures import paper_k_eq18, pick_direction_strains
from .style import MODEL_NAMES, atomic_output, suction_of, write_text_atomic

log = logging.getLogger("ftmodes.report")

# ------------------------------------------------------------------------------------ tolerances
PREP_VOID_RATIO_ABS = 0.03
CRITICAL_Q_P_ABS = 0.05
CRITICAL_E_ABS = 0.02
SR_PAPER = paper.DEGREE_OF_SATURATION
SR_ABS = 0.03
SR_PAPER_SUCTION_KPA = paper.DEGREE_OF_SATURATION_SUCTION_KPA
WETTING_DE_ABS = 0.01
WET_Q_P_INCREASE = 0.5
WET_Q_P_INCREASE_ABS = 0.15
K_REL = 0.25
KS_COLLAPSE = 0.10
WEAK_FORCE = dist.WEAK_FORCE  # "weak" = below half the mean (paper 4.2)
ISOTROPY_RATIO = (0.8, 1.25)
#: a claim holds only beyond this many standard errors of sampling noise (where one can be estimated);
#: closer than that the row is "inconclusive" (see the module docstring)
NOISE_SIGMAS = 2.0

#: paper section 2.5: void ratio after radius expansion (both contact models)
PAPER_PREP_VOID_RATIO = paper.PREP_VOID_RATIO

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


def _fmt(value: float, digits: int = 3) -> str:
    if value is None or not math.isfinite(value):
        return "–"
    return f"{value:.{digits}g}" if abs(value) >= 1e-3 or value == 0 else f"{value:.2e}"


def _pct(value: float) -> str:
    return "–" if not math.isfinite(value) else f"{100 * value:.1f} %"


def _missing(row: Row, what: str) -> Row:
    row.result = f"n/a: {what} missing"
    return row


def _sigma_text(sigma: float, fmt: Callable = None) -> str:
    fmt = fmt or _fmt
    return f"; σ = {fmt(sigma)}" if sigma is not None and math.isfinite(sigma) and sigma > 0 else ""


def _has_noise(sigma: float | None) -> bool:
    return sigma is not None and math.isfinite(sigma) and sigma > 0


def verdict_greater(delta: float, sigma: float | None = None) -> str:
    """The paper's sign (Δ > 0): pass/fail beyond NOISE_SIGMAS·σ, else inconclusive (no σ: the plain sign)."""
    if not _has_noise(sigma):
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
    if not _has_noise(sigma):
        return "pass" if distance <= tol else "fail"
    if distance + NOISE_SIGMAS * sigma <= tol:
        return "pass"
    if distance - NOISE_SIGMAS * sigma > tol:
        return "fail"
    return f"inconclusive: |Δ| ± {NOISE_SIGMAS:g}σ straddles the tolerance"


def verdict_range(value: float, low: float, high: float, sigma: float | None = None) -> str:
    """low ≤ value ≤ high, with the same noise logic as :func:`verdict_within`."""
    margin = NOISE_SIGMAS * sigma if _has_noise(sigma) else 0.0
    if low <= value - margin and value + margin <= high:
        return "pass"
    if value + margin < low or value - margin > high:
        return "fail"
    return f"inconclusive: ± {NOISE_SIGMAS:g}σ straddles the range"


def check_within(row: Row, ours: float, paper: float, tol: float, sigma: float | None = None) -> Row:
    """pass when |ours − paper| ≤ tol (beyond the noise σ when one is known)."""
    row.ours, row.tolerance = _fmt(ours) + _sigma_text(sigma), f"±{tol:g}"
    if not math.isfinite(ours):
        return _missing(row, "value")
    row.result = verdict_within(ours - paper, tol, sigma)
    return row


def check_agree(row: Row, a: float, b: float, tol: float, names: tuple[str, str],
                sigma: float | None = None) -> Row:
    """pass when |a − b| ≤ tol (two conditions agree); ``sigma``: noise of a − b."""
    row.ours = f"{names[0]} {_fmt(a)}, {names[1]} {_fmt(b)} (Δ = {_fmt(a - b, 2)}{_sigma_text(sigma)})"
    row.tolerance = f"|Δ| ≤ {tol:g}"
    if not (math.isfinite(a) and math.isfinite(b)):
        return _missing(row, "value")
    row.result = verdict_within(a - b, tol, sigma)
    return row


def check_greater(row: Row, a: float, b: float, names: tuple[str, str], fmt: Callable = _fmt,
                  sigma: float | None = None) -> Row:
    """pass when a > b (the paper's sign); ``sigma``: noise of a − b."""
    delta = a - b
    shown = fmt(delta) if fmt is _pct else _fmt(delta, 2)
    row.ours = f"{names[0]} {fmt(a)}, {names[1]} {fmt(b)} (Δ = {shown}{_sigma_text(sigma, fmt)})"
    row.tolerance = "Δ > 0"
    if not (math.isfinite(a) and math.isfinite(b)):
        return _missing(row, "value")
    row.result = verdict_greater(delta, sigma)
    return row


def _combine(*sigmas: float) -> float:
    """σ of a sum/difference of independent terms (NaN when any is unknown)."""
    values = [float(v) for v in sigmas]
    if not values or not all(math.isfinite(v) for v in values):
        return math.nan
    return math.sqrt(sum(v * v for v in values))


def _mean_sigma(sigmas: Sequence[float]) -> float:
    """σ of the mean of independent estimates with these σ."""
    return _combine(*sigmas) / len(sigmas) if sigmas else math.nan


# ------------------------------------------------------------------------------------ selections


def _runs(data: ReportData, **filters) -> list[RunData]:
    return data.select(**filters)


def _value(data: ReportData, runs: Sequence[RunData], column: str) -> float:
    return summary_value(data, runs, column) if runs else math.nan


def _not_stationary(data: ReportData, runs: Iterable[RunData]) -> list[str]:
    """The runs whose critical state was flagged as not stationary (their values are provisional)."""
    flagged = []
    for run in runs:
        flag = summary_value(data, [run], "critical_stationary")
        if math.isfinite(flag) and flag < 0.5:
            flagged.append(run.run_id)
    return flagged


def _stationarity_note(data: ReportData, runs: Iterable[RunData]) -> str:
    flagged = _not_stationary(data, runs)
    return f"; NOT stationary at the end: {', '.join(flagged)}" if flagged else ""


def _require_stationary(row: Row, data: ReportData, runs: Iterable[RunData]) -> Row:
    """A claim about critical-state values cannot be judged on runs that have not reached it: a pass/fail
    on such runs becomes 'inconclusive: not stationary', the end-of-shear verdict kept in brackets."""
    verdict = row.result.split(":")[0]
    if _not_stationary(data, runs) and verdict in ("pass", "fail", "inconclusive"):
        row.result = f"inconclusive: not stationary (end of shear: {verdict})"
    return row


def _seeds(runs: Sequence[RunData]) -> str:
    seeds = sorted({r.desc.get("seed") for r in runs}, key=str)
    return f"{len(seeds)} seed{'s' if len(seeds) != 1 else ''}"


_weak_fraction = dist.weak_fraction


def _weak_sigma(cond: Condition | None, state: str, quantity: str, threshold: float = WEAK_FORCE) -> float:
    """Binomial σ of :func:`_weak_fraction` (NaN when the sample size is not recorded)."""
    if cond is None:
        return math.nan
    return dist.fraction_sigma(_weak_fraction(cond, state, quantity, threshold), cond.n_samples(state, quantity))


def _weak_mean(conds: Sequence[Condition], state: str, quantity: str) -> tuple[float, float]:
    """Mean weak fraction over conditions and its σ."""
    values = [_weak_fraction(c, state, quantity) for c in conds]
    return float(np.mean(values)), _mean_sigma([_weak_sigma(c, state, quantity) for c in conds])


def _run_n(run: RunData, state: str, quantity: str) -> float:
    ds = run.analysis
    if ds is None or "n_samples" not in ds:
        return 0.0
    value = float(ds["n_samples"].sel(state=state, quantity=quantity).values)
    return value if math.isfinite(value) else 0.0


def _ks_floor(run_a: RunData, run_b: RunData, state: str, quantity: str) -> float:
    return dist.ks_noise_floor(_run_n(run_a, state, quantity), _run_n(run_b, state, quantity))


def _ks(data: ReportData, run_a: RunData, run_b: RunData, state: str, quantity: str) -> float:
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


def _max_ks(data: ReportData, runs: Sequence[RunData], state: str, quantity: str,
            differ: Sequence[str] = ("contact_model", "density")) -> tuple[float, str, float]:
    """Largest KS distance over pairs of runs that differ in one of ``differ``: (KS, pair, its noise floor)."""
    best, pair, floor = math.nan, "", math.nan
    for a, b in itertools.combinations(runs, 2):
        if not any(a.desc.get(k) != b.desc.get(k) for k in differ):
            continue
        value = _ks(data, a, b, state, quantity)
        if math.isfinite(value) and not (value <= best):
            best, pair, floor = value, f"{a.run_id} vs {b.run_id}", _ks_floor(a, b, state, quantity)
    return best, pair, floor


def _same_curve_row(row: Row, ks: float, pair: str, floor: float) -> Row:
    """'Same curve' as KS ≤ KS_COLLAPSE. The KS distance of two samples of ONE distribution reaches the
    sampling floor c(0.05)·sqrt((n+m)/(nm)) 5 % of the time: a floor above the tolerance cannot confirm
    sameness, and a distance above the tolerance but within the floor cannot refute it."""
    floor_text = f" (5 % sampling floor at these N: {_fmt(floor)})" if math.isfinite(floor) else ""
    row.ours, row.tolerance = f"max KS = {_fmt(ks)}{floor_text}", f"KS ≤ {KS_COLLAPSE:g}"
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


def _window_mean(cond: Condition | None, variable: str, window: float) -> tuple[float, float]:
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
    return float(np.mean(mean[mask])), _mean_sigma(sigmas)


def _critical_sigma(data: ReportData, runs: Sequence[RunData], variable: str) -> float:
    """σ of the seed-mean critical-window value of ``variable`` over ``runs``."""
    window = float(data.config.get("analysis", {}).get("critical_window_strain", schema_default("analysis.critical_window_strain")))
    sigmas = []
    for run in runs:
        if run.macro is None or variable not in run.macro or "axial_strain" not in run.macro:
            return math.nan
        s = np.asarray(run.macro["axial_strain"].values, dtype=float)
        v = np.asarray(run.macro[variable].values, dtype=float)
        sigmas.append(dist.window_mean_sigma(v[s >= np.nanmax(s) - window]))
    return _mean_sigma(sigmas)


CRITICAL_VARIABLE = {"q_p_critical": "stress_ratio", "e_critical": "void_ratio"}


def _peak(data: ReportData, runs: Sequence[RunData]) -> tuple[float, str]:
    """Peak q/p of ``runs``: the running-mean peak of summary.csv (q_p_peak_smoothed) when there, else q_p_peak."""
    value = _value(data, runs, "q_p_peak_smoothed")
    if math.isfinite(value):
        return value, "q_p_peak_smoothed (running mean over 0.5 % of ε_a)"
    return _value(data, runs, "q_p_peak"), "q_p_peak"


def _direction_ratio(cond: Condition | None, strain: float, sign: str) -> tuple[float, float, float, float]:
    """(axial/horizontal ratio, stored strain used, particle count, σ of the ratio) of ``sign`` directions
    nearest ``strain``."""
    if cond is None or cond.directions() is None:
        return math.nan, math.nan, math.nan, math.nan
    direction_strain, theta, p, n, signs = cond.directions()
    if sign not in signs:
        return math.nan, math.nan, math.nan, math.nan
    i = int(np.argmin(np.abs(direction_strain - strain)))
    j = signs.index(sign)
    count = float(n[i, j])
    if math.isfinite(count) and count <= 0:
        return math.nan, float(direction_strain[i]), count, math.nan
    ratio = dist.axial_to_horizontal_ratio(p[i, j], theta)
    sigma = dist.axial_to_horizontal_ratio_sigma(p[i, j], theta, count) if math.isfinite(count) else math.nan
    return ratio, float(direction_strain[i]), count, sigma


# ---------------------------------------------------------------------------------- claim groups


def preparation_rows(data: ReportData) -> list[Row]:
    rows = []
    for (psd, density), paper_void_ratio in PAPER_PREP_VOID_RATIO.items():
        for model in ["hooke", "hertz"]:
            row = Row("2.5 preparation", f"void ratio after radius expansion, {psd} {density}, "
                      f"{MODEL_NAMES[model]}", f"{paper_void_ratio:.2f}")
            runs = _runs(data, psd=psd, density=density, contact_model=model)
            if not runs:
                rows.append(row)
                continue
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
                rows.append(_missing(row, "void_ratio_interior in prepared.json"))
                continue
            check_within(row, float(np.mean(interior)), paper_void_ratio, PREP_VOID_RATIO_ABS)
            row.ours += f" (whole cell {_fmt(float(np.mean(cell)))})"
            rows.append(row)
    return rows


def dry_critical_rows(data: ReportData) -> list[Row]:
    rows = []
    psds = list(dict.fromkeys(["narrow", "wide"] + [r.desc["psd"] for r in _runs(data, study="dry")]))
    section = "3.1 dry critical state"

    def agree(row, runs_a, runs_b, column, tol, names):
        variable = CRITICAL_VARIABLE[column]
        sigma = _combine(_critical_sigma(data, runs_a, variable), _critical_sigma(data, runs_b, variable))
        check_agree(row, _value(data, runs_a, column), _value(data, runs_b, column), tol, names, sigma)
        return _require_stationary(row, data, runs_a + runs_b)

    for psd in psds:
        for model in ["hooke", "hertz"]:
            dense = _runs(data, study="dry", psd=psd, contact_model=model, density="dense")
            loose = _runs(data, study="dry", psd=psd, contact_model=model, density="loose")
            name = f"{psd}, {MODEL_NAMES[model]}"
            basis = f"summary.csv, {_seeds(dense + loose)}" + _stationarity_note(data, dense + loose)
            for column, label, tol in (("q_p_critical", "q/p", CRITICAL_Q_P_ABS),
                                       ("e_critical", "e", CRITICAL_E_ABS)):
                row = Row(section, f"unique critical {label}: dense = loose ({name})", "Δ ≈ 0", basis=basis)
                if dense and loose:
                    agree(row, dense, loose, column, tol, ("dense", "loose"))
                rows.append(row)
            row = Row(section, f"dense peak q/p above loose ({name})", "dense > loose", basis=basis)
            if dense and loose:
                (peak_dense, source), (peak_loose, _) = _peak(data, dense), _peak(data, loose)
                check_greater(row, peak_dense, peak_loose, ("dense", "loose"))
                row.basis = f"summary.csv {source}, {_seeds(dense + loose)}"
            rows.append(row)
        for density in ["dense", "loose"]:
            hooke = _runs(data, study="dry", psd=psd, contact_model="hooke", density=density)
            hertz = _runs(data, study="dry", psd=psd, contact_model="hertz", density=density)
            basis = f"summary.csv, {_seeds(hooke + hertz)}" + _stationarity_note(data, hooke + hertz)
            row = Row(section, f"critical q/p independent of contact model ({psd}, {density})", "Δ ≈ 0",
                      basis=basis)
            if hooke and hertz:
                agree(row, hooke, hertz, "q_p_critical", CRITICAL_Q_P_ABS, ("Hooke", "Hertz"))
            rows.append(row)
            if psd == "wide":
                row = Row(section, f"wide PSD: Hooke critical e above Hertz ({density})", "Hooke > Hertz",
                          basis=basis)
                if hooke and hertz:
                    sigma = _combine(_critical_sigma(data, hooke, "void_ratio"),
                                     _critical_sigma(data, hertz, "void_ratio"))
                    check_greater(row, _value(data, hooke, "e_critical"), _value(data, hertz, "e_critical"),
                                  ("Hooke", "Hertz"), sigma=sigma)
                    _require_stationary(row, data, hooke + hertz)
            else:
                row = Row(section, f"critical e independent of contact model ({psd}, {density})", "Δ ≈ 0",
                          basis=basis)
                if hooke and hertz:
                    agree(row, hooke, hertz, "e_critical", CRITICAL_E_ABS, ("Hooke", "Hertz"))
            rows.append(row)
    return rows


def dry_pdf_rows(data: ReportData) -> list[Row]:
    rows = []
    section = "3.2–3.3 dry PDFs"
    psds = list(dict.fromkeys(["narrow", "wide"] + [r.desc["psd"] for r in _runs(data, study="dry")]))
    for psd in psds:
        runs = _runs(data, study="dry", psd=psd)
        for quantity in ("normal_force", "tangential_force"):
            row = Row(section, f"unique critical-state {quantity.replace('_', ' ')} PDF across contact "
                      f"models and densities ({psd})", "same curve")
            if len({(r.desc["contact_model"], r.desc["density"]) for r in runs}) >= 2:
                _same_curve_row(row, *_max_ks(data, runs, "critical", quantity))
            rows.append(row)
        # the collapse is not trivial: initially Hooke and Hertz normal forces differ (Fig 6)
        hooke = data.condition(study="dry", psd=psd, contact_model="hooke", density="dense")
        hertz = data.condition(study="dry", psd=psd, contact_model="hertz", density="dense")
        row = Row(section, f"initial normal-force PDFs differ between Hooke and Hertz more than any "
                  f"critical-state pair ({psd}, dense)", "initial differ, critical same")
        if hooke and hertz:
            ks_initial = _ks(data, hooke.runs[0], hertz.runs[0], "initial", "normal_force")
            floor = _ks_floor(hooke.runs[0], hertz.runs[0], "initial", "normal_force")
            ks_critical, _, _ = _max_ks(data, runs, "critical", "normal_force")
            check_greater(row, ks_initial, ks_critical, ("KS initial", "max KS critical"))
            row.basis = "seed of the first run of each condition"
            if math.isfinite(floor):
                row.ours += f"; 5 % sampling floor of the initial pair: {_fmt(floor)}"
                if math.isfinite(ks_initial) and ks_initial <= floor:
                    row.result = "inconclusive: initial KS within the sampling floor"
        rows.append(row)
        row = Row(section, f"Hertz gives fewer small critical-state overlaps than Hooke, "
                  rf"P(δ/δ̄ < {WEAK_FORCE:g}) ({psd})", "Hertz < Hooke")
        hooke_runs = [c for c in data.conditions(study="dry", psd=psd, contact_model="hooke")]
        hertz_runs = [c for c in data.conditions(study="dry", psd=psd, contact_model="hertz")]
        if hooke_runs and hertz_runs:
            (p_hooke, s_hooke), (p_hertz, s_hertz) = (_weak_mean(hooke_runs, "critical", "overlap"),
                                                      _weak_mean(hertz_runs, "critical", "overlap"))
            check_greater(row, p_hooke, p_hertz, ("Hooke", "Hertz"), fmt=_pct, sigma=_combine(s_hooke, s_hertz))
            row.basis = "mean over densities"
        rows.append(row)
        row = Row(section, f"Hertz has more weak normal forces than Hooke at the initial state, "
                  f"P(F/F̄ < {WEAK_FORCE:g}) ({psd}, dense)", "Hertz > Hooke (flatter)")
        if hooke and hertz:
            check_greater(row, _weak_fraction(hertz, "initial", "normal_force"),
                          _weak_fraction(hooke, "initial", "normal_force"), ("Hertz", "Hooke"), fmt=_pct,
                          sigma=_combine(_weak_sigma(hertz, "initial", "normal_force"),
                                         _weak_sigma(hooke, "initial", "normal_force")))
        rows.append(row)
    narrow = data.conditions(study="dry", psd="narrow")
    wide = data.conditions(study="dry", psd="wide")
    row = Row(section, f"wide PSD has more weak critical-state normal forces than narrow, "
              f"P(F/F̄ < {WEAK_FORCE:g})", "wide > narrow")
    if narrow and wide:
        (p_wide, s_wide), (p_narrow, s_narrow) = (_weak_mean(wide, "critical", "normal_force"),
                                                  _weak_mean(narrow, "critical", "normal_force"))
        check_greater(row, p_wide, p_narrow, ("wide", "narrow"), fmt=_pct, sigma=_combine(s_wide, s_narrow))
        row.basis = "mean over contact models and densities"
    rows.append(row)
    return rows


def _k_sigma(cond: Condition, quantity: str) -> float:
    """Standard error of a condition's seed-mean K_gamma (MLE) from its critical-state sample size."""
    k = cond.mean_state_quantity("K_gamma", "critical", quantity)
    n = cond.n_samples("critical", quantity, fit=True)
    return dist.gamma_k_stderr(k, n) if n else math.nan


def _k_interval(conds: Sequence[Condition], name: str, quantity: str) -> tuple[float, float, float]:
    """(mean K, lower, upper end) over ``conds`` of the critical ``name`` (interior contacts) with its
    bootstrap interval from analysis.nc: each condition's interval is the seed-mean of its runs' ends, and
    the mean over conditions (independent samples) has half-widths sqrt(Σ h²)/n below and above. NaN ends
    when analysis.nc records no interval."""
    fits, below, above = [], [], []
    for cond in conds:
        k = cond.mean_state_quantity(name, "critical", quantity)
        low = cond.mean_state_quantity(f"{name}_ci_low", "critical", quantity)
        high = cond.mean_state_quantity(f"{name}_ci_high", "critical", quantity)
        if math.isfinite(k):
            fits.append(k)
            below.append(k - low)
            above.append(high - k)
    if not fits:
        return math.nan, math.nan, math.nan
    mean = float(np.mean(fits))
    half_below, half_above = _combine(*below) / len(fits), _combine(*above) / len(fits)
    return mean, mean - half_below, mean + half_above


def verdict_interval(low: float, high: float, tol: float) -> str:
    """|Δ| ≤ tol judged with a confidence interval [low, high] of Δ: pass when all of it lies within ±tol,
    fail when none of it does, inconclusive when it straddles a bound."""
    if low >= -tol and high <= tol:
        return "pass"
    if high < -tol or low > tol:
        return "fail"
    return "inconclusive: the K interval straddles the tolerance"


#: the estimators of the eq 18 rows (analysis.nc variables; ftmodes.analysis.fits.ESTIMATORS)
K_ESTIMATORS = (("K_gamma", "normalised eq 17 (gamma)"),  # maximum likelihood
                ("K_gamma_lsq", "normalised eq 17 (gamma) by least squares on the density"),
                ("K_eq17", "eq 17 as printed"))  # least squares on the density


def _k_detail(conds: Sequence[Condition], name: str, quantity: str) -> str:
    """The window K and the sensitivity to the weakest contacts (analysis.nc), seed and condition means."""
    parts = []
    window = [float(a[f"{name}_window"].sel(quantity=quantity).values) for c in conds for a in c.analyses()
              if f"{name}_window" in a and quantity in a["quantity"].values]
    if window and np.isfinite(window).any():
        parts.append(f"critical window pooled: {_fmt(float(np.nanmean(window)))}")
    weak = [c.mean_state_quantity(f"{name}_without_weakest", "critical", quantity) for c in conds]
    if weak and np.isfinite(weak).any():
        parts.append(f"without the weakest 1 %: {_fmt(float(np.nanmean(weak)))}")
    every = [c.mean_state_quantity(f"{name}_all", "critical", quantity) for c in conds]
    if every and np.isfinite(every).any():
        parts.append(f"all contacts: {_fmt(float(np.nanmean(every)))}")
    return "; " + "; ".join(parts) if parts else ""


def k_rows(data: ReportData) -> list[Row]:
    """Eq 18 against the fitted K (three estimators) per PSD and force, judged with the bootstrap interval."""
    rows = []
    section = "3.3 eq 17/18"
    psds = list(dict.fromkeys(["narrow", "wide"] + [r.desc["psd"] for r in _runs(data, study="dry")]))
    for psd in psds:
        conds = data.conditions(study="dry", psd=psd)
        k18, k18_sample = paper_k_eq18(data, conds, psd)
        for quantity in ("normal_force", "tangential_force"):
            for name, label in K_ESTIMATORS:
                row = Row(section, f"K of eq 18 matches the fitted K, {label}, critical "
                          f"{quantity.replace('_', ' ')} ({psd})", f"K(eq 18) = {_fmt(k18)}" if
                          math.isfinite(k18) else "eq 18")
                if conds:
                    fit, low, high = _k_interval(conds, name, quantity)
                    interval = math.isfinite(low) and math.isfinite(high)
                    # without a recorded interval: the MLE's asymptotic standard error (K_gamma only)
                    sigma = (_mean_sigma([_k_sigma(c, quantity) for c in conds])
                             if name == "K_gamma" and not interval else math.nan)
                    shown = f" [{_fmt(low)}, {_fmt(high)}]" if interval else _sigma_text(sigma)
                    row.ours = f"fitted K = {_fmt(fit)}{shown} (eq 18: {_fmt(k18)}){_k_detail(conds, name, quantity)}"
                    if math.isfinite(k18_sample) and abs(k18_sample - k18) > 5e-3:
                        row.ours += f"; eq 18 with the sample's number-mean d̄: {_fmt(k18_sample)}"
                    row.tolerance = f"|ΔK|/K ≤ {K_REL:.0%}" + (", whole interval" if interval else "")
                    row.basis = (f"mean over {len(conds)} dry conditions; interior contacts (centres ≥ the "
                                 "interior margin from every wall), last snapshot; d̄ of eq 18 = the configured "
                                 "mean diameter" + ("; [ ]: bootstrap interval over contacts (analysis.nc)"
                                                    if interval else ""))
                    if not (math.isfinite(fit) and math.isfinite(k18)):
                        row.result = "n/a: K missing"
                    elif interval:
                        row.result = verdict_interval((low - k18) / k18, (high - k18) / k18, K_REL)
                    else:
                        row.result = verdict_within((fit - k18) / k18, K_REL, sigma / k18)
                rows.append(row)
    return rows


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
    wet = [r for r in _runs(data, study="wet", psd=psd, density=density, moisture="wet")
           if suction_of(r.desc) == suction_kpa]
    wet_cond = data.condition(study="wet", psd=psd, density=density, moisture="wet", suction_kpa=suction_kpa)
    return _WetDryPair(f"{psd}, {density}, s = {suction_kpa:g} kPa", dry, dry_cond, wet, wet_cond,
                          suction_kpa == SR_PAPER_SUCTION_KPA, _stationarity_note(data, dry + wet))


def _saturation_row(data: ReportData, pair: _WetDryPair) -> Row:
    """Degree of saturation after wetting."""
    row = Row(WET_SECTION, f"degree of saturation Sr after wetting ({pair.tag})",
              "≈ 10 %" if pair.at_paper else "–")
    if pair.wet:
        sr = _stage_mean(data, pair.wet, "wetted", "degree_of_saturation")
        row.basis = "states/<state_id>/wetted.json"
        if not math.isfinite(sr):
            sr = _value(data, pair.wet, "degree_of_saturation")
            row.basis = "summary.csv (initial state of the shear)"
        if pair.at_paper:
            check_within(row, sr, SR_PAPER, SR_ABS)
            row.ours = _pct(sr)
            row.tolerance = f"±{100 * SR_ABS:g} %"
            row.basis += "; the paper also quotes Sr = 1.7 % for the wet sample of Fig 13"
        else:
            row.ours, row.result = _pct(sr), "n/a: the paper reports 20 kPa only"
    return row


def _wetting_void_ratio_row(data: ReportData, pair: _WetDryPair) -> Row:
    """Wetting leaves e unchanged."""
    row = Row(WET_SECTION, f"switching the bridges on leaves e unchanged ({pair.tag})", "Δe ≈ 0")
    if pair.wet:
        de = _wetting_void_ratio_change(data, pair.wet)
        row.ours, row.tolerance = f"Δe = {_fmt(de, 2)}", f"|Δe| ≤ {WETTING_DE_ABS:g}"
        row.basis = "wetted.json vs compressed.json"
        row.result = ("pass" if abs(de) <= WETTING_DE_ABS else "fail") if math.isfinite(de) \
            else "n/a: wetted.json missing"
    return row


def _wet_critical_state_rows(data: ReportData, pair: _WetDryPair) -> list[Row]:
    """Critical q/p rises by 0.5 (at the paper's suction), critical q/p and e higher when wet."""
    rows = []
    wet, dry, tag, basis = pair.wet, pair.dry, pair.tag, "summary.csv" + pair.note
    dq = _value(data, wet, "q_p_critical") - _value(data, dry, "q_p_critical") if wet and dry else math.nan
    sigma_qp = _combine(_critical_sigma(data, wet, "stress_ratio"),
                        _critical_sigma(data, dry, "stress_ratio")) if wet and dry else math.nan
    sigma_e = _combine(_critical_sigma(data, wet, "void_ratio"),
                       _critical_sigma(data, dry, "void_ratio")) if wet and dry else math.nan
    if pair.at_paper:
        row = Row(WET_SECTION, f"critical q/p rises by about 0.5 when wet ({tag})", "+0.5", basis=basis)
        if wet and dry:
            check_within(row, dq, WET_Q_P_INCREASE, WET_Q_P_INCREASE_ABS, sigma_qp)
            row.ours = f"Δ(q/p) = {_fmt(dq)}{_sigma_text(sigma_qp)}"
            row.tolerance = f"0.5 ± {WET_Q_P_INCREASE_ABS:g}"
            _require_stationary(row, data, dry + wet)
        rows.append(row)
    for column, label, sigma in (("q_p_critical", "q/p", sigma_qp), ("e_critical", "e", sigma_e)):
        row = Row(WET_SECTION, f"critical {label} higher when wet ({tag})", "wet > dry", basis=basis)
        if wet and dry:
            check_greater(row, _value(data, wet, column), _value(data, dry, column), ("wet", "dry"), sigma=sigma)
            _require_stationary(row, data, dry + wet)
        rows.append(row)
    return rows


def _wet_dilation_row(pair: _WetDryPair, window: float) -> Row:
    row = Row(WET_SECTION, f"wet dilates more: ε_v over the last {100 * window:g} % of ε_a lower "
              f"(compression +) ({pair.tag})", "wet < dry")
    if pair.wet and pair.dry:
        ev_wet, s_wet = _window_mean(pair.wet_cond, "volumetric_strain", window)
        ev_dry, s_dry = _window_mean(pair.dry_cond, "volumetric_strain", window)
        check_greater(row, -ev_wet, -ev_dry, ("−ε_v wet", "−ε_v dry"), sigma=_combine(s_wet, s_dry))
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
            check_greater(row, _weak_fraction(wet_cond, state, quantity),
                          _weak_fraction(dry_cond, state, quantity), ("wet", "dry"), fmt=_pct,
                          sigma=_combine(_weak_sigma(wet_cond, state, quantity),
                                         _weak_sigma(dry_cond, state, quantity)))
            row.basis = "analysis.nc pdf"
        rows.append(row)
    return rows


def _unique_critical_state_rows(data: ReportData, psd: str, suction_kpa: float | None) -> list[Row]:
    """Unique critical state of a moisture condition (``suction_kpa`` None: the dry reference): dense =
    loose in q/p and e, and when wet in the critical-state force PDFs."""
    rows = []
    moisture = "dry" if suction_kpa is None else "wet"
    runs_d = [r for r in _runs(data, study="wet", psd=psd, density="dense", moisture=moisture)
              if suction_of(r.desc) == suction_kpa]
    runs_l = [r for r in _runs(data, study="wet", psd=psd, density="loose", moisture=moisture)
              if suction_of(r.desc) == suction_kpa]
    tag = f"{psd}, " + ("dry reference" if suction_kpa is None else f"s = {suction_kpa:g} kPa")
    note = _stationarity_note(data, runs_d + runs_l)
    for column, label, tol in (("q_p_critical", "q/p", CRITICAL_Q_P_ABS), ("e_critical", "e", CRITICAL_E_ABS)):
        row = Row(WET_SECTION, f"unique critical {label} at 10 kPa: dense = loose ({tag})", "Δ ≈ 0",
                  basis="summary.csv" + note)
        if runs_d and runs_l:
            variable = CRITICAL_VARIABLE[column]
            sigma = _combine(_critical_sigma(data, runs_d, variable), _critical_sigma(data, runs_l, variable))
            check_agree(row, _value(data, runs_d, column), _value(data, runs_l, column), tol,
                        ("dense", "loose"), sigma)
            _require_stationary(row, data, runs_d + runs_l)
        rows.append(row)
    if suction_kpa is not None:
        for quantity in ("normal_force", "tangential_force"):
            row = Row(WET_SECTION, f"unique critical-state {quantity.replace('_', ' ')} PDF when wet: "
                      f"dense = loose ({tag})", "same curve")
            if runs_d and runs_l:
                _same_curve_row(row, *_max_ks(data, runs_d + runs_l, "critical", quantity, differ=("density",)))
            rows.append(row)
    return rows


def wet_rows(data: ReportData) -> list[Row]:
    rows = []
    window = float(data.config.get("analysis", {}).get("critical_window_strain", schema_default("analysis.critical_window_strain")))
    suctions = sorted(set(data.suctions()) | {SR_PAPER_SUCTION_KPA})
    psds = list(dict.fromkeys(["narrow"] + [r.desc["psd"] for r in _runs(data, study="wet")]))
    for psd in psds:
        for density in ["dense", "loose"]:
            dry = _runs(data, study="wet", psd=psd, density=density, moisture="dry")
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


DIRECTION_SECTION = "4.3 principal directions"


def _direction_strains(conds: Sequence[Condition | None], peak: float) -> tuple[float, float, float]:
    """(initial, peak, final) strain of the direction snapshots: those stored in the first condition with
    P(θ), else the requested ones."""
    available = []
    for cond in conds:
        if cond is not None and cond.directions() is not None:
            available = list(cond.directions()[0])
            break
    strains = pick_direction_strains(available, peak) if available else [0.0, peak, 0.30]
    return strains[0], strains[min(1, len(strains) - 1)], strains[-1]


def _compressive_direction_rows(cond: Condition | None, tag: str, strains: tuple[float, float, float]) -> list[Row]:
    """Compressive directions almost isotropic at ε_a = 0, mainly axial at the peak and at the end."""
    initial, peak_used, final = strains
    ratio, used, count, sigma = _direction_ratio(cond, initial, "compressive")
    row = Row(DIRECTION_SECTION, f"compressive directions almost isotropic at ε_a = 0 ({tag})", "≈ 1/(4π)")
    if cond is not None and cond.directions() is not None:
        row.ours = (f"axial/horizontal P = {_fmt(ratio)}{_sigma_text(sigma)} at ε_a = {100 * used:g} %"
                    + _all_particles_text(cond, initial, "compressive"))
        row.tolerance = f"{ISOTROPY_RATIO[0]:g}–{ISOTROPY_RATIO[1]:g}"
        row.result = verdict_range(ratio, *ISOTROPY_RATIO, sigma) if math.isfinite(ratio) \
            else "n/a: P(θ) missing"
        row.basis = _direction_basis(count)
    rows = [row]
    for strain in (peak_used, final):
        row = Row(DIRECTION_SECTION, f"compressive directions mainly axial at ε_a = {100 * strain:g} % ({tag})",
                  "P(θ≈0,π) > P(θ≈π/2)")
        if cond is not None and cond.directions() is not None:
            ratio, used, count, sigma = _direction_ratio(cond, strain, "compressive")
            _ratio_row(row, ratio, above=True, sigma=sigma, count=count)
        rows.append(row)
    return rows


def _missing_direction_rows(tag: str, dry: bool) -> list[Row]:
    """The claims of a condition without P(θ), each not in this matrix."""
    claims = (["anisotropy larger at the peak than at the critical state", "no particle in tension"] if dry else
              ["some particles in tension", "tensile directions mainly horizontal (peak)",
               "tensile directions mainly horizontal (end)", "compressive anisotropy at the peak higher than dry"])
    return [Row(DIRECTION_SECTION, f"{claim} ({tag})", "yes") for claim in claims]


def _dry_direction_rows(cond: Condition, tag: str, strains: tuple[float, float, float]) -> list[Row]:
    """Compressive anisotropy larger at the peak than at the end; no particle in tension."""
    _, peak_used, final = strains
    row = Row(DIRECTION_SECTION, f"compressive anisotropy larger at the peak than at ε_a = {100 * final:g} % "
              f"({tag})", "peak > critical")
    at_peak, at_end = _direction_ratio(cond, peak_used, "compressive"), _direction_ratio(cond, final, "compressive")
    check_greater(row, at_peak[0], at_end[0], ("peak", "end"), sigma=_combine(at_peak[3], at_end[3]))
    rows = [row]
    _, _, _, n, signs = cond.directions()
    row = Row(DIRECTION_SECTION, f"no particle in tension ({tag})", "all compressive")
    tensile = float(np.nansum(n[:, signs.index("tensile")])) if "tensile" in signs else 0.0
    row.ours, row.tolerance = f"{int(tensile)} tensile particle-states (interior, total forces)", "0"
    for variant, what in (("_all", "all particles"), ("_elastic", "interior, without dashpots"),
                          ("_elastic_all", "all particles, without dashpots")):
        other = cond.directions(variant)
        if other is not None and "tensile" in other[4]:
            row.ours += f"; {int(np.nansum(other[3][:, other[4].index('tensile')]))} ({what})"
    row.result = "pass" if tensile == 0 else "fail"
    row.basis = ("the snapshots at 0, the peak and the end; without dashpots a dry particle cannot be "
                 "tensile (the trace of eq 19 sums the normal components, all ≥ 0), so tensile dry "
                 "particles are the dashpots' doing")
    rows.append(row)
    return rows


def _wet_tension_row(cond: Condition, tag: str) -> Row:
    """Some particles in tension when wet."""
    _, _, _, n, signs = cond.directions()
    row = Row(DIRECTION_SECTION, f"some particles in tension ({tag})", "some tensile")
    tensile = n[:, signs.index("tensile")] if "tensile" in signs else np.zeros(1)
    row.ours = "tensile particles per snapshot (interior): " + ", ".join(str(int(v)) for v in tensile
                                                                         if math.isfinite(v))
    without = cond.directions("_elastic")
    if without is not None and "tensile" in without[4]:
        row.ours += "; without dashpots: " + ", ".join(
            str(int(v)) for v in without[3][:, without[4].index("tensile")] if math.isfinite(v))
    row.tolerance = "> 0"
    row.result = "pass" if np.nanmax(tensile) > 0 else "fail"
    return row


def _wet_direction_rows(cond: Condition, dry: Condition | None, tag: str,
                        strains: tuple[float, float, float]) -> list[Row]:
    """Some particles in tension, tensile directions mainly horizontal at the peak and at the end, and a
    compressive anisotropy at the peak higher than dry."""
    _, peak_used, final = strains
    rows = [_wet_tension_row(cond, tag)]
    for strain in (peak_used, final):
        row = Row(DIRECTION_SECTION, f"tensile directions mainly horizontal at ε_a = {100 * strain:g} % ({tag})",
                  "P(θ≈π/2) > P(θ≈0,π)")
        ratio, used, count, sigma = _direction_ratio(cond, strain, "tensile")
        if math.isfinite(count) and count <= 0:
            row.ours, row.result = "no tensile particle", "fail"
        else:
            _ratio_row(row, ratio, above=False, sigma=sigma, count=count)
        rows.append(row)
    row = Row(DIRECTION_SECTION, f"compressive anisotropy at the peak higher than dry ({tag})", "wet > dry")
    if dry is not None and dry.directions() is not None:
        wet_peak, dry_peak = _direction_ratio(cond, peak_used, "compressive"), \
            _direction_ratio(dry, peak_used, "compressive")
        check_greater(row, wet_peak[0], dry_peak[0], ("wet", "dry"), sigma=_combine(wet_peak[3], dry_peak[3]))
    rows.append(row)
    return rows


def direction_rows(data: ReportData) -> list[Row]:
    peak = float(data.config.get("analysis", {}).get("peak_strain", schema_default("analysis.peak_strain")))
    suctions = sorted(set(data.suctions()) | {SR_PAPER_SUCTION_KPA})
    psd = "narrow"
    dry = data.condition(study="wet", psd=psd, density="dense", moisture="dry")
    wets = {s: data.condition(study="wet", psd=psd, density="dense", moisture="wet", suction_kpa=s)
            for s in suctions}
    strains = _direction_strains([dry, *wets.values()], peak)
    rows = []
    for label, cond in [("dry", dry)] + [(f"wet, s = {s:g} kPa", c) for s, c in wets.items()]:
        tag = f"dense {psd}, {label}"
        rows += _compressive_direction_rows(cond, tag, strains)
        if cond is None or cond.directions() is None:
            rows += _missing_direction_rows(tag, dry=label == "dry")
        elif label == "dry":
            rows += _dry_direction_rows(cond, tag, strains)
        else:
            rows += _wet_direction_rows(cond, dry, tag, strains)
    return rows


def _direction_basis(count: float) -> str:
    counted = f", {int(count)} particles" if math.isfinite(count) else ""
    return (f"30° sectors, solid-angle weighted{counted}; σ: Poisson counts in the sectors; interior particles "
            "(centre ≥ the interior margin from every wall: a wall sets the principal axes of the particles "
            "touching it), all-particle value beside it")


def _all_particles_text(cond: Condition | None, strain: float, sign: str) -> str:
    if cond is None or cond.directions("_all") is None:
        return ""
    direction_strain, theta, p, n, signs = cond.directions("_all")
    if sign not in signs:
        return ""
    i = int(np.argmin(np.abs(direction_strain - strain)))
    ratio = dist.axial_to_horizontal_ratio(p[i, signs.index(sign)], theta)
    return f"; all particles: {_fmt(ratio)}" if math.isfinite(ratio) else ""


def _ratio_row(row: Row, ratio: float, above: bool, sigma: float = math.nan, count: float = math.nan) -> Row:
    row.ours = f"axial/horizontal P = {_fmt(ratio)}{_sigma_text(sigma)}"
    row.tolerance = "ratio > 1" if above else "ratio < 1"
    row.basis = _direction_basis(count)
    if not math.isfinite(ratio):
        return _missing(row, "P(θ)")
    row.result = verdict_greater(ratio - 1 if above else 1 - ratio, sigma)
    return row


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
                        "toroidal (paper's model)", f"max |ΔF/F| = {_pct(force)}, max |ΔV/V| = {_pct(volume)}",
                        "–", "info", "report/capillary_toroidal_vs_exact.csv, gaps up to rupture"))
    return rows


#: the bridge-law quantities the replication table shows side by side (all of them: report/bridge_law/)
BRIDGE_LAW_ROWS = ("degree_of_saturation_wetted", "delta_q_p_wet_dry", "weak_normal_force_share",
                   "tensile_particle_share")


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
                        "95 % t interval of the paired difference",
                        f"info: difference {'resolved' if r['resolved'] == 'yes' else 'not resolved'}"
                        if r["resolved"] != "n/a" else "info: fewer than 2 seed pairs",
                        "report/bridge_law/comparison.csv"))
    return rows


# -------------------------------------------------------------------------------------- assembly


CLAIM_GROUPS = (preparation_rows, dry_critical_rows, dry_pdf_rows, k_rows, wet_rows, direction_rows,
                capillary_rows, bridge_law_rows)


def replication_table(data: ReportData) -> pd.DataFrame:
    """All rows; a claim group that cannot be evaluated (malformed input) leaves one ``error`` row."""
    rows: list[Row] = []
    for group in CLAIM_GROUPS:
        try:
            rows.extend(group(data))
        except Exception as err:  # noqa: BLE001 - recorded in the table, and build_report fails on it
            log.exception("replication group %s failed", group.__name__)
            rows.append(Row("error", f"claims of {group.__name__}", "–", "–", "–",
                            f"error: {type(err).__name__}: {err}", "see the report log"))
    return pd.DataFrame([r.as_dict() for r in rows], columns=COLUMNS)


def _markdown_cell(value: Any) -> str:
    return str(value).replace("|", "\\|").replace("\n", " ")


def matrix_notes(data: ReportData) -> list[str]:
    """What the table stands on: runs, RVE size, particles, final strain, stationarity."""
    notes = []
    runs = [r for r in data.runs.values() if r.analysis is not None or r.macro is not None]
    seeds = sorted({r.desc.get("seed") for r in data.runs.values()}, key=str)
    edge = data.config.get("rve", {}).get("edge_diameters")
    strain = data.config.get("shear", {}).get("target_axial_strain")
    particles = []
    for run in runs:
        ds = run.analysis
        # every particle of the sample (n_particles_sign is of the interior ones where an _all twin exists)
        suffix = "_all" if ds is not None and "n_particles_sign_all" in ds else ""
        if ds is not None and f"n_particles_sign{suffix}" in ds:
            total = float(np.nansum(ds[f"n_particles_sign{suffix}"].isel(direction_strain=0).values))
            if f"n_particles_unloaded{suffix}" in ds:
                total += float(ds[f"n_particles_unloaded{suffix}"].isel(direction_strain=0).values)
            particles.append(int(total))
    size = f", {min(particles)}–{max(particles)} particles" if particles else ""
    edge_text = f"RVE edge {edge:g} d̄{size}" if edge else f"RVE{size}"
    strain_text = f", sheared to ε_a = {100 * float(strain):g} %" if strain else ""
    notes.append(f"Matrix: {len(runs)} of {len(data.runs)} runs with data ({len(seeds)} seed"
                 f"{'s' if len(seeds) != 1 else ''} each), {edge_text}{strain_text} "
                 "(paper: 20 d̄, ≈ 9000 particles, 30 %).")
    flagged = _not_stationary(data, runs)
    if flagged:
        window = data.config.get("analysis", {}).get("critical_window_strain")
        over = f" over the last {100 * float(window):g} % of ε_a" if window else ""
        notes.append(f"Critical state: {len(flagged)} of {len(runs)} runs are NOT stationary{over}; the "
                     "critical q/p and e rows of those runs read 'inconclusive: not stationary' with their "
                     "end-of-shear verdict in brackets. PDF, K and direction rows take the last snapshot as "
                     "the critical state.")
    margins = [float(r.analysis["interior_margin"].values) for r in runs
               if r.analysis is not None and "interior_margin" in r.analysis]
    d_mean = float(data.config.get("material", {}).get("mean_diameter_m", math.nan))
    if margins:
        band = (f"{max(margins) / d_mean:.3g} d̄" if math.isfinite(d_mean) and d_mean > 0
                else f"{max(margins):.3g} m")
        notes.append(f"Region: PDF, K and principal-direction rows use interior contacts and particles (centres "
                     f"≥ {band} from every wall, the band of the interior void ratio); the all-particle values "
                     "are in analysis.nc (suffix _all), summary.csv and beside them in the rows.")
    shares = [(r.run_id, float(np.nanmax(r.analysis["viscous_dominant_fraction"].values)),
               float(np.nanmax(r.analysis["viscous_force_share"].values))) for r in runs
              if r.analysis is not None and "viscous_dominant_fraction" in r.analysis
              and np.isfinite(r.analysis["viscous_dominant_fraction"].values).any()]
    if shares:
        dominant = [s[1] for s in shares]
        force = [s[2] for s in shares]
        notes.append(f"Dashpots: at a snapshot, the viscous part exceeds the elastic part of the normal force on "
                     f"{100 * min(dominant):.2g}–{100 * max(dominant):.2g} % of the interior contacts (worst "
                     f"snapshot of each run) and carries {100 * min(force):.2g}–{100 * max(force):.2g} % of "
                     "Σ|Fn|; the PDFs and K of the force without it are in analysis.nc (normal_force_elastic), "
                     "summary.csv (_elastic) and Fig 15.")
    notes.append(f"Noise: where sampling noise can be estimated (KS sampling floors from the interaction "
                 f"counts, binomial σ of fractions, the standard error of the maximum-likelihood K, Poisson σ "
                 f"of direction counts, AR(1) σ of window means), a claim passes or fails only beyond "
                 f"{NOISE_SIGMAS:g}σ; otherwise it is 'inconclusive'. Rows without a σ are plain comparisons "
                 "(one seed gives no seed-to-seed spread).")
    return notes


def to_markdown(table: pd.DataFrame, title: str = "Replication of Wang (2017)",
                notes: Sequence[str] = ()) -> str:
    counts = table["result"].str.split(":").str[0].value_counts()
    lines = [f"# {title}", "",
             "Each claim of the paper against this run matrix. Tolerances are fixed in "
             "`ftmodes.report.replication` (module docstring) before any result was seen. "
             "`n/a: not in this matrix` = the configuration has none of the runs the claim needs.", ""]
    for note in notes:
        lines += [f"- {note}"]
    if notes:
        lines.append("")
    lines += ["Summary: " + ", ".join(f"{k}: {v}" for k, v in counts.items()), "",
              "| " + " | ".join(COLUMNS) + " |", "|" + "|".join("---" for _ in COLUMNS) + "|"]
    for _, row in table.iterrows():
        lines.append("| " + " | ".join(_markdown_cell(row[c]) for c in COLUMNS) + " |")
    return "\n".join(lines) + "\n"


def to_html(table: pd.DataFrame, title: str = "Replication of Wang (2017)", notes: Sequence[str] = ()) -> str:
    """The same table as a self-contained HTML page (for the Snakemake report, which shows HTML inline)."""
    import html

    counts = table["result"].str.split(":").str[0].value_counts()
    colours = {"pass": "#e6f4ea", "fail": "#fce8e6", "inconclusive": "#fef7e0"}
    head = "".join(f"<th>{html.escape(c)}</th>" for c in COLUMNS)
    body = []
    for _, row in table.iterrows():
        colour = colours.get(str(row["result"]).split(":")[0], "#ffffff")
        cells = "".join(f"<td>{html.escape(str(row[c]))}</td>" for c in COLUMNS)
        body.append(f'<tr style="background:{colour}">{cells}</tr>')
    items = "".join(f"<li>{html.escape(n)}</li>" for n in notes)
    summary = ", ".join(f"{html.escape(str(k))}: {v}" for k, v in counts.items())
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>" + html.escape(title) + "</title>"
            "<style>body{font-family:sans-serif;font-size:13px;margin:1em}table{border-collapse:collapse}"
            "td,th{border:1px solid #ccc;padding:3px 6px;vertical-align:top}th{background:#eee}</style>"
            f"</head><body><h1>{html.escape(title)}</h1><p>Each claim of the paper against this run matrix; "
            "tolerances fixed in <code>ftmodes.report.replication</code>.</p>"
            f"<ul>{items}</ul><p>Summary: {summary}</p><table><tr>{head}</tr>{''.join(body)}</table>"
            "</body></html>\n")


def write_replication(table: pd.DataFrame, markdown_path: str | Path, csv_path: str | Path,
                      notes: Sequence[str] = (), html_path: str | Path | None = None) -> None:
    for path in (markdown_path, csv_path, html_path):
        if path is not None:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(markdown_path, to_markdown(table, notes=notes))
    with atomic_output(csv_path) as temporary:
        table.to_csv(temporary, index=False)
    if html_path is not None:
        write_text_atomic(html_path, to_html(table, notes=notes))
