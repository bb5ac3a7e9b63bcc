"""LIGGGHTS cohesion model capillary/exact against the Python Young-Laplace solver (ftmodes.capillary.young_laplace).

The two-particle runs of tests/test_capillary_liggghts.py (in.capillary_pair: particle 2 pulled out of a
small overlap beyond rupture, pushed back to 0.35 D_rup, then into contact) with `cohesion capillary/exact`
and the study's table (tests/test_capillary_exact.py): forces of `compute pair/gran/local` at every dumped gap
and the water volume (sum and half per atom) against the Python solver at the same gap, 1e-6 relative (the
table's interpolation error, tests/test_capillary_exact.py, is far below it); rupture between the last bridged
and the first broken step around the exact D_rup; no bridge on the way back, a bridge again at contact;
contact force = Hertz + the exact bridge at D = 0 (2.8 % above the toroidal one). On 2 MPI ranks with the
spheres on different ranks (where the OpenMPI build exists) the serial forces, volumes and counts to 1e-12.
Bad input (no table, another table's key, another suction, radii outside the table) stops with an ERROR.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ftmodes.capillary import exact_table, toroidal, young_laplace
from ftmodes.solver import Launch, SolverError, run_liggghts

from test_capillary_exact import SUCTION, study_table
from test_capillary_liggghts import (INPUT, TENSION, _hertz_force, attractive_normal_force, read_dump_local,
                                     read_thermo)

pytestmark = [pytest.mark.liggghts, pytest.mark.timeout(300)]

REL_TOL = 1e-6
MPI_TOL = 1e-12
TOROIDAL_PAIR_STYLE = ("pair_style      gran model ${model} tangential history cohesion capillary/toroidal "
                       "form_initial_bridges ${initial} capillary_table ${table}")
EXACT_PAIR_STYLE = ("variable        capillaryExactTable string ${exact_table}\n"
                    "variable        capillaryExactTableKey string ${exact_key}\n"
                    "pair_style      gran model ${model} tangential history cohesion capillary/exact "
                    "form_initial_bridges ${initial}")
# (r1, r2, model): radii inside the study's table (9-11 um at 20 kPa, theta 0)
CASES = {"unequal-hertz": (9.5e-6, 10.5e-6, "hertz"), "equal-hooke": (10e-6, 10e-6, "hooke")}


def exact_input(text: str, folder: Path) -> Path:
    assert TOROIDAL_PAIR_STYLE in text
    path = folder / "in.capillary_pair_exact"
    folder.mkdir(parents=True, exist_ok=True)
    path.write_text(text.replace(TOROIDAL_PAIR_STYLE, EXACT_PAIR_STYLE))
    return path


def pull_variables(r1, r2, model, table: Path, key: str, **extra) -> dict:
    d_rup = young_laplace.exact_rupture_distance(r1, r2, SUCTION, TENSION, 0.0)
    travel, overlap = 1e-9, 1e-9
    n1 = math.ceil((1.15 * d_rup + overlap) / travel)
    n2 = math.ceil(0.8 * d_rup / travel)
    n3 = math.ceil(0.35 * d_rup / travel) + 30
    return dict(d1=repr(2 * r1), d2=repr(2 * r2), x2=repr(r1 + r2 - overlap), suction=repr(SUCTION),
                theta1="0.0", theta2="0.0", vel="1.0", dt="1e-9", nsteps1=n1, nsteps2=n2, nsteps3=n3, every=25,
                skin=repr(0.1 * r1), model=model, initial="on", table="on", exact_table=str(table),
                exact_key=key, **extra)


def run(input_path, workdir, variables, binary=None, launch=None):
    workdir.mkdir(parents=True, exist_ok=True)
    log = workdir / "log.liggghts"
    run_liggghts(input_path, workdir, log, timeout_s=240, variables=variables, binary=binary,
                 launch=launch or Launch(1))
    return read_thermo(log), read_dump_local(workdir / "pairs.dump")


@pytest.fixture(scope="module")
def table():
    path = study_table()
    return path, exact_table.read(path).key


@pytest.fixture(scope="module", params=sorted(CASES))
def pull(request, table, tmp_path_factory):
    r1, r2, model = CASES[request.param]
    folder = tmp_path_factory.mktemp(f"exact-{request.param}")
    variables = pull_variables(r1, r2, model, *table)
    thermo, pairs = run(exact_input(INPUT.read_text(), folder), folder / "run", variables)
    return dict(r1=r1, r2=r2, model=model, n1=variables["nsteps1"], thermo=thermo, pairs=pairs,
                d_rup=young_laplace.exact_rupture_distance(r1, r2, SUCTION, TENSION, 0.0),
                log=(folder / "run" / "log.liggghts").read_text())


def test_force_matches_the_python_solver(pull):
    pairs = pull["pairs"]
    apart = pairs[(pairs.delta < 0) & (pairs.step <= pull["n1"])]
    assert len(apart) > 50
    gaps = -apart.delta.to_numpy()
    expected = np.array([b.force for b in young_laplace.solve_exact_bridges(pull["r1"], pull["r2"], gaps, SUCTION,
                                                                          TENSION, 0.0)])
    rel = np.abs(attractive_normal_force(apart) / expected - 1)
    assert rel.max() < REL_TOL, f"max rel err {rel.max():.2e} at gap {gaps[rel.argmax()]:.6e}"
    assert np.abs(apart[["ftx", "fty", "ftz"]].to_numpy()).max() <= 1e-12 * expected.max()
    assert "capillary/exact: table" in pull["log"]


def test_rupture_at_the_exact_distance_and_no_reforming(pull):
    thermo, n1, d_rup = pull["thermo"], pull["n1"], pull["d_rup"]
    out = thermo[thermo.step <= n1]
    assert out.nb.iloc[0] == 2
    attached = out[out.nb > 0]
    last_with = attached.iloc[-1]
    first_without = out[out.step > last_with.step].iloc[0]
    assert last_with.gap < d_rup <= first_without.gap + 1e-15
    assert first_without.gap - last_with.gap <= 1e-9 * (1 + 1e-6)
    # the exact bridge ruptures farther out than the toroidal one (the project's pair-level comparison: ~17 %)
    assert d_rup > 1.05 * toroidal.rupture_distance(pull["r1"], pull["r2"], SUCTION, TENSION, 0.0)
    back = thermo[(thermo.step > n1) & (thermo.gap > 0)]
    assert back.gap.min() < 0.5 * d_rup and (back.nb == 0).all() and (back.vw == 0).all()
    touching = thermo[(thermo.step > n1) & (thermo.gap < -1e-15)]
    assert len(touching) > 5 and (touching.nb == 2).all()


def test_water_volume_matches_the_python_solver(pull):
    thermo = pull["thermo"]
    rows = thermo[(thermo.step <= pull["n1"]) & (thermo.nb == 2) & (thermo.gap > 0)]
    rows = rows.iloc[:: max(1, len(rows) // 30)]
    expected = np.array([b.volume for b in young_laplace.solve_exact_bridges(pull["r1"], pull["r2"], rows.gap,
                                                                           SUCTION, TENSION, 0.0)])
    np.testing.assert_allclose(rows.vw.to_numpy(), expected, rtol=REL_TOL, atol=0)
    np.testing.assert_allclose(rows.vw1.to_numpy(), 0.5 * expected, rtol=REL_TOL, atol=0)
    np.testing.assert_array_equal(rows.vw1.to_numpy(), rows.vw2.to_numpy())


def test_contact_force_is_hertz_plus_the_exact_bridge(table, tmp_path):
    r1, r2, overlap = 9.5e-6, 10.5e-6, 2e-10
    variables = pull_variables(r1, r2, "hertz", *table)
    variables.update(vel="0.0", nsteps1=10, nsteps2=0, nsteps3=0, every=5, x2=repr(r1 + r2 - overlap))
    thermo, pairs = run(exact_input(INPUT.read_text(), tmp_path), tmp_path / "run", variables)
    assert len(pairs) >= 2 and (pairs.delta > 0).all()
    capillary = attractive_normal_force(pairs) + np.array([_hertz_force(r1, r2, d) for d in pairs.delta])
    expected = young_laplace.solve_exact_bridge(r1, r2, 0.0, SUCTION, TENSION, 0.0)
    np.testing.assert_allclose(capillary, expected.force, rtol=REL_TOL, atol=0)
    np.testing.assert_allclose(thermo.vw, expected.volume, rtol=REL_TOL, atol=0)
    # not the toroidal law: its contact force is 2-3 % lower
    assert expected.force > 1.01 * toroidal.solve_bridge(r1, r2, 0.0, SUCTION, TENSION, 0.0).force


BAD = {
    "no-table": ("variable        capillaryExactTable string ${exact_table}\n", "", "capillaryExactTable"),
    "other-key": ("string ${exact_key}", "string 0123456789abcdef", "key"),
    "other-suction": ("matricSuction scalar ${suction}", "matricSuction scalar 21000", "matricSuction"),
    "radius-outside": ("set             atom 2 diameter ${d2}", "set             atom 2 diameter 2.6e-5", "covers radii"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_stops_with_a_message(case, table, tmp_path):
    old, new, word = BAD[case]
    text = exact_input(INPUT.read_text(), tmp_path).read_text()
    assert old in text
    path = tmp_path / "in.bad"
    path.write_text(text.replace(old, new))
    variables = pull_variables(10e-6, 10e-6, "hertz", *table)
    variables.update(vel="0.0", nsteps1=5, nsteps2=0, nsteps3=0, every=5)
    with pytest.raises(SolverError) as err:
        run(path, tmp_path / "run", variables)
    assert "ERROR" in str(err.value) and "capillary/exact" in str(err.value) and word in str(err.value), str(err.value)


def test_two_ranks_give_the_serial_pull_off(table, tmp_path, liggghts_path, liggghts_mpi_path):
    """The pull-off with the two spheres on different ranks (the split input of tests/test_mpi_liggghts.py)."""
    from test_mpi_liggghts import pair_input

    inp = exact_input(pair_input(tmp_path).read_text(), tmp_path)
    r1, r2, model = CASES["unequal-hertz"]
    ts, ps = run(inp, tmp_path / "serial", pull_variables(r1, r2, model, *table, px=1), binary=liggghts_path,
                 launch=Launch(1))
    tp, pp = run(inp, tmp_path / "two-ranks", pull_variables(r1, r2, model, *table, px=2),
                 binary=liggghts_mpi_path, launch=Launch(2))
    assert "2 by 1 by 1 MPI processor grid" in (tmp_path / "two-ranks" / "log.liggghts").read_text()
    assert len(ts) == len(tp) > 1000 and (ts.nb == 0).any() and (ts.nb == 2).any()
    for col in ("nb", "nb1", "nb2"):
        np.testing.assert_array_equal(tp[col].to_numpy(), ts[col].to_numpy(), err_msg=col)
    for col in ("vw", "vw1", "vw2"):
        np.testing.assert_allclose(tp[col].to_numpy(), ts[col].to_numpy(), rtol=MPI_TOL,
                                   atol=MPI_TOL * np.abs(ts[col]).max(), err_msg=col)
    assert len(ps) == len(pp) > 50
    np.testing.assert_allclose(attractive_normal_force(pp), attractive_normal_force(ps), rtol=MPI_TOL, atol=0)
