"""Contact quantities and their normalised probability densities (paper 3.2, 4.2; Figs 5-8, 10, 11).

Which interactions enter which sample (named criteria below; see docs/analysis.md):
- only particle-particle interactions (``particle_pairs``: wall contacts never enter, as the paper's
  "inter-particle");
- solid contact (``solid_contacts``) = overlap delta > 0, LIGGGHTS' own test (pair_gran_base.h: the contact
  model's surfacesIntersect runs for r < r_i + r_j, surfacesClose otherwise). A capillary-only bridge
  (delta <= 0, a gap) carries the capillary force along the branch and no contact force;
- overlap: solid contacts only;
- normal force: the normal component of the TOTAL interaction force (capillary included), compression
  (repulsion) positive, over every particle-particle interaction (solid contacts AND capillary-only
  bridges), so it is negative (tensile) on bridges and on contacts whose capillary pull exceeds the
  Hertz push; ``tensile_fraction`` reports how many;
- tangential force: magnitude of the tangential part over solid contacts only. On a capillary-only bridge
  it is no contact force but the round-off of removing the normal part (~1e-20 N); such values would pile
  up at 0 and wreck a gamma fit (ln f ~ -46), and they are excluded by the contact criterion, not by a
  magnitude threshold;
- normalisation by the plain mean over that whole sample (negatives included), as the paper's x / x̄;
- density = counts / (N_all * bin width) with N_all the WHOLE sample: values outside the range (tensile
  normal forces, anything above 3) stay in the denominator, so the density integrates to the fraction of
  the sample inside the range (reported as fraction_in_range).
The K fits need a positive variable and use only the positive part of a sample (``fits.fit_sample``).
"""

from __future__ import annotations

import numpy as np

#: normal_force_elastic: the normal force without its dashpot part (ftmodes.analysis.contact_law), over the
#: same interactions as normal_force; sampled by ftmodes.analysis.run.region_samples
QUANTITIES = ("overlap", "normal_force", "tangential_force", "normal_force_elastic")
QUANTITY_UNITS = {"overlap": "m", "normal_force": "N", "tangential_force": "N", "normal_force_elastic": "N"}


def interaction_forces(branch: np.ndarray, force_on_i: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(normal, tangential) magnitudes of the total force on i relative to the branch x_j - x_i.

    normal = -F.n (positive when i is pushed away from j: compression positive), tangential = |F - (F.n) n|.
    """
    unit = branch / np.linalg.norm(branch, axis=1, keepdims=True)
    along = np.einsum("ij,ij->i", force_on_i, unit)
    tangential = np.linalg.norm(force_on_i - along[:, None] * unit, axis=1)
    return -along, tangential


#: ``kind`` flag of contacts.nc: 0 particle-particle contact (overlap > 0), 1 capillary-only bridge, 2 wall
WALL_KIND = 2


def particle_pairs(kind: np.ndarray) -> np.ndarray:
    """Mask of the particle-particle interactions (solid contacts and capillary-only bridges; no walls)."""
    return np.asarray(kind) != WALL_KIND


def solid_contacts(kind: np.ndarray, overlap: np.ndarray) -> np.ndarray:
    """Mask of the particle-particle interactions in solid contact: overlap delta > 0 (LIGGGHTS' r < r_i + r_j).

    Decided by the overlap itself, not by ``kind`` (which the converter derives from the same test).
    """
    return particle_pairs(kind) & (np.asarray(overlap) > 0)


def contact_samples(kind: np.ndarray, overlap: np.ndarray, branch: np.ndarray,
                    force_normal: np.ndarray, force_tangential: np.ndarray) -> dict[str, np.ndarray]:
    """Raw (unnormalised) samples of the three quantities from one snapshot's interactions.

    ``overlap``: solid contacts; ``normal_force`` (signed, compression positive): every particle-particle
    interaction, capillary-only bridges included; ``tangential_force``: solid contacts only.
    """
    pairs = particle_pairs(kind)
    total = force_normal[pairs] + force_tangential[pairs]
    normal, tangential = interaction_forces(branch[pairs], total)
    touching = solid_contacts(kind, overlap)
    return {"overlap": overlap[touching], "normal_force": normal, "tangential_force": tangential[touching[pairs]]}


def tensile_fraction(normal_force: np.ndarray) -> float:
    """Fraction of a (raw, signed) normal-force sample that is tensile (< 0; NaN for an empty sample)."""
    normal_force = np.asarray(normal_force, dtype=float)
    return float(np.mean(normal_force < 0)) if normal_force.size else float("nan")


def normalise_by_mean(samples: np.ndarray) -> tuple[np.ndarray, float]:
    """samples / mean(samples) and the mean (all NaN for an empty sample or a mean <= 0).

    A non-positive mean (possible for a normal-force sample dominated by capillary pull) would flip or
    blow up the normalised axis, so it yields NaN rather than a meaningless density.
    """
    samples = np.asarray(samples, dtype=float)
    mean = float(samples.mean()) if samples.size else float("nan")
    if not np.isfinite(mean) or mean <= 0:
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
