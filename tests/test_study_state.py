"""The study's state saved into the repository and restored on a fresh clone (ftmodes.study_state):
restore + `snakemake -n` plans only the unfinished work; nothing newer is overwritten; archives are
deterministic and checked."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tarfile
import time
from pathlib import Path

import pytest

from ftmodes import config as ftconfig
from ftmodes import study_state
from ftmodes.protocol import checkpoint
from test_workflow import job_counts, plan

FINISHED = "hertz-narrow-dense-dry-sstar0.001-seed1"
PARTIAL = "hertz-narrow-dense-dry-p10kPa-seed1"
CHECKPOINT_STATE = ("sstep={step} step={step} step_start=0 rate=1 loading=1 npaused=0 snap_index=1 next_snap=0.02 "
                    "pos_zlo=0 pos_zhi=1 xlo=0 xhi=1 ylo=0 yhi=1\n")


def _write(path: Path, text: str, mtime: float) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    os.utime(path, (mtime, mtime))


def _sealed_restart(path: Path, text: str, mtime: float) -> None:
    """A checkpoint restart with its digest, as a running stage seals it (ftmodes.protocol.checkpoint): these
    tests' restarts are not LIGGGHTS files, a restart without a digest is checked for its LIGGGHTS layout."""
    _write(path, text, mtime)
    checkpoint.write_digest(path)
    os.utime(checkpoint.digest_path(path), (mtime, mtime))


def _checkpoint(results: Path, run_id: str, step: int, mtime: float, key: str = "key") -> None:
    ck = results / "runs" / run_id / "checkpoints"
    _sealed_restart(ck / f"ckpt.{step}.restart", f"restart at {step}", mtime)
    _write(ck / f"ckpt.{step}.state", CHECKPOINT_STATE.format(step=step), mtime)
    _write(ck / "checkpoint_key.txt", f"{key}\n", mtime)
    _write(ck / "macro.partial", f"# step time axial_strain\n{step} 0.1 0.0123\n", mtime)
    _write(ck / "snapshots.log", "index=0 step=0 axial_strain=0\n", mtime)
    _write(results / "runs" / run_id / "shear" / "snapshots" / "contacts.0.bin", "dump", mtime)


@pytest.mark.timeout(600)
def test_a_finished_run_with_snapshots_is_re_analysed_not_restored_nor_resaved(tmp_path):
    """A finished run whose snapshots the state holds comes back without its analysis.nc (the DAG re-makes it
    from the snapshots with today's analysis, no DEM), counts as restored at the next restore, and a save of
    a re-made analysis.nc or macro.nc alone leaves its archive as it is; one without snapshots keeps its
    analysis.nc; a changed DEM output is saved."""
    source, state_dir = tmp_path / "results", tmp_path / "study-state"
    _study(source)
    study_state.save(source, state_dir)
    for i, name in enumerate(study_state.FINISHED_RUN_FILES):  # the partial shear finishes
        _write(source / "runs" / PARTIAL / name, name, 1.7e9 + 200 + i)
    study_state.save(source, state_dir)
    archive = state_dir / f"runs/{PARTIAL}{study_state.ARCHIVE_SUFFIX}"
    saved = archive.read_bytes()

    fresh = tmp_path / "fresh"
    lines = study_state.restore(state_dir, fresh)
    assert not (fresh / "runs" / PARTIAL / "analysis.nc").exists()
    assert (fresh / "runs" / PARTIAL / "macro.nc").is_file() and (fresh / "runs" / PARTIAL / "shear" / "macro.txt").is_file()
    assert any(line.startswith(f"restored  runs/{PARTIAL}") and "analysis.nc left to the DAG" in line for line in lines)
    assert (fresh / "runs" / FINISHED / "analysis.nc").read_text() == "analysis.nc"  # no snapshots: kept as saved
    again = study_state.restore(state_dir, fresh)
    assert f"kept      runs/{PARTIAL}{study_state.ARCHIVE_SUFFIX} (results already hold it)" in again
    # saved before the DAG re-made it: the same state keeps the archive; a new state saves the run finished,
    # without the analysis, and its snapshots
    assert any(line.startswith(f"unchanged runs/{PARTIAL}") for line in study_state.save(fresh, state_dir))
    assert archive.read_bytes() == saved
    other = tmp_path / "other-state"
    study_state.save(fresh, other)
    entries = study_state.read_manifest(other)["items"]
    assert entries[f"runs/{PARTIAL}{study_state.ARCHIVE_SUFFIX}"]["status"] == "finished"
    assert f"runs/{PARTIAL}/analysis.nc" not in entries[f"runs/{PARTIAL}{study_state.ARCHIVE_SUFFIX}"]["files"]
    assert any(e["kind"] == "snapshot" and e["id"].startswith(f"{PARTIAL}/") for e in entries.values())

    # the DAG re-made the analysis (and the conversion): a save keeps the archive of the run's DEM outputs
    _write(fresh / "runs" / PARTIAL / "analysis.nc", "re-made analysis", time.time())
    _write(fresh / "runs" / PARTIAL / "macro.nc", "re-made macro", time.time())
    lines = study_state.save(fresh, state_dir)
    assert any(line.startswith(f"unchanged runs/{PARTIAL}") and "not saved" in line for line in lines)
    assert archive.read_bytes() == saved
    # a changed DEM output is another run: saved
    _write(fresh / "runs" / PARTIAL / "shear" / "macro.txt", "another shear", time.time())
    lines = study_state.save(fresh, state_dir)
    assert any(line.startswith(f"saved     runs/{PARTIAL}") for line in lines) and archive.read_bytes() != saved


