"""Preparation checkpoints on a small RVE (edge 5 d̄, Hertz narrow dense).

* A preparation killed with SIGKILL (LIGGGHTS and its Python driver, the whole process group) in the middle
  of a radius-expansion pass and run again resumes from the pass's last checkpoint: the same particles, a
  growth log without repeated steps, and the jammed packing of an uninterrupted preparation, step for step.
* Killed at a seeded random step of the pass instead (not at a checkpoint count), the same.
* A preparation killed there whose newest checkpoint restart is then cut to half its size (what a full disk
  leaves: LIGGGHTS does not check its writes, the small state file is whole) names that checkpoint in its
  log and resumes from the one before, step for step the uninterrupted preparation: with the checkpoint's
  digest (a size and sha256 the run wrote once the restart was proven whole) and without one (a checkpoint
  written before digests: the restart's own structure is checked).
* A pass that finished is read back, not run again, when the preparation runs once more; a pass of other
  settings starts afresh.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import kill_after_checkpoints

from ftmodes import config as ftconfig
from ftmodes.protocol import checkpoint, prepare, runner

pytestmark = [pytest.mark.liggghts, pytest.mark.timeout(600)]

EVERY = 4000  # checkpoint interval of these tests: several checkpoints inside a 5 d̄ pass
CONFIG = {"studies": {"dry": {}, "wet": {}}, "rve": {"edge_diameters": 5}}

DRIVER = """
import json, sys
from ftmodes.protocol import checkpoint, prepare
prepare.CHECKPOINT_EVERY_STEPS = int(sys.argv[3])
params, out = json.loads(sys.argv[1]), sys.argv[2]
prepare.prepare_sample(params, {}, {"restart": out + "/prepared.restart", "summary": out + "/prepared.json"},
                       out + "/log", {})
