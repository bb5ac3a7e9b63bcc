"""Closed forms of the paper's force distributions and small statistics on binned PDFs and P(θ).

The laws themselves (eq 17 as printed and normalised, eq 18) live in ``ftmodes.analysis.fits``. Eq 17 is
printed as P(f) = K^K f^(K−1) exp(−K f). That is the gamma density of shape K and rate K
(mean 1, as a normalised force must have) *without* its 1/Γ(K): ∫₀^∞ P df = Γ(K), which is 1 only
for K = 1 and K = 2 (eq 16, the q-model of Liu et al., carries the 1/(C−1)!). The figures draw both
curves; the mean ∫ f P df / ∫ P df is 1 for either.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import polygamma


def bin_widths(bin_lower, bin_upper) -> np.ndarray:
    return np.asarray(bin_upper, dtype=float) - np.asarray(bin_lower, dtype=float)


def binned_cdf(pdf, bin_lower, bin_upper) -> np.ndarray:
    """CDF at the bin upper edges from a binned density (not renormalised: mass above the range stays out)."""
    return np.cumsum(np.nan_to_num(np.asarray(pdf, dtype=float)) * bin_widths(bin_lower, bin_upper), axis=-1)


def ks_distance_binned(pdf_a, pdf_b, bin_lower, bin_upper, below_a: float = 0.0, below_b: float = 0.0) -> float:
    """Kolmogorov–Smirnov distance max |CDF_a − CDF_b| between two binned densities on the same bins.

    ``below_*``: probability below the first bin (tensile normal forces, when the density is normalised by
    the whole sample); it starts each CDF. Resolution: one bin (the exact KS of the samples may be larger).
    """
    below_a, below_b = (0.0 if not np.isfinite(b) else float(b) for b in (below_a, below_b))
    cdf_a = below_a + binned_cdf(pdf_a, bin_lower, bin_upper)
    cdf_b = below_b + binned_cdf(pdf_b, bin_lower, bin_upper)
    return float(max(abs(below_a - below_b), np.max(np.abs(cdf_a - cdf_b))))


def fraction_below(pdf, bin_lower, bin_upper, threshold: float, below_range: float = 0.0) -> float:
    """Probability of a normalised value below ``threshold`` (bins wholly below it; use a bin edge).

    ``below_range``: the probability below the first bin (negative normal forces), added in.
    """
    upper = np.asarray(bin_upper, dtype=float)
    mask = upper <= threshold + 1e-9 * max(1.0, abs(threshold))
    mass = np.nan_to_num(np.asarray(pdf, dtype=float)) * bin_widths(bin_lower, bin_upper)
    extra = float(below_range) if np.isfinite(below_range) else 0.0
    return float(np.sum(mass[..., mask], axis=-1)) + extra


#: a "weak" force is below half the mean (paper 4.2)
WEAK_FORCE = 0.5


def weak_fraction(cond, state: str, quantity: str, threshold: float = WEAK_FORCE) -> float:
    """Seed-mean share of ``quantity`` below ``threshold`` × its mean in a ``data.Condition`` (NaN without a
    PDF); tensile (negative) normal forces lie below the histogram range but are weak forces too."""
    pdf = None if cond is None else cond.mean_pdf(state, quantity)
    if pdf is None:
        return math.nan
    lower, upper, _, mean, _, _ = pdf
    return fraction_below(mean, lower, upper, threshold, cond.below_range(state, quantity))


def fraction_above(pdf, bin_lower, bin_upper, threshold: float) -> float:
    """Probability of a normalised value above ``threshold`` within the binned range."""
    lower = np.asarray(bin_lower, dtype=float)
    mask = lower >= threshold - 1e-9 * max(1.0, abs(threshold))
    mass = np.nan_to_num(np.asarray(pdf, dtype=float)) * bin_widths(bin_lower, bin_upper)
    return float(np.sum(mass[..., mask], axis=-1))


# ------------------------------------------------------------------------------------------- P(θ)

#: half-width of the axial and horizontal sectors compared by :func:`axial_to_horizontal_ratio` (30°)
SECTOR_HALF_WIDTH_RAD = math.pi / 6


def isotropic_level(p_theta, theta_center) -> float:
    """The constant P an isotropic set of directions has under the same normalisation as ``p_theta``.

    For a density on the unit sphere this is 1/(4π); eq 20 as printed (π sinθ instead of 2π sinθ)
    gives 1/(2π). Computed as Σ P sinθ Δθ / Σ sinθ Δθ so that either normalisation is recognised.
    """
    p = np.asarray(p_theta, dtype=float)
    weights = np.sin(np.asarray(theta_center, dtype=float))
    ok = np.isfinite(p)
    if not ok.any():
        return math.nan
    return float(np.sum(p[ok] * weights[ok]) / np.sum(weights[ok]))


def axial_to_horizontal_ratio(p_theta, theta_center, half_width: float = SECTOR_HALF_WIDTH_RAD) -> float:
    """Solid-angle-weighted mean P within ``half_width`` of the z axis (θ≈0, π) over that near θ=π/2.

    > 1: directions concentrated along the loading axis; < 1: in the horizontal plane. The sin θ weight
    is the solid angle of each band, so the ratio is that of direction counts per solid angle.
    """
    p = np.asarray(p_theta, dtype=float)
    theta = np.asarray(theta_center, dtype=float)
    weights = np.sin(theta)
    axial = (np.minimum(theta, math.pi - theta) <= half_width) & np.isfinite(p)
    horizontal = (np.abs(theta - math.pi / 2) <= half_width) & np.isfinite(p)
    if not axial.any() or not horizontal.any():
        return math.nan
    mean_axial = np.sum(p[axial] * weights[axial]) / np.sum(weights[axial])
    mean_horizontal = np.sum(p[horizontal] * weights[horizontal]) / np.sum(weights[horizontal])
    if mean_horizontal <= 0:
        return math.inf if mean_axial > 0 else math.nan
    return float(mean_axial / mean_horizontal)


# ------------------------------------------------------------------------------ sampling noise
# Standard errors that a small RVE makes large; the replication table calls a claim only beyond them.

#: c(α) of the asymptotic two-sample Kolmogorov–Smirnov test at α = 0.05
KS_C_ALPHA_05 = 1.358


def ks_noise_floor(n_a: float, n_b: float) -> float:
    """KS distance two samples of sizes n_a, n_b drawn from ONE distribution exceed with 5 % probability:
    c(0.05) sqrt((n_a + n_b)/(n_a n_b)). NaN when a size is unknown (0)."""
    if not (n_a > 0 and n_b > 0):
        return math.nan
    return KS_C_ALPHA_05 * math.sqrt((n_a + n_b) / (n_a * n_b))


#: a difference counts only beyond this many standard errors of sampling noise (where one can be estimated);
#: closer than that it is not resolved (the replication table's "inconclusive"; its package docstring says why)
NOISE_SIGMAS = 2.0


def combine_sigmas(*sigmas: float) -> float:
    """σ of a sum/difference of independent terms (NaN when any is unknown)."""
    values = [float(v) for v in sigmas]
    if not values or not all(math.isfinite(v) for v in values):
        return math.nan
    return math.sqrt(sum(v * v for v in values))


def mean_sigma(sigmas) -> float:
    """σ of the mean of independent estimates with these σ."""
    sigmas = list(sigmas)
    return combine_sigmas(*sigmas) / len(sigmas) if sigmas else math.nan


def fraction_sigma(fraction: float, n: float) -> float:
    """Binomial standard error of a fraction estimated from n samples (NaN when n is unknown)."""
    if not (n > 0) or not math.isfinite(fraction):
        return math.nan
    p = min(max(fraction, 0.0), 1.0)
    return math.sqrt(p * (1.0 - p) / n)


def gamma_k_stderr(k: float, n: float) -> float:
    """Standard error of the maximum-likelihood shape K of the mean-1 gamma density from n samples.

    Per sample, ∂²/∂K² [K ln K − ln Γ(K) + (K−1) ln f − K f] = 1/K − ψ'(K), so the Fisher information is
    ψ'(K) − 1/K (> 0 for every K > 0) and SE = 1/sqrt(n (ψ'(K) − 1/K)).
    """
    if not (n > 0 and math.isfinite(k) and k > 0):
        return math.nan
    information = float(polygamma(1, k)) - 1.0 / k
    return 1.0 / math.sqrt(n * information) if information > 0 else math.nan


def window_mean_sigma(values) -> float:
    """Standard error of the mean of a serially correlated series (a macro variable over the critical
    window): residual standard deviation about its linear trend, over sqrt of the effective sample size
    n (1 − ρ₁)/(1 + ρ₁) of an AR(1) process with the residuals' lag-1 autocorrelation ρ₁ (≥ 1 sample)."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    n = values.size
    if n < 4:
        return math.nan
    x = np.arange(n, dtype=float)
    residual = values - np.polyval(np.polyfit(x, values, 1), x)
    sd = float(residual.std(ddof=2))
    if sd == 0:
        return 0.0
    rho = float(np.corrcoef(residual[:-1], residual[1:])[0, 1])
    rho = min(max(rho, 0.0), 0.999) if math.isfinite(rho) else 0.0
    n_eff = max(1.0, n * (1.0 - rho) / (1.0 + rho))
    return sd / math.sqrt(n_eff)


