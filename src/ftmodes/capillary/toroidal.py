"""Toroidal capillary bridge between two spheres at constant suction (Wang 2017, section 2.4, eqs 12-13).

Reference implementation for the LIGGGHTS capillary model: accurate to ~1e-12 relative away from the
rupture fold, so that a C++ port can be checked against it to 1e-6.

Conventions
-----------
Spheres of radii ``r1`` and ``r2`` on a common axis, surface gap ``gap`` (``gap <= 0``, i.e. contact or
overlap, is treated as ``gap = 0``). ``suction_pa`` S = u_a - u_w >= 0, ``surface_tension`` T,
``contact_angle_rad`` theta in [0, pi/2]. Unknowns: filling half-angles phi1, phi2 (at the sphere
centres, from the line of centres to the triple line), meridian radius r_ext > 0 and neck radius
r_int > 0. The meridian is a circular arc whose centre lies at distance r_int + r_ext from the axis:

  (a) R1 sin(phi1) + r_ext sin(phi1 + theta) = r_int + r_ext
  (b) R2 sin(phi2) + r_ext sin(phi2 + theta) = r_int + r_ext
  (c) R1 (1 - cos phi1) + R2 (1 - cos phi2) + D = r_ext [cos(phi1 + theta) + cos(phi2 + theta)]
  (d) S = T (1/r_ext - 1/r_int)                                         (eq 12)

Force (gorge method, eq 13), attractive positive: F = S pi r_int^2 + 2 pi T r_int.

Solution method
---------------
The filling angle phi_s on the *smaller* sphere is the parameter. For a given phi_s, (a) and (d) give
r_ext as the smaller root of  c k r^2 - (1 + a k + c) r + a = 0  with a = R_s sin(phi_s),
c = 1 - sin(phi_s + theta), k = S/T (the only root with r_int > 0), and r_int = a - c r_ext (no
cancellation: c r_ext < a c/(1+c)). Equation (b) is  A sin(phi_l) + B cos(phi_l) = r_int + r_ext with
A = R_l + r_ext cos(theta), B = r_ext sin(theta), solved in closed form on its principal branch (always
valid when parametrising by the smaller sphere, since then r_int + r_ext <= hypot(A, B)). Equation (c)
gives the gap D(phi_s). D rises from 0 at phi_s = 0 to a maximum (the rupture distance, the fold
where the two solution branches merge) and then falls below 0; the stable bridge is the root of
D(phi_s) = gap on the falling side (larger phi_s, larger neck). Roots are found by bisection to full
double precision (vectorised over gaps), the fold by bounded Brent minimisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.optimize import minimize_scalar

__all__ = ["Bridge", "solve_bridge", "rupture_distance", "bridge_force", "bridge_volume", "validate_parameters"]

DEFAULT_SURFACE_TENSION = 0.073  # N/m, distilled water (paper section 2.4)


@dataclass(frozen=True)
class Bridge:
    """One toroidal bridge. Lengths in m, angles in rad, force in N (attractive positive)."""

    force: float
    r_int: float
    r_ext: float
    phi1: float
    phi2: float
    volume: float
    gap: float
    # Axial distance from the centre of sphere 1 to the neck (centre of the meridian circle).
    neck_x: float = math.nan


def validate_parameters(r1, r2, suction_pa, surface_tension, contact_angle_rad) -> None:
    """Raise ValueError naming the offending argument."""
    for name, value in (("r1", r1), ("r2", r2)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive finite radius in m, got {value!r}")
    if not (np.isfinite(suction_pa) and suction_pa >= 0):
        raise ValueError(f"suction_pa must be a finite non-negative suction in Pa, got {suction_pa!r}")
    if not (np.isfinite(surface_tension) and surface_tension > 0):
        raise ValueError(f"surface_tension must be positive and finite in N/m, got {surface_tension!r}")
    if not (np.isfinite(contact_angle_rad) and 0.0 <= contact_angle_rad <= math.pi / 2):
        raise ValueError(f"contact_angle_rad must lie in [0, pi/2], got {contact_angle_rad!r}")


def _geometry(phi_s, r_small, r_large, k, theta):
    """Closed-form bridge geometry for filling angle(s) phi_s on the smaller sphere.

    Returns (r_ext, r_int, phi_l, gap) as numpy arrays; k = S/T in 1/m. Keeps the precision of phi_s
    (float64, or np.longdouble for the extended-precision accuracy check in bench/).
    """
    phi_s = np.asarray(phi_s)
    phi_s = phi_s.astype(np.result_type(phi_s.dtype, np.float64))
    a = r_small * np.sin(phi_s)
    c = 1.0 - np.sin(phi_s + theta)
    b = 1.0 + a * k + c
    # discriminant b^2 - 4 c k a rewritten as a sum of non-negative terms (no cancellation)
    disc = (1.0 + a * k - c) ** 2 + 4.0 * c
    r_ext = 2.0 * a / (b + np.sqrt(disc))
    r_int = a - c * r_ext
    height = r_int + r_ext  # distance of the meridian-circle centre from the axis
    if r_small == r_large:
        phi_l = phi_s.copy()
    else:
        amp_a = r_large + r_ext * np.cos(theta)
        amp_b = r_ext * np.sin(theta)
        phi_l = np.arcsin(np.minimum(height / np.hypot(amp_a, amp_b), 1.0)) - np.arctan2(amp_b, amp_a)
    gap = (
        r_ext * (np.cos(phi_s + theta) + np.cos(phi_l + theta))
        - 2.0 * r_small * np.sin(0.5 * phi_s) ** 2
        - 2.0 * r_large * np.sin(0.5 * phi_l) ** 2
    )
    return r_ext, r_int, phi_l, gap


def bridge_volume(r1, r2, phi1, phi2, r_ext, r_int, contact_angle_rad=0.0):
    """Closed-form water volume [m^3] of a toroidal bridge.

    Volume of revolution (about the line of centres) of the meridian arc y(u) = H - sqrt(r^2 - u^2),
    H = r_int + r_ext, u measured from the neck, between the triple lines u = -r cos(phi1 + theta) and
    u = r cos(phi2 + theta), minus the two spherical caps of height R_i (1 - cos phi_i) inside it.
    """
    theta = contact_angle_rad
    r = np.asarray(r_ext, dtype=float)
    height = np.asarray(r_int, dtype=float) + r
    u1, u2 = r * np.cos(phi1 + theta), r * np.cos(phi2 + theta)
    w1, w2 = r * np.sin(phi1 + theta), r * np.sin(phi2 + theta)  # sqrt(r^2 - u_i^2)
    arcsin_sum = np.pi - phi1 - phi2 - 2.0 * theta  # asin(u1/r) + asin(u2/r)
    revolved = np.pi * (
        (height**2 + r**2) * (u1 + u2) - (u1**3 + u2**3) / 3.0 - height * (u1 * w1 + u2 * w2 + r**2 * arcsin_sum)
    )
    h1 = 2.0 * r1 * np.sin(0.5 * np.asarray(phi1)) ** 2
    h2 = 2.0 * r2 * np.sin(0.5 * np.asarray(phi2)) ** 2
    caps = np.pi * h1**2 * (3.0 * r1 - h1) / 3.0 + np.pi * h2**2 * (3.0 * r2 - h2) / 3.0
    return revolved - caps


@lru_cache(maxsize=4096)
def _fold(r_small, r_large, k, theta):
    """(phi_fold, gap_fold, phi_negative) for one parameter set: the maximum of D(phi_s) and a filling
    angle beyond it with D < 0 (brackets the stable branch)."""
    # log-spaced scan: the fold moves to phi ~ (T/(S R))^(1/2) for strong suction
    grid = np.concatenate([np.geomspace(1e-9, 0.05, 160), np.linspace(0.05, math.pi * (1 - 1e-9), 400)[1:]])
    _, _, _, gaps = _geometry(grid, r_small, r_large, k, theta)
    i_max = int(np.argmax(gaps))
    if gaps[i_max] <= 0.0:
        return 0.0, 0.0, 0.0  # no bridge with positive neck can span any gap (e.g. theta = pi/2)
    if i_max == 0:
        raise RuntimeError("toroidal: fold below the scanned filling-angle range; parameters too extreme")
    negative = np.nonzero(gaps[i_max:] < 0.0)[0]
    if negative.size == 0:
        raise RuntimeError("toroidal: no negative gap found beyond the fold")
    i_neg = i_max + int(negative[0])
    if not np.all(np.diff(gaps[: i_max + 1]) > 0) or not np.all(np.diff(gaps[i_max : i_neg + 1]) < 0):
        raise RuntimeError("toroidal: gap(phi) is not unimodal on the scanned range")
    lo, hi = grid[i_max - 1], grid[i_max + 1]

    def neg_gap(phi):
        return -float(_geometry(phi, r_small, r_large, k, theta)[3])

    res = minimize_scalar(neg_gap, bounds=(lo, hi), method="bounded", options={"xatol": 1e-15 * hi + 1e-300})
    phi_fold = float(res.x)
    gap_fold = -neg_gap(phi_fold)
    if gap_fold < gaps[i_max]:  # never worse than the grid point
        phi_fold, gap_fold = float(grid[i_max]), float(gaps[i_max])
    return phi_fold, gap_fold, float(grid[i_neg])


def _bisect(lo, hi, target, r_small, r_large, k, theta, increasing):
    """Vectorised bisection for D(phi) = target on brackets [lo, hi], to full double precision."""
    lo = np.array(lo, dtype=float)
    hi = np.array(hi, dtype=float)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        done = (mid <= lo) | (mid >= hi)
        if np.all(done):
            break
        above = _geometry(mid, r_small, r_large, k, theta)[3] >= target
        if increasing:
            hi = np.where(above & ~done, mid, hi)
            lo = np.where(~above & ~done, mid, lo)
        else:
            lo = np.where(above & ~done, mid, lo)
            hi = np.where(~above & ~done, mid, hi)
    return 0.5 * (lo + hi)


def _solve_arrays(r1, r2, gaps, suction_pa, surface_tension, contact_angle_rad, branch="stable"):
    """Vectorised core. Returns dict of arrays; entries are nan where no bridge exists."""
    validate_parameters(r1, r2, suction_pa, surface_tension, contact_angle_rad)
    if branch not in ("stable", "unstable"):
        raise ValueError(f"branch must be 'stable' or 'unstable', got {branch!r}")
    gaps = np.asarray(gaps, dtype=float)
    if not np.all(np.isfinite(gaps)):
        raise ValueError("gap must be finite")
    r1, r2, theta = float(r1), float(r2), float(contact_angle_rad)
    k = float(suction_pa) / float(surface_tension)
    swapped = r1 > r2
    r_small, r_large = (r2, r1) if swapped else (r1, r2)
    phi_fold, gap_fold, phi_neg = _fold(r_small, r_large, k, theta)
    target = np.maximum(gaps, 0.0)  # contact or overlap is treated as touching
    if branch == "stable":
        exists = target <= gap_fold
        phi_s = _bisect(np.full(target.shape, phi_fold), np.full(target.shape, phi_neg), target,
                        r_small, r_large, k, theta, increasing=False)
    else:
        exists = (target > 0.0) & (target <= gap_fold)
        phi_s = _bisect(np.zeros(target.shape), np.full(target.shape, phi_fold), target,
                        r_small, r_large, k, theta, increasing=True)
    if gap_fold <= 0.0:
        exists = np.zeros(target.shape, dtype=bool)
    r_ext, r_int, phi_l, _ = _geometry(phi_s, r_small, r_large, k, theta)
    phi1, phi2 = (phi_l, phi_s) if swapped else (phi_s, phi_l)
    force = suction_pa * np.pi * r_int**2 + 2.0 * np.pi * surface_tension * r_int
    volume = bridge_volume(r1, r2, phi1, phi2, r_ext, r_int, theta)
    neck_x = r1 * np.cos(phi1) + r_ext * np.cos(phi1 + theta)
    out = dict(force=force, r_int=r_int, r_ext=r_ext, phi1=phi1, phi2=phi2, volume=volume, gap=target,
               neck_x=neck_x)
    return {name: np.where(exists, value, np.nan) for name, value in out.items()}, exists


def solve_bridge(r1, r2, gap, suction_pa, surface_tension=DEFAULT_SURFACE_TENSION, contact_angle_rad=0.0,
                 branch="stable") -> Bridge | None:
    """Toroidal bridge at surface gap ``gap`` [m]; None beyond the rupture distance (and for
    contact_angle_rad = pi/2, where no bridge with a positive neck exists).

    ``branch="unstable"`` returns the small-neck root instead (defined for 0 < gap <= rupture distance);
    the two branches merge at the rupture distance.
    """
    values, exists = _solve_arrays(r1, r2, np.array([gap], dtype=float), suction_pa, surface_tension,
                                   contact_angle_rad, branch)
    if not exists[0]:
        return None
    return Bridge(**{name: float(value[0]) for name, value in values.items()})


def rupture_distance(r1, r2, suction_pa, surface_tension=DEFAULT_SURFACE_TENSION, contact_angle_rad=0.0) -> float:
    """Largest surface gap [m] at which a toroidal bridge exists (the fold of D(phi))."""
    validate_parameters(r1, r2, suction_pa, surface_tension, contact_angle_rad)
    r_small, r_large = sorted((float(r1), float(r2)))
    return _fold(r_small, r_large, float(suction_pa) / float(surface_tension), float(contact_angle_rad))[1]


def bridge_force(r1, r2, gaps, suction_pa, surface_tension=DEFAULT_SURFACE_TENSION, contact_angle_rad=0.0):
    """Capillary force [N] for an array of gaps [m]; 0 beyond rupture, gap <= 0 treated as 0."""
    values, exists = _solve_arrays(r1, r2, gaps, suction_pa, surface_tension, contact_angle_rad)
    return np.where(exists, values["force"], 0.0)
