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
- ``fit_k_gamma_lsq``: the normalised mean-1 gamma density by least squares on the histogram of the same
  variable (the density-fitting counterpart of the MLE; consistent, unlike the printed eq 17).
- ``k_eq18``: K = 3/2 (2/3)^((d_max - d_min)/d_mean) from the sample's actual diameters.

Uncertainty (``bootstrap_k``): percentile bootstrap intervals of all three estimators, resampling contacts
(and, for a pooled critical window, snapshots first, then contacts within each). Every replicate is
normalised by its own mean, as the estimate is; the replicates' fits are vectorised (closed-form Newton
for the MLE, a grid + Gauss-Newton least squares for the two density fits), so 400 replicates of 4e4
contacts take well under a second. ``k_without_weakest`` refits after dropping the weakest fraction.

Both fits need a positive variable: a gamma has no mass at f <= 0. ``fit_sample`` makes that selection
explicit and counts what it leaves out (tensile normal forces; exact zeros), and ``k_fits`` runs both fits
on it: the fit variable is the POSITIVE part of a sample divided by ITS OWN mean (for a wet normal-force
sample this is the compressive part; dividing it by the whole-sample mean, negatives included, would give a
mean > 1 and bias the mean-1 fit low). For a sample without non-positive values (dry runs) it is the
sample / mean of the pdf, so nothing changes there. ``fit_k_gamma_mle`` refuses non-positive input rather
than dropping it silently.
"""

from __future__ import annotations

import functools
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


def _least_squares_k(model, bin_centers: np.ndarray, density: np.ndarray, k0: float) -> float:
    """Least-squares K of ``model(f, K)`` on a histogram (all bins with a finite density, zeros included)."""
    x = np.asarray(bin_centers, dtype=float)
    y = np.asarray(density, dtype=float)
    use = np.isfinite(y) & (x > 0)
    if use.sum() < 2 or not np.any(y[use] > 0):
        return float("nan")
    try:
        (k,), _ = optimize.curve_fit(model, x[use], y[use], p0=[k0], bounds=K_BOUNDS)
    except (RuntimeError, ValueError):
        return float("nan")
    return float(k)


def fit_k_eq17(bin_centers: np.ndarray, density: np.ndarray, k0: float = 1.5) -> float:
    """Least-squares K of the printed eq 17 on a histogram (all bins with a finite density, zeros included)."""
    return _least_squares_k(eq17_density, bin_centers, density, k0)


def fit_k_gamma_lsq(bin_centers: np.ndarray, density: np.ndarray, k0: float = 1.5) -> float:
    """Least-squares K of the normalised mean-1 gamma density (eq 16 form) on a histogram (as fit_k_eq17)."""
    return _least_squares_k(gamma_mean_one_density, bin_centers, density, k0)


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
    ``value_range``, counts / (n_fit * width)); K_gamma: ``fit_k_gamma_mle``; K_gamma_lsq:
    ``fit_k_gamma_lsq`` on the same density. Returns K_eq17, K_gamma, K_gamma_lsq, fit_mean (mean of the positive part, sample units), n_fit, n_excluded, fraction_excluded.
    """
    part = fit_sample(samples)
    edges = bin_edges(bins, value_range)
    centers = 0.5 * (edges[:-1] + edges[1:])
    density = density_histogram(part.normalised, bins, value_range)
    return {"K_eq17": fit_k_eq17(centers, density), "K_gamma": fit_k_gamma_mle(part.normalised),
            "K_gamma_lsq": fit_k_gamma_lsq(centers, density),
            "fit_mean": part.mean, "n_fit": part.n_fit, "n_excluded": part.n_excluded,
            "fraction_excluded": part.fraction_excluded}


def k_eq18(d_max: float, d_min: float, d_mean: float) -> float:
    """Eq 18: K = 3/2 (2/3)^((d_max - d_min) / d_mean)."""
    return 1.5 * (2.0 / 3.0) ** ((d_max - d_min) / d_mean)


# ------------------------------------------------------------------------------------ uncertainty

#: the three estimators of K, by the name of their analysis.nc variable
ESTIMATORS = {
    "K_gamma": "maximum likelihood of the normalised (mean-1) gamma on the positive part / its own mean",
    "K_gamma_lsq": "least squares of the normalised (mean-1) gamma density on the histogram of that variable",
    "K_eq17": "least squares of eq 17 as printed, K^K f^(K-1) exp(-K f), on the same histogram",
}


