"""The capillary/toroidal table against the exact toroidal solution, in C++ (no LIGGGHTS needed).

tests/capillary_table_check.cpp builds the table of envs/liggghts/models/capillary_toroidal_geometry.h with
the model's settings and compares it with the exact solution of the same header at random radii and table
variables (the exact solution is checked against the Python reference through LIGGGHTS in
test_capillary_liggghts.py). Bounds: force 1e-8, volume 3e-8 relative (measured ~1e-9 and ~4e-9 for the
study's radii, a few times more for a 1:3 radius range); and the model's own init self-check (printed to
the LIGGGHTS log) must see errors of the same size as the random samples (it decides whether the table is
used).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from conftest import compile_model_check

SOURCE = Path(__file__).parent / "capillary_table_check.cpp"

F_TOL, V_TOL = 1e-8, 3e-8


@pytest.fixture(scope="module")
def checker(tmp_path_factory):
    return compile_model_check(SOURCE, tmp_path_factory.mktemp("check"))


def run_check(exe, suction, theta_deg, rmin, rmax, nsamples=300):
    out = subprocess.run([str(exe), repr(suction), repr(theta_deg), repr(rmin), repr(rmax), str(nsamples)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    words = out.stdout.split()
    return {words[k]: float(words[k + 1]) for k in range(0, len(words), 2)}


# (suction Pa, mean contact angle deg, rmin, rmax): the study (narrow PSD, 20 kPa, theta 0), other
# suctions and angles, zero suction, a monodisperse set, and the wide PSD (1:3 radius range)
CASES = {
    "study": (20e3, 0.0, 9e-6, 11e-6),
    "5kPa-30deg": (5e3, 30.0, 9e-6, 13e-6),
    "zero-suction": (0.0, 0.0, 9e-6, 11e-6),
    "200kPa-45deg": (200e3, 45.0, 9e-6, 11e-6),
    "monodisperse": (20e3, 0.0, 10e-6, 10e-6),
    "wide": (20e3, 0.0, 5e-6, 15e-6),
}


@pytest.mark.timeout(300)
@pytest.mark.parametrize("case", sorted(CASES))
def test_table_matches_exact_solution(checker, case):
    result = run_check(checker, *CASES[case])
    assert result["maxF"] < F_TOL and result["maxV"] < V_TOL, result
    # the init self-check sees the same order of error as random points (within 10x), and passes the
    # model's acceptance bound 1e-7 (above which the model falls back to the exact solution)
    assert result["selfF"] < 1e-7 and result["selfV"] < 1e-7, result
    assert result["selfF"] > 0.1 * result["maxF"] and result["selfV"] > 0.1 * result["maxV"], result


@pytest.mark.timeout(300)
def test_table_error_shrinks_with_resolution(checker):
    """The bound is the interpolation's, not a floor of the exact solver: the wide range (coarser radius
    nodes, capped at 64 per axis) must be less accurate than the narrow one."""
    narrow = run_check(checker, *CASES["study"])
    wide = run_check(checker, *CASES["wide"])
    assert wide["nr"] == 64 and narrow["nr"] < 64
    assert wide["maxF"] > 1.5 * narrow["maxF"], (narrow, wide)
