"""Dry protocol on a small RVE (edge 5 d̄, Hertz narrow dense): prepare -> compress -> shear.

Checks against independent numbers: void ratio in the range of random packings, the stress of eq 15 at
σ* = 0.001 within 1 %, macro series complete and UFR bound honoured (no loading interval starts while
the UFR is above the limit), strictly increasing steps, Hooke dt limit check.
"""
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ftmodes import config as ftconfig
from ftmodes.protocol import numerics, stages


def test_hooke_dt_check_rejects_unstable_step():
    cfg = ftconfig.validate_config({"studies": {"dry": {}, "wet": {}}, "numerics": {"dt_fraction_hooke": 0.9}})
    params = ftconfig.sample_parameters(cfg, ftconfig.Sample("hooke", "wide", "dense", 1))
    with pytest.raises(numerics.NumericsError, match="dt_fraction_hooke"):
        numerics.time_step(params)


@pytest.mark.liggghts
@pytest.mark.timeout(600)
def test_dry_prepare_compress_shear(tmp_path, monkeypatch, liggghts_path):
    monkeypatch.setenv("FTMODES_LIGGGHTS", str(liggghts_path))
    cfg = ftconfig.validate_config({"studies": {"dry": {}, "wet": {}}, "rve": {"edge_diameters": 5},
                                    "shear": {"target_axial_strain": 0.03, "snapshot_strains": [0.0, 0.03]}})
    sample = ftconfig.Sample("hertz", "narrow", "dense", 1)
    state = ftconfig.State(sample, "dimensionless", 0.001)
    run = ftconfig.Run(state, "dry")
    sp = ftconfig.sample_parameters(cfg, sample)
    prep = stages.prepare_sample(sp, {}, {"restart": tmp_path / "p.restart", "summary": tmp_path / "p.json"},
                                 tmp_path / "log", {})
    # random packings of spheres between walls: 0.5 < e < 1.1 on a 5 d̄ box (wall layering loosens it)
    assert 0.5 < prep["void_ratio"] < 1.1
    assert abs(prep["void_ratio"] - prep["void_ratio_lammps"]) < 1e-6
    cp = {**sp, "stress_kind": "dimensionless", "stress_value": 0.001}
    comp = stages.compress_sample(cp, {"restart": tmp_path / "p.restart", "summary": tmp_path / "p.json"},
                                  {"restart": tmp_path / "compressed.restart", "summary": tmp_path / "compressed.json"},
                                  tmp_path / "log", {})
    assert comp["max_stress_deviation"] < 0.01
    # eq 15 recomputed independently from the recorded mean overlap
    e_star = 7e10 / (2 * (1 - 0.25 ** 2))
    r = 1e-5
    sstar = comp["stress_reached_pa"] * r / (4 / 3 * e_star * np.sqrt(0.5 * r * comp["mean_overlap_m"]))
    assert abs(sstar / 0.001 - 1) < 0.02
    shp = {**sp, "run": run.describe(), "stress_kind": "dimensionless", "stress_value": 0.001, "shear": cfg["shear"]}
    out = tmp_path / "run" / "shear"
    meta = stages.shear(shp, {"restart": tmp_path / "compressed.restart"},
                        {"macro": out / "macro.txt", "snapshots": out / "snapshots.json"}, tmp_path / "log",
                        {"checkpoint_dir": tmp_path / "run" / "ck"})
    lines = (out / "macro.txt").read_text().splitlines()
    assert lines[0].split()[1:] == stages.MACRO_COLUMNS
    macro = pd.read_csv(out / "macro.txt", sep=r"\s+", comment="#", header=None, names=stages.MACRO_COLUMNS)
    assert macro["axial_strain"].iloc[-1] >= 0.03 - 1e-9
    assert np.all(np.diff(macro["step"]) > 0)
    # UFR bound: a row above the limit is always followed by a paused interval
    above = macro["ufr"].to_numpy()[:-1] > 0.01
    assert np.all(macro["loading"].to_numpy()[1:][above] == 0)
    snaps = json.loads((out / "snapshots.json").read_text())
    assert [s["target_strain"] for s in snaps["snapshots"]] == [0.0, 0.03]
    for s in snaps["snapshots"]:
        assert (out / s["contacts"]).is_file() and (out / s["particles"]).is_file()


def test_hooke_dt_accounts_for_caged_spheres():
    """A sphere caged by z contacts (stiffness z k, damping z γ on its own mass) limits the Hooke step.

    Hand-computed limit for the narrow PSD: m = ρ π d_min³/6, tangential mass (2/7) m, γ_t = 2 ζ sqrt(m/2 k_t)
    per pair; ω = sqrt(z k_t / m_t), ζ_c = z γ_t / (2 sqrt(z k_t m_t)), velocity-Verlet limit
    2 (sqrt(1 + ζ_c²) - ζ_c) / ω. The old default fraction 0.1 exceeds half of it (and heated 20 d̄ samples).
    """
    import math
    old = ftconfig.validate_config({"studies": {"dry": {}, "wet": {}}, "numerics": {"dt_fraction_hooke": 0.1}})
    params = ftconfig.sample_parameters(old, ftconfig.Sample("hooke", "narrow", "dense", 1))
    with pytest.raises(numerics.NumericsError, match="caged"):
        numerics.time_step(params)
    cfg = ftconfig.validate_config({"studies": {"dry": {}, "wet": {}}})
    params = ftconfig.sample_parameters(cfg, ftconfig.Sample("hooke", "narrow", "dense", 1))
    dt = numerics.time_step(params)
    m = 2500 * math.pi / 6 * (0.9 * 2e-5) ** 3
    kt, zeta, z = 1e5, 0.7, 10
    gamma_t = 2 * zeta * math.sqrt(m / 2 * kt)
    m_t = 2 / 7 * m
    zeta_c = z * gamma_t / (2 * math.sqrt(z * kt * m_t))
    limit = 2 * (math.sqrt(1 + zeta_c ** 2) - zeta_c) / math.sqrt(z * kt / m_t)
    assert dt <= 0.5 * limit
    assert 0.1 * math.sqrt(m / 1e5) > 0.5 * limit  # the old default really was too large
