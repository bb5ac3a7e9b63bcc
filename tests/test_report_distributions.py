"""Closed forms of eq 17/18 and the small statistics the replication table uses."""

import math

import numpy as np
import pytest
from scipy import integrate, stats

from ftmodes.analysis import fits
from ftmodes.report import distributions as dist


@pytest.mark.parametrize("k", [0.7, 1.0, 1.383, 2.0, 3.5])
def test_normalised_eq17_is_a_mean_one_gamma_density(k):
    area = integrate.quad(lambda f: fits.gamma_mean_one_density(f, k), 0, np.inf)[0]
    mean = integrate.quad(lambda f: f * fits.gamma_mean_one_density(f, k), 0, np.inf)[0]
    second = integrate.quad(lambda f: f * f * fits.gamma_mean_one_density(f, k), 0, np.inf)[0]
    assert area == pytest.approx(1.0, rel=1e-7)
    assert mean == pytest.approx(1.0, rel=1e-7)
    assert second - mean ** 2 == pytest.approx(1.0 / k, rel=1e-6)  # gamma(shape K, rate K)
    f = np.linspace(0.05, 4, 50)
    np.testing.assert_allclose(fits.gamma_mean_one_density(f, k), stats.gamma.pdf(f, a=k, scale=1 / k), rtol=1e-10)


@pytest.mark.parametrize("k", [0.7, 1.0, 1.383, 2.0, 3.5])
def test_printed_eq17_integrates_to_gamma_of_k_with_mean_one(k):
    area = integrate.quad(lambda f: fits.eq17_density(f, k), 0, np.inf)[0]
    first = integrate.quad(lambda f: f * fits.eq17_density(f, k), 0, np.inf)[0]
    assert area == pytest.approx(math.gamma(k), rel=1e-7)
    assert first / area == pytest.approx(1.0, rel=1e-7)
    f = np.linspace(0.05, 4, 50)
    np.testing.assert_allclose(fits.eq17_density(f, k), k ** k * f ** (k - 1) * np.exp(-k * f), rtol=1e-12)


def test_printed_eq17_is_a_density_only_for_k_one_and_two():
    for k in (1.0, 2.0):
        assert integrate.quad(lambda f: fits.eq17_density(f, k), 0, np.inf)[0] == pytest.approx(1.0)
    # the narrow PSD's K of eq 18 (1.383): the printed curve holds only Γ(K) ≈ 0.888 of the probability
    k = fits.k_eq18(1.1, 0.9, 1.0)
    assert integrate.quad(lambda f: fits.eq17_density(f, k), 0, np.inf)[0] == pytest.approx(0.8885, abs=1e-3)
    np.testing.assert_allclose(fits.eq17_density(np.array([0.5, 1.0]), 1.0), np.exp([-0.5, -1.0]))


def test_eq18_for_the_papers_psds():
    assert fits.k_eq18(1.1, 0.9, 1.0) == pytest.approx(1.5 * (2 / 3) ** 0.2)
    assert fits.k_eq18(1.5, 0.5, 1.0) == pytest.approx(1.0)  # wide PSD: exponential distribution
    assert fits.k_eq18(1e-5, 1e-5, 2e-5) == pytest.approx(1.5)  # monodisperse
    assert fits.k_eq18(1.1e-5 * 2, 0.9e-5 * 2, 2e-5) == pytest.approx(fits.k_eq18(1.1, 0.9, 1.0))


def _binned(cdf, edges):
    return (cdf(edges[1:]) - cdf(edges[:-1])) / np.diff(edges)


def test_binned_ks_distance_and_weak_fraction_against_closed_forms():
    edges = np.linspace(0, 3, 601)
    a = _binned(lambda x: stats.expon.cdf(x), edges)
    b = _binned(lambda x: stats.expon.cdf(x, scale=0.5), edges)
    x = np.linspace(0, 3, 30001)
    exact = np.max(np.abs(stats.expon.cdf(x) - stats.expon.cdf(x, scale=0.5)))  # = 1/4 at x = ln 2
    assert exact == pytest.approx(0.25, abs=1e-6)
    assert dist.ks_distance_binned(a, b, edges[:-1], edges[1:]) == pytest.approx(exact, abs=2e-3)
    assert dist.ks_distance_binned(a, a, edges[:-1], edges[1:]) == 0.0
    assert dist.fraction_below(a, edges[:-1], edges[1:], 0.5) == pytest.approx(1 - math.exp(-0.5), rel=1e-9)
    # mass below the range (tensile normal forces) counts as weak and starts the CDF
    assert dist.fraction_below(0.9 * a, edges[:-1], edges[1:], 0.5, below_range=0.1) == pytest.approx(
        0.1 + 0.9 * (1 - math.exp(-0.5)), rel=1e-9)
    assert dist.ks_distance_binned(0.9 * a, a, edges[:-1], edges[1:], 0.1, 0.0) == pytest.approx(0.1, abs=1e-3)
    assert dist.fraction_above(a, edges[:-1], edges[1:], 2.0) == pytest.approx(
        math.exp(-2) - math.exp(-3), rel=1e-9)


def _sector_ratio_exact(a, half_width):
    """Axial/horizontal ratio of the sphere density (1 + a P2(cos θ))/(4π) over 30° sectors (quadrature)."""
    density = lambda t: (1 + a * (3 * math.cos(t) ** 2 - 1) / 2) * math.sin(t)  # noqa: E731
    axial = integrate.quad(density, 0, half_width)[0] / (1 - math.cos(half_width))
    lo, hi = math.pi / 2 - half_width, math.pi / 2 + half_width
    horizontal = integrate.quad(density, lo, hi)[0] / (math.cos(lo) - math.cos(hi))
    return axial / horizontal


@pytest.mark.parametrize("a", [0.0, 0.6, -0.8])
def test_axial_to_horizontal_ratio_of_a_known_direction_density(a):
    theta = (np.arange(36) + 0.5) * math.pi / 36
    p = (1 + a * (3 * np.cos(theta) ** 2 - 1) / 2) / (4 * math.pi)
    ratio = dist.axial_to_horizontal_ratio(p, theta)
    assert ratio == pytest.approx(_sector_ratio_exact(a, dist.SECTOR_HALF_WIDTH_RAD), rel=0.02)
    assert (ratio > 1) == (a > 0) and (ratio < 1) == (a < 0)


def test_isotropic_level_recognises_either_normalisation():
    theta = (np.arange(18) + 0.5) * math.pi / 18
    assert dist.isotropic_level(np.full(18, 1 / (4 * math.pi)), theta) == pytest.approx(1 / (4 * math.pi))
    # eq 20 as printed (π sin θ in the denominator) gives 1/(2π) for isotropic directions
    rng = np.random.default_rng(3)
    cos_t = rng.uniform(-1, 1, 200_000)  # isotropic unit vectors
    counts, edges = np.histogram(np.arccos(cos_t), bins=18, range=(0, math.pi))
    p_eq20 = counts / (math.pi * np.sin(theta) * counts.sum() * np.diff(edges))
    assert dist.isotropic_level(p_eq20, theta) == pytest.approx(1 / (2 * math.pi), rel=0.01)
