"""The K parameter of the critical-state force distribution (paper eqs 16-18), three ways.

- ``fit_k_eq17``: eq 17 EXACTLY AS PRINTED, P(f) = K^K f^(K-1) exp(-K f), least squares on the histogram.
  The printed form lacks the 1/Gamma(K) of a normalised density (compare eq 16, C^C/(C-1)!), so it
  integrates to Gamma(K), not 1. On data drawn from a true mean-1 gamma of shape K0 the fit therefore
  returns K0 only where Gamma(K0) = 1 (K0 = 1 and 2); elsewhere it returns the K whose *unnormalised*
  curve best matches the histogram: on the exact binned density (60 bins on 0-3) K0 = 1.383 -> 1.350,
  K0 = 1.5 -> 1.609, K0 = 3 -> 2.20 (tests/test_analysis_fits.py checks this on sampled data).
- ``fit_k_gamma_mle``: the normalised mean-1 gamma density (shape K, scale 1/K) by maximum likelihood on the
  samples, a 1-D MLE of K with the scale tied to 1/K (root of the score equation). For samples whose mean
  is exactly 1 this is the same K as scipy.stats.gamma.fit(samples, floc=0) (whose MLE scale is mean/K).
- ``k_eq18``: K = 3/2 (2/3)^((d_max - d_min)/d_mean) from the sample's actual diameters.
"""

from __future__ import annotations

import numpy as np
from scipy import optimize, special, stats

K_BOUNDS = (1e-3, 1e3)


def eq17_density(f: np.ndarray, k: float) -> np.ndarray:
    """Eq 17 as printed: K^K f^(K-1) exp(-K f) (integrates to Gamma(K), not 1)."""
    f = np.asarray(f, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return np.exp(k * np.log(k) + (k - 1) * np.log(f) - k * f)


def gamma_mean_one_density(f: np.ndarray, k: float) -> np.ndarray:
    """Normalised gamma density of shape K and scale 1/K (mean 1): eq 17 divided by Gamma(K) = eq 16."""
    return stats.gamma.pdf(f, a=k, scale=1.0 / k)


def fit_k_eq17(bin_centers: np.ndarray, density: np.ndarray, k0: float = 1.5) -> float:
    """Least-squares K of the printed eq 17 on a histogram (all bins with a finite density, zeros included)."""
    x = np.asarray(bin_centers, dtype=float)
    y = np.asarray(density, dtype=float)
    use = np.isfinite(y) & (x > 0)
    if use.sum() < 2 or not np.any(y[use] > 0):
        return float("nan")
    try:
        (k,), _ = optimize.curve_fit(eq17_density, x[use], y[use], p0=[k0], bounds=K_BOUNDS)
    except (RuntimeError, ValueError):
        return float("nan")
    return float(k)


def fit_k_gamma_mle(samples: np.ndarray) -> float:
    """MLE of K for the mean-1 gamma (shape K, scale 1/K) on the positive samples.

    Log-likelihood per sample: K ln K - ln Gamma(K) + (K-1) <ln f> - K <f>; its K-derivative
    ln K + 1 - digamma(K) + <ln f> - <f> vanishes at the MLE. ln K - digamma(K) falls monotonically from
    +inf to 0, and <f> - 1 - <ln f> >= 0 (Jensen), so the root is unique. Non-positive samples (the gamma
    has no mass there: tensile normal forces, zero tangential forces of bridges) are left out.
    """
    f = np.asarray(samples, dtype=float)
    f = f[np.isfinite(f) & (f > 0)]
    if f.size < 2:
        return float("nan")
    target = f.mean() - 1.0 - np.log(f).mean()
    if target <= 0:
        return float("nan")

    def score(k):
        return np.log(k) - special.digamma(k) - target

    lo, hi = K_BOUNDS
    if score(lo) * score(hi) > 0:
        return float("nan")
    return float(optimize.brentq(score, lo, hi, xtol=1e-12, rtol=1e-12))


def k_eq18(d_max: float, d_min: float, d_mean: float) -> float:
    """Eq 18: K = 3/2 (2/3)^((d_max - d_min) / d_mean)."""
    return 1.5 * (2.0 / 3.0) ** ((d_max - d_min) / d_mean)
