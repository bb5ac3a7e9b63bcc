"""Solid volume in a box, against closed forms: caps, half/quarter/eighth spheres, lattice packings."""

import math

import numpy as np
import pytest

from ftmodes.analysis.packing import interior_void_ratio, solid_volume_in_box, wall_distance_profile
from ftmodes.protocol import geometry

R = 1.0e-5
LO, HI = np.zeros(3), np.full(3, 1.0e-4)


def sphere(r=R):
    return 4.0 / 3.0 * math.pi * r ** 3


def test_whole_sphere_is_exact():
    v = solid_volume_in_box(np.array([[5e-5, 5e-5, 5e-5]]), np.array([R]), LO, HI)
    assert v == pytest.approx(sphere(), rel=1e-12)


@pytest.mark.parametrize("centre, fraction", [
    ([0.0, 5e-5, 5e-5], 0.5),      # on a face
    ([0.0, 0.0, 5e-5], 0.25),      # on an edge
    ([0.0, 0.0, 0.0], 0.125),      # on a corner
    ([-2e-5, 5e-5, 5e-5], 0.0),    # outside
])
def test_sphere_cut_by_faces(centre, fraction):
    v = solid_volume_in_box(np.array([centre]), np.array([R]), LO, HI)
    assert v == pytest.approx(fraction * sphere(), rel=5e-3, abs=1e-3 * sphere())


@pytest.mark.parametrize("h_over_r", [-0.8, -0.3, 0.2, 0.7])
def test_spherical_cap(h_over_r):
    # centre at signed distance h inside the face x = 0: the inside part is a cap of height r + h
    h = h_over_r * R
    v = solid_volume_in_box(np.array([[h, 5e-5, 5e-5]]), np.array([R]), LO, HI)
    height = R + h
    cap = math.pi * height ** 2 * (3 * R - height) / 3.0
    assert v == pytest.approx(cap, rel=5e-3)


def _lattice(basis, a, n):
    cells = np.array([[i, j, k] for i in range(n) for j in range(n) for k in range(n)], dtype=float)
    return ((cells[:, None, :] + np.asarray(basis)[None, :, :]) * a).reshape(-1, 3)


@pytest.mark.parametrize("name, basis, radius_over_a, phi", [
    ("simple cubic", [[0, 0, 0]], 0.5, math.pi / 6.0),
    ("fcc", [[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]], math.sqrt(2) / 4, math.pi / (3 * math.sqrt(2))),
])
def test_lattice_solid_fraction_in_an_unaligned_box(name, basis, radius_over_a, phi):
    a = 2.0e-5
    centres = _lattice(basis, a, 10)
    radii = np.full(len(centres), radius_over_a * a)
    # whole periods from an arbitrary offset: the faces cut spheres at arbitrary heights, the mean is exact
    lo = np.array([2.37, 1.81, 3.06]) * a
    hi = lo + 5 * a
    measured = solid_volume_in_box(centres, radii, lo, hi) / np.prod(hi - lo)
    assert measured == pytest.approx(phi, rel=3e-3), name


def test_margin_zero_with_all_spheres_inside_is_the_cell_void_ratio():
    rng = np.random.default_rng(3)
    box = {"xlo": 0.0, "xhi": 2e-4, "ylo": 0.0, "yhi": 2e-4, "zlo": 0.0, "zhi": 2e-4}
    radii = rng.uniform(0.5e-5, 1.5e-5, 60)
    centres = geometry.random_nonoverlapping(rng, radii, np.zeros(3), np.full(3, 2e-4))
    assert interior_void_ratio(centres, radii, box, 0.0) == pytest.approx(
        geometry.void_ratio(box, 2 * radii), rel=1e-12)


def test_a_margin_that_leaves_no_interior_is_refused():
    box = {"xlo": 0.0, "xhi": 1e-4, "ylo": 0.0, "yhi": 1e-4, "zlo": 0.0, "zhi": 1e-4}
    with pytest.raises(ValueError, match="margin"):
        interior_void_ratio(np.array([[5e-5] * 3]), np.array([R]), box, 6e-5)


def test_wall_distance_profile_of_a_lattice_is_flat_and_sees_an_empty_layer():
    """Simple cubic lattice with a one-period empty layer at every wall: shells of whole periods inside
    have pi/6, the empty layer 0."""
    a = 2.0e-5
    centres = _lattice([[0, 0, 0]], a, 10) + 1.5 * a  # cells [a, 11a) in a box [0, 12a]
    radii = np.full(len(centres), 0.5 * a)
    box = {f"{axis}{end}": value for axis in "xyz" for end, value in (("lo", 0.0), ("hi", 12 * a))}
    distance, phi = wall_distance_profile(centres, radii, box, a, 4 * a)
    np.testing.assert_allclose(distance, [0.5 * a, 1.5 * a, 2.5 * a, 3.5 * a])
    assert phi[0] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(phi[1:], math.pi / 6.0, rtol=3e-3)


def test_disk_rectangle_area_against_a_fine_grid():
    from ftmodes.analysis.packing import _disk_rectangle_area
    rng = np.random.default_rng(7)
    n = 1200
    u = (np.arange(n) + 0.5) / n * 2 - 1  # grid over the disk's bounding square, radius 1
    gx, gy = np.meshgrid(u, u, indexing="ij")
    disk = gx ** 2 + gy ** 2 <= 1.0
    for _ in range(20):
        x1, x2 = np.sort(rng.uniform(-1.3, 1.3, 2))
        y1, y2 = np.sort(rng.uniform(-1.3, 1.3, 2))
        grid = np.count_nonzero(disk & (gx >= x1) & (gx <= x2) & (gy >= y1) & (gy <= y2)) * (2.0 / n) ** 2
        exact = float(_disk_rectangle_area(np.array(1.0), np.array(x1), np.array(x2), np.array(y1), np.array(y2)))
        assert exact == pytest.approx(grid, abs=5e-3), (x1, x2, y1, y2)