"""


def _params(overrides: dict | None = None) -> dict:
    cfg = ftconfig.validate_config({**CONFIG, **(overrides or {})})
    return ftconfig.prepare_parameters(cfg, ftconfig.Sample("hertz", "narrow", "dense", 1))


def _prepare(params: dict, out: Path) -> dict:
    return prepare.prepare_sample(params, {}, {"restart": out / "prepared.restart", "summary": out / "prepared.json"},
                                  out / "log", {})


def _start_driver(params: dict, out: Path, liggghts_path) -> subprocess.Popen:
    """The preparation in a process group of its own (so that a kill takes LIGGGHTS with it)."""
    return subprocess.Popen([sys.executable, "-c", DRIVER, json.dumps(params), str(out), str(EVERY)],
                            start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "FTMODES_LIGGGHTS": str(liggghts_path)})


def _progress_steps(pass_dir: Path) -> list[int]:
    return [int(line.split()[0].split("=")[1]) for line in (pass_dir / "progress.txt").read_text().splitlines()
            if line.startswith("step=")]


@pytest.fixture(scope="module")
def reference(tmp_path_factory, liggghts_path):
    mp = pytest.MonkeyPatch()
    mp.setenv("FTMODES_LIGGGHTS", str(liggghts_path))
    mp.setattr(prepare, "CHECKPOINT_EVERY_STEPS", EVERY)
    out = tmp_path_factory.mktemp("reference")
    summary = _prepare(_params(), out)
    yield out, summary
    mp.undo()


def test_a_killed_preparation_resumes_from_its_checkpoint(reference, tmp_path, monkeypatch, liggghts_path):
    ref_dir, ref = reference
    assert ref["passes"][0]["steps"] > 3 * EVERY, "the pass is too short to be killed inside it"
    monkeypatch.setenv("FTMODES_LIGGGHTS", str(liggghts_path))
    monkeypatch.setattr(prepare, "CHECKPOINT_EVERY_STEPS", EVERY)
    params, out = _params(), tmp_path / "killed"
    out.mkdir()
    proc = _start_driver(params, out, liggghts_path)
    checkpoints = out / "prepare_work" / "pass1" / "checkpoints"
    kill_after_checkpoints(proc, checkpoints, 2, "preparation", timeout_s=300, poll_s=0.02)  # inside pass 1
    assert not (out / "prepared.restart").exists()  # a killed preparation publishes nothing

    summary = _prepare(params, out)
    log = (out / "log").read_text()
    assert "resumed from its checkpoint at step" in log
    assert summary["n_particles"] == ref["n_particles"]
    assert len(summary["passes"]) == len(ref["passes"])
    steps = _progress_steps(out / "prepare_work" / "pass1")
    assert steps == sorted(set(steps))  # the rows after the checkpoint were dropped, then grown again
    # the restart holds the particles and the contact history, the state file the phase and the jam count:
    # the resumed integration is the uninterrupted one, step for step (a wrong phase or count would jam at
    # another step), on the same binary and machine
    for resumed, uninterrupted in zip(summary["passes"], ref["passes"]):
        assert resumed["steps"] == uninterrupted["steps"]
        assert resumed["phi_jam"] == pytest.approx(uninterrupted["phi_jam"], rel=1e-12)
    assert summary["void_ratio"] == pytest.approx(ref["void_ratio"], rel=1e-12)
    assert not list(checkpoints.glob("ckpt.*"))  # a finished pass keeps its packing, not its checkpoints


def test_a_pass_stopped_by_its_step_cap_resumes_once_the_cap_is_raised(reference, tmp_path, monkeypatch,
                                                                        liggghts_path):
    """The step cap only stops a pass that has not jammed (config.STAGE_CAPS): a pass stopped by a cap
    inside it keeps its checkpoints and, run again under a higher cap, resumes from the last one (the same
    checkpoint key) and jams where the uninterrupted pass did, step for step."""
    ref_dir, ref = reference
    monkeypatch.setenv("FTMODES_LIGGGHTS", str(liggghts_path))
    monkeypatch.setattr(prepare, "CHECKPOINT_EVERY_STEPS", EVERY)
    cap = 2 * EVERY + EVERY // 2
    assert ref["passes"][0]["steps"] > cap
    capped = _params({"numerics": {"prep": {"max_steps": cap}}})
    assert capped != _params() and prepare.pass_key(capped, 0.6) == prepare.pass_key(_params(), 0.6)
    out = tmp_path / "capped"
    with pytest.raises(runner.BlowUpError, match=f"no jamming within {cap} steps"):
        _prepare(capped, out)
    checkpoints = out / "prepare_work" / "pass1" / "checkpoints"
    assert sorted(int(p.name.split(".")[1]) for p in checkpoints.glob("ckpt.*.state")) == [EVERY, 2 * EVERY]

    summary = _prepare(_params(), out)
    assert f"resumed from its checkpoint at step {2 * EVERY}" in (out / "log").read_text()
    assert [p["steps"] for p in summary["passes"]] == [p["steps"] for p in ref["passes"]]
    assert summary["passes"][0]["phi_jam"] == pytest.approx(ref["passes"][0]["phi_jam"], rel=1e-12)
    assert summary["void_ratio"] == pytest.approx(ref["void_ratio"], rel=1e-12)


def _steps_reached(pass_dir: Path) -> int:
    try:
        return max(_progress_steps(pass_dir) or [-1])
    except (OSError, ValueError, IndexError):  # not there yet, or its last line half written
        return -1


@pytest.mark.parametrize("seed", [21])
def test_a_preparation_killed_at_a_random_step_resumes_step_for_step(reference, tmp_path, monkeypatch,
                                                                   liggghts_path, seed):
    """A kill at a seeded random step of pass 1 (not at a checkpoint count; it may land inside a
    checkpoint write): the rerun gives the uninterrupted preparation, step for step."""
    ref_dir, ref = reference
    kill_at = int(np.random.default_rng(seed).uniform(1.2 * EVERY, 0.9 * ref["passes"][0]["steps"]))
    monkeypatch.setenv("FTMODES_LIGGGHTS", str(liggghts_path))
    monkeypatch.setattr(prepare, "CHECKPOINT_EVERY_STEPS", EVERY)
    params, out = _params(), tmp_path / "killed"
    out.mkdir()
    proc = _start_driver(params, out, liggghts_path)
    pass_dir = out / "prepare_work" / "pass1"
    deadline = time.monotonic() + 300
    while _steps_reached(pass_dir) < kill_at:
        assert proc.poll() is None, "the preparation finished its pass before it could be killed"
        assert time.monotonic() < deadline, "the preparation did not reach its kill step"
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert not (out / "prepared.restart").exists()
    summary = _prepare(params, out)
    for resumed, uninterrupted in zip(summary["passes"], ref["passes"]):
        assert resumed["steps"] == uninterrupted["steps"]
        assert resumed["phi_jam"] == pytest.approx(uninterrupted["phi_jam"], rel=1e-12)
    assert summary["void_ratio"] == pytest.approx(ref["void_ratio"], rel=1e-12)


def _killed(params: dict, out: Path, liggghts_path, count: int, pattern: str) -> Path:
    """``out`` with a preparation killed inside pass 1 once its checkpoints hold ``count`` files matching
    ``pattern``; returns the pass's checkpoint folder."""
    out.mkdir()
    proc = _start_driver(params, out, liggghts_path)
    checkpoints = out / "prepare_work" / "pass1" / "checkpoints"
    kill_after_checkpoints(proc, checkpoints, count, "preparation", timeout_s=300, poll_s=0.02, pattern=pattern)
    assert not (out / "prepared.restart").exists()  # a killed preparation publishes nothing
    return checkpoints


