"""Toroidal capillary bridge reference (ftmodes.capillary.toroidal): geometry, closed forms, limits."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from ftmodes.capillary import toroidal

T = 0.073
R = 1e-5


def approx(expected, rel=1e-12, abs=0.0):
    # SI values here are ~1e-17..1e-5: never let pytest's default abs=1e-12 swallow the comparison
    return pytest.approx(expected, rel=rel, abs=abs)

# (r1, r2, gap, suction, theta) spanning the paper's regime plus unequal radii, contact angles, S = 0
CASES = [
    (R, R, 0.0, 20e3, 0.0),
    (R, R, 0.05 * R, 20e3, 0.0),
    (R, 1.5 * R, 0.02 * R, 5e3, 0.0),
    (0.5 * R, 1.5 * R, 0.01 * R, 50e3, 0.4),
    (1.5 * R, 0.5 * R, 0.0, 200e3, 1.0),
    (R, 2 * R, 0.1 * R, 0.0, 0.3),
]


def _solve(case):
    r1, r2, gap, suction, theta = case
    bridge = toroidal.solve_bridge(r1, r2, gap, suction, T, theta)
    assert bridge is not None
    return bridge


@pytest.mark.parametrize("case", CASES)
def test_equations_a_to_d_and_contact_angle_geometry(case):
    r1, r2, gap, suction, theta = case
    b = _solve(case)
    height = b.r_int + b.r_ext
    assert b.r_int > 0 and b.r_ext > 0
    # (a), (b), (c) relative to the bridge size, (d) relative to the meridian curvature term
    assert abs(r1 * math.sin(b.phi1) + b.r_ext * math.sin(b.phi1 + theta) - height) < 1e-12 * height
    assert abs(r2 * math.sin(b.phi2) + b.r_ext * math.sin(b.phi2 + theta) - height) < 1e-12 * height
    lhs_c = r1 * (1 - math.cos(b.phi1)) + r2 * (1 - math.cos(b.phi2)) + gap
    assert abs(lhs_c - b.r_ext * (math.cos(b.phi1 + theta) + math.cos(b.phi2 + theta))) < 1e-12 * height
    assert abs(suction - T * (1 / b.r_ext - 1 / b.r_int)) < 1e-12 * T / b.r_ext
    assert b.force == approx(suction * math.pi * b.r_int**2 + 2 * math.pi * T * b.r_int, rel=1e-14)
    # independent geometric statement of the contact angle: a circle of radius r_ext meeting a sphere of
    # radius R_i at angle theta (through the liquid) has its centre at distance^2 R^2 + r^2 + 2 R r cos(theta)
    centre = np.array([b.neck_x, height])
    for sphere_centre, radius, phi in (((0.0, 0.0), r1, b.phi1), ((r1 + r2 + gap, 0.0), r2, b.phi2)):
        dist2 = np.sum((centre - np.array(sphere_centre)) ** 2)
        expected = radius**2 + b.r_ext**2 + 2 * radius * b.r_ext * math.cos(theta)
        assert dist2 == approx(expected, rel=1e-12)
        # the triple line lies on the meridian circle
        sign = 1.0 if sphere_centre[0] == 0.0 else -1.0
        triple = np.array([sphere_centre[0] + sign * radius * math.cos(phi), radius * math.sin(phi)])
        assert np.hypot(*(triple - centre)) == approx(b.r_ext, rel=1e-12)


@pytest.mark.parametrize("case", CASES)
def test_volume_closed_form_matches_quadrature_of_profile(case):
    r1, r2, gap, suction, theta = case
    b = _solve(case)
    height = b.r_int + b.r_ext
    centre2 = r1 + r2 + gap
    x1, x2 = r1 * math.cos(b.phi1), centre2 - r2 * math.cos(b.phi2)

    def wet_area(x):  # water cross-section: inside the meridian arc, outside both spheres
        y = height - math.sqrt(max(b.r_ext**2 - (x - b.neck_x) ** 2, 0.0))
        inside1 = max(r1**2 - x**2, 0.0)
        inside2 = max(r2**2 - (x - centre2) ** 2, 0.0)
        return math.pi * (y * y - inside1 - inside2)

    breaks = sorted({min(max(p, x1), x2) for p in (r1, centre2 - r2, b.neck_x)})
    volume, err = quad(wet_area, x1, x2, points=breaks, epsabs=0, epsrel=1e-13, limit=200)
    assert b.volume > 0
    assert b.volume == approx(volume, rel=1e-10)


@pytest.mark.parametrize("case", CASES)
def test_swapping_spheres_swaps_filling_angles_only(case):
    r1, r2, gap, suction, theta = case
    b = _solve(case)
    s = toroidal.solve_bridge(r2, r1, gap, suction, T, theta)
    assert s.force == approx(b.force, rel=1e-13)
    assert s.volume == approx(b.volume, rel=1e-12)
    assert (s.phi1, s.phi2) == approx((b.phi2, b.phi1), rel=1e-13)
    assert s.neck_x == approx(r1 + r2 + gap - b.neck_x, rel=1e-12)
    assert toroidal.rupture_distance(r2, r1, suction, T, theta) == toroidal.rupture_distance(r1, r2, suction, T,
                                                                                             theta)


@pytest.mark.parametrize("case", [c for c in CASES if c[0] != c[1]])
def test_parametrising_by_the_other_sphere_gives_the_same_bridge(case):
    # the solver parametrises by the smaller sphere; solving (b) for the *smaller* sphere's angle from the
    # larger one's must give back the same point of the solution curve
    r1, r2, gap, suction, theta = case
    b = _solve(case)
    k = suction / T
    (r_small, phi_small), (r_large, phi_large) = sorted(((r1, b.phi1), (r2, b.phi2)))
    r_ext, r_int, phi_back, gap_back = toroidal._geometry(phi_large, r_large, r_small, k, theta)
    assert float(phi_back) == approx(phi_small, rel=1e-10)
    assert float(r_ext) == approx(b.r_ext, rel=1e-10)
    assert float(r_int) == approx(b.r_int, rel=1e-10)
    assert float(gap_back) == approx(max(gap, 0.0), abs=1e-10 * b.r_ext)


def test_zero_suction_contact_hand_solution():
    # S = 0, theta = 0, D = 0, equal spheres: r_int = r_ext and (a), (c) give sin(phi) cos(phi) / (2 - sin(phi))
    # = 1 - cos(phi), solved by sin(phi) = 4/5, cos(phi) = 3/5; so r_int = r_ext = 2R/3 and F = 4 pi R T / 3
    b = toroidal.solve_bridge(R, R, 0.0, 0.0, T)
    assert b.phi1 == approx(math.atan2(4, 3), rel=1e-13)
    assert b.r_int == approx(2 * R / 3, rel=1e-13)
    assert b.r_ext == approx(2 * R / 3, rel=1e-13)
    assert b.force == approx(4 * math.pi * R * T / 3, rel=1e-13)


@pytest.mark.parametrize("suction", [1e3, 20e3, 1e6, 1e8])
def test_equal_spheres_in_contact_closed_form(suction):
    # theta = 0, D = 0: the meridian circle is tangent to both spheres, so (r_int + r_ext)^2 = 2 R r_ext + r_ext^2;
    # with (d) the gorge force reduces exactly to F = 2 pi R T (1 - r_int / (2R))
    b = toroidal.solve_bridge(R, R, 0.0, suction, T)
    assert (b.r_int + b.r_ext) ** 2 == approx(2 * R * b.r_ext + b.r_ext**2, rel=1e-12)
    assert b.force == approx(2 * math.pi * R * T * (1 - b.r_int / (2 * R)), rel=1e-12)


@pytest.mark.parametrize(
    "r1, r2, theta",
    [(R, R, 0.0), (R, 2 * R, 0.0), (0.5 * R, 1.5 * R, 0.0), (R, R, 0.7), (R, 3 * R, 1.2)],
)
def test_derjaguin_limit_for_tiny_bridges_at_contact(r1, r2, theta):
    # S -> infinity at D = 0: F -> 4 pi T cos(theta) R1 R2 / (R1 + R2) (= 2 pi R T cos(theta) for equal
    # spheres), with a leading correction O((T / (S R))^(1/2)) (exactly -1/sqrt(2 sigma) for equal spheres)
    limit = 4 * math.pi * T * math.cos(theta) * r1 * r2 / (r1 + r2)
    sigmas = np.array([1e3, 1e4, 1e5, 1e6, 1e7])
    errors = np.array([toroidal.solve_bridge(r1, r2, 0.0, s * T / r1, T, theta).force / limit - 1 for s in sigmas])
    assert np.all(np.diff(np.abs(errors)) < 0)
    assert abs(errors[-1]) < 1e-3
    scaled = np.abs(errors) * np.sqrt(sigmas)  # converges to a constant if the rate is sigma^-1/2
    assert scaled[-1] == approx(scaled[-2], rel=0.02)
    if r1 == r2 and theta == 0.0:
        assert scaled[-1] == approx(1 / math.sqrt(2), rel=1e-3)


@pytest.mark.parametrize("r2, suction, theta", [(R, 20e3, 0.0), (1.5 * R, 5e3, 0.3), (0.6 * R, 200e3, 0.8)])
def test_rupture_fold(r2, suction, theta):
    rupture = toroidal.rupture_distance(R, r2, suction, T, theta)
    assert rupture > 0
    assert toroidal.solve_bridge(R, r2, rupture * (1 + 1e-9), suction, T, theta) is None
    assert toroidal.solve_bridge(R, r2, rupture * (1 - 1e-9), suction, T, theta) is not None
    assert toroidal.bridge_force(R, r2, np.array([rupture * (1 + 1e-9)]), suction, T, theta)[0] == 0.0
    # rupture is the maximum of D(phi): both branches exist below it and merge at it, |dphi| ~ sqrt(dD)
    separations = []
    for eps in (1e-4, 1e-6):
        stable = toroidal.solve_bridge(R, r2, rupture * (1 - eps), suction, T, theta)
        unstable = toroidal.solve_bridge(R, r2, rupture * (1 - eps), suction, T, theta, branch="unstable")
        assert stable.phi1 > unstable.phi1 and stable.r_int > unstable.r_int
        separations.append(stable.phi1 - unstable.phi1)
    assert separations[1] / separations[0] == approx(0.1, rel=0.05)
    fold = toroidal.solve_bridge(R, r2, rupture, suction, T, theta)
    other = toroidal.solve_bridge(R, r2, rupture, suction, T, theta, branch="unstable")
    assert other.phi1 == approx(fold.phi1, rel=1e-6)


@pytest.mark.parametrize("r2, suction, theta", [(R, 20e3, 0.0), (1.5 * R, 5e3, 0.3), (R, 200e3, 1.0)])
def test_force_decreases_monotonically_with_gap_on_stable_branch(r2, suction, theta):
    rupture = toroidal.rupture_distance(R, r2, suction, T, theta)
    gaps = np.linspace(0, rupture, 400)
    forces = toroidal.bridge_force(R, r2, gaps, suction, T, theta)
    assert np.all(forces > 0)
    assert np.all(np.diff(forces) < 0)
    # (the volume is not monotone at constant suction: it first grows slightly with the gap)


def test_dimensional_scaling():
    # F/(T R) = f(D/R, S R/T, R2/R1, theta): lengths scale with T/S, so
    # F(lR, lD, S/l, T) = l F,  V -> l^3 V,  rupture -> l rupture;  and F(R, D, mS, mT) = m F
    base = toroidal.solve_bridge(R, 1.3 * R, 0.03 * R, 20e3, T, 0.2)
    for lam in (1e-2, 7.0, 1e3):
        scaled = toroidal.solve_bridge(lam * R, lam * 1.3 * R, lam * 0.03 * R, 20e3 / lam, T, 0.2)
        assert scaled.force == approx(lam * base.force, rel=1e-12)
        assert scaled.volume == approx(lam**3 * base.volume, rel=1e-11)
        assert scaled.r_int == approx(lam * base.r_int, rel=1e-12)
        assert (scaled.phi1, scaled.phi2) == approx((base.phi1, base.phi2), rel=1e-12)
        assert toroidal.rupture_distance(lam * R, lam * 1.3 * R, 20e3 / lam, T, 0.2) == approx(
            lam * toroidal.rupture_distance(R, 1.3 * R, 20e3, T, 0.2), rel=1e-12)
    tension_scaled = toroidal.solve_bridge(R, 1.3 * R, 0.03 * R, 3 * 20e3, 3 * T, 0.2)
    assert tension_scaled.force == approx(3 * base.force, rel=1e-12)
    assert tension_scaled.volume == approx(base.volume, rel=1e-12)


def test_bridge_force_matches_solve_bridge_and_treats_contact_as_zero_gap():
    gaps = np.array([-1e-7, 0.0, 1e-7, 5e-7, 1e-5])
    forces = toroidal.bridge_force(R, 1.2 * R, gaps, 20e3)
    expected = [0.0 if (b := toroidal.solve_bridge(R, 1.2 * R, g, 20e3)) is None else b.force for g in gaps]
    np.testing.assert_array_equal(forces, expected)
    assert forces[0] == forces[1] > 0 and forces[-1] == 0.0
    assert toroidal.solve_bridge(R, 1.2 * R, -1e-7, 20e3).gap == 0.0


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(r1=-1e-5), "r1"),
        (dict(r2=0.0), "r2"),
        (dict(suction_pa=-1.0), "suction_pa"),
        (dict(surface_tension=0.0), "surface_tension"),
        (dict(contact_angle_rad=-0.1), "contact_angle_rad"),
        (dict(contact_angle_rad=2.0), "contact_angle_rad"),
    ],
)
def test_invalid_arguments_raise_naming_the_argument(kwargs, name):
    args = dict(r1=R, r2=R, gap=0.0, suction_pa=20e3, surface_tension=T, contact_angle_rad=0.0) | kwargs
    with pytest.raises(ValueError, match=name):
        toroidal.solve_bridge(**args)
    args.pop("gap")
    with pytest.raises(ValueError, match=name):
        toroidal.rupture_distance(**args)