def k_mle_from_log_ratio(log_ratio: np.ndarray, iterations: int = 8) -> np.ndarray:
    """Vectorised root of ln K - digamma(K) = t (t = ln<x> - <ln x>), the MLE of ``fit_k_gamma_mle``.

    Start: Minka's approximation (3 - t + sqrt((t - 3)^2 + 24 t)) / (12 t), within ~1.5 % everywhere; then
    Newton steps on the convex, decreasing left side (quadratic convergence: 8 steps reach round-off).
    NaN where t <= 0 or not finite.
    """
    t = np.asarray(log_ratio, dtype=float)
    ok = np.isfinite(t) & (t > 0)
    safe = np.where(ok, t, 1.0)
    k = np.clip((3.0 - safe + np.sqrt((safe - 3.0) ** 2 + 24.0 * safe)) / (12.0 * safe), *K_BOUNDS)
    for _ in range(iterations):
        step = (np.log(k) - special.digamma(k) - safe) / (1.0 / k - special.polygamma(1, k))
        k = np.clip(k - step, 0.5 * k, 2.0 * k)  # keeps K > 0 on the rare overshoot
    return np.where(ok, np.clip(k, *K_BOUNDS), np.nan)


#: log-spaced K grid that seeds the vectorised least squares (within K_BOUNDS, the range seen in DEM data)
_K_GRID = np.geomspace(0.05, 50.0, 241)


