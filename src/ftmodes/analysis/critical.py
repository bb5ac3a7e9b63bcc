"""The critical state: the last stretch of shear, with its stationarity CHECKED and reported.

The window is the last ``critical_window_strain`` of axial strain (every macro row with
axial_strain >= max - window). Over it, q/p and e are regressed linearly on the axial strain
(scipy.stats.linregress); the drift is slope * window span and the relative drift is drift / |window
mean|. A series is stationary when |relative drift| <= its tolerance: 5 % for q/p and 1 % for e by
default (``STATIONARITY_TOLERANCES``). ``critical_stationary`` is the AND of both.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

STATIONARITY_TOLERANCES = {"stress_ratio": 0.05, "void_ratio": 0.01}


def critical_window(axial_strain: np.ndarray, window_strain: float) -> np.ndarray:
    """Boolean mask of the rows in the last ``window_strain`` of axial strain."""
    axial_strain = np.asarray(axial_strain, dtype=float)
    return axial_strain >= axial_strain.max() - window_strain


def stationarity(strain: np.ndarray, series: np.ndarray, tolerance: float) -> dict[str, float]:
    """Linear trend of ``series`` against ``strain`` and whether its relative drift is within tolerance."""
    strain = np.asarray(strain, dtype=float)
    series = np.asarray(series, dtype=float)
    mean = float(series.mean())
    span = float(strain.max() - strain.min()) if strain.size else 0.0
    if strain.size < 3 or span == 0:
        return {"mean": mean, "slope": np.nan, "slope_stderr": np.nan, "drift": np.nan,
                "relative_drift": np.nan, "stationary": False}
    fit = stats.linregress(strain, series)
    drift = fit.slope * span
    relative = drift / abs(mean) if mean != 0 else np.inf
    return {"mean": mean, "slope": float(fit.slope), "slope_stderr": float(fit.stderr), "drift": float(drift),
            "relative_drift": float(relative), "stationary": bool(abs(relative) <= tolerance)}


def critical_state(axial_strain: np.ndarray, stress_ratio: np.ndarray, void_ratio: np.ndarray,
                   window_strain: float, tolerances: dict[str, float] | None = None) -> dict[str, float]:
    """Critical-state means, the initial/peak values and the stationarity verdict of one macro series."""
    tol = {**STATIONARITY_TOLERANCES, **(tolerances or {})}
    axial_strain = np.asarray(axial_strain, dtype=float)
    window = critical_window(axial_strain, window_strain)
    qp = stationarity(axial_strain[window], np.asarray(stress_ratio)[window], tol["stress_ratio"])
    e = stationarity(axial_strain[window], np.asarray(void_ratio)[window], tol["void_ratio"])
    return {
        "q_p_critical": qp["mean"], "e_critical": e["mean"],
        "q_p_peak": float(np.max(stress_ratio)), "strain_at_q_p_peak": float(axial_strain[np.argmax(stress_ratio)]),
        "e_initial": float(np.asarray(void_ratio)[0]),
        "critical_window_start": float(axial_strain[window].min()), "critical_window_end": float(axial_strain.max()),
        "critical_window_rows": int(window.sum()),
        "q_p_slope": qp["slope"], "q_p_slope_stderr": qp["slope_stderr"], "q_p_relative_drift": qp["relative_drift"],
        "e_slope": e["slope"], "e_slope_stderr": e["slope_stderr"], "e_relative_drift": e["relative_drift"],
        "q_p_stationary": int(qp["stationary"]), "e_stationary": int(e["stationary"]),
        "critical_stationary": int(qp["stationary"] and e["stationary"]),
        "q_p_tolerance": tol["stress_ratio"], "e_tolerance": tol["void_ratio"],
    }
