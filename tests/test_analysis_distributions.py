"""Which interactions enter the PDFs, the sign of the normal force, and the KS collapse measure."""

from __future__ import annotations

import numpy as np
import pytest

from ftmodes.analysis.collapse import ks_distance, ks_matrix
from ftmodes.analysis.distributions import (contact_samples, interaction_forces, normalise_by_mean, particle_pairs,
                                            range_fractions, solid_contacts, tensile_fraction)
from ftmodes.analysis.fits import fit_k_gamma_mle
from ftmodes.analysis.run import state_statistics


def test_samples_select_interactions_and_signs():
    kind = np.array([0, 0, 1, 2])  # two contacts, a capillary-only bridge, a wall contact
    overlap = np.array([1e-8, 3e-8, -2e-8, 5e-8])
    branch = np.array([[1.0, 0, 0], [0, 2.0, 0], [0, 0, 3.0], [1.0, 0, 0]])
    force_normal = np.array([[-2.0, 0, 0], [0, -4.0, 0], [0, 0, 0.5], [-9.0, 0, 0]])  # on i
    force_tangential = np.array([[0, 1.0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 7.0]])
    samples = contact_samples(kind, overlap, branch, force_normal, force_tangential)
    np.testing.assert_array_equal(samples["overlap"], [1e-8, 3e-8])  # touching pairs only, no wall
    np.testing.assert_allclose(samples["normal_force"], [2.0, 4.0, -0.5])  # repulsion +, bridge pull -
    np.testing.assert_allclose(samples["tangential_force"], [1.0, 0.0])  # solid contacts only: no bridge
    np.testing.assert_array_equal(particle_pairs(kind), [True, True, True, False])
    np.testing.assert_array_equal(solid_contacts(kind, overlap), [True, True, False, False])
    assert tensile_fraction(samples["normal_force"]) == pytest.approx(1 / 3)


def test_solid_contact_is_decided_by_the_overlap_not_by_magnitudes():
    """delta > 0 (LIGGGHTS' r < r_i + r_j) is the criterion: a gap of any size is no contact, a tiny overlap is."""
    kind = np.array([0, 1, 1, 0])
    overlap = np.array([1e-15, 0.0, -1e-15, 2e-8])
    np.testing.assert_array_equal(solid_contacts(kind, overlap), [True, False, False, True])


def synthetic_wet_contacts(k_normal, k_tangential, n_compressive, n_tensile_contacts, n_bridges, seed=0):
    """Interactions of a wet snapshot with known laws, in the layout of contacts.nc (force on particle i).

    Solid contacts (overlap > 0): n_compressive with Fn ~ gamma(k_normal) and n_tensile_contacts whose capillary
    pull beats the Hertz push (Fn < 0); all with Ft ~ gamma(k_tangential). Capillary-only bridges (overlap < 0):
    Fn = -capillary force, tangential 1e-20 N (the round-off seen in the dumps). Plus wall contacts.
    """
    rng = np.random.default_rng(seed)
    n_solid = n_compressive + n_tensile_contacts
    n_walls = 2_000
    n = n_solid + n_bridges + n_walls
    kind = np.concatenate([np.zeros(n_solid), np.ones(n_bridges), np.full(n_walls, 2)]).astype(np.int8)
    overlap = np.concatenate([rng.uniform(1e-9, 1e-7, n_solid), -rng.uniform(1e-9, 2e-6, n_bridges),
                              rng.uniform(1e-9, 1e-7, n_walls)])
    normal_magnitude = np.concatenate([rng.gamma(k_normal, 2e-3 / k_normal, n_compressive),  # N, mean 2 mN
                                       -rng.uniform(1e-5, 4e-4, n_tensile_contacts),
                                       -rng.uniform(1e-5, 4e-4, n_bridges),
                                       rng.gamma(2.0, 0.05, n_walls)])  # large wall forces, never in the PDFs
    tangential_magnitude = np.concatenate([rng.gamma(k_tangential, 5e-4 / k_tangential, n_solid),
                                           np.full(n_bridges, 1e-20), rng.gamma(2.0, 0.05, n_walls)])
    branch = rng.normal(size=(n, 3)) * rng.uniform(1e-5, 3e-5, (n, 1))
    unit = branch / np.linalg.norm(branch, axis=1, keepdims=True)
    perpendicular = np.cross(unit, rng.normal(size=(n, 3)))
    perpendicular /= np.linalg.norm(perpendicular, axis=1, keepdims=True)
    return {"kind": kind, "overlap": overlap, "branch": branch,
            "force_normal": -normal_magnitude[:, None] * unit,  # repulsion pushes i away from j: -n
            "force_tangential": tangential_magnitude[:, None] * perpendicular}


