"""Exact axisymmetric Young-Laplace capillary bridge between two spheres at constant suction.

Independent reference for the toroidal approximation (toroidal.py).

Sign convention and profile equation
------------------------------------
Axis x along the line of centres, y the distance from it; water inside (small y), air outside. With
principal curvatures counted positive when their centre lies in the air, Young-Laplace reads
S = u_a - u_w = T (kappa_meridian + kappa_azimuthal), i.e. the mean curvature is fixed,
kappa_m + kappa_a = S/T (for the toroidal neck: 1/r_ext - 1/r_int, eq 12). In arc length s along the
meridian (moving in +x), with psi the tangent angle to the x axis:

    dx/ds = cos psi,  dy/ds = sin psi,  dpsi/ds = kappa_m = S/T + cos(psi)/y

(the azimuthal curvature is -cos(psi)/y: its centre is on the axis, in the water). The neck is at
psi = 0, y = r_int, and the profile is symmetric about it. On the meniscus psi grows monotonically
(dpsi/ds > 0 while psi < pi/2), so psi is used as the independent variable:

    dx/dpsi = cos(psi) y / (k y + cos psi),  dy/dpsi = sin(psi) y / (k y + cos psi),   k = S/T.

Contact with sphere i (radius R_i) at filling angle phi_i and contact angle theta requires the
tangent angle psi_i = pi/2 - phi_i - theta (measured going away from the neck) and
y(psi_i) = R_i sin(phi_i) = R_i cos(theta + psi_i): the first root of y(psi) - R_i cos(theta + psi)
on (0, pi/2 - theta) (it exists when r_int < R_i cos theta, i.e. when the neck lies between the two
triple lines, which always holds for theta = 0). The sphere centre then sits at
x_i + R_i cos(phi_i) from the neck, so for one neck radius the gap follows directly:

    D(r_int) = x_1 + x_2 - R_1 (1 - cos phi_1) - R_2 (1 - cos phi_2).

The single shooting unknown is r_int (the neck position follows from the contact conditions); the
stable bridge is the root of D(r_int) = gap on the large-neck side of the fold max D = rupture distance.

Force invariant: F(s) = pi S y^2 + 2 pi T y cos(psi) has dF/ds = 0 on any solution, so the gorge force
(neck: pi S r_int^2 + 2 pi T r_int) equals the force at either triple line (suction on the wetted
cap's projected area plus the axial component of the tension) - a conservation check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from . import toroidal

__all__ = ["ExactBridge", "solve_exact_bridge", "solve_exact_bridges", "exact_rupture_distance"]

_RTOL = 1e-12


@dataclass(frozen=True)
class ExactBridge:
    """Exact Young-Laplace bridge. Lengths m, angles rad, forces N (attractive positive), volume m^3."""

    force: float  # gorge method at the neck
    force_contact1: float  # same force evaluated at the triple line on sphere 1
    force_contact2: float  # ... and on sphere 2
    r_int: float
    phi1: float
    phi2: float
    volume: float
    gap: float
    neck_x: float  # axial distance from the centre of sphere 1 to the neck


@dataclass(frozen=True)
class _Shot:
    gap: float  # dimensionless (units of the length scale)
    x: tuple  # axial neck-to-triple-line distances (sphere 1, sphere 2)
    y: tuple  # triple-line radii
    psi: tuple  # meniscus tangent angles at the triple lines
    phi: tuple  # filling angles
    revolved: tuple  # integral of y^2 dx from the neck to each triple line


def _shoot(y0: float, k: float, rho1: float, rho2: float, theta: float) -> _Shot | None:
    """Integrate the meniscus from a neck of radius y0 (dimensionless; k = S L / T) to both spheres."""
    psi_end = math.pi / 2 - theta
    if psi_end <= 0 or not (0 < y0 < min(rho1, rho2) * math.cos(theta)):
        return None

    def rhs(psi, state):
        _, y, _ = state
        cos_psi = math.cos(psi)
        scale = y / (k * y + cos_psi)
        dx = cos_psi * scale
        return [dx, math.sin(psi) * scale, y * y * dx]

    def contact(rho):
        def event(psi, state):
            return state[1] - rho * math.cos(theta + psi)

        return event

    # stop at the triple line that is reached last (the larger sphere); equal spheres share one event
    if rho1 == rho2:
        events = [contact(rho1)]
        events[0].terminal = True
    else:
        events = [contact(rho1), contact(rho2)]
        events[0].terminal = rho1 > rho2
        events[1].terminal = rho2 > rho1
    sol = solve_ivp(rhs, (0.0, psi_end), [0.0, y0, 0.0], method="DOP853", rtol=_RTOL, atol=1e-14 * y0,
                    events=events)
    if sol.status < 0 or any(len(t) == 0 for t in sol.t_events):
        return None
    t_events = sol.t_events * 2 if rho1 == rho2 else sol.t_events
    y_events = sol.y_events * 2 if rho1 == rho2 else sol.y_events
    psi_c = (float(t_events[0][0]), float(t_events[1][0]))
    states = (y_events[0][0], y_events[1][0])
    phi = tuple(psi_end - p for p in psi_c)
    gap = (states[0][0] + states[1][0] - 2 * rho1 * math.sin(phi[0] / 2) ** 2
           - 2 * rho2 * math.sin(phi[1] / 2) ** 2)
    return _Shot(gap=float(gap), x=(states[0][0], states[1][0]), y=(states[0][1], states[1][1]), psi=psi_c,
                 phi=phi, revolved=(states[0][2], states[1][2]))


def _gap_of(y0, k, rho1, rho2, theta):
    shot = _shoot(y0, k, rho1, rho2, theta)
    return math.nan if shot is None else shot.gap


@lru_cache(maxsize=256)
def _exact_fold(k, rho1, rho2, theta, y_guess):
    """(y_fold, gap_fold, y_top): maximum of D(r_int) and the largest admissible neck radius."""
    y_top = min(rho1, rho2) * math.cos(theta) * (1 - 1e-9)
    grid = np.geomspace(max(0.2 * y_guess, 1e-6 * y_top), min(4.0 * y_guess, y_top), 24)
    gaps = np.array([_gap_of(y, k, rho1, rho2, theta) for y in grid])
    if np.all(np.isnan(gaps)):
        raise RuntimeError("young_laplace: no meniscus found near the toroidal fold")
    i_max = int(np.nanargmax(gaps))
    if i_max == 0 or i_max == len(grid) - 1:
        raise RuntimeError("young_laplace: fold not bracketed by the scan around the toroidal fold")
    res = minimize_scalar(lambda y: -_gap_of(y, k, rho1, rho2, theta), bounds=(grid[i_max - 1], grid[i_max + 1]),
                          method="bounded", options={"xatol": 1e-10 * grid[i_max]})
    y_fold, gap_fold = float(res.x), -float(res.fun)
    if not gap_fold >= gaps[i_max]:
        y_fold, gap_fold = float(grid[i_max]), float(gaps[i_max])
    return y_fold, gap_fold, y_top


def _scaled(r1, r2, suction_pa, surface_tension, contact_angle_rad):
    toroidal.validate_parameters(r1, r2, suction_pa, surface_tension, contact_angle_rad)
    if contact_angle_rad >= math.pi / 2:
        raise ValueError("contact_angle_rad must be < pi/2 for the exact solver (no bridge at pi/2)")
    length = min(r1, r2)
    k = suction_pa * length / surface_tension
    fold = toroidal.solve_bridge(r1, r2, toroidal.rupture_distance(r1, r2, suction_pa, surface_tension,
                                                                   contact_angle_rad),
                                 suction_pa, surface_tension, contact_angle_rad)
    y_guess = fold.r_int / length
    return length, k, r1 / length, r2 / length, float(contact_angle_rad), y_guess


def exact_rupture_distance(r1, r2, suction_pa, surface_tension=0.073, contact_angle_rad=0.0) -> float:
    """Largest gap [m] with an exact Young-Laplace bridge (fold of D(r_int))."""
    length, k, rho1, rho2, theta, y_guess = _scaled(r1, r2, suction_pa, surface_tension, contact_angle_rad)
    return _exact_fold(k, rho1, rho2, theta, y_guess)[1] * length


def solve_exact_bridge(r1, r2, gap, suction_pa, surface_tension=0.073, contact_angle_rad=0.0) -> ExactBridge | None:
    """Exact bridge on the stable branch at surface gap ``gap`` (<= 0 treated as 0); None beyond rupture
    (more than 1e-14 relative beyond the fold)."""
    return solve_exact_bridges(r1, r2, [gap], suction_pa, surface_tension, contact_angle_rad)[0]


def solve_exact_bridges(r1, r2, gaps, suction_pa, surface_tension=0.073, contact_angle_rad=0.0) -> list:
    """``solve_exact_bridge`` at each of ``gaps`` (one setup for all; after the first, each neck radius is
    bracketed next to the one predicted from the previous solutions, a few shots instead of a search of the
    whole stable branch: a table's curve in a fraction of the time)."""
    length, k, rho1, rho2, theta, y_guess = _scaled(r1, r2, suction_pa, surface_tension, contact_angle_rad)
    y_fold, gap_fold, y_top = _exact_fold(k, rho1, rho2, theta, y_guess)
    gap_top = None
    solved: list = []  # (target, y0) of the solutions so far

    def residual(y, target):
        return _gap_of(y, k, rho1, rho2, theta) - target

    out = []
    for gap in gaps:
        target = max(float(gap), 0.0) / length
        if target > gap_fold * (1 + 1e-14):
            out.append(None)
            continue
        # a gap given as the rupture distance itself may exceed the fold by the round-off of the scaling
        target = min(target, gap_fold)
        if gap_top is None:
            gap_top = _gap_of(y_top, k, rho1, rho2, theta)
            if not gap_top < target:
                raise NotImplementedError("young_laplace: stable neck would lie outside the triple lines "
                                          "(large contact angle / very unequal spheres) - not supported")
        if target == gap_fold:
            y0 = y_fold
        else:
            lo, hi = y_fold, y_top
            if len(solved) >= 2:
                (t1, y1), (t2, y2) = solved[-2], solved[-1]
                guess = y2 + (target - t2) * (y2 - y1) / (t2 - t1) if t2 != t1 else y2
                width = 1e-3 * (y_top - y_fold)
                for _ in range(8):  # widen until the root is bracketed (D decreases along the branch)
                    a, b = max(guess - width, y_fold), min(guess + width, y_top)
                    if residual(a, target) >= 0 >= residual(b, target):
                        lo, hi = a, b
                        break
                    width *= 8
            y0 = brentq(residual, lo, hi, args=(target,), xtol=1e-14 * y_fold, rtol=1e-13)
        solved.append((target, y0))
        out.append(_bridge(y0, target, length, k, rho1, rho2, theta, surface_tension))
    return out


def _bridge(y0, target, length, k, rho1, rho2, theta, tension) -> ExactBridge:
    """The bridge of neck radius y0 (dimensionless) at the dimensionless gap target."""
    shot = _shoot(y0, k, rho1, rho2, theta)
    unit_force = tension * length  # dimensionless force F / (T L) = pi k y^2 + 2 pi y cos(psi)

    def invariant(y, psi):
        return (math.pi * k * y * y + 2 * math.pi * y * math.cos(psi)) * unit_force

    caps = sum(math.pi * h * h * (3 * rho - h) / 3 for h, rho in
               ((2 * rho1 * math.sin(shot.phi[0] / 2) ** 2, rho1), (2 * rho2 * math.sin(shot.phi[1] / 2) ** 2, rho2)))
    volume = (math.pi * (shot.revolved[0] + shot.revolved[1]) - caps) * length**3
    return ExactBridge(
        force=invariant(y0, 0.0),
        force_contact1=invariant(shot.y[0], shot.psi[0]),
        force_contact2=invariant(shot.y[1], shot.psi[1]),
        r_int=y0 * length,
        phi1=shot.phi[0],
        phi2=shot.phi[1],
        volume=volume,
        gap=target * length,
        neck_x=(shot.x[0] + rho1 * math.cos(shot.phi[0])) * length,
    )
