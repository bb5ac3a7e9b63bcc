"""Which interactions enter the PDFs, the sign of the normal force, and the KS collapse measure."""

from __future__ import annotations

import numpy as np
import pytest

from ftmodes.analysis.collapse import ks_distance, ks_matrix
from ftmodes.analysis.distributions import contact_samples, normalise_by_mean, range_fractions


def test_samples_select_interactions_and_signs():
    kind = np.array([0, 0, 1, 2])  # two contacts, a capillary-only bridge, a wall contact
    overlap = np.array([1e-8, 3e-8, -2e-8, 5e-8])
    branch = np.array([[1.0, 0, 0], [0, 2.0, 0], [0, 0, 3.0], [1.0, 0, 0]])
    force_normal = np.array([[-2.0, 0, 0], [0, -4.0, 0], [0, 0, 0.5], [-9.0, 0, 0]])  # on i
    force_tangential = np.array([[0, 1.0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 7.0]])
    samples = contact_samples(kind, overlap, branch, force_normal, force_tangential)
    np.testing.assert_array_equal(samples["overlap"], [1e-8, 3e-8])  # touching pairs only, no wall
    np.testing.assert_allclose(samples["normal_force"], [2.0, 4.0, -0.5])  # repulsion +, bridge pull -
    np.testing.assert_allclose(samples["tangential_force"], [1.0, 0.0, 0.0])


def test_normalisation_keeps_negatives_in_mean_and_denominator():
    values = np.array([-1.0, 1.0, 2.0, 6.0])
    normalised, mean = normalise_by_mean(values)
    assert mean == 2.0
    np.testing.assert_allclose(normalised, [-0.5, 0.5, 1.0, 3.0])
    assert range_fractions(normalised, (0, 3)) == (0.25, 0.0)


def test_ks_distance_known_values():
    rng = np.random.default_rng(0)
    a = rng.gamma(1.4, 1 / 1.4, 20_000)
    assert ks_distance(a, a) == 0.0
    assert ks_distance(a, a + 10) == 1.0
    b = rng.gamma(1.4, 1 / 1.4, 20_000)
    assert ks_distance(a, b) < 0.02  # same law: ~ sqrt(2/N) scale
    assert ks_distance(a, rng.exponential(1.0, 20_000)) > 0.05
    matrix = ks_matrix([a, b, a + 10])
    np.testing.assert_allclose(matrix, matrix.T)
    assert np.all(np.diag(matrix) == 0)
    assert np.isnan(ks_distance(a, np.array([]))) and matrix[0, 2] == pytest.approx(1.0)