def _study(results: Path) -> None:
    """A results tree of the default config: every stage state done, one run finished, one half sheared."""
    cfg = ftconfig.validate_config(ftconfig.load_config("config/config.yaml"))
    t0 = 1.7e9
    for sample_id in ftconfig.sample_table(cfg):
        for suffix in ("restart", "json"):
            _write(results / "samples" / sample_id / f"prepared.{suffix}", f"{sample_id} {suffix}", t0)
    for state_id, state in ftconfig.state_table(cfg).items():
        stage = "compressed" if state.suction_kpa is None else "wetted"
        if stage == "wetted":
            for suffix in ("restart", "json"):
                _write(results / "states" / state.compressed_id / f"compressed.{suffix}", "c", t0 + 10)
        for suffix in ("restart", "json"):
            _write(results / "states" / state_id / f"{stage}.{suffix}", f"{state_id}", t0 + 20)
    for i, name in enumerate(study_state.FINISHED_RUN_FILES):
        _write(results / "runs" / FINISHED / name, name, t0 + 100 + (i if "/" not in name else -5))
    _checkpoint(results, PARTIAL, 20000, t0 + 50)


@pytest.mark.timeout(600)
def test_restore_plans_only_unfinished_work(tmp_path):
    source, state_dir, fresh = tmp_path / "results", tmp_path / "study-state", tmp_path / "fresh"
    _study(source)
    saved = study_state.save(source, state_dir)
    assert sum(line.startswith("saved") for line in saved) == 8 + 10 + 2 + 2 + 1  # samples, compressed and wetted states, runs, a snapshot
    restored = study_state.restore(state_dir, fresh)
    assert all(line.startswith("restored") for line in restored)
    shifts = set()
    for path in source.rglob("*"):
        copy = fresh / path.relative_to(source)
        if path.is_file() and copy.is_file():
            assert copy.read_bytes() == path.read_bytes()
            shifts.add(round(copy.stat().st_mtime - path.stat().st_mtime, 3))
    # Snakemake judges by mtime: one shift for all keeps every output newer than its inputs, and the newest
    # file is now (newer than a fresh clone's scripts)
    assert len(shifts) == 1
    assert max(p.stat().st_mtime for p in fresh.rglob("*") if p.is_file()) > Path("scripts/shear.py").stat().st_mtime
    partial = fresh / "runs" / PARTIAL
    assert (partial / "checkpoints" / "ckpt.20000.restart").is_file()
    assert (partial / "shear" / "snapshots" / "contacts.0.bin").is_file()
    assert not (fresh / "runs" / FINISHED / "checkpoints").exists()  # a finished run's checkpoints stay out

    # `make reproduce` builds the solver path first, in a call of its own (see the Makefile)
    solver_path = fresh / "solver" / "liggghts.path"
    solver_path.parent.mkdir(parents=True)
    solver_path.write_text("/usr/bin/liggghts\n")
    out = plan(results_dir=str(fresh))
    assert out.returncode == 0, out.stderr
    counts = job_counts(out.stdout + out.stderr)
    for upstream in ("prepare_sample", "compress_sample", "wet_sample"):
        assert counts.get(upstream, 0) == 0, out.stdout
    assert counts["shear"] == 11  # the finished run plans nothing, the partial one resumes
    assert counts["analyse_run"] == 11 and counts["convert_run"] == 11

    # an edited thin script re-runs no finished stage (profiles/default: no code rerun trigger)
    script = Path("scripts/prepare_sample.py")
    before = script.stat()
    try:
        future = time.time() + 3600
        os.utime(script, (future, future))
        again = job_counts((lambda o: o.stdout + o.stderr)(plan(results_dir=str(fresh))))
    finally:
        os.utime(script, ns=(before.st_atime_ns, before.st_mtime_ns))
    assert again.get("prepare_sample", 0) == 0 and again["shear"] == 11


@pytest.mark.timeout(600)
def test_an_upstream_item_restored_again_stays_older_than_what_was_made_from_it(tmp_path):
    """A sample's folder deleted after a restore (by hand, or by a Snakemake that started to redo it) and
    restored again: it gets the mtimes of the first restore, not a new shift that would make it the newest
    file, so no state or run made from it is planned again."""
    source, state_dir, fresh = tmp_path / "results", tmp_path / "study-state", tmp_path / "fresh"
    _study(source)
    study_state.save(source, state_dir)
    study_state.restore(state_dir, fresh)
    sample = fresh / "samples" / "hertz-narrow-dense-seed1"
    first = {p.relative_to(fresh): p.stat().st_mtime for p in sample.rglob("*") if p.is_file()}
    shutil.rmtree(sample)
    time.sleep(1.5)  # a new shift (now - newest) would differ by this much
    lines = study_state.restore(state_dir, fresh)
    assert "restored  samples/hertz-narrow-dense-seed1.tar.xz (prepared)" in lines
    again = {p.relative_to(fresh): p.stat().st_mtime for p in sample.rglob("*") if p.is_file()}
    assert again == pytest.approx(first, abs=1e-3)
    state = fresh / "states" / "hertz-narrow-dense-seed1-p10kPa" / "compressed.json"
    assert max(again.values()) < state.stat().st_mtime
    solver_path = fresh / "solver" / "liggghts.path"
    solver_path.parent.mkdir(parents=True)
    solver_path.write_text("/usr/bin/liggghts\n")
    counts = job_counts((lambda o: o.stdout + o.stderr)(plan(results_dir=str(fresh))))
    for upstream in ("prepare_sample", "compress_sample", "wet_sample"):
        assert counts.get(upstream, 0) == 0
    assert counts["shear"] == 11


def test_save_is_deterministic_and_incremental(tmp_path):
    source, state_dir = tmp_path / "results", tmp_path / "study-state"
    _study(source)
    study_state.save(source, state_dir)
    archive = state_dir / f"runs/{PARTIAL}{study_state.ARCHIVE_SUFFIX}"
    first = archive.read_bytes()
    again = study_state.save(source, state_dir)
    assert all(line.startswith("unchanged") for line in again)
    archive.unlink()
    study_state.save(source, state_dir)
    assert archive.read_bytes() == first  # same content, same bytes: nothing new for git to store
    # a newer checkpoint replaces the archive, which then holds only the latest one
    _checkpoint(source, PARTIAL, 40000, 1.7e9 + 60)
    lines = study_state.save(source, state_dir)
    assert any(line.startswith("saved") and PARTIAL in line for line in lines)
    with tarfile.open(archive) as tar:
        names = tar.getnames()
    assert any(n.endswith("ckpt.40000.restart") for n in names)
    assert not any(n.endswith("ckpt.20000.restart") for n in names)
    manifest = study_state.read_manifest(state_dir)
    assert manifest["items"][f"runs/{PARTIAL}{study_state.ARCHIVE_SUFFIX}"]["shear_step"] == 40000