def _log_density(model: str, x: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ln model, d ln model / dK) of eq 17 as printed ("K_eq17") or the mean-1 gamma ("K_gamma_lsq")."""
    log_x = np.log(x)
    log_m = k * np.log(k) + (k - 1) * log_x - k * x
    d_log = np.log(k) + 1.0 + log_x - x
    if model == "K_gamma_lsq":
        log_m = log_m - special.gammaln(k)
        d_log = d_log - special.digamma(k)
    return log_m, d_log


@functools.lru_cache(maxsize=16)
def _grid_model(model: str, bin_centers: bytes) -> np.ndarray:
    """The model density at every K of _K_GRID (grid x bins), made once per binning: a bootstrap fits ~30
    chunks of replicates on the same bins."""
    x = np.frombuffer(bin_centers, dtype=float)
    grid = np.exp(_log_density(model, x[None, :], _K_GRID[:, None])[0])
    grid.flags.writeable = False
    return grid


def k_lsq_vectorised(model: str, bin_centers: np.ndarray, densities: np.ndarray, iterations: int = 30) -> np.ndarray:
    """Least-squares K of ``model`` ("K_eq17" or "K_gamma_lsq") on each row of ``densities`` (replicates x bins).

    The same objective as ``fit_k_eq17``/``fit_k_gamma_lsq`` (bins with x > 0, squared residuals), solved for
    all rows at once: the best point of a log-spaced grid, then Gauss-Newton steps that are kept only where
    they lower the residual (so each row descends into the grid point's basin).
    """
    x = np.asarray(bin_centers, dtype=float)
    y = np.atleast_2d(np.asarray(densities, dtype=float))
    use = x > 0
    x, y = x[use], y[:, use]
    valid = np.all(np.isfinite(y), axis=1) & np.any(y > 0, axis=1)
    grid_model = _grid_model(model, x.tobytes())  # (grid, bins)
    sse = ((grid_model[None, :, :] - y[:, None, :]) ** 2).sum(axis=2)
    k = _K_GRID[np.argmin(sse, axis=1)]

    def residual(kk):
        log_m, d_log = _log_density(model, x[None, :], kk[:, None])
        m = np.exp(log_m)
        return m - y, m * d_log

    r, jac = residual(k)
    best = (r ** 2).sum(axis=1)
    for _ in range(iterations):
        step = -(r * jac).sum(axis=1) / np.maximum((jac ** 2).sum(axis=1), 1e-300)
        trial = np.clip(k + step, *K_BOUNDS)
        r_new, jac_new = residual(trial)
        sse_new = (r_new ** 2).sum(axis=1)
        better = sse_new < best
        if not better.any():  # every row has converged: the steps left would repeat this one
            break
        k = np.where(better, trial, k)
        r = np.where(better[:, None], r_new, r)
        jac = np.where(better[:, None], jac_new, jac)
        best = np.where(better, sse_new, best)
    return np.where(valid, k, np.nan)


def _replicate_statistics(blocks: list[np.ndarray], choice: np.ndarray, rng: np.random.Generator,
                          edges: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per replicate: (n, sum of ln x, histogram counts) of the pooled resample.

    ``choice`` (replicates x slots): the block drawn for each slot. Each slot's block is resampled with
    replacement to its own size and divided by its own resample mean (as every estimate normalises), so the
    pooled mean is exactly 1 and only n, sum ln x and the counts are needed. Replicates that drew the same
    block in a slot are drawn together (one (count, n) index array per block and slot).
    """
    n_rep, n_slots = choice.shape
    bins = len(edges) - 1
    lo, width = edges[0], edges[1] - edges[0]
    n = np.zeros(n_rep)
    sum_log = np.zeros(n_rep)
    counts = np.zeros((n_rep, bins))
    for slot in range(n_slots):
        for block, values in enumerate(blocks):
            rows = np.flatnonzero(choice[:, slot] == block)
            if rows.size == 0:
                continue
            x = values[rng.integers(0, values.size, size=(rows.size, values.size))]
            x /= x.mean(axis=1, keepdims=True)
            n[rows] += values.size
            sum_log[rows] += np.log(x).sum(axis=1)
            index = np.floor((x - lo) / width).astype(np.int64)
            inside = (index >= 0) & (index < bins)
            flat = (np.arange(rows.size)[:, None] * bins + index)[inside]
            counts[rows] += np.bincount(flat, minlength=rows.size * bins).reshape(rows.size, bins)
    return n, sum_log, counts


def k_estimates(blocks: list[np.ndarray], bins: int, value_range: tuple[float, float]) -> dict[str, float]:
    """The three estimators on the pooled blocks, each block (positive, finite values) / its own mean."""
    pooled = np.concatenate([b / b.mean() for b in blocks]) if blocks else np.array([])
    if pooled.size < 2:
        return {name: float("nan") for name in ESTIMATORS}
    edges = bin_edges(bins, value_range)
    centers = 0.5 * (edges[:-1] + edges[1:])
    density = density_histogram(pooled, bins, value_range)
    return {"K_gamma": fit_k_gamma_mle(pooled), "K_gamma_lsq": fit_k_gamma_lsq(centers, density),
            "K_eq17": fit_k_eq17(centers, density)}


def bootstrap_k(blocks: list[np.ndarray], bins: int, value_range: tuple[float, float], replicates: int,
                rng: np.random.Generator, confidence: float = 0.95, resample_blocks: bool | None = None,
                chunk: int = 25) -> dict[str, tuple[float, float]]:
    """Percentile bootstrap intervals of the three K estimators of the pooled ``blocks``.

    ``blocks``: positive, finite samples (one per snapshot; raw units, each is normalised by its own mean).
    One block: the contacts are resampled. Several (a critical window): the snapshots are resampled with
    replacement first (``resample_blocks``, default: when there are several), then the contacts of each.
    Returns {estimator: (low, high)} at ``confidence``; NaN when fewer than 2 values or replicates fail.
    """
    blocks = [np.asarray(b, dtype=float) for b in blocks if np.asarray(b).size > 0]
    nan = {name: (float("nan"), float("nan")) for name in ESTIMATORS}
    if not blocks or sum(b.size for b in blocks) < 2 or replicates < 2:
        return nan
    if any(np.any(~np.isfinite(b) | (b <= 0)) for b in blocks):
        raise ValueError("bootstrap_k: blocks must hold finite values > 0 (select them with fit_sample)")
    resample_blocks = len(blocks) > 1 if resample_blocks is None else resample_blocks
    edges = bin_edges(bins, value_range)
    centers = 0.5 * (edges[:-1] + edges[1:])
    estimates = {name: [] for name in ESTIMATORS}
    for start in range(0, replicates, chunk):
        size = min(chunk, replicates - start)
        if resample_blocks:
            choice = rng.integers(0, len(blocks), size=(size, len(blocks)))
        else:
            choice = np.tile(np.arange(len(blocks)), (size, 1))
        n, sum_log, counts = _replicate_statistics(blocks, choice, rng, edges)
        # pooled mean is 1: ln<x> - <ln x> = -<ln x>
        estimates["K_gamma"].append(k_mle_from_log_ratio(-sum_log / n))
        density = counts / (n[:, None] * np.diff(edges)[None, :])
        for name in ("K_gamma_lsq", "K_eq17"):
            estimates[name].append(k_lsq_vectorised(name, centers, density))
    tail = 0.5 * (1.0 - confidence)
    out = {}
    for name, parts in estimates.items():
        values = np.concatenate(parts)
        values = values[np.isfinite(values)]
        out[name] = ((float(np.quantile(values, tail)), float(np.quantile(values, 1.0 - tail)))
                     if values.size >= 2 else (float("nan"), float("nan")))
    return out


def k_without_weakest(blocks: list[np.ndarray], bins: int, value_range: tuple[float, float],
                      fraction: float) -> dict[str, float]:
    """The three estimators after dropping the weakest ``fraction`` of each block (values below its
    ``fraction`` quantile), each block renormalised by the mean of what is left: the sensitivity of K to the
    weakest contacts, which dominate <ln x> and so the MLE."""
    kept = []
    for block in blocks:
        block = np.asarray(block, dtype=float)
        if block.size:
            kept.append(block[block >= np.quantile(block, fraction)] if fraction > 0 else block)
    return k_estimates(kept, bins, value_range)
