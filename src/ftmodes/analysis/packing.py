"""Solid fraction and void ratio of a region of the sample, away from the walls.

A flat rigid wall orders the first particle layer and leaves a gap behind it: within about one diameter of
each wall the solid fraction is well below the bulk value. In a 20 d̄ cube the six wall layers hold ~15 % of
the volume, so the void ratio of the whole cell (box volume / solid volume − 1) is ~0.05–0.07 above that of
the interior (measured on this study's samples). The paper does not say which one it reports; the report
gives both.
"""

from __future__ import annotations

import numpy as np

AXES = ("x", "y", "z")
#: the interior starts this many mean diameters d̄ (material.mean_diameter_m) from every wall; the value
#: changes by < 0.01 between 2 and 3 d̄ on this study's samples (docs/protocol.md, "Void ratio")
INTERIOR_MARGIN_DIAMETERS = 2.0


def _box_bounds(box: dict) -> tuple[np.ndarray, np.ndarray]:
    lo = np.array([box[f"{a}lo"] for a in AXES], dtype=float)
    hi = np.array([box[f"{a}hi"] for a in AXES], dtype=float)
    return lo, hi


def solid_volume_in_box(centres: np.ndarray, radii: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                        points_per_diameter: int = 48) -> float:
    """Volume of the union of the spheres inside the axis-aligned box [lo, hi] (m³), spheres not overlapping.

    Spheres wholly inside count their exact volume; those cut by the box faces are integrated with the
    midpoint rule on a local grid of ``points_per_diameter``³ cells over their bounding cube (the relative
    error per cut sphere is ~1e-3 and of random sign, so it averages out over a sample's surface layer).
    Overlaps of touching spheres (δ/d ~ 1e-3 at the study's stresses) are counted twice: negligible."""
    centres = np.asarray(centres, dtype=float)
    radii = np.asarray(radii, dtype=float)
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    inside = np.all((centres - radii[:, None] >= lo) & (centres + radii[:, None] <= hi), axis=1)
    outside = np.any((centres + radii[:, None] <= lo) | (centres - radii[:, None] >= hi), axis=1)
    volume = float(np.sum(4.0 / 3.0 * np.pi * radii[inside] ** 3))
    n = int(points_per_diameter)
    unit = (np.arange(n) + 0.5) / n * 2.0 - 1.0  # cell midpoints on [-1, 1]
    gx, gy, gz = np.meshgrid(unit, unit, unit, indexing="ij")
    in_ball = (gx ** 2 + gy ** 2 + gz ** 2) <= 1.0
    local = np.stack([gx[in_ball], gy[in_ball], gz[in_ball]], axis=1)  # points of the unit ball
    cell = (2.0 / n) ** 3
    for c, r in zip(centres[~inside & ~outside], radii[~inside & ~outside]):
        points = c + r * local
        kept = np.all((points >= lo) & (points <= hi), axis=1)
        volume += float(np.count_nonzero(kept)) * cell * r ** 3
    return volume


def interior_void_ratio(centres: np.ndarray, radii: np.ndarray, box: dict, margin_m: float) -> float:
    """Void ratio of the box shrunk by ``margin_m`` on every side (box: xlo … zhi, the walls' positions)."""
    lo, hi = _box_bounds(box)
    lo, hi = lo + margin_m, hi - margin_m
    if np.any(hi <= lo):
        raise ValueError(f"interior margin {margin_m:g} m leaves no interior in box {box}")
    solid = solid_volume_in_box(centres, radii, lo, hi)
    if solid <= 0:
        raise ValueError("no solid inside the interior region")
    return float(np.prod(hi - lo)) / solid - 1.0
