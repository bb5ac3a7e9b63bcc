"""Preparation checkpoints on a small RVE (edge 5 d̄, Hertz narrow dense).

* A preparation killed with SIGKILL (LIGGGHTS and its Python driver, the whole process group) in the middle
  of a radius-expansion pass and run again resumes from the pass's last checkpoint: the same particles, a
  growth log without repeated steps, and the jammed packing of an uninterrupted preparation, step for step.
* A pass that finished is read back, not run again, when the preparation runs once more; a pass of other
  settings starts afresh.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import kill_after_checkpoints

from ftmodes import config as ftconfig
from ftmodes.protocol import prepare

pytestmark = [pytest.mark.liggghts, pytest.mark.timeout(600)]

EVERY = 4000  # checkpoint interval of these tests: several checkpoints inside a 5 d̄ pass
CONFIG = {"studies": {"dry": {}, "wet": {}}, "rve": {"edge_diameters": 5}}

DRIVER = """
import json, sys
from ftmodes.protocol import prepare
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
    proc = subprocess.Popen([sys.executable, "-c", DRIVER, json.dumps(params), str(out), str(EVERY)],
                            start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "FTMODES_LIGGGHTS": str(liggghts_path)})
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
