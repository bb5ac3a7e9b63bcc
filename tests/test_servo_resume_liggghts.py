"""A resumed shear continues its lateral servos (LIGGGHTS patch 0007, ``shear.servo_resume``) on a small RVE
(edge 5 d̄, Hertz narrow dense, σ* = 0.001, σ3 = 2.3 MPa): the shear run once to 2 % with every checkpoint
kept, then resumed from two of its checkpoints (0.54 % and 1.02 % strain, the sample dilating) as a
killed run resumes, continued and from rest (the resume before 2026-12-18: no fix_modify).

Over the first 1000 steps (five checks) after the resume, the interval mean of σ2 and σ3: continued, it
stays within 0.1 % of σ3 of the uninterrupted run (measured 0.019 % and 0.027 %; the resumed session
rebuilds its wall meshes from 15-digit positions, so it is not the same doubles); from rest it is off by
1.2 % and 1.95 % (the integral rebuilds the wall speed that dilation needs), more than 0.5 %.

A run that is not resumed is the same as before bit for bit: the shear with the build without 0007 (which
gets the input without the velocity lines, ``solver.supports_servo_resume``) writes the same macro series
and the same checkpoint restarts, byte for byte but for the compile time in the restart's version line.

A resumed wet shear (edge 5 d̄, 10 kPa, s = 20 kPa) keeps the bridges of its checkpoint and the
uninterrupted run's UFR (``shear.resumed_cohesion``: ``form_initial_bridges off``); re-issued as before it
gains bridges at the resume.
"""

from __future__ import annotations

import functools
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import binary_without_patch

from ftmodes import config as ftconfig
from ftmodes import solver
from ftmodes.io.dumps import read_macro
from ftmodes.protocol import checkpoint, stages
from ftmodes.protocol import shear as shear_stage

pytestmark = [pytest.mark.liggghts, pytest.mark.timeout(600)]

PATCH = "0007-stress-servo-integral-from-velocity.patch"
STRAIN = 0.02
SAMPLE = ftconfig.Sample("hertz", "narrow", "dense", 1)
RESUME_AT = (4600, 6000)  # shear steps of checkpoints (every 1500 steps, at the next check)
WINDOW = 1000  # steps after the resume
CONTINUED_BOUND = 0.001
FROM_REST_AT_LEAST = 0.005


def _params(target: float) -> dict:
    raw = {"studies": {"dry": {}, "wet": {}}, "rve": {"edge_diameters": 5},
           "shear": {"target_axial_strain": target, "snapshot_strains": [0.0]},
           "numerics": {"shear": {"checkpoint_every": 1500}}}
    cfg = ftconfig.validate_config(raw)
    run = ftconfig.Run(ftconfig.State(SAMPLE, "dimensionless", 0.001), "dry")
    return {**ftconfig.sample_parameters(cfg, SAMPLE), "run": run.describe(), "stress_kind": "dimensionless",
            "stress_value": 0.001, "shear": cfg["shear"]}


@pytest.fixture(scope="module")
def reference(tmp_path_factory, liggghts_path, stage_cache):
    """The compressed sample and its shear to STRAIN, uninterrupted, with every checkpoint kept."""
    os.environ["FTMODES_LIGGGHTS"] = str(liggghts_path)
    base = {"studies": {"dry": {}, "wet": {}}, "rve": {"edge_diameters": 5}}
    cached = stage_cache.compressed(ftconfig.validate_config(base), ftconfig.State(SAMPLE, "dimensionless", 0.001))
    work = stage_cache.copy_into(cached, tmp_path_factory.mktemp("servo_resume"))
    ref = work / "ref"
    seal = checkpoint.seal
    checkpoint.seal = functools.partial(seal, keep=1000)
    try:
        stages.shear(_params(STRAIN), {"restart": work / "c.restart"},
                     {"macro": ref / "macro.txt", "snapshots": ref / "s.json"}, ref / "log",
                     {"checkpoint_dir": ref / "ck"})
    finally:
        checkpoint.seal = seal
    return work


