"""Per-particle stress tensors (paper eq 19), principal directions and their distribution (eq 20).

Eq 19 is printed as sigma_ij = 3/(4 pi R^3) sum_a n_i^a f_j^a with n a UNIT vector, which has units N/m^3;
the stress of Love-Weber over the particle volume carries the lever arm: sigma_ij = (1/V) sum_a d_i^a f_j^a
with d^a the vector from the force point to the centre. We take the force point on the particle surface
along the branch (|d| = R, as the paper's "stress volume = particle volume"), so
    sigma_ij = 3/(4 pi R^3) sum_a R n_i^a f_j^a = 3/(4 pi R^2) sum_a n_i^a f_j^a,
with n^a the unit vector from the force point to the centre and f^a the force ON the particle. For an
interaction recorded as (branch b = x_j - x_i, force F on i): n = -b/|b| for i and +b/|b| for j, whose
force is -F, so both receive -(b/|b|) (x) F times 3/(4 pi R^2). Wall contacts use b = contact point -
centre. Compression is positive: a particle squeezed by two opposite forces F along z has
sigma_zz = 3 (2 F R)/(4 pi R^3) = 3F/(2 pi R^2) > 0; a capillary-only bridge pulls (tensile, negative).
The tensor is not exactly symmetric out of equilibrium; its symmetric part is used for eigenvectors.
"""

from __future__ import annotations

import numpy as np


def particle_stress_tensors(n_particles: int, index_i: np.ndarray, index_j: np.ndarray, branch: np.ndarray,
                            force_on_i: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """(n_particles, 3, 3) stress tensors, compression positive.

    ``index_i``/``index_j``: particle indices (0..n-1) of each interaction; index_j < 0 for a wall contact
    (only i gets it). ``branch``: x_j - x_i (wall: contact point - x_i). ``force_on_i``: total force on i.
    """
    index_i = np.asarray(index_i, dtype=np.int64)
    index_j = np.asarray(index_j, dtype=np.int64)
    unit = branch / np.linalg.norm(branch, axis=1, keepdims=True)
    dyad = -unit[:, :, None] * force_on_i[:, None, :]  # (n_int, 3, 3): -b_hat (x) F
    scale = 3.0 / (4.0 * np.pi * np.asarray(radius, dtype=float) ** 2)
    sigma = np.zeros((n_particles, 9))
    flat = dyad.reshape(-1, 9)
    has_j = index_j >= 0
    for component in range(9):  # 9 components, each a vectorised bincount over interactions
        sigma[:, component] += np.bincount(index_i, weights=flat[:, component], minlength=n_particles)
        sigma[:, component] += np.bincount(index_j[has_j], weights=flat[has_j, component], minlength=n_particles)
    return sigma.reshape(n_particles, 3, 3) * scale[:, None, None]


def mean_stress(sigma: np.ndarray) -> np.ndarray:
    """tr(sigma)/3 per particle: > 0 compressive, < 0 tensile."""
    return np.trace(sigma, axis1=-2, axis2=-1) / 3.0


def major_principal_directions(sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Major principal direction and sign class of each particle.

    Returns (directions (n, 3) unit vectors, sign (n,) with +1 compressive, -1 tensile, 0 unloaded).
    Compressive particle (mean stress > 0): eigenvector of the largest (most compressive) eigenvalue of the
    symmetric part; tensile particle (mean stress < 0): eigenvector of the smallest (most tensile) one.
    Unloaded particles (no interactions, mean stress 0) get NaN directions.
    """
    symmetric = 0.5 * (sigma + np.swapaxes(sigma, -1, -2))
    _, vectors = np.linalg.eigh(symmetric)  # ascending eigenvalues, eigenvectors in columns
    p = mean_stress(sigma)
    sign = np.sign(p).astype(int)
    directions = np.where((sign > 0)[:, None], vectors[:, :, -1], vectors[:, :, 0])
    directions[sign == 0] = np.nan
    return directions, sign


def direction_density(directions: np.ndarray, bins: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq 20: probability density of principal directions per unit solid angle vs theta from z.

    Both +v and -v of every particle are counted (N = 2 x particles). theta in [0, pi] on ``bins`` equal
    bins; P(theta_k) = N_k / (N * Omega_k) with Omega_k = 2 pi (cos theta_lo - cos theta_hi) the solid
    angle of the full azimuthal band. This is the paper's N_theta / (pi sin(theta) N dtheta) with
    N_theta counted on a half band (one side of the x-z plane: half the full band by axisymmetry) and the
    exact band area instead of sin(theta) dtheta (they differ by sin(h)/h, h = dtheta/2: 0.13 % at 18
    bins). An isotropic set gives 1/(4 pi) in every bin, and sum_k P_k Omega_k = 1.
    Returns (density, bin edges, counts).
    """
    directions = np.asarray(directions, dtype=float)
    directions = directions[np.all(np.isfinite(directions), axis=1)]
    edges = np.linspace(0.0, np.pi, bins + 1)
    if len(directions) == 0:
        return np.full(bins, np.nan), edges, np.zeros(bins, dtype=np.int64)
    unit = directions / np.linalg.norm(directions, axis=1, keepdims=True)
    cos_theta = np.clip(np.concatenate([unit[:, 2], -unit[:, 2]]), -1.0, 1.0)
    counts, _ = np.histogram(np.arccos(cos_theta), bins=edges)
    solid_angle = 2 * np.pi * (np.cos(edges[:-1]) - np.cos(edges[1:]))
    return counts / (len(cos_theta) * solid_angle), edges, counts
