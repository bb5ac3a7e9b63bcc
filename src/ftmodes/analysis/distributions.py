"""Contact quantities and their normalised probability densities (paper 3.2, 4.2; Figs 5-8, 10, 11).

Conventions (see docs/analysis.md):
- only particle-particle interactions enter (wall contacts never do, as in the paper's "inter-particle");
- overlap: particle-particle contacts with delta > 0 only (capillary-only bridges have no overlap);
- normal force: the normal component of the TOTAL interaction force (capillary included), compression
  (repulsion) positive, over every particle-particle interaction incl. capillary-only bridges, so it can be
  negative; tangential force: magnitude of the tangential part, same interactions (zero on bridges);
- normalisation by the plain mean over that whole sample (negatives included), as the paper's x / x̄;
- density = counts / (N_all * bin width) with N_all the WHOLE sample: values outside the range (negative
  normal forces, anything above 3) stay in the denominator, so the density integrates to the fraction of
  the sample inside the range (reported as fraction_in_range).
"""

from __future__ import annotations

import numpy as np

QUANTITIES = ("overlap", "normal_force", "tangential_force")
QUANTITY_UNITS = {"overlap": "m", "normal_force": "N", "tangential_force": "N"}


def interaction_forces(branch: np.ndarray, force_on_i: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(normal, tangential) magnitudes of the total force on i relative to the branch x_j - x_i.

    normal = -F.n (positive when i is pushed away from j: compression positive), tangential = |F - (F.n) n|.
    """
    unit = branch / np.linalg.norm(branch, axis=1, keepdims=True)
    along = np.einsum("ij,ij->i", force_on_i, unit)
    tangential = np.linalg.norm(force_on_i - along[:, None] * unit, axis=1)
    return -along, tangential


def contact_samples(kind: np.ndarray, overlap: np.ndarray, branch: np.ndarray,
                    force_normal: np.ndarray, force_tangential: np.ndarray) -> dict[str, np.ndarray]:
    """Raw (unnormalised) samples of the three quantities from one snapshot's interactions.

    ``kind``: 0 particle-particle contact, 1 capillary-only bridge, 2 wall contact (excluded).
    """
    particle_pair = kind != 2
    total = force_normal[particle_pair] + force_tangential[particle_pair]
    normal, tangential = interaction_forces(branch[particle_pair], total)
    touching = particle_pair & (overlap > 0)
    return {"overlap": overlap[touching], "normal_force": normal, "tangential_force": tangential}


def normalise_by_mean(samples: np.ndarray) -> tuple[np.ndarray, float]:
    """samples / mean(samples) and the mean (NaN for an empty sample or a zero mean)."""
    samples = np.asarray(samples, dtype=float)
    mean = float(samples.mean()) if samples.size else float("nan")
    if not np.isfinite(mean) or mean == 0:
        return np.full(samples.shape, np.nan), mean
    return samples / mean, mean


def bin_edges(bins: int, value_range: tuple[float, float]) -> np.ndarray:
    return np.linspace(value_range[0], value_range[1], bins + 1)


def density_histogram(samples: np.ndarray, bins: int, value_range: tuple[float, float]) -> np.ndarray:
    """Probability density on equal bins, normalised by the WHOLE sample size (not just the in-range part).

    The density integrates (sum * width) to the fraction of samples inside ``value_range``.
    """
    samples = np.asarray(samples, dtype=float)
    edges = bin_edges(bins, value_range)
    if samples.size == 0:
        return np.full(bins, np.nan)
    counts, _ = np.histogram(samples, bins=edges)
    return counts / (samples.size * np.diff(edges))


def range_fractions(samples: np.ndarray, value_range: tuple[float, float]) -> tuple[float, float]:
    """Fractions of the sample below and above the histogram range."""
    samples = np.asarray(samples, dtype=float)
    if samples.size == 0:
        return float("nan"), float("nan")
    return float(np.mean(samples < value_range[0])), float(np.mean(samples > value_range[1]))