def _resumed(reference: Path, at: int, continued: bool, out: Path):
    """The shear resumed from its checkpoint at shear step ``at`` (the newer ones removed, as a kill right
    after it leaves the folder), 0.4 % of strain on (the copy's key re-made for that target strain)."""
    shutil.copytree(reference / "ref" / "ck", out / "ck")
    # the snapshots taken before the checkpoint: a resume needs them whole (a run folder holds them)
    shutil.copytree(reference / "ref" / "snapshots", out / "snapshots")
    for path in (out / "ck").glob("ckpt.*"):
        if int(path.name.split(".")[1]) > at:
            path.unlink()
    macro = read_macro(reference / "ref" / "macro.txt")
    params = _params(float(macro[macro["step"] <= at]["axial_strain"].iloc[-1]) + 0.004)
    (out / "ck" / "checkpoint_key.txt").write_text(
        checkpoint.checkpoint_key(params, reference / "c.restart", False) + "\n")
    original = shear_stage.servo_resume
    if not continued:
        shear_stage.servo_resume = lambda *args, **kwargs: []
    try:
        stages.shear(params, {"restart": reference / "c.restart"},
                     {"macro": out / "macro.txt", "snapshots": out / "s.json"}, out / "log",
                     {"checkpoint_dir": out / "ck"})
    finally:
        shear_stage.servo_resume = original
    log = (out / "log").read_text()
    assert f"resuming from checkpoint {out / 'ck' / f'ckpt.{at}.restart'}" in log
    assert ("lateral servo: resumed from the wall velocities recorded at shear step" in log) == continued
    return read_macro(out / "macro.txt")


def _lateral(macro, at: int) -> np.ndarray:
    rows = macro[(macro["step"] > at) & (macro["step"] <= at + WINDOW)]
    return rows[["sigma2_interval_mean", "sigma3_interval_mean"]].to_numpy()


@pytest.mark.parametrize("at", RESUME_AT)
def test_a_resumed_shear_continues_its_lateral_servo(reference, tmp_path, at):
    sigma3 = json.loads((reference / "ref" / "s.json").read_text())["sigma3_target_pa"]
    state = checkpoint.runner.read_keyvalues(reference / "ref" / "ck" / f"ckpt.{at}.state")
    assert all(f"vel_{w}" in state for w in ("xlo", "xhi", "ylo", "yhi"))  # the checkpoint records them
    assert state["vel_xlo"] < 0 < state["vel_xhi"] and state["vel_ylo"] < 0 < state["vel_yhi"]  # dilating
    uninterrupted = _lateral(read_macro(reference / "ref" / "macro.txt"), at)
    continued = _lateral(_resumed(reference, at, True, tmp_path / "continued"), at)
    from_rest = _lateral(_resumed(reference, at, False, tmp_path / "rest"), at)
    assert len(uninterrupted) == len(continued) == len(from_rest) == WINDOW // 200
    off_continued = np.abs(continued - uninterrupted).max() / sigma3
    off_rest = np.abs(from_rest - uninterrupted).max() / sigma3
    print(f"from shear step {at}: continued {100 * off_continued:.3f} %, from rest {100 * off_rest:.3f} % of sigma3 "
          f"off the uninterrupted run")
    assert off_continued < CONTINUED_BOUND
    assert off_rest > FROM_REST_AT_LEAST


def _restart_bytes(path: Path) -> bytes:
    """A restart file less the compile time in its version line (the one thing two builds write differently)."""
    data = path.read_bytes()
    start = data.index(b"compiled ") + len(b"compiled ")
    return data[:start] + data[data.index(b" by ", start):]


def test_a_run_that_is_not_resumed_is_the_same_as_with_the_build_without_the_patch(reference, tmp_path):
    unpatched = binary_without_patch(PATCH)  # a renamed patch fails; only an uncached build skips
    assert not solver.supports_servo_resume(unpatched)
    before = os.environ["FTMODES_LIGGGHTS"]
    os.environ["FTMODES_LIGGGHTS"] = str(unpatched)
    try:
        stages.shear(_params(STRAIN), {"restart": reference / "c.restart"},
                     {"macro": tmp_path / "macro.txt", "snapshots": tmp_path / "s.json"}, tmp_path / "log",
                     {"checkpoint_dir": tmp_path / "ck"})
    finally:
        os.environ["FTMODES_LIGGGHTS"] = before
    assert "has no LIGGGHTS patch 0007" in (tmp_path / "log").read_text()
    assert (tmp_path / "macro.txt").read_bytes() == (reference / "ref" / "macro.txt").read_bytes()
    restarts = sorted((tmp_path / "ck").glob("ckpt.*.restart"))
    assert len(restarts) == 2
    for restart in restarts:
        assert _restart_bytes(restart) == _restart_bytes(reference / "ref" / "ck" / restart.name), restart.name
    for snapshot in (tmp_path / "snapshots").glob("*.bin"):
        assert snapshot.read_bytes() == (reference / "ref" / "snapshots" / snapshot.name).read_bytes()


