"""LIGGGHTS cohesion model capillary/toroidal against the Python reference ftmodes.capillary.toroidal.

Two-particle runs (tests/liggghts_inputs/in.capillary_pair): particle 1 fixed, particle 2 pulled away
from a small overlap at constant speed, pushed back to a gap below D_rup and then into contact.
Forces come from `compute pair/gran/local` dumped with `dump local`; bridge count and water volume
from `compute reduce` of the model's per-atom outputs and from those of atoms 1 and 2, printed every step
by thermo. Force and volume tolerance 1e-6 relative with atol = 0 (forces are ~1e-6 N, volumes ~1e-17 m^3),
for both the tabulated model (default `capillary_table on`) and the exact per-step solution (`off`);
measured agreement ~1e-9 (table) and ~1e-13 (exact) (envs/liggghts/README.md). The table's own error
against the exact solution is tested tighter (TABLE_TOL) on the same runs.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ftmodes.capillary import toroidal
from ftmodes.solver import SolverError, run_liggghts

pytestmark = pytest.mark.liggghts

INPUT = Path(__file__).parent / "liggghts_inputs" / "in.capillary_pair"
TENSION = 0.073
YOUNG, POISSON = 7e10, 0.25
REL_TOL = 1e-6
# table vs exact solution in LIGGGHTS (same runs, same gaps): the table's interpolation error is ~1e-9
# (envs/liggghts/README.md); 2e-8 leaves room for the float-stored higher cubic coefficients
TABLE_TOL = 2e-8

PGL_COLUMNS = ["x1", "y1", "z1", "x2", "y2", "z2", "id1", "id2", "periodic", "fx", "fy", "fz",
               "fnx", "fny", "fnz", "ftx", "fty", "ftz", "delta", "cpx", "cpy", "cpz"]


def read_dump_local(path: Path) -> pd.DataFrame:
    """All entries of a LIGGGHTS `dump local` file, with a `step` column."""
    rows, lines, k = [], path.read_text().splitlines(), 0
    while k < len(lines):
        if lines[k].startswith("ITEM: TIMESTEP"):
            step = int(lines[k + 1])
            n = int(lines[k + 3])
            header = k + 8  # TIMESTEP, NUMBER OF ENTRIES, BOX BOUNDS (3 lines), ENTRIES
            assert lines[header].startswith("ITEM: ENTRIES"), lines[header]
            for line in lines[header + 1: header + 1 + n]:
                rows.append([step, *map(float, line.split())])
            k = header + 1 + n
        else:
            k += 1
    return pd.DataFrame(rows, columns=["step", *PGL_COLUMNS])


# thermo header as LIGGGHTS prints `step v_gap c_nb c_vw v_nb1 v_nb2 v_vw1 v_vw2` (prefixes dropped)
THERMO_COLUMNS = ["Step", "gap", "nb", "vw", "nb1", "nb2", "vw1", "vw2"]


def read_thermo(log: Path) -> pd.DataFrame:
    """Thermo rows of every run in a log (columns step gap nb vw nb1 nb2 vw1 vw2: bridge count and water volume
    summed over atoms and of atoms 1 and 2), duplicates at run boundaries dropped (the first row of a run is
    the state after the previous run's last step, recomputed at setup: kept as the later one)."""
    rows, inside = [], False
    for line in log.read_text().splitlines():
        words = line.split()
        if words[:1] == ["Step"]:
            inside, names = True, words
            assert names == THERMO_COLUMNS, names
            continue
        if inside and line.startswith("Loop time"):
            inside = False
            continue
        if inside and len(words) == len(names):
            try:
                rows.append([float(w) for w in words])
            except ValueError:
                pass
    frame = pd.DataFrame(rows, columns=["step", *THERMO_COLUMNS[1:]])
    return frame.drop_duplicates("step", keep="last").reset_index(drop=True)


def run_pair(workdir: Path, r1, r2, suction, theta1_deg=0.0, theta2_deg=0.0, vel=1.0, dt=1e-9,
             steps=(0, 0, 0), every=25, overlap=1e-9, model="hertz", initial="on", x2=None,
             input_text=None, table="on"):
    workdir.mkdir(parents=True, exist_ok=True)
    input_path = INPUT
    if input_text is not None:
        input_path = workdir / "in.variant"
        input_path.write_text(input_text)
    variables = dict(d1=repr(2 * r1), d2=repr(2 * r2), x2=repr(x2 if x2 is not None else r1 + r2 - overlap),
                     suction=repr(suction), theta1=repr(theta1_deg), theta2=repr(theta2_deg), vel=repr(vel),
                     dt=repr(dt), nsteps1=steps[0], nsteps2=steps[1], nsteps3=steps[2], every=every,
                     skin=repr(0.1 * r1), model=model, initial=initial, table=table)
    log = workdir / "log.liggghts"
    run_liggghts(input_path, workdir, log, timeout_s=120, variables=variables)
    return read_thermo(log), read_dump_local(workdir / "pairs.dump")


def attractive_normal_force(pairs: pd.DataFrame) -> np.ndarray:
    """Normal force on particle id1 projected on the direction to id2 (> 0 = attraction)."""
    d = pairs[["x2", "y2", "z2"]].to_numpy() - pairs[["x1", "y1", "z1"]].to_numpy()
    d /= np.linalg.norm(d, axis=1)[:, None]
    return np.einsum("ij,ij->i", pairs[["fnx", "fny", "fnz"]].to_numpy(), d)


# (r1, r2, suction, theta1, theta2, model)
PULL_CASES = {
    "equal-20kPa": (10e-6, 10e-6, 20e3, 0.0, 0.0, "hertz"),
    "equal-5kPa": (10e-6, 10e-6, 5e3, 0.0, 0.0, "hertz"),
    "unequal-20kPa": (10e-6, 13e-6, 20e3, 0.0, 0.0, "hertz"),
    "unequal-5kPa": (9e-6, 11e-6, 5e3, 0.0, 0.0, "hertz"),
    "unequal-angles-hooke": (10e-6, 13e-6, 20e3, 20.0, 40.0, "hooke"),
}


@pytest.fixture(scope="module", params=[(case, table) for case in sorted(PULL_CASES) for table in ("on", "off")],
                ids=lambda p: f"{p[0]}-table-{p[1]}")
def pull_run(request, tmp_path_factory):
    case, table = request.param
    r1, r2, suction, th1, th2, model = PULL_CASES[case]
    theta = math.radians(0.5 * (th1 + th2))  # the model uses the mean of the two types' angles
    d_rup = toroidal.rupture_distance(r1, r2, suction, TENSION, theta)
    vel, dt, overlap = 1.0, 1e-9, 1e-9
    travel = vel * dt
    n1 = math.ceil((1.15 * d_rup + overlap) / travel)   # out beyond rupture
    n2 = math.ceil(0.65 * d_rup / travel)               # back to 0.5 D_rup: no bridge may form
    n3 = math.ceil(0.5 * d_rup / travel) + 30           # on into contact: bridge re-forms
    workdir = tmp_path_factory.mktemp(f"{case}-table-{table}")
    thermo, pairs = run_pair(workdir, r1, r2, suction, th1, th2, vel=vel, dt=dt, steps=(n1, n2, n3),
                             every=25, overlap=overlap, model=model, table=table)
    return dict(r1=r1, r2=r2, suction=suction, theta=theta, d_rup=d_rup, travel=travel,
                n=(n1, n2, n3), thermo=thermo, pairs=pairs, name=case, table=table, log=workdir / "log.liggghts")


@pytest.mark.timeout(300)
def test_bridge_force_matches_reference(pull_run):
    pairs = pull_run["pairs"]
    n1 = pull_run["n"][0]
    bridges = pairs[(pairs.delta < 0) & (pairs.step <= n1)]
    assert len(bridges) > 20, "too few capillary-only rows in the dump"
    measured = attractive_normal_force(bridges)
    gaps = -bridges.delta.to_numpy()
    expected = np.array([toroidal.solve_bridge(pull_run["r1"], pull_run["r2"], g, pull_run["suction"], TENSION,
                                               pull_run["theta"]).force for g in gaps])
    rel = np.abs(measured / expected - 1)
    assert rel.max() < REL_TOL, f"max rel err {rel.max():.2e} at gap {gaps[rel.argmax()]:.6e}"
    # purely normal: no tangential force on a capillary-only bridge
    assert np.abs(bridges[["ftx", "fty", "ftz"]].to_numpy()).max() <= 1e-12 * expected.max()
    # the gap in the dump is -delta
    centre_dist = np.linalg.norm(bridges[["x2", "y2", "z2"]].to_numpy() - bridges[["x1", "y1", "z1"]].to_numpy(), axis=1)
    np.testing.assert_allclose(gaps, centre_dist - pull_run["r1"] - pull_run["r2"], rtol=0, atol=1e-18)


@pytest.mark.timeout(300)
def test_rupture_at_reference_distance_and_no_reforming(pull_run):
    thermo, n1 = pull_run["thermo"], pull_run["n"][0]
    d_rup, travel = pull_run["d_rup"], pull_run["travel"]
    out = thermo[thermo.step <= n1]
    assert out.gap.iloc[0] < 0 and out.nb.iloc[0] == 2  # bridged from the first evaluation (initial overlap)
    attached = out[out.nb > 0]
    assert (attached.nb == 2).all()  # one bridge, counted on both particles
    assert (attached.nb1 == 1).all() and (attached.nb2 == 1).all()
    last_with = attached.iloc[-1]
    first_without = out[out.step > last_with.step].iloc[0]
    assert first_without.nb == 0
    assert last_with.gap < d_rup <= first_without.gap + 1e-15
    assert first_without.gap - last_with.gap <= travel * (1 + 1e-6)
    assert (out[out.step > last_with.step].nb == 0).all()  # stays broken on the way out
    # way back: gaps below D_rup but no contact -> still no bridge, and no capillary rows in the dump
    back = thermo[(thermo.step > n1) & (thermo.gap > 0)]
    assert back.gap.min() < 0.6 * d_rup
    assert (back.nb == 0).all() and (back.vw == 0).all()
    pairs = pull_run["pairs"]
    assert pairs[(pairs.step > last_with.step) & (pairs.delta < 0)].empty
    # contact again -> the bridge re-forms
    touching = thermo[(thermo.step > n1) & (thermo.gap < -1e-15)]  # overlapping (gap 0 is not contact)
    assert len(touching) > 5 and (touching.nb == 2).all()


@pytest.mark.timeout(300)
def test_water_volume_matches_reference(pull_run):
    thermo, n1 = pull_run["thermo"], pull_run["n"][0]
    rows = thermo[(thermo.step <= n1) & (thermo.nb == 2) & (thermo.gap > 0)]
    rows = rows.iloc[:: max(1, len(rows) // 40)]
    expected = np.array([toroidal.solve_bridge(pull_run["r1"], pull_run["r2"], g, pull_run["suction"], TENSION,
                                               pull_run["theta"]).volume for g in rows.gap])
    # the thermo gap is printed to 17 digits from LIGGGHTS' own positions; volume is smooth in the gap
    np.testing.assert_allclose(rows.vw.to_numpy(), expected, rtol=REL_TOL, atol=0)
    # per atom: half of the bridge's water on each of the two particles, one bridge each
    np.testing.assert_allclose(rows.vw1.to_numpy(), 0.5 * expected, rtol=REL_TOL, atol=0)
    np.testing.assert_array_equal(rows.vw1.to_numpy(), rows.vw2.to_numpy())
    assert (rows.nb1 == 1).all() and (rows.nb2 == 1).all()
    # gone with the bridge
    after = thermo[(thermo.step <= n1) & (thermo.nb == 0)]
    assert len(after) > 0 and (after[["vw", "vw1", "vw2", "nb1", "nb2"]] == 0).all().all()


def _hertz_force(r1, r2, overlap):
    y_eff = YOUNG / (2 * (1 - POISSON**2))
    r_eff = r1 * r2 / (r1 + r2)
    return 4.0 / 3.0 * y_eff * math.sqrt(r_eff * overlap) * overlap


@pytest.mark.timeout(120)
@pytest.mark.parametrize("table", ["on", "off"])
@pytest.mark.parametrize("r1,r2,suction", [(10e-6, 10e-6, 20e3), (10e-6, 13e-6, 5e3)])
def test_contact_force_is_hertz_plus_bridge_at_zero_gap(tmp_path, r1, r2, suction, table):
    overlap = 2e-10  # Hertz part comparable to the capillary force, so the difference is well resolved
    thermo, pairs = run_pair(tmp_path, r1, r2, suction, vel=0.0, steps=(10, 0, 0), every=5, overlap=overlap,
                             table=table)
    assert len(pairs) >= 2 and (pairs.delta > 0).all()
    delta = pairs.delta.to_numpy()
    capillary = attractive_normal_force(pairs) + np.array([_hertz_force(r1, r2, d) for d in delta])
    expected = toroidal.solve_bridge(r1, r2, 0.0, suction, TENSION, 0.0)
    np.testing.assert_allclose(capillary, expected.force, rtol=REL_TOL, atol=0)
    # every step, including step 0 (the first force evaluation after pair_style)
    np.testing.assert_allclose(thermo.vw, expected.volume, rtol=REL_TOL, atol=0)
    assert (thermo.nb == 2).all() and (thermo.nb1 == 1).all() and (thermo.nb2 == 1).all()


@pytest.mark.timeout(120)
@pytest.mark.parametrize("initial,fraction,bridged", [("on", 0.5, True), ("off", 0.5, False), ("on", 1.02, False)])
def test_initial_bridges_option(tmp_path, initial, fraction, bridged):
    r1, r2, suction = 10e-6, 12e-6, 20e3
    d_rup = toroidal.rupture_distance(r1, r2, suction, TENSION, 0.0)
    gap = fraction * d_rup
    thermo, pairs = run_pair(tmp_path, r1, r2, suction, vel=0.0, steps=(10, 0, 0), every=5, initial=initial,
                             x2=r1 + r2 + gap)
    if bridged:
        assert (thermo.nb == 2).all()
        expected = toroidal.solve_bridge(r1, r2, -pairs.delta.iloc[0], suction, TENSION, 0.0).force
        np.testing.assert_allclose(attractive_normal_force(pairs), expected, rtol=REL_TOL, atol=0)
    else:
        assert (thermo.nb == 0).all() and pairs.empty


@pytest.mark.timeout(120)
@pytest.mark.parametrize("table", ["on", "off"])
@pytest.mark.parametrize("fraction", [0.3, 0.97])
def test_slow_motion_matches_reference(tmp_path, fraction, table):
    """Quasi-static motion (1e-12 m per step): the exact solution's warm-started per-step Newton takes its
    shortcut (one step, no re-evaluation) here, which the fast pulls above never do; the table stays in
    one cached interval for many steps."""
    r1, r2, suction = 10e-6, 12e-6, 20e3
    d_rup = toroidal.rupture_distance(r1, r2, suction, TENSION, 0.0)
    vel, dt, steps = 1e-3, 1e-9, 2000
    thermo, pairs = run_pair(tmp_path, r1, r2, suction, vel=vel, dt=dt, steps=(steps, 0, 0), every=100,
                             x2=r1 + r2 + fraction * d_rup, table=table)
    assert len(pairs) == steps // 100 + 1 and (pairs.delta < 0).all() and (thermo.nb == 2).all()
    gaps = -pairs.delta.to_numpy()
    assert gaps.max() - gaps.min() == pytest.approx(vel * dt * steps, rel=1e-6, abs=0)
    expected = np.array([toroidal.solve_bridge(r1, r2, g, suction, TENSION, 0.0).force for g in gaps])
    np.testing.assert_allclose(attractive_normal_force(pairs), expected, rtol=REL_TOL, atol=0)
    rows = thermo.iloc[::100]
    volumes = np.array([toroidal.solve_bridge(r1, r2, g, suction, TENSION, 0.0).volume for g in rows.gap])
    np.testing.assert_allclose(rows.vw.to_numpy(), volumes, rtol=REL_TOL, atol=0)


def _variant(**replace):
    text = INPUT.read_text()
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new)
    return text


BAD_INPUTS = {
    "missing-suction": (dict(), "fix m5 all property/global matricSuction scalar ${suction}", "", "matricSuction"),
    "negative-suction": (dict(suction=-100.0), None, None, "matricSuction"),
    "angle-above-90": (dict(theta1=120.0), None, None, "contactAngle"),
    "angle-negative": (dict(theta2=-5.0), None, None, "contactAngle"),
}


@pytest.mark.timeout(60)
@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_input_stops_with_property_name(tmp_path, case):
    overrides, old, new, name = BAD_INPUTS[case]
    kwargs = dict(suction=20e3, theta1_deg=0.0, theta2_deg=0.0)
    kwargs.update({"theta1_deg" if k == "theta1" else "theta2_deg" if k == "theta2" else k: v
                   for k, v in overrides.items()})
    text = _variant(**{old: new}) if old else None
    with pytest.raises(SolverError) as err:
        run_pair(tmp_path, 10e-6, 10e-6, vel=0.0, steps=(0, 0, 0), input_text=text, **kwargs)
    message = str(err.value)
    assert "ERROR" in message and name in message, message


# ---- table against the exact solution, in LIGGGHTS ----------------------------------------------------

@pytest.mark.timeout(300)
@pytest.mark.parametrize("case", sorted(PULL_CASES))
def test_table_agrees_with_exact_solution(tmp_path, case):
    """Same prescribed pull with `capillary_table on` and `off`: identical gaps, so forces and volumes differ
    only by the table's interpolation error (stated ~1e-9; bound TABLE_TOL). The table's self-check at init
    (printed to the log) must also be within it."""
    r1, r2, suction, th1, th2, model = PULL_CASES[case]
    theta = math.radians(0.5 * (th1 + th2))
    d_rup = toroidal.rupture_distance(r1, r2, suction, TENSION, theta)
    n1 = math.ceil((1.05 * d_rup + 1e-9) / 1e-9)
    runs = {}
    for table in ("on", "off"):
        runs[table] = run_pair(tmp_path / table, r1, r2, suction, th1, th2, steps=(n1, 0, 0), every=3,
                               model=model, table=table)
    (th_on, p_on), (th_off, p_off) = runs["on"], runs["off"]
    assert len(p_on) == len(p_off) > 100
    np.testing.assert_array_equal(p_on.delta.to_numpy(), p_off.delta.to_numpy())   # prescribed motion
    apart = (p_on.delta < 0).to_numpy()
    assert apart.sum() > 100 and (~apart).sum() > 0
    f_on, f_off = attractive_normal_force(p_on), attractive_normal_force(p_off)
    rel = np.abs(f_on[apart] / f_off[apart] - 1)
    assert rel.max() < TABLE_TOL, f"table force error {rel.max():.2e}"
    # in contact the normal force includes the (identical) Hertz part: compare the capillary part
    hertz = np.array([_hertz_force(r1, r2, d) for d in p_on.delta.to_numpy()[~apart]]) if model == "hertz" else None
    if hertz is not None:
        cap_on, cap_off = f_on[~apart] + hertz, f_off[~apart] + hertz
        assert np.abs(cap_on / cap_off - 1).max() < 1e3 * TABLE_TOL   # Hertz >> capillary here: cancellation
    wet = (th_on.nb == 2).to_numpy()
    np.testing.assert_array_equal(wet, (th_off.nb == 2).to_numpy())   # rupture at the same step
    np.testing.assert_allclose(th_on.vw[wet], th_off.vw[wet], rtol=TABLE_TOL, atol=0)
    log = (tmp_path / "on" / "log.liggghts").read_text()
    m = re.search(r"capillary/toroidal: table .*force ([0-9.e+-]+), volume ([0-9.e+-]+)", log)
    assert m, "no table report in the log"
    assert float(m.group(1)) < TABLE_TOL and float(m.group(2)) < TABLE_TOL


# ---- per-atom outputs of a cluster: account bookkeeping under dynamics --------------------------------

CLUSTER_INPUT = Path(__file__).parent / "liggghts_inputs" / "in.capillary_cluster"
CLUSTER_ANGLES_DEG = {1: 0.0, 2: 20.0}


def _read_dump_frames(path: Path, columns):
    """{step: DataFrame} of a dump (custom or local) file."""
    frames, lines, k = {}, path.read_text().splitlines(), 0
    while k < len(lines):
        if lines[k].startswith("ITEM: TIMESTEP"):
            step, n = int(lines[k + 1]), int(lines[k + 3])
            header = k + 8
            rows = [list(map(float, line.split())) for line in lines[header + 1: header + 1 + n]]
            frames[step] = pd.DataFrame(rows, columns=columns)
            k = header + 1 + n
        else:
            k += 1
    return frames


@pytest.mark.timeout(300)
@pytest.mark.parametrize("table", ["on", "off"])
def test_cluster_per_atom_outputs_match_bridges(tmp_path, table):
    """27 wet spheres that pull together, bounce and settle: bridges enter and leave contact (and break)
    many times, over two runs. At every dump, each atom's bridge count, water volume and capillary virial
    must equal the bridges listed by compute pair/gran/local for that atom (Python reference volumes and
    forces, half per atom; virial F r with r = R1 + R2 + gap, and R1 + R2 in contact, as documented)."""
    variables = dict(table=table, seed=15485863, nsteps=3000, every=100)
    log = tmp_path / "log.liggghts"
    run_liggghts(CLUSTER_INPUT, tmp_path, log, timeout_s=240, variables=variables)
    atoms = _read_dump_frames(tmp_path / "atoms.dump", ["id", "type", "radius", "x", "y", "z", "vol", "nb", "vir"])
    pairs = _read_dump_frames(tmp_path / "pairs.dump", ["id1", "id2", "periodic", "delta"])
    assert sorted(atoms) == sorted(pairs) and len(atoms) >= 20
    n_contact = n_apart = 0
    volumes_cache: dict = {}
    transitions = {"into contact": 0, "out of contact": 0, "broken": 0, "new": 0}
    previous = None
    for step in sorted(pairs):
        state = {(int(a), int(b)): d > 0 for a, b, d in zip(pairs[step].id1, pairs[step].id2, pairs[step].delta)}
        if previous is not None:
            for key, touching in state.items():
                if key not in previous:
                    transitions["new"] += 1
                elif touching != previous[key]:
                    transitions["into contact" if touching else "out of contact"] += 1
            transitions["broken"] += sum(key not in state for key in previous)
        previous = state
    for step, frame in atoms.items():
        frame = frame.set_index(frame.id.astype(int))
        expected_nb = pd.Series(0.0, index=frame.index)
        expected_vol = pd.Series(0.0, index=frame.index)
        expected_vir = pd.Series(0.0, index=frame.index)
        for row in pairs[step].itertuples():
            i, j = int(row.id1), int(row.id2)
            ri, rj = frame.radius[i], frame.radius[j]
            theta = math.radians(0.5 * (CLUSTER_ANGLES_DEG[int(frame.type[i])] + CLUSTER_ANGLES_DEG[int(frame.type[j])]))
            gap = max(-row.delta, 0.0)
            if gap == 0.0:
                n_contact += 1
            else:
                n_apart += 1
            key = (ri, rj, gap, theta)
            if key not in volumes_cache:
                bridge = toroidal.solve_bridge(ri, rj, gap, 20e3, TENSION, theta)
                assert bridge is not None, f"step {step}: a bridge beyond its rupture distance ({i}-{j}, gap {gap})"
                volumes_cache[key] = bridge
            bridge = volumes_cache[key]
            for a in (i, j):
                expected_nb[a] += 1
                expected_vol[a] += 0.5 * bridge.volume
                expected_vir[a] += 0.5 * bridge.force * (ri + rj + gap)
        np.testing.assert_array_equal(frame.nb.to_numpy(), expected_nb.to_numpy(), err_msg=f"step {step}")
        np.testing.assert_allclose(frame.vol.to_numpy(), expected_vol.to_numpy(), rtol=REL_TOL, atol=0,
                                   err_msg=f"step {step}")
        np.testing.assert_allclose(frame.vir.to_numpy(), expected_vir.to_numpy(), rtol=REL_TOL, atol=0,
                                   err_msg=f"step {step} (capillary virial)")
    # the run must have exercised both kinds of bridge and every change of state (seen between dumps)
    assert n_contact > 50 and n_apart > 50, (n_contact, n_apart)
    assert min(transitions.values()) >= 3 and transitions["into contact"] > 20, transitions
