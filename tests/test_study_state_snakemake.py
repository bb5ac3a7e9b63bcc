"""A restore after a Snakemake was killed while it ran a stage: the finished outputs restored for that stage
are kept by the next Snakemake, not deleted and computed again.

A Snakemake killed while a job runs leaves that job's outputs marked incomplete in
``.snakemake/incomplete``; the profiles' ``rerun-incomplete: true`` then deletes a marked output that
exists and runs its job again, also when the output is a finished one a restore has since put there (a
preparation that another machine finished: hours). The workflow is copied into a folder of the test (the
checkout's ``.snakemake`` and ``results/`` stay untouched) and its preparation script, in the copy, waits;
the installed Snakemake is killed (SIGKILL) while it runs it.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ftmodes import snakemake_lock, study_state
from test_workflow import job_counts

REPO = Path(__file__).resolve().parents[1]
SAMPLE = "hertz-narrow-dense-seed1"
OUTPUTS = [f"results/samples/{SAMPLE}/prepared.restart", f"results/samples/{SAMPLE}/prepared.json"]
pytestmark = pytest.mark.timeout(300)


def _dry_run(work: Path) -> subprocess.CompletedProcess:
    """What the same command plans next (the default profile applies: rerun-incomplete)."""
    return subprocess.run([sys.executable, "-m", "snakemake", "-n", "--cores", "1", OUTPUTS[1]], cwd=work,
                          capture_output=True, text=True, timeout=180)


def test_a_restored_output_marked_incomplete_by_a_killed_snakemake_is_kept(tmp_path):
    work = tmp_path / "study"
    work.mkdir()
    shutil.copy(REPO / "Snakefile", work)
    for folder in ("workflow", "config", "envs", "scripts", "profiles"):
        shutil.copytree(REPO / folder, work / folder)
    (work / "scripts" / "prepare_sample.py").write_text("import time\ntime.sleep(120)\n")
    solver = work / "results" / "solver" / "liggghts.path"  # built: only the preparation runs
    solver.parent.mkdir(parents=True)
    solver.write_text("/usr/bin/liggghts\n")

    first = subprocess.Popen([sys.executable, "-m", "snakemake", "--cores", "1", OUTPUTS[1]], cwd=work,
                             start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while len(snakemake_lock.incomplete_marks(work, [work / f for f in OUTPUTS])) < 2:
            assert first.poll() is None, first.stderr.read()
            assert time.monotonic() < deadline, "Snakemake never marked the preparation's outputs incomplete"
            time.sleep(0.1)
    finally:
        os.killpg(first.pid, signal.SIGKILL)
        first.wait(timeout=30)
    assert "removed a stale Snakemake lock" in snakemake_lock.clear_stale_lock(work)

    # the same sample, finished elsewhere and saved
    source, state_dir = tmp_path / "elsewhere", tmp_path / "study-state"
    for name in OUTPUTS:
        path = source / Path(name).relative_to("results")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(f"{path.name} finished")
    study_state.save(source, state_dir)

    # the hazard, with this Snakemake: finished outputs placed without clearing the marks are planned again
    for name in OUTPUTS:
        shutil.copy2(source / Path(name).relative_to("results"), work / name)
    planned = _dry_run(work)
    assert planned.returncode == 0, planned.stderr
    assert job_counts(planned.stdout).get("prepare_sample") == 1, planned.stdout
    assert "forced" in planned.stdout, planned.stdout  # rerun-incomplete: a marked output is run again
    for name in OUTPUTS:
        (work / name).unlink()

    lines = study_state.restore(state_dir, work / "results")
    assert f"restored  samples/{SAMPLE}.tar.xz (prepared)" in lines
    assert any(line.startswith("cleared") and "2 restored file(s)" in line for line in lines), lines
    assert snakemake_lock.incomplete_marks(work, [work / f for f in OUTPUTS]) == {}
    kept = _dry_run(work)
    assert kept.returncode == 0, kept.stderr
    assert job_counts(kept.stdout).get("prepare_sample", 0) == 0, kept.stdout
    assert all((work / name).read_text().endswith("finished") for name in OUTPUTS)


def test_marks_are_found_under_either_spelling_and_a_live_snakemakes_stand(tmp_path, monkeypatch):
    """A rule may spell an output relative to the working directory or absolute (a results_dir given as an
    absolute path); a Snakemake still running in the directory may be running that very job."""
    output = tmp_path / "results" / "samples" / SAMPLE / "prepared.json"
    output.parent.mkdir(parents=True)
    output.write_text("finished")
    for key in (f"results/samples/{SAMPLE}/prepared.json", str(output)):
        mark = snakemake_lock._mark_path(tmp_path, key)
        mark.parent.mkdir(parents=True, exist_ok=True)
        mark.write_text("{}")
        assert snakemake_lock.incomplete_marks(tmp_path, [output]) == {output: [mark]}
        monkeypatch.setattr(snakemake_lock, "live_snakemakes", lambda directory: [4242])
        assert "left alone" in snakemake_lock.clear_incomplete_marks([output]) and mark.is_file()
        monkeypatch.undo()
        assert snakemake_lock.clear_incomplete_marks([output]).startswith("cleared")
        assert not mark.exists() and snakemake_lock.clear_incomplete_marks([output]) is None
    # results/ a symbolic link (to scratch space, say): Snakemake keys the path as the rule spells it
    scratch = tmp_path / "scratch"
    (scratch / "samples" / SAMPLE).mkdir(parents=True)
    linked = tmp_path / "linked"
    linked.symlink_to(scratch, target_is_directory=True)
    output = linked / "samples" / SAMPLE / "prepared.json"
    output.write_text("finished")
    mark = snakemake_lock._mark_path(tmp_path, f"linked/samples/{SAMPLE}/prepared.json")
    mark.write_text("{}")
    assert snakemake_lock.incomplete_marks(tmp_path, [output]) == {output: [mark]}
    # a path longer than a file name: Snakemake cuts the mark's name into folders; both cut it alike
    from types import SimpleNamespace
    from snakemake.persistence.file import FilePersistence
    deep = tmp_path / "results" / ("x" * 150) / ("y" * 150) / "prepared.json"
    deep.parent.mkdir(parents=True)
    deep.write_text("finished")
    key = deep.relative_to(tmp_path).as_posix()
    subject = tmp_path / ".snakemake" / "incomplete"
    theirs = FilePersistence._record_path(SimpleNamespace(_fetch_max_len=lambda folder: os.pathconf(
        folder, "PC_NAME_MAX")), str(subject), key)
    mark = snakemake_lock._mark_path(tmp_path, key)
    assert mark == Path(theirs) and mark.parent != subject
    mark.parent.mkdir(parents=True)
    mark.write_text("{}")
    assert snakemake_lock.incomplete_marks(tmp_path, [deep]) == {deep: [mark]}