@pytest.fixture(scope="module")
def wet_reference(tmp_path_factory, liggghts_path, stage_cache):
    """A small wet shear (edge 5 d̄, Hertz narrow dense, 10 kPa, s = 20 kPa) to 0.4 %, every checkpoint kept."""
    os.environ["FTMODES_LIGGGHTS"] = str(liggghts_path)
    work = tmp_path_factory.mktemp("wet_resume")
    cfg = ftconfig.validate_config({"studies": {"dry": {}, "wet": {}}, "rve": {"edge_diameters": 5},
                                    "shear": {"target_axial_strain": 0.004, "snapshot_strains": [0.0]},
                                    "numerics": {"shear": {"checkpoint_every": 1500}}})
    run = ftconfig.run_table(cfg)["hertz-narrow-dense-wet-s20kPa-p10kPa-seed1"]
    dry = next(s for s in ftconfig.compressed_table(cfg).values()
               if s.sample == run.state.sample and s.stress_tag == run.state.stress_tag)
    stage_cache.copy_into(stage_cache.compressed(cfg, dry), work)
    stages.wet_sample(ftconfig.wet_parameters(cfg, run.state), {"restart": work / "c.restart", "summary": work / "c.json"},
                      {"restart": work / "w.restart", "summary": work / "w.json"}, work / "log", {})
    params = ftconfig.shear_parameters(cfg, run)
    seal = checkpoint.seal
    checkpoint.seal = functools.partial(seal, keep=1000)
    try:
        stages.shear(params, {"restart": work / "w.restart"},
                     {"macro": work / "ref" / "macro.txt", "snapshots": work / "ref" / "s.json"}, work / "log",
                     {"checkpoint_dir": work / "ref" / "ck"})
    finally:
        checkpoint.seal = seal
    return work, params


def test_a_resumed_wet_shear_keeps_its_bridges(wet_reference, tmp_path):
    """Resumed near its end (some bridges have broken by then), the wet shear goes on with the bridges of its
    checkpoint and the uninterrupted run's UFR; with the pair style re-issued as before
    (``form_initial_bridges`` on) it gains bridges at the resume (measured: 362 -> 365)."""
    work, params = wet_reference
    at = sorted(int(c["sstep"]) for c in checkpoint.complete_checkpoints(work / "ref" / "ck"))[-2]
    ref = read_macro(work / "ref" / "macro.txt")
    assert ref["n_bridges"].iloc[-1] < ref["n_bridges"].iloc[0]  # bridges broke: a re-wetting would show
    after = {}
    for keep in (True, False):
        out = tmp_path / f"keep{keep}"
        shutil.copytree(work / "ref" / "ck", out / "ck")
        shutil.copytree(work / "ref" / "snapshots", out / "snapshots")  # a resume needs them whole
        for path in (out / "ck").glob("ckpt.*"):
            if int(path.name.split(".")[1]) > at:
                path.unlink()
        original = shear_stage.resumed_cohesion
        if not keep:
            shear_stage.resumed_cohesion = lambda cohesion: cohesion
        try:
            stages.shear(params, {"restart": work / "w.restart"},
                         {"macro": out / "macro.txt", "snapshots": out / "s.json"}, out / "log",
                         {"checkpoint_dir": out / "ck"})
        finally:
            shear_stage.resumed_cohesion = original
        text = next((out / "work").glob("shear_*.in")).read_text()
        assert ("form_initial_bridges off" in text) == keep
        macro = read_macro(out / "macro.txt")
        after[keep] = macro[(macro["step"] > at) & (macro["step"] <= at + 400)]
    expected = ref[(ref["step"] > at) & (ref["step"] <= at + 400)]
    assert len(expected) == 2
    assert list(after[True]["n_bridges"]) == list(expected["n_bridges"])
    assert np.allclose(after[True]["ufr"], expected["ufr"], rtol=0.05)
    assert after[False]["n_bridges"].iloc[0] > expected["n_bridges"].iloc[0]