def test_wet_contact_set_recovers_k_and_reports_the_tensile_fraction():
    k_normal, k_tangential = 1.383, 1.1
    n_compressive, n_tensile, n_bridges = 100_000, 3_000, 40_000
    contact = synthetic_wet_contacts(k_normal, k_tangential, n_compressive, n_tensile, n_bridges)
    raw = contact_samples(contact["kind"], contact["overlap"], contact["branch"], contact["force_normal"],
                          contact["force_tangential"])
    raw["normal_force_elastic"] = raw["normal_force"]  # no dashpot part in this set
    bootstrap = {"seed": 1, "replicates": 20, "confidence": 0.95, "weak_fraction": 0.01}
    stats_ = state_statistics(raw, 60, (0.0, 3.0), bootstrap, (0,))
    normal, tangential = stats_["normal_force"], stats_["tangential_force"]
    assert abs(normal["K_gamma"] / k_normal - 1) < 0.02
    assert abs(tangential["K_gamma"] / k_tangential - 1) < 0.02
    expected_tensile = (n_tensile + n_bridges) / (n_compressive + n_tensile + n_bridges)
    assert stats_["tensile_fraction"] == expected_tensile
    assert normal["fraction_excluded"] == expected_tensile and normal["n_fit"] == n_compressive
    # every particle-particle interaction is in the normal-force pdf; the tensile ones below its range
    assert normal["n"] == n_compressive + n_tensile + n_bridges
    assert normal["below"] == pytest.approx(expected_tensile, rel=1e-12)
    width = 3.0 / 60
    assert np.sum(normal["pdf"]) * width == pytest.approx(1 - normal["below"] - normal["above"], rel=1e-12)
    # Ft and overlaps: solid contacts only (bridges are out by the contact criterion), nothing else excluded
    assert tangential["n"] == tangential["n_fit"] == n_compressive + n_tensile
    assert tangential["fraction_excluded"] == 0.0
    assert stats_["overlap"]["n"] == n_compressive + n_tensile
    # the artefact this guards against: the bridges' ~1e-20 N tangential round-off passes an "f > 0" filter and
    # the MLE of K collapses
    pairs = contact["kind"] != 2
    _, all_pairs_ft = interaction_forces(contact["branch"][pairs],
                                         contact["force_normal"][pairs] + contact["force_tangential"][pairs])
    passes_old_filter = all_pairs_ft[all_pairs_ft > 0]
    assert np.sum(passes_old_filter < 1e-15) > n_bridges // 2  # round-off of removing the normal part
    assert fit_k_gamma_mle(passes_old_filter) < 0.5 * k_tangential


def test_normalisation_keeps_negatives_in_mean_and_denominator():
    values = np.array([-1.0, 1.0, 2.0, 6.0])
    normalised, mean = normalise_by_mean(values)
    assert mean == 2.0
    np.testing.assert_allclose(normalised, [-0.5, 0.5, 1.0, 3.0])
    assert range_fractions(normalised, (0, 3)) == (0.25, 0.0)
    # a non-positive mean (pull dominates) has no meaningful normalised axis
    normalised, mean = normalise_by_mean(np.array([-3.0, 1.0]))
    assert mean == -1.0 and np.all(np.isnan(normalised))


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
