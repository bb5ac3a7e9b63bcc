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


def _corner_area(rho: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Area of the disk X² + Y² ≤ rho² with X ≤ x and Y ≤ y (closed form, vectorised)."""
    rho = np.maximum(rho, 0.0)
    x = np.clip(x, -rho, rho)
    y = np.clip(y, -rho, rho)
    safe = np.where(rho > 0, rho, 1.0)

    def strip(u):  # ∫_{-rho}^{u} sqrt(rho² - X²) dX, u in [-rho, rho]
        ratio = np.clip(u / safe, -1.0, 1.0)
        return 0.5 * (u * np.sqrt(np.maximum(rho ** 2 - u ** 2, 0.0)) + rho ** 2 * np.arcsin(ratio)) \
            + 0.25 * np.pi * rho ** 2

    # ∫_{-rho}^{x} [clip(y, -s, s) + s] dX with s = sqrt(rho² - X²): the clip is y where s > |y| (|X| < w)
    w = np.sqrt(np.maximum(rho ** 2 - y ** 2, 0.0))
    inner = np.clip(x, -w, w) - (-w)                      # length of [-w, w] ∩ [-rho, x]
    outer = strip(np.minimum(x, -w)) + np.where(x > w, strip(x) - strip(w), 0.0)
    area = strip(x) + y * inner + np.sign(y) * outer
    return np.where(rho > 0, area, 0.0)


def _disk_rectangle_area(rho, x1, x2, y1, y2):
    """Area of the disk of radius rho at the origin inside the rectangle [x1, x2] × [y1, y2]."""
    return (_corner_area(rho, x2, y2) - _corner_area(rho, x1, y2) - _corner_area(rho, x2, y1)
            + _corner_area(rho, x1, y1))


def solid_volume_in_box(centres: np.ndarray, radii: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                        quadrature_nodes: int = 64) -> float:
    """Volume of the union of the spheres inside the axis-aligned box [lo, hi] (m³), spheres not overlapping.

    Spheres wholly inside count their exact volume. Those cut by the box faces are integrated over z
    (Gauss–Legendre, ``quadrature_nodes`` nodes) of the closed-form area of their slice, a disk, inside the
    box's x–y rectangle; the relative error per cut sphere is ~1e-4. Overlaps of touching spheres
    (δ/d ~ 1e-3 at the study's stresses) are counted twice: negligible."""
    centres = np.asarray(centres, dtype=float)
    radii = np.asarray(radii, dtype=float)
    ok = np.isfinite(radii) & np.all(np.isfinite(centres), axis=1)
    centres, radii = centres[ok], radii[ok]
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    inside = np.all((centres - radii[:, None] >= lo) & (centres + radii[:, None] <= hi), axis=1)
    outside = np.any((centres + radii[:, None] <= lo) | (centres - radii[:, None] >= hi), axis=1)
    volume = float(np.sum(4.0 / 3.0 * np.pi * radii[inside] ** 3))
    cut = ~inside & ~outside
    if not np.any(cut):
        return volume
    c, r = centres[cut], radii[cut]
    z_lo = np.maximum(lo[2], c[:, 2] - r)
    z_hi = np.minimum(hi[2], c[:, 2] + r)
    nodes, weights = np.polynomial.legendre.leggauss(int(quadrature_nodes))
    half = 0.5 * (z_hi - z_lo)
    z = 0.5 * (z_hi + z_lo)[:, None] + half[:, None] * nodes[None, :]
    rho = np.sqrt(np.maximum(r[:, None] ** 2 - (z - c[:, 2:3]) ** 2, 0.0))
    area = _disk_rectangle_area(rho, (lo[0] - c[:, 0])[:, None], (hi[0] - c[:, 0])[:, None],
                                (lo[1] - c[:, 1])[:, None], (hi[1] - c[:, 1])[:, None])
    return volume + float(np.sum(half * (area @ weights)))


def interior_bounds(box: dict, margin_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of the interior region: the walls' box (xlo … zhi) shrunk by ``margin_m`` on every side.

    The one definition of "away from the walls" behind both the interior void ratio and the interior
    fabric and force statistics (``interior_particles``)."""
    lo, hi = _box_bounds(box)
    lo, hi = lo + margin_m, hi - margin_m
    if np.any(hi <= lo):
        raise ValueError(f"interior margin {margin_m:g} m leaves no interior in box {box}")
    return lo, hi


def interior_particles(centres: np.ndarray, box: dict, margin_m: float) -> np.ndarray:
    """Mask of the particles whose centre lies in the interior region (``interior_bounds``). With a margin
    of 2 d̄ no such particle reaches a wall (radii ≤ 0.75 d̄ on the study's PSDs)."""
    lo, hi = interior_bounds(box, margin_m)
    centres = np.asarray(centres, dtype=float)
    return np.all((centres >= lo) & (centres <= hi), axis=1)


def interior_void_ratio(centres: np.ndarray, radii: np.ndarray, box: dict, margin_m: float) -> float:
    """Void ratio of the box shrunk by ``margin_m`` on every side (box: xlo … zhi, the walls' positions)."""
    lo, hi = interior_bounds(box, margin_m)
    solid = solid_volume_in_box(centres, radii, lo, hi)
    if solid <= 0:
        raise ValueError("no solid inside the interior region")
    return float(np.prod(hi - lo)) / solid - 1.0


def wall_distance_profile(centres: np.ndarray, radii: np.ndarray, box: dict, shell_m: float,
                          depth_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Solid fraction in nested shells at distance [k·shell, (k+1)·shell) from the nearest wall, k·shell < depth.

    Returns (shell mid-distances in m, solid fraction per shell): differences of the solid volume inside the
    box shrunk by successive margins, so the shells tile the region within ``depth_m`` of the walls."""
    lo, hi = _box_bounds(box)
    margins = np.arange(0.0, depth_m + 0.5 * shell_m, shell_m)
    if np.any(hi - lo <= 2 * margins[-1]):
        raise ValueError(f"profile depth {depth_m:g} m reaches the centre of box {box}")
    solid = np.array([solid_volume_in_box(centres, radii, lo + m, hi - m) for m in margins])
    volume = np.array([np.prod(hi - lo - 2 * m) for m in margins])
    return 0.5 * (margins[:-1] + margins[1:]), -np.diff(solid) / -np.diff(volume)
