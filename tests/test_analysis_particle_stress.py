"""Eq 19 particle stress tensors and eq 20 direction densities against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from ftmodes.analysis.particle_stress import (direction_density, major_principal_directions, mean_stress,
                                              particle_stress_tensors)

R, F = 1e-5, 2e-3


def test_two_opposite_forces_along_z():
    """Particle 0 squeezed between 1 (above) and 2 (below): sigma_zz = 3 (2 F R) / (4 pi R^3)."""
    branch = np.array([[0, 0, 2 * R], [0, 0, 2 * R]])  # (0 -> 1) and (2 -> 0)
    force_on_i = np.array([[0, 0, -F], [0, 0, -F]])  # 0 pushed down by 1; 2 pushed down by 0
    sigma = particle_stress_tensors(3, [0, 2], [1, 0], branch, force_on_i, np.full(3, R))
    expected = np.zeros((3, 3))
    expected[2, 2] = 3 * (2 * F * R) / (4 * np.pi * R**3)
    np.testing.assert_allclose(sigma[0], expected, rtol=1e-12, atol=1e-12 * expected[2, 2])
    assert mean_stress(sigma)[0] > 0  # compression positive
    directions, sign = major_principal_directions(sigma)
    assert sign[0] == 1 and abs(directions[0, 2]) == pytest.approx(1.0)


def test_unequal_radii_each_use_their_own_radius():
    r1, r2 = 1e-5, 2e-5
    sigma = particle_stress_tensors(2, [0], [1], np.array([[r1 + r2, 0, 0]]), np.array([[-F, 0, 0]]),
                                    np.array([r1, r2]))
    assert sigma[0, 0, 0] == pytest.approx(3 * F * r1 / (4 * np.pi * r1**3))
    assert sigma[1, 0, 0] == pytest.approx(3 * F * r2 / (4 * np.pi * r2**3))


def test_hydrostatic_set_gives_isotropic_tensor():
    """12 icosahedron contacts pressing inward with F: sigma = (12 F / (4 pi R^2)) I = pressure I."""
    phi = (1 + 5**0.5) / 2
    vertices = np.array([[0, s1, s2 * phi] for s1 in (-1, 1) for s2 in (-1, 1)], dtype=float)
    vertices = np.concatenate([vertices, np.roll(vertices, 1, axis=1), np.roll(vertices, 2, axis=1)])
    outward = vertices / np.linalg.norm(vertices, axis=1, keepdims=True)
    # wall contacts (index_j = -1): branch = contact point - centre, force on the particle inward
    sigma = particle_stress_tensors(1, np.zeros(12, int), np.full(12, -1), R * outward, -F * outward, [R])
    pressure = 12 * F / (4 * np.pi * R**2)  # total force over the surface area
    np.testing.assert_allclose(sigma[0], pressure * np.eye(3), rtol=1e-12, atol=1e-12 * pressure)


def test_capillary_bridge_is_tensile_with_horizontal_major_direction():
    """Particle 0 pulled by bridges towards +x and -x neighbours (gap, attractive force)."""
    branch = np.array([[2.1 * R, 0, 0], [2.1 * R, 0, 0]])  # (0 -> 1), (2 -> 0)
    force_on_i = np.array([[F, 0, 0], [F, 0, 0]])  # 0 pulled towards 1 (+x); 2 pulled towards 0 (+x)
    sigma = particle_stress_tensors(3, [0, 2], [1, 0], branch, force_on_i, np.full(3, R))
    assert sigma[0, 0, 0] == pytest.approx(-3 * 2 * F / (4 * np.pi * R**2))
    directions, sign = major_principal_directions(sigma)
    assert sign[0] == -1 and abs(directions[0, 0]) == pytest.approx(1.0)


def test_unloaded_particle_has_no_direction():
    sigma = particle_stress_tensors(2, [0], [-1], np.array([[0, 0, -R]]), np.array([[0, 0, F]]), [R, R])
    directions, sign = major_principal_directions(sigma)
    assert sign.tolist() == [1, 0] and np.isnan(directions[1]).all()


def random_unit_vectors(n, seed=0, stretch=(1.0, 1.0, 1.0)):
    v = np.random.default_rng(seed).normal(size=(n, 3)) * np.asarray(stretch)
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def binomial_sigma(n_particles, edges):
    """Std of P_k for isotropic directions: N_k (v or -v in bin k) ~ Binomial(M, q_k), q_k = 2 Omega_k/(4 pi)."""
    omega = 2 * np.pi * (np.cos(edges[:-1]) - np.cos(edges[1:]))
    q = 2 * omega / (4 * np.pi)
    return np.sqrt(n_particles * q * (1 - q)) / (2 * n_particles * omega)


def test_isotropic_directions_give_one_over_four_pi():
    n = 20_000
    density, edges, counts = direction_density(random_unit_vectors(n), 18)
    assert counts.sum() == 2 * n  # +v and -v both counted
    omega = 2 * np.pi * (np.cos(edges[:-1]) - np.cos(edges[1:]))
    assert np.sum(density * omega) == pytest.approx(1.0)  # a density per steradian over the sphere
    np.testing.assert_allclose(density, density[::-1])  # +-v symmetry
    # every bin within 5 binomial standard deviations (false alarm ~1e-6 per bin)
    assert np.all(np.abs(density - 1 / (4 * np.pi)) < 5 * binomial_sigma(n, edges))


def test_axially_biased_directions_are_detected():
    n = 20_000
    density, edges, _ = direction_density(random_unit_vectors(n, seed=1, stretch=(1, 1, 1.5)), 18)
    excess = (density - 1 / (4 * np.pi)) / binomial_sigma(n, edges)
    assert excess[0] > 10 and excess[-1] > 10  # near the z axis
    assert excess[len(excess) // 2] < -10  # horizontal plane depleted
