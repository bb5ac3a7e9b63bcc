"""The K parameter of the critical-state force distribution (paper eqs 16-18), three ways.

- ``fit_k_eq17``: eq 17 EXACTLY AS PRINTED, P(f) = K^K f^(K-1) exp(-K f), least squares on the histogram.
  The printed form lacks the 1/Gamma(K) of a normalised density (compare eq 16, C^C/(C-1)!), so it
  integrates to Gamma(K), not 1. On data drawn from a true mean-1 gamma of shape K0 the fit therefore
  returns K0 only where Gamma(K0) = 1 (K0 = 1 and 2); elsewhere it returns the K whose *unnormalised*
  curve best matches the histogram: on the exact binned density (60 bins on 0-3) K0 = 1.383 -> 1.350,
  K0 = 1.5 -> 1.609, K0 = 3 -> 2.20 (tests/test_analysis_fits.py checks this on sampled data).
- ``fit_k_gamma_mle``: the normalised mean-1 gamma density (shape K, scale 1/K) by maximum likelihood on
  the samples divided by their own mean (a 1-D root of the score equation). This is the shape of
  scipy.stats.gamma.fit(samples, floc=0) (whose MLE scale is mean/K), for any positive sample.
- ``k_eq18``: K = 3/2 (2/3)^((d_max - d_min)/d_mean) from the sample's actual diameters.

Both fits need a positive variable: a gamma has no mass at f <= 0. ``fit_sample`` makes that selection
explicit and counts what it leaves out (tensile normal forces; exact zeros), and ``k_fits`` runs both fits
on it: the fit variable is the POSITIVE part of a sample divided by ITS OWN mean (for a wet normal-force
sample this is the compressive part; dividing it by the whole-sample mean, negatives included, would give a
mean > 1 and bias the mean-1 fit low). For a sample without non-positive values (dry runs) it is the
sample / mean of the pdf, so nothing changes there. ``fit_k_gamma_mle`` refuses non-positive input rather
than dropping it silently.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize, special, stats

from ftmodes.analysis.distributions import bin_edges, density_histogram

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
    """MLE of K for the mean-1 gamma (shape K, scale 1/K) on ``samples / mean(samples)``; all must be > 0.

    Log-likelihood per sample of f = x / <x>: K ln K - ln Gamma(K) + (K-1) <ln f> - K <f>, <f> = 1; its
    K-derivative ln K + 1 - digamma(K) + <ln f> - 1 vanishes at the MLE, i.e. ln K - digamma(K) =
    ln <x> - <ln x>. ln K - digamma(K) falls monotonically from +inf to 0 and ln <x> - <ln x> >= 0 (Jensen),
    so the root is unique. Non-positive or non-finite samples raise ValueError: select the fit sample
    explicitly (``fit_sample``) so that what is left out is counted, not dropped silently.
    NaN for fewer than 2 samples or identical samples.
    """
    x = np.asarray(samples, dtype=float)
    if not np.all(np.isfinite(x) & (x > 0)):
        bad = int(np.sum(~(np.isfinite(x) & (x > 0))))
        raise ValueError(f"fit_k_gamma_mle: {bad} of {x.size} samples are not finite and > 0; "
                         "select the positive part with fits.fit_sample first")
    if x.size < 2:
        return float("nan")
    target = float(np.log(x.mean()) - np.log(x).mean())
    if not target > 0:
        return float("nan")

    def score(k):
        return np.log(k) - special.digamma(k) - target

    lo, hi = K_BOUNDS
    if score(lo) * score(hi) > 0:
        return float("nan")
    return float(optimize.brentq(score, lo, hi, xtol=1e-12, rtol=1e-12))


@dataclass(frozen=True)
class FitSample:
    """The positive part of a sample, normalised by its own mean, and what was left out."""

    normalised: np.ndarray  # positive values / their mean (mean 1)
    mean: float  # mean of the positive values (units of the sample; NaN if none)
    n_fit: int  # positive values used
    n_excluded: int  # values <= 0 (tensile normal forces, zero forces) or non-finite, left out of the fits

    @property
    def fraction_excluded(self) -> float:
        total = self.n_fit + self.n_excluded
        return self.n_excluded / total if total else float("nan")


def fit_sample(samples: np.ndarray) -> FitSample:
    """Select the part of a raw sample the K fits can use: finite values > 0, divided by their own mean."""
    x = np.asarray(samples, dtype=float)
    positive = x[np.isfinite(x) & (x > 0)]
    mean = float(positive.mean()) if positive.size else float("nan")
    return FitSample(normalised=positive / mean if positive.size else positive, mean=mean,
                     n_fit=int(positive.size), n_excluded=int(x.size - positive.size))


def k_fits(samples: np.ndarray, bins: int, value_range: tuple[float, float]) -> dict[str, float]:
    """Both K fits of a raw sample on its positive part (``fit_sample``) and the bookkeeping of that selection.

    K_eq17: least squares of the printed eq 17 on the density of the fit variable (``bins`` equal bins of
    ``value_range``, counts / (n_fit * width)); K_gamma: ``fit_k_gamma_mle``. Returns K_eq17, K_gamma,
    fit_mean (mean of the positive part, sample units), n_fit, n_excluded, fraction_excluded.
    """
    part = fit_sample(samples)
    edges = bin_edges(bins, value_range)
    centers = 0.5 * (edges[:-1] + edges[1:])
    density = density_histogram(part.normalised, bins, value_range)
    return {"K_eq17": fit_k_eq17(centers, density), "K_gamma": fit_k_gamma_mle(part.normalised),
            "fit_mean": part.mean, "n_fit": part.n_fit, "n_excluded": part.n_excluded,
            "fraction_excluded": part.fraction_excluded}


def k_eq18(d_max: float, d_min: float, d_mean: float) -> float:
    """Eq 18: K = 3/2 (2/3)^((d_max - d_min) / d_mean)."""
    return 1.5 * (2.0 / 3.0) ** ((d_max - d_min) / d_mean)
