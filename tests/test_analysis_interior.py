"""Interior statistics on a synthetic packing whose interior is isotropic by construction and whose wall
layer is not: the interior numbers must show the interior's law, the all-particle ones the wall layer's."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from ftmodes.analysis.contact_law import ContactLaw
from ftmodes.analysis.packing import interior_particles
from ftmodes.analysis.run import (direction_statistics, particle_stresses, region_samples, snapshot_forces,
                                  state_statistics)

D = 2e-5  # mean diameter
EDGE = 14 * D
MARGIN = 2 * D
K_INTERIOR, K_WALL_LAYER = 1.5, 6.0
BOOTSTRAP = {"seed": 3, "replicates": 100, "confidence": 0.95, "weak_fraction": 0.01}
LAW = ContactLaw.from_run_config({"contact_model": "hooke", "contact": {"kn_n_per_m": 1e5}})


def layered_packing(n_interior_dimers=3000, n_wall_dimers=1500, seed=0):
    """Dimers of touching spheres (r = d/2, overlap 10 nm), each pair carrying one contact force.

    Interior: dimer centres at least 3 d from every wall, axes uniform on the sphere, forces ~ gamma(1.5):
    every particle's stress is uniaxial along its dimer's axis, so the major directions are isotropic.
    Wall layer: dimers standing on a random wall (axis = its normal, both centres within 1.5 d of it), the
    wall pushing the first sphere with the dimer's force, forces ~ gamma(6): major directions along the axes.
    """
    rng = np.random.default_rng(seed)
    r, delta = D / 2, 1e-8
    axis = rng.normal(size=(n_interior_dimers, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    centre = rng.uniform(3 * D, EDGE - 3 * D, (n_interior_dimers, 3))
    half = (r - delta / 2) * axis
    first, second = [centre - half], [centre + half]
    force = [rng.gamma(K_INTERIOR, 1e-4 / K_INTERIOR, n_interior_dimers)]
    wall_dim = rng.integers(0, 3, n_wall_dimers)
    high_side = rng.integers(0, 2, n_wall_dimers).astype(bool)
    inward = np.zeros((n_wall_dimers, 3))
    inward[np.arange(n_wall_dimers), wall_dim] = np.where(high_side, -1.0, 1.0)
    base = rng.uniform(3 * D, EDGE - 3 * D, (n_wall_dimers, 3))
    base[np.arange(n_wall_dimers), wall_dim] = np.where(high_side, EDGE - (r - delta), r - delta)
    first.append(base)
    second.append(base + inward * (2 * r - delta))
    force.append(rng.gamma(K_WALL_LAYER, 1e-4 / K_WALL_LAYER, n_wall_dimers))
    first, second, force = np.concatenate(first), np.concatenate(second), np.concatenate(force)
    n_pairs = len(force)
    positions = np.concatenate([first, second])
    ids = np.arange(1, 2 * n_pairs + 1)
    branch = second - first
    unit = branch / np.linalg.norm(branch, axis=1, keepdims=True)
    # walls: contact point on the wall below the first sphere of each wall dimer, force = the wall's push
    wall_first = np.arange(n_interior_dimers, n_pairs)
    wall_point = positions[wall_first] - inward * r
    wall_force = force[n_interior_dimers:, None] * inward
    contact = {
        "kind": np.concatenate([np.zeros(n_pairs), np.full(n_wall_dimers, 2)]).astype(np.int8),
        "id_i": np.concatenate([ids[:n_pairs], ids[wall_first]]),
        "id_j": np.concatenate([ids[n_pairs:], -np.ones(n_wall_dimers, dtype=np.int64)]),
        "overlap": np.full(n_pairs + n_wall_dimers, delta),
        "branch": np.concatenate([branch, wall_point - positions[wall_first]]),
        "force_normal": np.concatenate([-force[:, None] * unit, wall_force]),
        "force_tangential": np.zeros((n_pairs + n_wall_dimers, 3)),
    }
    particle = {"id": ids, "radius": np.full(2 * n_pairs, r), "position": positions}
    box = {"xlo": 0.0, "xhi": EDGE, "ylo": 0.0, "yhi": EDGE, "zlo": 0.0, "zhi": EDGE}
    return contact, particle, box, n_interior_dimers


def isotropy_p_value(p_theta: np.ndarray, n_particles: int, n_theta: int) -> float:
    """Chi-square test of the axes behind P(theta) against isotropy. P counts +v and -v of every particle
    (N = 2 n): bands theta and pi - theta hold the same axes, so fold them into one count per particle and
    compare with n * 2 Omega_k / (4 pi)."""
    edges = np.linspace(0, np.pi, n_theta + 1)
    omega = 2 * np.pi * (np.cos(edges[:-1]) - np.cos(edges[1:]))
    counts = np.rint(p_theta * omega * 2 * n_particles)
    half = n_theta // 2
    folded = (counts[:half] + counts[::-1][:half]) / 2
    expected = n_particles * 2 * omega[:half] / (4 * np.pi)
    return float(stats.chisquare(folded, expected).pvalue)


@pytest.fixture(scope="module")
def packing():
    contact, particle, box, n_interior_dimers = layered_packing()
    interior = interior_particles(particle["position"], box, MARGIN)
    forces = snapshot_forces(contact, particle, LAW, interior)
    return contact, particle, box, n_interior_dimers, interior, forces


def test_the_interior_is_the_dimers_away_from_the_walls(packing):
    contact, particle, box, n_interior_dimers, interior, forces = packing
    assert interior.sum() == 2 * n_interior_dimers
    assert forces["interior"].sum() == n_interior_dimers  # their contacts, no wall contact
    assert not np.any(forces["interior"] & (contact["kind"] == 2))


def test_interior_force_pdf_and_k_are_the_interiors(packing):
    contact, _, _, n_interior_dimers, _, forces = packing
    interior = state_statistics(region_samples(contact, forces, forces["interior"]), 60, (0.0, 3.0), BOOTSTRAP, (0,))
    every = state_statistics(region_samples(contact, forces, np.ones(len(forces["total"]), bool)), 60, (0.0, 3.0),
                             BOOTSTRAP, (1,))
    normal = interior["normal_force"]
    assert normal["n"] == n_interior_dimers
    assert normal["K_gamma_ci_low"] <= K_INTERIOR <= normal["K_gamma_ci_high"]
    # all particles: a mixture with the stiffer wall-layer law, K well above the interior's interval
    assert every["normal_force"]["n"] == len(contact["kind"]) - np.sum(contact["kind"] == 2)
    assert every["normal_force"]["K_gamma_ci_low"] > normal["K_gamma_ci_high"]


def test_interior_principal_directions_are_isotropic_and_all_particles_are_not(packing):
    contact, particle, _, _, interior, _ = packing
    sigma = particle_stresses(contact, particle)
    n_theta = 18
    p_int, n_int, unloaded, _ = direction_statistics(sigma, interior, n_theta)
    p_all, n_all, _, _ = direction_statistics(sigma, np.ones(len(interior), bool), n_theta)
    assert n_int[0] == interior.sum() and n_int[1] == 0 and unloaded == 0
    assert isotropy_p_value(p_int[0], n_int[0], n_theta) > 1e-3
    assert isotropy_p_value(p_all[0], n_all[0], n_theta) < 1e-10
    # axial (first and last bands) over horizontal (the two middle bands), the replication table's ratio
    ratio = lambda p: (p[0] + p[-1]) / (p[n_theta // 2 - 1] + p[n_theta // 2])  # noqa: E731
    assert ratio(p_int[0]) == pytest.approx(1.0, abs=0.25)
    assert ratio(p_all[0]) > 1.5