def axial_to_horizontal_ratio_sigma(p_theta, theta_center, n_particles: float,
                                    half_width: float = SECTOR_HALF_WIDTH_RAD) -> float:
    """Poisson standard error of :func:`axial_to_horizontal_ratio` for ``n_particles`` particles.

    The P(θ) of eq 20 counts both ±v of each particle, so a sector symmetric about the equator holds two
    directions per particle: its particle count is P·Ω·N/2 summed over its bands (Ω: band solid angle,
    N = 2·n_particles). σ(ratio)/ratio = sqrt(1/n_axial + 1/n_horizontal).
    """
    p = np.asarray(p_theta, dtype=float)
    theta = np.asarray(theta_center, dtype=float)
    if not (n_particles > 0) or theta.size == 0:
        return math.nan
    half_bin = 0.5 * math.pi / theta.size  # equal bins on [0, π]
    omega = 2 * np.pi * (np.cos(theta - half_bin) - np.cos(theta + half_bin))
    particles = np.nan_to_num(p) * omega * n_particles  # = directions / 2
    axial = np.minimum(theta, math.pi - theta) <= half_width
    horizontal = np.abs(theta - math.pi / 2) <= half_width
    n_axial, n_horizontal = float(particles[axial].sum()), float(particles[horizontal].sum())
    ratio = axial_to_horizontal_ratio(p, theta, half_width)
    if n_axial <= 0 or n_horizontal <= 0 or not math.isfinite(ratio):
        return math.nan
    return ratio * math.sqrt(1.0 / n_axial + 1.0 / n_horizontal)
