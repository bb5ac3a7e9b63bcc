"""A resumed shear continues its lateral servos (LIGGGHTS patch 0007), without LIGGGHTS: which velocities the
resumed session hands to ``fix_modify ... servo/integral_from_velocity`` (``shear.servo_resume``), and a run
in progress whose checkpoints were keyed by the control text before it is re-keyed at its checkpoint, not
restarted, and resumes from its walls' mean velocities."""

from __future__ import annotations

import json
import logging

import pytest

from ftmodes import config as ftconfig
from ftmodes import solver
from ftmodes.protocol import checkpoint, runner, shear

IDS = {w: f"w3{w}" for w in ("xlo", "xhi", "ylo", "yhi", "zlo", "zhi")}
LOG = logging.getLogger("test")


def _state(ckdir, sstep, walls, velocities=None):
    restart = ckdir / f"ckpt.{sstep}.restart"
    restart.write_text(f"restart {sstep}")
    checkpoint.write_digest(restart)
    vel = "".join(f" vel_{w}={v}" for w, v in (velocities or {}).items())
    (ckdir / f"ckpt.{sstep}.state").write_text(
        f"sstep={sstep} step={sstep + 100} step_start=100 rate=1e-7 loading=1 npaused=0 snap_index=1 next_snap=0.02 "
        f"pos_zlo=-1e-4 pos_zhi=1e-4{vel} " + " ".join(f"{w}={v!r}" for w, v in walls.items()) + "\n")


def test_a_checkpoint_with_recorded_velocities_resumes_at_them(tmp_path):
    _state(tmp_path, 40000, {"xlo": -1.0e-4, "xhi": 1.0e-4, "ylo": -1.0e-4, "yhi": 1.0e-4},
           {"xlo": -2.5e-6, "xhi": 2.25e-6, "ylo": -1.5e-6, "yhi": 3e-6})
    ck = checkpoint.latest_checkpoint(tmp_path)
    resume = shear.servo_resume(ck, tmp_path, [{"from_shear_step": 0, "dt": 2e-9}], IDS, LOG)
    assert resume == [{"id": "w3xlo", "velocity": ["-2.5e-06", "0", "0"]},
                      {"id": "w3xhi", "velocity": ["2.25e-06", "0", "0"]},
                      {"id": "w3ylo", "velocity": ["0", "-1.5e-06", "0"]},
                      {"id": "w3yhi", "velocity": ["0", "3e-06", "0"]}]
    assert shear.servo_resume(None, tmp_path, [], IDS, LOG) == []  # a fresh start has nothing to continue


def test_an_older_checkpoint_resumes_at_the_walls_mean_velocities_since_the_one_before(tmp_path):
    # 20 000 steps at the step in force from shear step 0 (a later change does not apply to that interval)
    _state(tmp_path, 20000, {"xlo": -1.0e-4, "xhi": 1.0e-4, "ylo": -1.0e-4, "yhi": 1.0e-4})
    _state(tmp_path, 40000, {"xlo": -1.0e-4 - 8e-8, "xhi": 1.0e-4 + 4e-8, "ylo": -1.0e-4, "yhi": 1.0e-4 + 2e-8})
    history = [{"from_shear_step": 0, "dt": 2e-9}, {"from_shear_step": 40000, "dt": 3e-9}]
    resume = shear.servo_resume(checkpoint.latest_checkpoint(tmp_path), tmp_path, history, IDS, LOG)
    span = 20000 * 2e-9
    got = {r["id"][2:]: [float(v) for v in r["velocity"]] for r in resume}
    assert got["xlo"] == pytest.approx([-8e-8 / span, 0, 0], rel=1e-9)
    assert got["xhi"] == pytest.approx([4e-8 / span, 0, 0], rel=1e-9)
    assert got["ylo"] == pytest.approx([0, 0, 0], abs=1e-12)
    assert got["yhi"] == pytest.approx([0, 2e-8 / span, 0], rel=1e-9)
    # with one checkpoint only and nothing recorded: from rest, as before
    (tmp_path / "ckpt.20000.state").unlink()
    assert shear.servo_resume(checkpoint.latest_checkpoint(tmp_path), tmp_path, history, IDS, LOG) == []


