"""How well critical-state PDFs collapse across runs: two-sample Kolmogorov-Smirnov distances."""

from __future__ import annotations

import numpy as np
from scipy import stats


def ks_distance(sample_a: np.ndarray, sample_b: np.ndarray) -> float:
    """sup |F_a - F_b| of two normalised samples (scipy.stats.ks_2samp statistic); NaN if one is empty."""
    a = np.asarray(sample_a, dtype=float)
    b = np.asarray(sample_b, dtype=float)
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if a.size == 0 or b.size == 0:
        return float("nan")
    return float(stats.ks_2samp(a, b).statistic)


def ks_matrix(samples: list[np.ndarray]) -> np.ndarray:
    """Symmetric matrix of pairwise KS distances (zero diagonal for non-empty samples)."""
    n = len(samples)
    matrix = np.full((n, n), np.nan)
    for a in range(n):
        for b in range(a, n):
            matrix[a, b] = matrix[b, a] = ks_distance(samples[a], samples[b])
    return matrix
