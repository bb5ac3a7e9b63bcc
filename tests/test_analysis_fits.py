"""K fits with known answers: MLE on gamma samples, the printed eq 17 on true gamma data, eq 18."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate, optimize, special, stats

from ftmodes.analysis.distributions import bin_edges, density_histogram
from ftmodes.analysis.fits import (eq17_density, fit_k_eq17, fit_k_gamma_mle, fit_sample, gamma_mean_one_density,
                                   k_eq18, k_fits)

EDGES = bin_edges(60, (0.0, 3.0))
CENTERS = 0.5 * (EDGES[:-1] + EDGES[1:])


def gamma_sample(k, n=100_000, seed=0):
    return np.random.default_rng(seed).gamma(shape=k, scale=1.0 / k, size=n)


@pytest.mark.parametrize("k", [0.8, 1.0, 1.383, 2.0, 4.0])
def test_mle_recovers_shape_within_two_percent(k):
    estimate = fit_k_gamma_mle(gamma_sample(k))
    assert abs(estimate / k - 1) < 0.02


def test_mle_matches_scipy_gamma_fit_on_mean_one_samples():
    samples = gamma_sample(1.7, n=20_000, seed=3)
    samples /= samples.mean()  # normalised by the sample mean, as the analysis does
    shape, loc, scale = stats.gamma.fit(samples, floc=0)
    assert fit_k_gamma_mle(samples) == pytest.approx(shape, rel=1e-4)
    assert scale == pytest.approx(1 / shape, rel=1e-4)  # mean-1: the scale is 1/K at the MLE


def test_mle_refuses_non_positive_values_instead_of_dropping_them():
    samples = gamma_sample(2.0, n=50_000, seed=4)
    for bad in (-np.abs(samples[:500]), np.zeros(100), np.array([np.nan])):
        with pytest.raises(ValueError, match="fit_sample"):
            fit_k_gamma_mle(np.concatenate([samples, bad]))


def test_mle_is_scale_free_and_equals_scipy_shape():
    """K is a shape: the same for forces in N, normalised forces, or a part normalised by another mean."""
    samples = gamma_sample(1.383, n=20_000, seed=8)
    shape, _, _ = stats.gamma.fit(samples * 3.7e-4, floc=0)
    for scale in (1.0, 3.7e-4, 1 / 0.8):
        assert fit_k_gamma_mle(samples * scale) == pytest.approx(shape, rel=1e-4)


def test_fit_sample_counts_what_it_leaves_out():
    values = np.array([-2.0, 0.0, 1.0, 3.0, -0.5, 2.0])
    part = fit_sample(values)
    np.testing.assert_allclose(part.normalised, [0.5, 1.5, 1.0])  # positive part / its own mean (2)
    assert (part.mean, part.n_fit, part.n_excluded) == (2.0, 3, 3)
    assert part.fraction_excluded == 0.5
    empty = fit_sample(np.array([-1.0]))
    assert empty.n_fit == 0 and np.isnan(empty.mean) and empty.fraction_excluded == 1.0


@pytest.mark.parametrize("k", [1.0, 1.383, 2.5])
def test_k_fits_on_a_sample_with_a_tensile_block_recover_k_of_the_compressive_part(k):
    """A block of negative values (and exact zeros) changes neither fit: both see the positive part only."""
    compressive = gamma_sample(k, seed=9) * 0.02  # newtons
    rng = np.random.default_rng(10)
    tensile = -rng.uniform(1e-4, 5e-3, 30_000)
    mixed = rng.permutation(np.concatenate([compressive, tensile, np.zeros(50)]))
    fits, pure = k_fits(mixed, 60, (0.0, 3.0)), k_fits(compressive, 60, (0.0, 3.0))
    assert abs(fits["K_gamma"] / k - 1) < 0.02
    assert fits["K_gamma"] == pytest.approx(pure["K_gamma"], rel=1e-12)
    assert fits["K_eq17"] == pytest.approx(pure["K_eq17"], rel=1e-9)
    assert fits["n_fit"] == compressive.size and fits["n_excluded"] == 30_050
    assert fits["fraction_excluded"] == pytest.approx(30_050 / mixed.size, rel=1e-15)
    assert fits["fit_mean"] == pytest.approx(compressive.mean(), rel=1e-12)
    # the normalisation matters: the positive part / the WHOLE-sample mean (negatives included) has a mean
    # > 1, and a mean-1 gamma MLE on it (scale tied to 1/K, the score solved here independently) is biased low
    assert mean_one_gamma_mle(compressive / mixed.mean()) < 0.95 * k


def mean_one_gamma_mle(f):
    """K maximising sum log gamma.pdf(f; K, scale=1/K) without renormalising f (a second implementation)."""
    mean_log, mean = np.mean(np.log(f)), np.mean(f)
    return optimize.brentq(lambda k: np.log(k) + 1 - special.digamma(k) + mean_log - mean, 1e-3, 1e3)


def test_printed_eq17_integrates_to_gamma_k():
    for k in (0.9, 1.383, 3.0):
        total, _ = integrate.quad(lambda f: eq17_density(f, k), 0, np.inf)
        assert total == pytest.approx(special.gamma(k), rel=1e-6)
        normalised, _ = integrate.quad(lambda f: gamma_mean_one_density(f, k), 0, np.inf)
        assert normalised == pytest.approx(1.0, rel=1e-6)


@pytest.mark.parametrize("k", [1.0, 2.0])
def test_eq17_lsq_recovers_k_where_gamma_k_is_one(k):
    pdf = density_histogram(gamma_sample(k, seed=5), 60, (0.0, 3.0))
    assert abs(fit_k_eq17(CENTERS, pdf) / k - 1) < 0.02


@pytest.mark.parametrize("k, printed_fit", [(1.383, 1.350), (1.5, 1.609), (3.0, 2.201)])
def test_eq17_lsq_on_true_gamma_data_is_biased_as_documented(k, printed_fit):
    """Gamma(K) != 1: the printed eq 17 fit lands on the documented, different K (here from 1e5 samples)."""
    pdf = density_histogram(gamma_sample(k, seed=6), 60, (0.0, 3.0))
    estimate = fit_k_eq17(CENTERS, pdf)
    assert estimate == pytest.approx(printed_fit, rel=0.02)
    assert abs(estimate - k) > 0.02
    # the noise-free binned density gives the same answer: the bias is the formula's, not the sample's
    exact = np.diff(stats.gamma.cdf(EDGES, a=k, scale=1 / k)) / np.diff(EDGES)
    assert fit_k_eq17(CENTERS, exact) == pytest.approx(printed_fit, rel=2e-3)


def test_eq18_values():
    assert k_eq18(1.1, 0.9, 1.0) == pytest.approx(1.5 * (2 / 3) ** 0.2)  # narrow: 1.383
    assert k_eq18(1.5, 0.5, 1.0) == pytest.approx(1.0)  # wide: exponential distribution
    assert k_eq18(2e-5, 2e-5, 2e-5) == 1.5  # mono-sized
    assert k_eq18(33e-6, 11e-6, 22e-6) == pytest.approx(1.0)  # scale-free


def test_density_integrates_to_fraction_in_range():
    rng = np.random.default_rng(7)
    samples = np.concatenate([rng.normal(1, 0.8, 30_000), rng.uniform(3.5, 5, 5_000)])
    pdf = density_histogram(samples, 60, (0.0, 3.0))
    inside = np.mean((samples >= 0) & (samples <= 3))
    assert np.sum(pdf * np.diff(EDGES)) == pytest.approx(inside, rel=1e-12)
    full = density_histogram(rng.uniform(0, 3, 1000), 60, (0.0, 3.0))
    assert np.sum(full * np.diff(EDGES)) == pytest.approx(1.0)