def test_a_run_keyed_by_the_control_text_before_the_servo_state_is_re_keyed_and_continues(tmp_path):
    """The runs in progress on 2026-12-18: their key is the one under shear.2026-12-18.control.in; at their
    next resume ``claim`` keeps their checkpoints (re-keyed, the old key in the key history) and the servos
    start from the walls' mean velocities between the two newest checkpoints."""
    assert checkpoint.LEGACY_CONTROLS[0] == "shear.2026-12-18.control.in"
    cfg = ftconfig.validate_config({"studies": {"dry": {}, "wet": {}}})
    run = next(r for r in ftconfig.run_table(cfg).values() if r.state.suction_kpa is None)
    params = ftconfig.shear_parameters(cfg, run)
    restart0 = tmp_path / "compressed.restart"
    restart0.write_bytes(b"the shear's input state")
    old_key = checkpoint.checkpoint_key(params, restart0, False, checkpoint.legacy_control(checkpoint.LEGACY_CONTROLS[0]))
    new_key = checkpoint.checkpoint_key(params, restart0, False)
    assert old_key != new_key
    ckdir = tmp_path / "ck"
    ckdir.mkdir()
    _state(ckdir, 940134, {"xlo": -1.0e-4, "xhi": 1.0e-4, "ylo": -1.0e-4, "yhi": 1.0e-4})
    _state(ckdir, 960134, {"xlo": -1.0e-4 - 1e-8, "xhi": 1.0e-4 + 1e-8, "ylo": -1.0e-4 - 1e-8, "yhi": 1.0e-4 + 1e-8})
    (ckdir / "checkpoint_key.txt").write_text(old_key + "\n")
    (ckdir / "macro.partial").write_text("# step\n960134\n")
    ck = checkpoint.claim(ckdir, new_key, (ckdir / "macro.partial",),
                          legacy_keys=checkpoint.legacy_checkpoint_keys(params, restart0, False), logger=LOG)
    assert ck["sstep"] == 960134 and (ckdir / "macro.partial").is_file()
    assert (ckdir / "checkpoint_key.txt").read_text().strip() == new_key
    assert (ckdir / checkpoint.KEY_HISTORY).read_text() == \
        f"{old_key} shear.2026-12-18.control.in until shear step 960134\n"
    resume = shear.servo_resume(ck, ckdir, [{"from_shear_step": 0, "dt": 2.5e-9}], IDS, LOG)
    assert [float(r["velocity"][i]) for r, i in zip(resume, (0, 0, 1, 1))] == pytest.approx(
        [s * 1e-8 / (20000 * 2.5e-9) for s in (-1, 1, -1, 1)], rel=1e-9)


def test_today_s_control_text_is_the_frozen_one_plus_the_servo_state(tmp_path):
    """shear.in differs from the text it replaced only by the servo state: the wall velocities' variables, the
    fix_modify of a resume and the velocities in the checkpoint's state line."""
    today = checkpoint.control_text((runner.TEMPLATE_DIR / "shear.in").read_text()).splitlines()
    frozen = checkpoint.legacy_control("shear.2026-12-18.control.in").splitlines()
    added = [ln for ln in today if ln not in frozen]
    removed = [ln for ln in frozen if ln not in today]
    assert len(removed) == 1 and removed[0].startswith("print ") and "ckpt.${sstep}.state" in removed[0]
    assert all(ln.startswith("#") or "vel_" in ln or "servo_resume" in ln or "servo_velocity" in ln
               or "integral_from_velocity" in ln or ln.startswith("{% endfor") for ln in added), added


def test_a_build_without_the_patch_is_recognised(tmp_path):
    old, new = tmp_path / "old", tmp_path / "new"
    old.write_bytes(b"\x7fELF ... fix_modify integrate ... ")
    new.write_bytes(b"\x7fELF ... integral_from_velocity ... ")
    assert not solver.supports_servo_resume(old)
    assert solver.supports_servo_resume(new)
    assert solver.supports_servo_resume(tmp_path / "missing")
    assert json.dumps(shear.servo_velocity_expressions(IDS)) == json.dumps(
        {"xlo": "f_w3xlo[13]", "xhi": "f_w3xhi[13]", "ylo": "f_w3ylo[14]", "yhi": "f_w3yhi[14]"})


def test_a_checkpoint_dropped_while_it_is_read_is_passed_over_silently(tmp_path, monkeypatch, caplog):
    """The status tool reads a running stage's checkpoints while the stage drops its older ones (seal's
    rotation): one that goes between the listing and the reading is as if never listed, not an error and
    not a damaged checkpoint named in the log (the quick profile's watch log, 2026-12-25, showed a
    FileNotFoundError there)."""
    walls = {"xlo": -1.0e-4, "xhi": 1.0e-4, "ylo": -1.0e-4, "yhi": 1.0e-4}
    for sstep in (20000, 40000, 60000):
        _state(tmp_path, sstep, walls)
    damage, read = checkpoint.restart_damage, runner.read_keyvalues

    def dropped_first(restart):  # the newest restart goes as its digest is being checked
        if "60000" in str(restart):
            for name in (restart, restart.with_suffix(".state"), checkpoint.digest_path(restart)):
                name.unlink()
            raise FileNotFoundError(2, "No such file or directory", str(restart))
        return damage(restart)

    monkeypatch.setattr(checkpoint, "restart_damage", dropped_first)
    with caplog.at_level(logging.WARNING):
        assert checkpoint.latest_checkpoint(tmp_path)["sstep"] == 40000
    assert caplog.records == []

    def state_dropped(path):  # a state file that goes between the glob and its reading
        if "40000" in str(path):
            path.unlink()
        return read(path)

    monkeypatch.setattr(runner, "read_keyvalues", state_dropped)
    assert [ck["sstep"] for ck in checkpoint.complete_checkpoints(tmp_path)] == [20000]
    # a restart that is there but damaged is still named and passed over
    monkeypatch.setattr(checkpoint, "restart_damage", damage)
    (tmp_path / "ckpt.20000.restart").write_text("cut")
    with caplog.at_level(logging.WARNING):
        assert checkpoint.latest_checkpoint(tmp_path) is None
    assert any("passed over" in r.getMessage() for r in caplog.records)
