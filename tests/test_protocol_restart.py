"""Shear checkpoints and blow-up detection on a small RVE (edge 5 d̄, Hertz narrow dense, σ* = 0.001).

* A shear killed with SIGKILL (LIGGGHTS and its Python driver, the whole process group) and run again
  resumes from its last checkpoint and ends like an uninterrupted shear of the same sample, within the
  noise of the method (the resumed session rebuilds the servo state and the wall meshes).
* Killed at a seeded random step (not at a checkpoint count; it may land inside a checkpoint write), it
  resumes the same way and keeps two good checkpoints.
* Killed there, with its newest checkpoint's restart then cut to half (a full disk leaves that: the state
  file whole, the restart short), it names that checkpoint in its log and resumes from the one before:
  exactly the run resumed from that one with the newest removed by hand, and within the method's noise of
  the uninterrupted shear; the finished run keeps only its two newest good checkpoints.
* With its checkpoints on a file system that fills up during the second checkpoint (a small tmpfs), the shear
  fails with an error naming the folder, its free space and the checkpoint a rerun takes, and publishes
  nothing; with space freed, the same call resumes there and ends within the method's noise of the
  uninterrupted one.
* A shear whose lateral servo is unstable (loop gain 0.5 per step: the walls overshoot and lose the
  sample) fails with a diagnostic BlowUpError and leaves no macro series or snapshot index behind.
* A servo speed LIGGGHTS would refuse is rejected before LIGGGHTS starts, naming the keys.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import kill_after_checkpoints

from ftmodes import config as ftconfig
from ftmodes import cost_record
from ftmodes.io.dumps import read_dump, read_macro
from ftmodes.protocol import checkpoint, numerics, runner, stages
from ftmodes.solver import SolverError

pytestmark = pytest.mark.liggghts

STRAIN = 0.04
BASE = {"studies": {"dry": {}, "wet": {}}, "rve": {"edge_diameters": 5},
        "shear": {"target_axial_strain": STRAIN, "snapshot_strains": [0.0, STRAIN]},
        "numerics": {"shear": {"checkpoint_every": 1500}}}
SAMPLE = ftconfig.Sample("hertz", "narrow", "dense", 1)


def _shear_params(overrides: dict | None = None) -> dict:
    raw = json.loads(json.dumps(BASE))
    for key, value in (overrides or {}).items():
        raw["numerics"]["shear"][key] = value
    cfg = ftconfig.validate_config(raw)
    run = ftconfig.Run(ftconfig.State(SAMPLE, "dimensionless", 0.001), "dry")
    return {**ftconfig.sample_parameters(cfg, SAMPLE), "run": run.describe(), "stress_kind": "dimensionless",
            "stress_value": 0.001, "shear": cfg["shear"]}


@pytest.fixture(scope="module")
def compressed(stage_cache, liggghts_path):
    """The compressed restart of SAMPLE at σ* = 0.001 (the session's cached one: read, never written)."""
    os.environ["FTMODES_LIGGGHTS"] = str(liggghts_path)
    state = ftconfig.State(SAMPLE, "dimensionless", 0.001)
    return stage_cache.compressed(ftconfig.validate_config(BASE), state) / "c.restart"


def _read_macro(path: Path) -> pd.DataFrame:
    return read_macro(path)


DRIVER = """
import json, sys
from ftmodes.protocol import stages
params, restart, out, ck = json.loads(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4]
stages.shear(params, {"restart": restart}, {"macro": out + "/macro.txt", "snapshots": out + "/snapshots.json"},
             out + "/log", {"checkpoint_dir": ck})
"""


@pytest.fixture(scope="module")
def plain_run(compressed, tmp_path_factory) -> Path:
    """The folder of the shear run once, without a kill."""
    plain = tmp_path_factory.mktemp("plain")
    stages.shear(_shear_params(), {"restart": compressed},
                 {"macro": plain / "macro.txt", "snapshots": plain / "s.json"}, plain / "log",
                 {"checkpoint_dir": plain / "ck"})
    return plain


@pytest.fixture(scope="module")
def uninterrupted(plain_run) -> pd.DataFrame:
    """The macro series of the shear run once, without a kill."""
    return _read_macro(plain_run / "macro.txt")


def _killed_shear(params: dict, compressed: Path, out: Path, pattern: str = "ckpt.*.state") -> Path:
    """``out`` with the shear killed once its checkpoint folder holds two files matching ``pattern``."""
    ck = out / "ck"
    out.mkdir()
    proc = subprocess.Popen([sys.executable, "-c", DRIVER, json.dumps(params), str(compressed), str(out), str(ck)],
                            start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    kill_after_checkpoints(proc, ck, 2, "shear", timeout_s=300, pattern=pattern)  # well inside the shear
    assert not (out / "macro.txt").exists()  # a killed run publishes nothing
    assert _read_macro(ck / "macro.partial")["axial_strain"].iloc[-1] < STRAIN
    return ck


def _resume(params: dict, compressed: Path, out: Path) -> tuple[dict, pd.DataFrame]:
    meta = stages.shear(params, {"restart": compressed}, {"macro": out / "macro.txt", "snapshots": out / "s.json"},
                        out / "log", {"checkpoint_dir": out / "ck"})
    resumed = _read_macro(out / "macro.txt")
    assert meta["sessions"] == 2  # it resumed instead of starting over
    assert np.all(np.diff(resumed["step"]) > 0)
    assert resumed["axial_strain"].iloc[-1] >= STRAIN - 1e-9
    return meta, resumed


# How far two shears of this case end apart when they differ only in round-off (measured, bench/
# bench_twin_divergence.py, 2026-12-24: the unbroken shear and 9 distinct resumed twins, killed over the first
# 75 % of its 18 036 steps; a resume restarts from the same bits but rebuilds the neighbour lists, so the
# trajectories part at round-off and grow apart as any two runs of a packing do). The bounds are 4 x the rms
# difference from the unbroken run: end q/p (mean of the last 10 checks) rms 0.0152 (largest 0.033), end e
# rms 0.00069 (largest 0.0015), final-snapshot contacts rms 4.1 % of 255 (largest 7.5 %). Every twin ended
# with fewer contacts than the unbroken run: its luck or a resume bias, which more unbroken twins would tell.
# A 2-rank run (another summation order at every step) parts the same way (tests/test_mpi_shear.py).
TWIN_QP_BOUND = 0.061
TWIN_E_BOUND = 0.0028
TWIN_CONTACTS_BOUND = 0.17  # relative


def _within_noise(resumed: pd.DataFrame, reference: pd.DataFrame) -> None:
    # same physics: the end state of the resumed run matches the uninterrupted one within the spread of
    # round-off twins (TWIN_*_BOUND)
    last = slice(-10, None)
    dqp = resumed["stress_ratio"].iloc[last].mean() - reference["stress_ratio"].iloc[last].mean()
    assert abs(dqp) < TWIN_QP_BOUND, dqp
    de = resumed["void_ratio"].iloc[-1] - reference["void_ratio"].iloc[-1]
    assert abs(de) < TWIN_E_BOUND, de


@pytest.mark.timeout(600)
def test_killed_shear_resumes_from_checkpoint_and_matches(compressed, uninterrupted, tmp_path):
    params = _shear_params()
    out = tmp_path / "killed"
    _killed_shear(params, compressed, out)
    meta, resumed = _resume(params, compressed, out)
    _within_noise(resumed, uninterrupted)
    # the snapshot at the final strain exists once
    snaps = json.loads((out / "s.json").read_text())["snapshots"]
    assert [s["target_strain"] for s in snaps] == [0.0, STRAIN]
    # the cost record: the killed session (its driver died with it) taken from its log and CPU sample when the
    # next one started, the resumed one measured; together they ran at least every step of the series
    record = cost_record.read(out / cost_record.RECORD_NAME)
    assert [(e["input"], e["source"]) for e in record] == [("shear_0", "backfilled"), ("shear_1", "measured")]
    assert all(e["cpu_s"] > 0 and e["steps"] > 0 for e in record)
    assert record[1]["steps"] < resumed["step"].iloc[-1] <= record[0]["steps"] + record[1]["steps"]
    cost = cost_record.sessions_cost(out / cost_record.RECORD_NAME, None, meta["sessions"])
    assert cost["basis"] == "record" and cost["core_hours"] == pytest.approx(sum(e["cpu_s"] for e in record) / 3600)


def _last_step(macro_partial: Path) -> int:
    try:
        lines = macro_partial.read_text().splitlines()
    except OSError:
        return -1
    rows = [line.split() for line in lines if line and not line.startswith("#")]
    return int(float(rows[-2][0])) if len(rows) > 1 else -1  # the last row may be half written


@pytest.mark.timeout(900)
@pytest.mark.parametrize("seed", [11, 12])
def test_a_shear_killed_at_a_random_point_resumes_and_matches(compressed, uninterrupted, tmp_path, seed):
    """A kill at a seeded random step between the first checkpoint and the end, not aligned with any
    checkpoint write (it may land inside one): the rerun resumes, keeps two good checkpoints, and ends
    within the method's noise of the uninterrupted shear."""
    params = _shear_params()
    every = params["numerics"]["shear"]["checkpoint_every"]
    kill_at = int(np.random.default_rng(seed).uniform(1.2 * every, 0.9 * uninterrupted["step"].iloc[-1]))
    out, ck = tmp_path / "killed", tmp_path / "killed" / "ck"
    out.mkdir()
    proc = subprocess.Popen([sys.executable, "-c", DRIVER, json.dumps(params), str(compressed), str(out), str(ck)],
                            start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    while _last_step(ck / "macro.partial") < kill_at:
        assert proc.poll() is None, "the shear finished before it could be killed"
        assert time.monotonic() < deadline, "the shear did not reach its kill step"
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert not (out / "macro.txt").exists()
    meta, resumed = _resume(params, compressed, out)
    _within_noise(resumed, uninterrupted)
    good = checkpoint.complete_checkpoints(ck)
    assert len(good) == checkpoint.KEEP and all(checkpoint.restart_damage(c["restart"]) is None for c in good)


@pytest.mark.timeout(900)
def test_a_cut_newest_checkpoint_is_named_and_the_shear_resumes_from_the_one_before(compressed, uninterrupted,
                                                                                   tmp_path):
    params = _shear_params()
    damaged = tmp_path / "damaged"
    ck = _killed_shear(params, compressed, damaged, pattern="ckpt.*" + checkpoint.DIGEST_SUFFIX)
    newest, previous = checkpoint.complete_checkpoints(ck)[:2]
    by_hand = tmp_path / "by_hand"  # the same kill, the newest checkpoint removed instead of damaged
    shutil.copytree(damaged, by_hand)
    for path in (by_hand / "ck").glob(f"ckpt.{int(newest['sstep'])}.*"):
        path.unlink()
    restart = Path(newest["restart"])
    os.truncate(restart, restart.stat().st_size // 2)

    meta, resumed = _resume(params, compressed, damaged)
    log = (damaged / "log").read_text()
    assert f"checkpoint at step {int(newest['sstep'])} passed over" in log and str(restart) in log, log
    assert f"(shear step {int(previous['sstep'])})" in log
    _, reference = _resume(params, compressed, by_hand)
    # a resume from one checkpoint is deterministic (same binary and machine): nothing of the damaged one
    # reached the run
    pd.testing.assert_frame_equal(resumed, reference, check_exact=True)
    _within_noise(resumed, uninterrupted)
    good = [c for c in checkpoint.complete_checkpoints(ck) if checkpoint.restart_damage(c["restart"]) is None]
    assert len(good) == checkpoint.KEEP == len(checkpoint.complete_checkpoints(ck))
    assert all(checkpoint.digest_path(c["restart"]).is_file() for c in good)


@pytest.mark.timeout(900)
def test_a_disk_that_fills_during_a_checkpoint_fails_clearly_and_the_rerun_completes(compressed, uninterrupted,
                                                                                    tmp_path, small_filesystem):
    params = _shear_params()
    # room for one checkpoint (its restart is about the input state's size) and the small files beside it
    ck = small_filesystem(int(1.6 * compressed.stat().st_size) + (64 << 10), "ck")
    out = tmp_path / "full"
    outputs = {"macro": out / "macro.txt", "snapshots": out / "s.json"}
    with pytest.raises(checkpoint.CheckpointWriteError) as info:
        stages.shear(params, {"restart": compressed}, outputs, out / "log", {"checkpoint_dir": ck})
    message = str(info.value)
    # what came out incomplete depends on where the disk filled (a restart, its digest, the state files)
    free = int(re.search(rf"(\d+) bytes free on the file system of {re.escape(str(ck))}", message).group(1))
    assert free < compressed.stat().st_size, message  # less than one checkpoint: the disk is what failed
    step = int(re.search(r"resumes from the checkpoint at step (\d+)", message).group(1))
    assert not outputs["macro"].exists() and not outputs["snapshots"].exists()
    small_filesystem.resize(ck, 64 << 20)
    meta = stages.shear(params, {"restart": compressed}, outputs, out / "log", {"checkpoint_dir": ck})
    assert meta["sessions"] == 2
    assert f"(shear step {step})" in (out / "log").read_text()
    resumed = _read_macro(outputs["macro"])
    assert np.all(np.diff(resumed["step"]) > 0)
    _within_noise(resumed, uninterrupted)


def _page_bytes(path: Path) -> int:
    return -(-path.stat().st_size // 4096) * 4096


@pytest.mark.timeout(900)
def test_a_disk_that_fills_during_a_snapshot_fails_clearly_and_the_rerun_takes_it_again(compressed, plain_run,
                                                                                      uninterrupted, tmp_path,
                                                                                      small_filesystem):
    params = _shear_params()
    snaps = [0.0, 0.01, STRAIN]
    params["shear"] = {**params["shear"], "snapshot_strains": snaps}
    out, ck = tmp_path / "full", tmp_path / "ck"
    out.mkdir()
    # the snapshot folder on a file system with room for the first snapshot and half of the next one
    first = sum(_page_bytes(p) for p in (plain_run / "snapshots").glob("*.0.*"))
    snapdir = small_filesystem(int(1.5 * first), "full/snapshots")
    outputs = {"macro": out / "macro.txt", "snapshots": out / "s.json"}
    with pytest.raises(checkpoint.CheckpointWriteError) as info:
        stages.shear(params, {"restart": compressed}, outputs, out / "log", {"checkpoint_dir": ck})
    message = str(info.value)
    assert re.search(r"snapshot 1 \(target strain 0.01, shear step \d+\) is not whole: ", message), message
    assert str(snapdir) in message and "bytes free on the file system of" in message, message
    assert not outputs["macro"].exists() and not outputs["snapshots"].exists()  # nothing published
    failed_at = int(re.search(r"snapshot 1 \(target strain 0.01, shear step (\d+)\)", message).group(1))
    # no checkpoint after the failed snapshot is left to resume from; one before it is
    assert all(c["sstep"] <= failed_at for c in checkpoint.complete_checkpoints(ck))
    step = int(re.search(r"resumes from the checkpoint at step (\d+)", message).group(1))
    assert 0 < step <= failed_at
    small_filesystem.resize(snapdir, 64 << 20)
    meta = stages.shear(params, {"restart": compressed}, outputs, out / "log", {"checkpoint_dir": ck})
    assert meta["sessions"] == 2 and f"(shear step {step})" in (out / "log").read_text()
    written = json.loads(outputs["snapshots"].read_text())["snapshots"]
    assert [s["target_strain"] for s in written] == snaps
    for snap in written:  # every snapshot whole, the one retaken included
        for kind in ("contacts", "walls", "particles"):
            frame = read_dump(out / snap[kind])
            assert frame.n_rows > 0 and frame.timestep >= 0
    resumed = _read_macro(outputs["macro"])
    assert np.all(np.diff(resumed["step"]) > 0)
    _within_noise(resumed, uninterrupted)


@pytest.mark.timeout(600)
def test_blow_up_fails_with_a_diagnostic_and_no_output(compressed, tmp_path):
    # the lateral servo with its local limits lifted: its damping feedback (gain x gamma / contact force ~ 3)
    # exceeds 1, so the walls lose the sample (docs/protocol.md)
    params = _shear_params({"servo_crossings": 0.3, "servo_damping_gain_max": 100.0, "servo_local_gain_max": 1.0,
                            "wall_damping_scale": 1.0})
    out = tmp_path / "blown"
    # the shear input's blow-up checks write their diagnosis to failure.txt and quit; runner.run_input raises
    # BlowUpError with it (as it does for LIGGGHTS' own "Lost atoms"). Which check fires first depends on the
    # chaotic trajectory of the lost sample (here, 2026-12-24: "UFR 0.52 did not recover below 0.008 within
    # 200 checks"), so any of the input's diagnoses is right, but it must be one of them
    with pytest.raises(runner.BlowUpError) as info:
        stages.shear(params, {"restart": compressed}, {"macro": out / "macro.txt", "snapshots": out / "s.json"},
                     tmp_path / "log", {"checkpoint_dir": out / "ck"})
    message = str(info.value)
    diagnoses = ("NaN in stresses", "lost atoms", "sample exploding", "negative wall stress",
                 "volumetric strain", "did not recover below", "largest overlap")
    assert any(d.lower() in message.lower() for d in diagnoses), message
    assert not (out / "macro.txt").exists()
    assert not (out / "s.json").exists()


def test_servo_speed_beyond_the_neighbour_skin_is_rejected_before_liggghts(compressed, tmp_path):
    params = _shear_params({"inertial_number_max": 5.0})
    out = tmp_path / "fast"
    with pytest.raises(numerics.NumericsError, match="servo_speed_factor"):
        stages.shear(params, {"restart": compressed}, {"macro": out / "macro.txt", "snapshots": out / "s.json"},
                     tmp_path / "log", {"checkpoint_dir": out / "ck"})
    assert not list((out / "work").glob("shear_*.log"))  # LIGGGHTS never started


def test_checkpoint_key_follows_the_control_law_not_the_snapshot_format(tmp_path, monkeypatch):
    """A shear resumes only under the control law it started with: an edit of the loop (or of the UFR's
    definition in _measure.in) gives a new key, an edit of the snapshot block (dump format) does not."""
    templates = tmp_path / "templates"
    templates.mkdir()
    for name in ("shear.in", "_measure.in"):
        (templates / name).write_text((runner.TEMPLATE_DIR / name).read_text())
    monkeypatch.setattr(runner, "TEMPLATE_DIR", templates)
    restart = tmp_path / "state.restart"
    restart.write_bytes(b"restart bytes")
    params = _shear_params()
    key0 = stages._checkpoint_key(params, restart, wet=False)
    shear = (templates / "shear.in").read_text()
    assert "label           snapshot" in shear and "write_dump      all local" in shear
    (templates / "shear.in").write_text(shear.replace("write_dump      all local", "write_dump      all  local"))
    assert stages._checkpoint_key(params, restart, wet=False) == key0
    (templates / "shear.in").write_text(shear.replace("{{ lateral_rate_down }}", "0.5"))
    assert stages._checkpoint_key(params, restart, wet=False) != key0
    (templates / "shear.in").write_text(shear)
    measure = (templates / "_measure.in").read_text()
    (templates / "_measure.in").write_text(measure.replace("v_fcontact+1e-300", "v_fcontact+1e-30"))
    assert stages._checkpoint_key(params, restart, wet=False) != key0
    (templates / "_measure.in").write_text(measure)
    assert stages._checkpoint_key(params, restart, wet=False) == key0
    assert stages._checkpoint_key(params, restart, wet=True) != key0


@pytest.mark.timeout(600)
def test_overlap_beyond_what_the_step_was_derived_for_stops_the_run(compressed, tmp_path):
    """The contact-stiffness step rests on the largest overlap staying below growth x its start value: with
    no growth allowed, the first larger overlap of the shear stops the run, naming the numbers and the key."""
    params = ftconfig.for_stage(_shear_params({"dt_overlap_growth": 1.0}), "shear")
    out = tmp_path / "grown"
    with pytest.raises(runner.BlowUpError, match="dt_overlap_growth") as info:
        stages.shear(params, {"restart": compressed}, {"macro": out / "macro.txt", "snapshots": out / "s.json"},
                     tmp_path / "log", {"checkpoint_dir": out / "ck"})
    assert "largest overlap" in str(info.value)
    assert not (out / "macro.txt").exists()


@pytest.mark.timeout(600)
def test_a_step_beyond_the_stability_limit_heats_a_held_state(compressed, tmp_path, liggghts_path):
    """Held between fixed walls, the state keeps its (small) kinetic energy at the rule's step; at 4x the
    analysed per-sphere limit the integrator feeds it (numerical heating)."""
    from ftmodes.protocol import stability
    params = ftconfig.for_stage(_shear_params(), "shear")
    classes = stages._classes_from_params(params)
    values = stages._common_values(params, stages._stage_friction(params), classes)
    rule = stages._shear_time_step(params, compressed, stages._state_summary(compressed)["box"], values, tmp_path,
                                   tmp_path, liggghts_path, resumed=False, logger=stages._logger(None))
    hold_time = 4000 * rule["dt"]
    energies = {}
    for tag, dt in (("rule", rule["dt"]), ("too_large", 4.0 * rule["stability_limit"])):
        held = stability.held_state_energy(params, compressed, dt, int(hold_time / dt), 50, tmp_path / tag,
                                           liggghts_path)
        energies[tag] = float(held["kinetic_energy_j"].max())
    assert energies["too_large"] > 100.0 * energies["rule"], energies


def test_macro_time_adds_up_the_steps_of_each_segment():
    from ftmodes.protocol.shear import macro_time
    history = [{"from_shear_step": 0, "dt": 2.0}, {"from_shear_step": 100, "dt": 3.0},
               {"from_shear_step": 250, "dt": 1.0}]
    steps = np.array([0, 50, 100, 150, 250, 300])
    expected = [0, 100, 200, 200 + 150, 200 + 450, 650 + 50]  # by hand: 100 x 2, then 150 x 3, then 1 a step
    assert np.allclose(macro_time(steps, history, dt_rounding=float), expected)
    assert np.allclose(macro_time(steps, history[:1], dt_rounding=float), 2.0 * steps)


def test_the_step_size_is_not_part_of_the_checkpoint_key(compressed):
    params = _shear_params()
    key0 = stages._checkpoint_key(params, compressed, wet=False)
    for name, value in (("dt_safety", 0.7), ("dt_max_fraction_rayleigh", 0.9)):
        assert stages._checkpoint_key(_shear_params({name: value}), compressed, wet=False) == key0, name
    # the settings that change what the shear does (its watch, its rule's kind) still do
    assert stages._checkpoint_key(_shear_params({"dt_overlap_growth": 2.0}), compressed, wet=False) != key0
    assert stages._checkpoint_key(_shear_params({"check_every": 120}), compressed, wet=False) != key0


@pytest.mark.timeout(900)
def test_a_resumed_shear_moves_to_a_changed_step_at_its_checkpoint(compressed, tmp_path):
    """A killed shear resumed under another step size keeps its checkpoints (no fresh start), moves to the
    new step at the checkpoint and records it: time_step.json, snapshots.json, the log; the macro series'
    time column adds up each segment's steps."""
    # at σ* = 0.001 the rule sits on its floor, the Rayleigh step: a larger safety factor lifts it off
    old, new = _shear_params({"dt_safety": 1.0}), _shear_params({"dt_safety": 1.5})
    out, ck = tmp_path / "run", tmp_path / "run" / "ck"
    out.mkdir()
    proc = subprocess.Popen([sys.executable, "-c", DRIVER, json.dumps(old), str(compressed), str(out), str(ck)],
                            start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    kill_after_checkpoints(proc, ck, 2, "shear", timeout_s=300)
    dt_old = json.loads((ck / "time_step.json").read_text())["dt"]
    resumed_at = stages.latest_checkpoint(ck)["sstep"]
    log = tmp_path / "log"
    meta = stages.shear(new, {"restart": compressed}, {"macro": out / "macro.txt", "snapshots": out / "s.json"},
                        log, {"checkpoint_dir": ck})
    assert meta["sessions"] == 2  # resumed, not started afresh
    history = meta["time_step"]["history"]
    assert len(history) == 2 and history[0]["dt"] == dt_old and history[1]["from_shear_step"] == resumed_at
    dt_new = history[1]["dt"]
    assert dt_new > dt_old
    assert json.loads((ck / "time_step.json").read_text())["history"] == history
    assert "time step moves" in log.read_text()
    macro = _read_macro(out / "macro.txt")
    step, time = macro["step"].to_numpy(), macro["time"].to_numpy()
    before, after = step <= resumed_at, step > resumed_at
    assert before.sum() > 2 and after.sum() > 2
    rate_before = np.diff(time[before]) / np.diff(step[before])
    rate_after = np.diff(time[after]) / np.diff(step[after])
    assert np.allclose(rate_before, float(f"{dt_old:.9e}"), rtol=1e-9)
    assert np.allclose(rate_after, float(f"{dt_new:.9e}"), rtol=1e-9)
    # continuous across the change: the first row after it is its steps at the new step past the last before
    gap = (step[after][0] - step[before][-1])
    expected = time[before][-1] + (resumed_at - step[before][-1]) * float(f"{dt_old:.9e}") \
        + (step[after][0] - resumed_at) * float(f"{dt_new:.9e}")
    assert gap > 0 and time[after][0] == pytest.approx(expected, rel=1e-9)
    assert macro["axial_strain"].iloc[-1] >= STRAIN - 1e-9


@pytest.mark.timeout(900)
def test_writing_a_snapshot_does_not_change_the_run(compressed, tmp_path):
    """The same shear with and without a snapshot halfway gives the same macro rows, every column to the
    last digit: a snapshot only writes files, it neither shifts the control's checks nor touches the state."""
    rows = {}
    for tag, snaps in (("with", [0.0, 0.5 * STRAIN, STRAIN]), ("without", [0.0, STRAIN])):
        params = _shear_params()
        params["shear"] = {**params["shear"], "snapshot_strains": snaps}
        out = tmp_path / tag
        stages.shear(params, {"restart": compressed}, {"macro": out / "macro.txt", "snapshots": out / "s.json"},
                     tmp_path / "log", {"checkpoint_dir": out / "ck"})
        rows[tag] = (out / "macro.txt").read_text().splitlines()
        if tag == "with":
            written = json.loads((out / "s.json").read_text())["snapshots"]
            assert [s["target_strain"] for s in written] == snaps
            strains = read_macro(out / "macro.txt")["axial_strain"].to_numpy()
            first_past = strains[strains >= 0.5 * STRAIN][0]  # taken at the first check past its strain
            assert written[1]["axial_strain"] == pytest.approx(first_past, rel=1e-12)
    assert len(rows["with"]) == len(rows["without"]) > 20
    assert rows["with"] == rows["without"]


def test_a_run_keyed_by_a_frozen_control_text_is_re_keyed_not_restarted(tmp_path):
    """checkpoint.claim: checkpoints made under an earlier control text (LEGACY_CONTROLS) are kept and
    re-keyed, the old key recorded; checkpoints of any other key are dropped (a fresh start)."""
    from ftmodes.protocol import checkpoint

    def checkpoints(ckdir: Path, key: str) -> None:
        ckdir.mkdir(parents=True)
        (ckdir / "ckpt.3000.restart").write_text("restart")
        checkpoint.write_digest(ckdir / "ckpt.3000.restart")  # sealed: no structural check of this stand-in
        (ckdir / "ckpt.3000.state").write_text("sstep=3000 xlo=0 yhi=1\n")
        (ckdir / "checkpoint_key.txt").write_text(key + "\n")
        (ckdir / "macro.partial").write_text("# step\n3000\n")

    legacy = {"old-key": "shear.2026-12-17.control.in"}
    checkpoints(tmp_path / "legacy", "old-key")
    ck = checkpoint.claim(tmp_path / "legacy", "new-key", (tmp_path / "legacy" / "macro.partial",), legacy_keys=legacy)
    assert ck is not None and ck["sstep"] == 3000
    assert (tmp_path / "legacy" / "checkpoint_key.txt").read_text().strip() == "new-key"
    assert checkpoint.key_history(tmp_path / "legacy") == ["old-key"]
    assert (tmp_path / "legacy" / "macro.partial").is_file()
    # claimed again under the new key: nothing more to migrate
    assert checkpoint.claim(tmp_path / "legacy", "new-key", (), legacy_keys=legacy)["sstep"] == 3000
    assert checkpoint.key_history(tmp_path / "legacy") == ["old-key"]

    checkpoints(tmp_path / "other", "someone-else")
    assert checkpoint.claim(tmp_path / "other", "new-key", (tmp_path / "other" / "macro.partial",),
                            legacy_keys=legacy) is None
    assert not list((tmp_path / "other").glob("ckpt.*")) and not (tmp_path / "other" / "macro.partial").exists()
    # every frozen text is in the package
    for name in checkpoint.LEGACY_CONTROLS:
        assert "label           shear_loop" in checkpoint.legacy_control(name)