def test_a_cut_newest_checkpoint_is_never_saved(tmp_path, caplog):
    """A running shear's newest checkpoint whose restart no longer matches its digest (a full disk, a bad
    copy) is named and passed over: the save takes the one before."""
    source, state_dir = tmp_path / "results", tmp_path / "study-state"
    _study(source)
    _checkpoint(source, PARTIAL, 40000, 1.7e9 + 60)
    restart = source / "runs" / PARTIAL / "checkpoints" / "ckpt.40000.restart"
    os.truncate(restart, restart.stat().st_size // 2)
    study_state.save(source, state_dir)
    with tarfile.open(state_dir / f"runs/{PARTIAL}{study_state.ARCHIVE_SUFFIX}") as tar:
        names = tar.getnames()
    assert any(n.endswith("ckpt.20000.restart") for n in names) and any(n.endswith("ckpt.20000.digest") for n in names)
    assert not any("ckpt.40000." in n for n in names)
    assert study_state.read_manifest(state_dir)["items"][f"runs/{PARTIAL}{study_state.ARCHIVE_SUFFIX}"][
        "shear_step"] == 20000
    assert f"{restart}: " in caplog.text and "passed over" in caplog.text


def _archive_bytes(state_dir: Path) -> dict[str, bytes]:
    return {p.relative_to(state_dir).as_posix(): p.read_bytes() for p in sorted(state_dir.rglob("*")) if p.is_file()}


def test_a_save_right_after_a_restore_rewrites_nothing(tmp_path):
    """A new machine restores the state (which shifts every mtime) and saves it again at once: not one
    archive, nor the manifest, may change, or every working period would commit the whole state anew."""
    import shutil

    source, state_dir, fresh = tmp_path / "results", tmp_path / "study-state", tmp_path / "fresh"
    _study(source)
    study_state.save(source, state_dir)
    before = _archive_bytes(state_dir)
    time.sleep(0.01)
    study_state.restore(state_dir, fresh)
    assert any(abs(p.stat().st_mtime - time.time()) < 60 for p in fresh.rglob("*") if p.is_file())  # the restore did shift the mtimes
    copy = tmp_path / "copy"
    shutil.copytree(state_dir, copy)
    lines = study_state.save(fresh, copy)
    assert lines and all(line.startswith("unchanged") for line in lines), lines
    assert _archive_bytes(copy) == before


def test_a_manifest_with_the_old_mtime_digests_is_upgraded_without_rewriting_archives(tmp_path):
    """Manifests saved before the digest left out mtimes (content_sha256): the digest is recomputed from
    each archive, so only the manifest changes."""
    import json

    source, state_dir, fresh = tmp_path / "results", tmp_path / "study-state", tmp_path / "fresh"
    _study(source)
    study_state.save(source, state_dir)
    manifest_path = state_dir / study_state.MANIFEST
    manifest = json.loads(manifest_path.read_text())
    for entry in manifest["items"].values():
        entry["content_sha256"] = "0" * 64  # the old definition: whatever it was, it no longer matches
        del entry["content_digest"]
    manifest_path.write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    archives = {k: v for k, v in _archive_bytes(state_dir).items() if k != study_state.MANIFEST}
    study_state.restore(state_dir, fresh)
    lines = study_state.save(fresh, state_dir)
    assert all(line.startswith("unchanged") for line in lines), lines
    assert {k: v for k, v in _archive_bytes(state_dir).items() if k != study_state.MANIFEST} == archives
    upgraded = study_state.read_manifest(state_dir)["items"]
    assert all("content_digest" in e and "content_sha256" not in e for e in upgraded.values())
    # and a changed item is still seen as changed
    (fresh / "runs" / FINISHED / "macro.nc").write_text("another macro")
    assert any(line.startswith("saved") and FINISHED in line for line in study_state.save(fresh, state_dir))


def test_restore_never_goes_backwards(tmp_path):
    source, state_dir, target = tmp_path / "results", tmp_path / "study-state", tmp_path / "target"
    _study(source)
    study_state.save(source, state_dir)
    _checkpoint(target, PARTIAL, 60000, 1.7e9 + 70)  # this machine got further than the saved state
    (target / "samples" / "hooke-wide-dense-seed1").mkdir(parents=True)
    _write(target / "samples" / "hooke-wide-dense-seed1" / "prepared.restart", "local", 1.7e9)
    _write(target / "samples" / "hooke-wide-dense-seed1" / "prepared.json", "local", 1.7e9)
    lines = study_state.restore(state_dir, target)
    assert any(line.startswith("kept") and PARTIAL in line for line in lines)
    assert (target / "runs" / PARTIAL / "checkpoints" / "ckpt.60000.restart").is_file()
    assert not (target / "runs" / PARTIAL / "checkpoints" / "ckpt.20000.restart").exists()
    assert (target / "samples" / "hooke-wide-dense-seed1" / "prepared.restart").read_text() == "local"


def test_damaged_archive_is_named_and_the_rest_is_restored(tmp_path, capsys):
    source, state_dir = tmp_path / "results", tmp_path / "study-state"
    _study(source)
    study_state.save(source, state_dir)
    archive = state_dir / f"runs/{FINISHED}{study_state.ARCHIVE_SUFFIX}"
    archive.write_bytes(archive.read_bytes()[:-10])
    with pytest.raises(study_state.StudyStateError, match=FINISHED) as info:
        study_state.restore(state_dir, tmp_path / "fresh")
    assert str(archive) in str(info.value) and "1 archive(s) refused" in str(info.value)
    assert not (tmp_path / "fresh" / "runs" / FINISHED).exists()
    restored = [f for e in study_state.read_manifest(state_dir)["items"].values() if e["id"] != FINISHED
                for f in e["files"]]
    assert len(restored) > 40 and all((tmp_path / "fresh" / f).is_file() for f in restored)
    capsys.readouterr()
    assert study_state.main(["restore", "--state-dir", str(state_dir), "--results", str(tmp_path / "x")]) == 1
    out = capsys.readouterr()
    assert f"REFUSED   runs/{FINISHED}" in out.out and "restored  runs/" + PARTIAL in out.out
    assert str(archive) in out.err


def test_a_second_save_or_restore_of_one_state_stops_at_once(tmp_path):
    """Two saves (or a save and a restore) of one state directory would mix their archives: the second
    stops, naming the directory, and changes nothing."""
    import fcntl

    source, state_dir = tmp_path / "results", tmp_path / "study-state"
    _study(source)
    study_state.save(source, state_dir)
    before = _archive_bytes(state_dir)
    _checkpoint(source, PARTIAL, 40000, 1.7e9 + 60)
    fd = os.open(state_dir, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as a running save holds it
        for call in (lambda: study_state.save(source, state_dir), lambda: study_state.restore(state_dir, tmp_path / "x"),
                     lambda: study_state.describe(state_dir)):
            with pytest.raises(study_state.StudyStateError, match="in use by another"):
                call()
    finally:
        os.close(fd)
    assert _archive_bytes(state_dir) == before and not (tmp_path / "x" / "runs").exists()


def test_incomplete_checkpoint_is_refused(tmp_path):
    source = tmp_path / "results"
    _study(source)
    (source / "runs" / PARTIAL / "checkpoints" / "checkpoint_key.txt").unlink()
    with pytest.raises(study_state.StudyStateError, match="checkpoint_key.txt"):
        study_state.save(source, tmp_path / "study-state")


def test_a_finished_run_replaces_its_checkpoint_and_keeps_its_snapshots(tmp_path):
    """A finished run's archive replaces its checkpoint; its snapshots stay saved (the ones it wrote after
    the last save too) and come back on a fresh clone, so a new statistic needs no DEM."""
    source, state_dir = tmp_path / "results", tmp_path / "study-state"
    _study(source)
    study_state.save(source, state_dir)
    snapshot = state_dir / f"runs/{PARTIAL}.snapshots/0{study_state.SNAPSHOT_SUFFIX}"
    first = snapshot.read_bytes()
    for i, name in enumerate(study_state.FINISHED_RUN_FILES):
        _write(source / "runs" / PARTIAL / name, name, 1.7e9 + 200 + i)
    _write(source / "runs" / PARTIAL / "shear" / "snapshots" / "contacts.90000.bin", "final dump", 1.7e9 + 150)
    lines = study_state.save(source, state_dir)
    assert not any(line.startswith("removed") for line in lines)
    assert snapshot.read_bytes() == first  # unchanged, not rewritten
    last = state_dir / f"runs/{PARTIAL}.snapshots/90000{study_state.SNAPSHOT_SUFFIX}"
    assert last.is_file()  # written after the last save of the running shear
    entry = study_state.read_manifest(state_dir)["items"][f"runs/{PARTIAL}{study_state.ARCHIVE_SUFFIX}"]
    assert entry["status"] == "finished"
    assert sorted(entry["files"]) == sorted(f"runs/{PARTIAL}/{n}" for n in study_state.FINISHED_RUN_FILES)
    fresh = tmp_path / "fresh"
    study_state.restore(state_dir, fresh)
    dumps = fresh / "runs" / PARTIAL / "shear" / "snapshots"
    assert (dumps / "contacts.0.bin").read_text() == "dump" and (dumps / "contacts.90000.bin").is_file()
    assert (fresh / "runs" / PARTIAL / "macro.nc").is_file()


def test_a_shear_started_afresh_drops_the_snapshots_of_its_old_start(tmp_path):
    source, state_dir = tmp_path / "results", tmp_path / "study-state"
    _study(source)
    _write(source / "runs" / PARTIAL / "shear" / "snapshots" / "contacts.15000.bin", "old dump", 1.7e9 + 50)
    study_state.save(source, state_dir)
    old_snapshot = state_dir / f"runs/{PARTIAL}.snapshots/15000{study_state.SNAPSHOT_SUFFIX}"
    assert old_snapshot.is_file()
    # the input state was re-made: the shear deleted its checkpoints and began again under a new key
    (source / "runs" / PARTIAL / "shear" / "snapshots" / "contacts.15000.bin").unlink()
    for stale in (source / "runs" / PARTIAL / "checkpoints").glob("ckpt.*"):
        stale.unlink()
    _checkpoint(source, PARTIAL, 10000, 1.7e9 + 300, key="new key")
    lines = study_state.save(source, state_dir)
    assert any(line.startswith("removed") and "15000" in line for line in lines)
    assert not old_snapshot.exists()
    manifest = study_state.read_manifest(state_dir)["items"]
    assert f"runs/{PARTIAL}.snapshots/0{study_state.SNAPSHOT_SUFFIX}" in manifest  # re-saved from the new start
    assert manifest[f"runs/{PARTIAL}{study_state.ARCHIVE_SUFFIX}"]["checkpoint_key"] == "new key"
    # a save of the same start keeps its snapshots
    again = study_state.save(source, state_dir)
    assert not any(line.startswith("removed") for line in again)


def _preparation_in_progress(results: Path, sample_id: str, step: int, mtime: float) -> Path:
    """A preparation whose first pass finished and whose second one has checkpoints up to ``step``."""
    work = results / "samples" / sample_id / "prepare_work"
    _write(work / "pass1" / "pass.json", '{"key": "k1", "wall_time_s": 1.0}\n', mtime)
    _write(work / "pass1" / "jammed.txt", "step=41000 pwall=1 vsolid=1 coord=4 ufr=0 sxx=1 syy=1 szz=1\n", mtime)
    _write(work / "pass1" / "jammed.dump", "dump", mtime)
    _write(work / "pass1" / "progress.txt", "step=100 phase=0\n", mtime)
    ck = work / "pass2" / "checkpoints"
    for s in (step - 100, step):
        _sealed_restart(ck / f"ckpt.{s}.restart", f"restart at {s}", mtime)
        _write(ck / f"ckpt.{s}.state", f"sstep={s} phase=1 njam=0\n", mtime)
    _write(ck / "checkpoint_key.txt", "k2\n", mtime)
    _write(work / "pass2" / "progress.txt", f"step={step} phase=1\n", mtime)
    return work


def test_a_preparation_in_progress_travels_and_never_goes_backwards(tmp_path):
    results, state = tmp_path / "results", tmp_path / "state"
    sample_id = "hooke-wide-dense-seed1"
    _preparation_in_progress(results, sample_id, 300, 1000.0)
    study_state.save(results, state)
    entry = study_state.read_manifest(state)["items"][f"samples/{sample_id}.tar.xz"]
    assert (entry["status"], entry["prepare_pass"], entry["prepare_step"]) == ("prepare-partial", 2, 300)
    assert not any("ckpt.200." in f for f in entry["files"])  # only the newest checkpoint travels
    assert any(line.endswith("pass 2 at step 300, " + f"{entry['archive_bytes'] / 1e6:.2f} MB")
               for line in study_state.describe(state))

    fresh = tmp_path / "fresh"
    study_state.restore(state, fresh)
    work = fresh / "samples" / sample_id / "prepare_work"
    assert (work / "pass1" / "jammed.dump").is_file() and (work / "pass2" / "checkpoints" / "ckpt.300.state").is_file()
    # a preparation that got further here is kept: its newer checkpoint and nothing older mixed in
    _sealed_restart(work / "pass2" / "checkpoints" / "ckpt.400.restart", "restart at 400", 2000.0)
    _write(work / "pass2" / "checkpoints" / "ckpt.400.state", "sstep=400 phase=1 njam=1\n", 2000.0)
    assert study_state.restore(state, fresh) == [f"kept      samples/{sample_id}.tar.xz (results already hold it)"]
    # one that is behind the archive gets the archive, without its stale checkpoints
    behind = tmp_path / "behind"
    _preparation_in_progress(behind, sample_id, 150, 500.0)
    assert study_state.restore(state, behind) == [f"restored  samples/{sample_id}.tar.xz (prepare-partial)"]
    names = sorted(p.name for p in (behind / "samples" / sample_id / "prepare_work" / "pass2" / "checkpoints").glob("ckpt.*"))
    assert names == ["ckpt.300.digest", "ckpt.300.restart", "ckpt.300.state"]
    # once prepared, the sample replaces its partial archive
    _write(results / "samples" / sample_id / "prepared.restart", "prepared", 3000.0)
    _write(results / "samples" / sample_id / "prepared.json", "{}", 3000.0)
    study_state.save(results, state)
    assert study_state.read_manifest(state)["items"][f"samples/{sample_id}.tar.xz"]["status"] == "prepared"


def _members(archive: Path) -> set[str]:
    with tarfile.open(archive, mode="r:xz") as tar:
        return {m.name for m in tar.getmembers()}


def test_appended_logs_travel_as_plain_files_beside_their_archive(tmp_path):
    """A running shear's macro.partial and a preparation pass's progress.txt are kept beside their item's
    archive as plain files (git deltas an appended file, never a new xz archive): a later save replaces the
    copy with one that starts with the old copy's bytes; a restore puts them back byte for byte, with their
    mtimes shifted as the archived files' are; a finished run drops its copy; a damaged copy is refused
    naming it."""
    results, state_dir, fresh = tmp_path / "results", tmp_path / "study-state", tmp_path / "fresh"
    _study(results)
    sample_id = "hooke-wide-dense-seed1"
    for name in ("prepared.restart", "prepared.json"):
        (results / "samples" / sample_id / name).unlink()
    _preparation_in_progress(results, sample_id, 300, 1.7e9 + 30)
    study_state.save(results, state_dir)
    manifest = study_state.read_manifest(state_dir)
    run_name, sample_name = f"runs/{PARTIAL}.tar.xz", f"samples/{sample_id}.tar.xz"
    macro = f"runs/{PARTIAL}/checkpoints/macro.partial"
    progress = {f for f in manifest["items"][sample_name]["files"] if f.endswith("progress.txt")}
    assert set(manifest["items"][run_name]["logs"]) == {macro} and progress
    assert set(manifest["items"][sample_name]["logs"]) == progress
    for name, entry in ((run_name, manifest["items"][run_name]), (sample_name, manifest["items"][sample_name])):
        assert not _members(state_dir / name) & set(entry["logs"])  # not inside the archive
        assert _members(state_dir / name) | set(entry["logs"]) == set(entry["files"])
        for log in entry["logs"]:
            assert study_state.read_log_copy(state_dir, name, log, entry["logs"][log]) == (results / log).read_bytes()
    old_copy = study_state.read_log_copy(state_dir, run_name, macro, manifest["items"][run_name]["logs"][macro])

    study_state.restore(state_dir, fresh)
    restored = {f: (fresh / f).stat().st_mtime for f in manifest["items"][run_name]["files"]}
    for log in (macro, *progress):
        assert (fresh / log).read_bytes() == (results / log).read_bytes()
    original = {f: (results / f).stat().st_mtime for f in restored}
    shift = {round(restored[f] - original[f], 3) for f in restored}
    assert len(shift) == 1 and shift.pop() > 0  # every file moved by the same shift: their order holds
    copy = tmp_path / "copy"
    shutil.copytree(state_dir, copy)
    assert all(line.startswith("unchanged") for line in study_state.save(fresh, copy))  # restore -> save: nothing

    rows = (results / macro).read_text()
    _checkpoint(results, PARTIAL, 40000, 1.7e9 + 60)  # the shear goes on: a new checkpoint, rows appended
    _write(results / macro, rows + "40000 0.2 0.0250\n", 1.7e9 + 60)
    study_state.save(results, state_dir)
    saved_macro = study_state.read_manifest(state_dir)["items"][run_name]["logs"][macro]
    new_copy = study_state.read_log_copy(state_dir, run_name, macro, saved_macro)
    assert new_copy.startswith(old_copy) and len(new_copy) > len(old_copy)

    first_log = sorted(progress)[0]
    segment, _ = study_state.log_copies(sample_name, first_log, manifest["items"][sample_name]["logs"][first_log])[0]
    (state_dir / segment).write_text("edited\n")
    with pytest.raises(study_state.RestoreRefused, match=r"progress\.txt\.0000: digest differs"):
        study_state.restore(state_dir, tmp_path / "other")

    for i, name in enumerate(study_state.FINISHED_RUN_FILES):  # the shear finishes
        _write(results / "runs" / PARTIAL / name, name, 1.7e9 + 200 + i)
    study_state.save(results, state_dir)
    assert "logs" not in study_state.read_manifest(state_dir)["items"][run_name]
    assert not any((state_dir / c).exists() for c, _ in study_state.log_copies(run_name, macro, saved_macro))


def test_a_growing_log_is_saved_in_segments_and_only_changed_ones_are_written(tmp_path, monkeypatch):
    """A log beside its archive is cut into LOG_SEGMENT_LINES-line segments: when a running shear's
    macro.partial grows (and its rows after the old checkpoint are re-made), a save leaves the earlier
    segments untouched (not rewritten), writes the changed and new ones, and a restore joins them back."""
    monkeypatch.setattr(study_state, "LOG_SEGMENT_LINES", 3)
    results, state_dir = tmp_path / "results", tmp_path / "study-state"
    _study(results)
    macro = f"runs/{PARTIAL}/checkpoints/macro.partial"
    rows = [f"{step} 0.{step:05d} 0.01\n" for step in range(0, 8000, 1000)]  # 8 rows: segments of 3, 3, 2
    _write(results / macro, "".join(rows), 1.7e9 + 50)
    study_state.save(results, state_dir)
    name = f"runs/{PARTIAL}{study_state.ARCHIVE_SUFFIX}"
    saved = study_state.read_manifest(state_dir)["items"][name]["logs"][macro]
    copies = [state_dir / c for c, _ in study_state.log_copies(name, macro, saved)]
    assert len(copies) == 3 and b"".join(c.read_bytes() for c in copies) == "".join(rows).encode()
    before = [c.stat().st_mtime_ns for c in copies]
    time.sleep(0.01)
    # the shear goes on from a checkpoint at row 7: row 7 re-made with other round-off, four rows appended
    grown = rows[:7] + ["7000 0.07001 0.01\n"] + [f"{s} 0.{s:05d} 0.01\n" for s in range(8000, 12000, 1000)]
    _checkpoint(results, PARTIAL, 40000, 1.7e9 + 60)
    _write(results / macro, "".join(grown), 1.7e9 + 60)
    study_state.save(results, state_dir)
    saved = study_state.read_manifest(state_dir)["items"][name]["logs"][macro]
    copies = [state_dir / c for c, _ in study_state.log_copies(name, macro, saved)]
    assert len(copies) == 4
    assert [c.stat().st_mtime_ns for c in copies[:2]] == before[:2]  # the first two segments: not rewritten
    assert copies[2].stat().st_mtime_ns != before[2]
    assert study_state.read_log_copy(state_dir, name, macro, saved) == "".join(grown).encode()
    fresh = tmp_path / "fresh"
    study_state.restore(state_dir, fresh)
    assert (fresh / macro).read_text() == "".join(grown)
    # a damaged segment is named
    copies[1].write_text("edited\n")
    with pytest.raises(study_state.RestoreRefused, match=r"macro\.partial\.0001: digest differs"):
        study_state.restore(state_dir, tmp_path / "other")


def test_an_archive_holding_its_logs_inside_restores_and_is_kept(tmp_path, monkeypatch):
    """An archive saved before the logs moved beside it (its macro.partial inside) restores as before, and
    the save after that restore rewrites nothing."""
    results, state_dir, fresh = tmp_path / "results", tmp_path / "study-state", tmp_path / "fresh"
    _study(results)
    with monkeypatch.context() as patch:
        patch.setattr(study_state, "APPENDED_LOGS", ())
        study_state.save(results, state_dir)
    run_name, macro = f"runs/{PARTIAL}.tar.xz", f"runs/{PARTIAL}/checkpoints/macro.partial"
    assert macro in _members(state_dir / run_name)
    assert "logs" not in study_state.read_manifest(state_dir)["items"][run_name]
    before = _archive_bytes(state_dir)
    study_state.restore(state_dir, fresh)
    assert (fresh / macro).read_bytes() == (results / macro).read_bytes()
    assert all(line.startswith("unchanged") for line in study_state.save(fresh, state_dir))
    assert _archive_bytes(state_dir) == before


def test_a_log_appended_to_during_a_save_is_saved_as_read(tmp_path, monkeypatch):
    """A running shear appends to its macro.partial while a save reads it: the digest, the archive and the
    log's copy are made from one read, so a restore of that save and a save right after it rewrite nothing
    (made from two reads, the copy held the new rows and the digest did not: every later save rewrote it)."""
    results, state_dir, fresh = tmp_path / "results", tmp_path / "study-state", tmp_path / "fresh"
    _study(results)
    macro = results / "runs" / PARTIAL / "checkpoints" / "macro.partial"
    read_item = study_state._read_item

    def read_then_append(root, files):
        contents = read_item(root, files)
        if any(f.endswith("macro.partial") for f in files):
            with open(macro, "a") as handle:  # the shear's next row lands right after the read
                handle.write("20100 0.2 0.0124\n")
        return contents

    monkeypatch.setattr(study_state, "_read_item", read_then_append)
    study_state.save(results, state_dir)
    monkeypatch.undo()
    study_state.restore(state_dir, fresh)
    assert all(line.startswith("unchanged") for line in study_state.save(fresh, state_dir))


def test_show_gives_the_bytes_per_stage_and_run_and_the_projected_size(tmp_path):
    """`show` (describe): bytes per stage and per run summed from the state directory's own files, and for a
    config the projected size: the done items' bytes plus, for each item not done, the mean of the done
    ones of its stage and PSD."""
    source, state_dir = tmp_path / "results", tmp_path / "study-state"
    _study(source)
    study_state.save(source, state_dir)
    on_disk = {p.relative_to(state_dir).as_posix(): p.stat().st_size for p in state_dir.rglob("*") if p.is_file()}
    manifest = study_state.read_manifest(state_dir)
    stage_of = {"sample": "samples", "state": "states", "run": "runs", "snapshot": "snapshots"}
    expected: dict[str, int] = {}
    for name, entry in manifest["items"].items():
        files = [name] + [c for log, saved in entry.get("logs", {}).items() for c, _ in study_state.log_copies(name, log, saved)]
        expected[stage_of[entry["kind"]]] = expected.get(stage_of[entry["kind"]], 0) + sum(on_disk[f] for f in files)
    cfg = ftconfig.load_config("config/config.yaml")
    table = study_state.size_table(state_dir, cfg)
    assert table["per_stage"] == expected and table["total"] == sum(on_disk[f] for f in on_disk if f != "MANIFEST.json")
    partial_bytes = sum(on_disk[f] for f in on_disk if f.startswith(f"runs/{PARTIAL}"))
    assert table["per_run"][PARTIAL] == {"bytes": partial_bytes, "snapshots": 1, "status": "shear-partial"}
    # 8 samples, 12 states (the wet ones' compressed states are the dry 10 kPa ones), 12 runs; 1 run finished
    projected = table["projected"]
    assert projected["items"] == 8 + 12 + 12 and projected["done"] == 8 + 12 + 1
    # every other run (narrow or not) from the one done: its own bytes without its snapshots, plus the
    # config's six snapshots at the mean saved snapshot (all in the codec's form here)
    snapshot_files = [n for n, e in manifest["items"].items() if e["kind"] == "snapshot"]
    assert snapshot_files and all(n.endswith(study_state.SNAPSHOT_SUFFIX) for n in snapshot_files)
    finished_snapshots = sum(on_disk[n] for n in snapshot_files if n.startswith(f"runs/{FINISHED}."))
    own = table["per_run"][FINISHED]["bytes"] - finished_snapshots
    mean_snapshot = sum(on_disk[n] for n in snapshot_files) / len(snapshot_files)
    assert projected["mean_snapshot_bytes"] == pytest.approx(mean_snapshot)
    assert projected["estimated_bytes"] == 11 * int(own + len(cfg["shear"]["snapshot_strains"]) * mean_snapshot)
    lines = study_state.describe(state_dir, cfg, "config/config.yaml")
    assert any(line.startswith("projected for config/config.yaml") for line in lines)
    # the repository's own size (history included) against the budget, where the state lies in a git repository
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    subprocess.run(["git", "-C", str(tmp_path), "add", "study-state"], check=True)
    subprocess.run(["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "s"],
                   check=True)
    in_git = study_state.size_table(state_dir, cfg)["projected"]
    assert in_git["repository"] == in_git["repository_now"] + in_git["estimated_bytes"] > 0
    lines = study_state.describe(state_dir, cfg, "config/config.yaml")
    assert any(line.startswith("the repository (git count-objects") and "budget 500 MB" in line for line in lines)
    assert any(line.startswith(f"  {FINISHED}: ") for line in lines)


def _as_saved_before_the_snapshot_codec(state_dir: Path) -> None:
    """The state's snapshot archives as a save before the snapshot codec wrote them: a tar.xz (the state's own
    tar writer) under the tar.xz name, its manifest entry renamed with them."""
    from ftmodes.io import snapshot_codec

    manifest = study_state.read_manifest(state_dir)
    for name in [n for n in manifest["items"] if n.endswith(study_state.SNAPSHOT_SUFFIX)]:
        entry = manifest["items"].pop(name)
        old = name[:-len(study_state.SNAPSHOT_SUFFIX)] + study_state.ARCHIVE_SUFFIX
        (state_dir / old).write_bytes(study_state.archive_bytes(snapshot_codec.decode((state_dir / name).read_bytes())))
        (state_dir / name).unlink()
        entry.update(archive_bytes=(state_dir / old).stat().st_size,
                     archive_sha256=checkpoint.file_sha256(state_dir / old))
        manifest["items"][old] = entry
    (state_dir / study_state.MANIFEST).write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")


def test_snapshots_saved_before_the_codec_stay_tar_xz_and_new_ones_take_it(tmp_path):
    """A state whose snapshots were saved as tar.xz: they restore as before and are never rewritten (a restore
    then a save rewrites nothing); a snapshot the shear writes afterwards is saved by the snapshot codec beside
    them; the manifest, `show` and a restore know both; a stray pending codec archive of a killed save goes."""
    source, state_dir = tmp_path / "results", tmp_path / "study-state"
    _study(source)
    study_state.save(source, state_dir)
    _as_saved_before_the_snapshot_codec(state_dir)
    old_name = f"runs/{PARTIAL}.snapshots/0{study_state.ARCHIVE_SUFFIX}"
    before = _archive_bytes(state_dir)
    assert old_name in study_state.read_manifest(state_dir)["items"]

    fresh = tmp_path / "fresh"
    study_state.restore(state_dir, fresh)
    dumps = fresh / "runs" / PARTIAL / "shear" / "snapshots"
    assert (dumps / "contacts.0.bin").read_text() == "dump"
    lines = study_state.save(fresh, state_dir)
    assert lines and all(line.startswith("unchanged") for line in lines), lines
    assert _archive_bytes(state_dir) == before

    # the shear goes on and writes a snapshot
    _checkpoint(fresh, PARTIAL, 40000, time.time())
    _write(dumps / "contacts.40000.bin", "dump at 40000", time.time())
    lines = study_state.save(fresh, state_dir)
    new_name = f"runs/{PARTIAL}.snapshots/40000{study_state.SNAPSHOT_SUFFIX}"
    assert f"unchanged {old_name} (written)" in lines and any(line.startswith(f"saved     {new_name}") for line in lines)
    assert (state_dir / old_name).read_bytes() == before[old_name]
    manifest = study_state.read_manifest(state_dir)["items"]
    assert {old_name, new_name} <= set(manifest)
    assert study_state.size_table(state_dir)["per_run"][PARTIAL]["snapshots"] == 2
    shown = study_state.describe(state_dir)
    for name in (old_name, new_name):
        assert f"{name}: written, {manifest[name]['archive_bytes'] / 1e6:.2f} MB" in shown

    again = tmp_path / "again"
    study_state.restore(state_dir, again)
    for step in (0, 40000):
        name = f"runs/{PARTIAL}/shear/snapshots/contacts.{step}.bin"
        assert (again / name).read_bytes() == (fresh / name).read_bytes()

    stray = state_dir / (new_name.replace("40000", "50000") + study_state.PENDING)
    stray.write_bytes(b"left by a killed save")
    assert any(line.startswith("dropped") and stray.name in line for line in study_state.recover(state_dir))
    assert not stray.exists()


def test_a_codec_archive_under_another_kinds_name_is_refused(tmp_path):
    """Only a snapshot may have a snapshot codec archive: a manifest entry of another kind under such a name
    is refused, naming the entry and the archive its kind and id make."""
    source, state_dir = tmp_path / "results", tmp_path / "study-state"
    _study(source)
    study_state.save(source, state_dir)
    path = state_dir / study_state.MANIFEST
    manifest = json.loads(path.read_text())
    name = f"runs/{FINISHED}{study_state.ARCHIVE_SUFFIX}"
    manifest["items"][f"runs/{FINISHED}{study_state.SNAPSHOT_SUFFIX}"] = manifest["items"].pop(name)
    path.write_text(json.dumps(manifest))
    with pytest.raises(study_state.StudyStateError, match=f"make the archive '{name}'"):
        study_state.read_manifest(state_dir)


def test_a_damaged_codec_archive_whose_digest_was_rewritten_is_named(tmp_path):
    """A snapshot codec archive that does not decode (its manifest digest rewritten by hand to match) stops
    the restore with an error naming the archive."""
    source, state_dir = tmp_path / "results", tmp_path / "study-state"
    _study(source)
    study_state.save(source, state_dir)
    name = f"runs/{PARTIAL}.snapshots/0{study_state.SNAPSHOT_SUFFIX}"
    archive = state_dir / name
    archive.write_bytes(archive.read_bytes()[:-20])
    path = state_dir / study_state.MANIFEST
    manifest = json.loads(path.read_text())
    manifest["items"][name]["archive_sha256"] = checkpoint.file_sha256(archive)
    path.write_text(json.dumps(manifest))
    with pytest.raises(study_state.StudyStateError, match="damaged snapshot archive") as info:
        study_state.restore(state_dir, tmp_path / "fresh")
    assert str(archive) in str(info.value)


@pytest.mark.timeout(600)
def test_the_retention_curves_looks_travel_so_a_fresh_clone_runs_no_liggghts_for_them(tmp_path):
    source, state_dir, fresh = tmp_path / "results", tmp_path / "study-state", tmp_path / "fresh"
    cfg = ftconfig.validate_config(ftconfig.load_config("config/config.yaml", "config/beyond.yaml"))
    t0 = 1.7e9
    states = ftconfig.retention_states(cfg)
    for state in states:  # each wetted state, then its look (rule retention_state) made from it
        for suffix in ("restart", "json"):
            _write(source / "states" / state.compressed_id / f"compressed.{suffix}", "c", t0)
            _write(source / "states" / state.state_id / f"wetted.{suffix}", state.state_id, t0 + 10)
        _write(source / "retention" / f"{state.state_id}.json", json.dumps({"overlap_share": 0.0}), t0 + 20)
    saved = study_state.save(source, state_dir)
    looks = [line for line in saved if line.startswith("saved     retention/")]
    assert len(looks) == len(states) == 36, saved
    manifest = json.loads((state_dir / "MANIFEST.json").read_text())
    entry = manifest["items"][f"retention/{states[0].state_id}.tar.xz"]
    assert (entry["kind"], entry["status"], entry["files"]) == (
        "retention", "looked", [f"retention/{states[0].state_id}.json"])
    # the wetted states' archives hold their own files only (a look does not rewrite them)
    assert manifest["items"][f"states/{states[0].state_id}.tar.xz"]["files"] == [
        f"states/{states[0].state_id}/wetted.restart", f"states/{states[0].state_id}/wetted.json"]
    assert all(line.startswith("unchanged") for line in study_state.save(source, state_dir))

    study_state.restore(state_dir, fresh)
    look = fresh / "retention" / f"{states[0].state_id}.json"
    assert look.read_bytes() == (source / "retention" / look.name).read_bytes()
    assert look.stat().st_mtime > (fresh / "states" / states[0].state_id / "wetted.restart").stat().st_mtime
    solver_path = fresh / "solver" / "liggghts.path"
    solver_path.parent.mkdir(parents=True)
    solver_path.write_text("/usr/bin/liggghts\n")
    curve = str(fresh / "report" / "retention" / "retention.csv")
    counts = job_counts((lambda o: o.stdout + o.stderr)(
        plan("--configfile", "config/config.yaml", "config/beyond.yaml", "--config", "--", curve,
             results_dir=str(fresh))))
    # every look restored and newer than its state: none runs again (without them: 36, ≈ 19 min of LIGGGHTS)
    assert counts.get("retention_state", 0) == 0 and counts["retention_curve"] == 1, counts
    assert counts.get("wet_sample", 0) == 0 and counts.get("compress_sample", 0) == 0, counts