def test_a_cut_newest_checkpoint_is_named_and_the_previous_one_resumes(reference, tmp_path, monkeypatch,
                                                                        liggghts_path):
    ref_dir, ref = reference
    monkeypatch.setenv("FTMODES_LIGGGHTS", str(liggghts_path))
    monkeypatch.setattr(prepare, "CHECKPOINT_EVERY_STEPS", EVERY)
    params = _params()
    # two sealed checkpoints: the newest to damage and one before it
    sealed = _killed(params, tmp_path / "sealed", liggghts_path, 2, "ckpt.*" + checkpoint.DIGEST_SUFFIX)
    legacy_out = tmp_path / "legacy"
    shutil.copytree(tmp_path / "sealed", legacy_out)
    legacy = legacy_out / "prepare_work" / "pass1" / "checkpoints"
    for digest in legacy.glob("ckpt.*" + checkpoint.DIGEST_SUFFIX):
        digest.unlink()
    for out, ckdir in ((tmp_path / "sealed", sealed), (legacy_out, legacy)):
        complete = checkpoint.complete_checkpoints(ckdir, prepare.CHECKPOINT_LAST_KEY)
        assert len(complete) >= 2
        newest, previous = complete[0], complete[1]
        restart = Path(newest["restart"])
        os.truncate(restart, restart.stat().st_size // 2)
        summary = _prepare(params, out)
        log = (out / "log").read_text()
        assert f"checkpoint at step {int(newest['sstep'])} passed over" in log and str(restart) in log, log
        assert f"resumed from its checkpoint at step {int(previous['sstep'])}" in log
        steps = _progress_steps(out / "prepare_work" / "pass1")
        assert steps == sorted(set(steps))
        for resumed, uninterrupted in zip(summary["passes"], ref["passes"]):
            assert resumed["steps"] == uninterrupted["steps"]
            assert resumed["phi_jam"] == pytest.approx(uninterrupted["phi_jam"], rel=1e-12)
        assert summary["void_ratio"] == pytest.approx(ref["void_ratio"], rel=1e-12)
        # bit for bit: the packing the resumed preparation publishes is the uninterrupted one's
        assert (out / "prepare_work" / "pass1" / "jammed.dump").read_bytes() == (
            ref_dir / "prepare_work" / "pass1" / "jammed.dump").read_bytes()


def test_a_finished_pass_is_read_back_and_other_settings_start_afresh(reference, monkeypatch, liggghts_path):
    ref_dir, ref = reference
    monkeypatch.setenv("FTMODES_LIGGGHTS", str(liggghts_path))
    monkeypatch.setattr(prepare, "CHECKPOINT_EVERY_STEPS", EVERY)
    for name in ("prepared.restart", "prepared.json"):
        (ref_dir / name).unlink()
    again = _prepare(_params(), ref_dir)
    assert "already finished, read back" in (ref_dir / "log").read_text()
    assert again["passes"] == ref["passes"]  # the very same jammed packings
    assert again["void_ratio"] == pytest.approx(ref["void_ratio"], rel=1e-12)

    other = _params({"numerics": {"prep": {"slow_inertial_number": 0.04}}})
    assert prepare.pass_key(other, ref["passes"][0]["phi_guess"]) != prepare.pass_key(
        _params(), ref["passes"][0]["phi_guess"])
    for name in ("prepared.restart", "prepared.json"):
        (ref_dir / name).unlink()
    log_size = (ref_dir / "log").stat().st_size
    afresh = _prepare(other, ref_dir)
    new_log = (ref_dir / "log").read_text()[log_size:]
    assert "read back" not in new_log and "resumed" not in new_log
    assert afresh["passes"][0]["steps"] != ref["passes"][0]["steps"]  # another growth rate, another path
