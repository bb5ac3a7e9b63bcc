"""A `snakemake` started by hand beside a running one, on overlapping outputs, is refused by Snakemake's own
lock (``.snakemake/locks``) and touches nothing.

The workflow (Snakefile, rules, scripts, config and the solver recipe) is copied into a folder of the test,
so that neither the checkout's ``.snakemake`` nor its ``results/`` is used. The first Snakemake runs the
capillary comparison (a rule of the report that needs no solver), whose script is, in the copy, one that
waits a minute: a job that is sure to be running while the test looks (its real script takes from a few
seconds to half a minute, too short a window to be sure of). While it runs, a second Snakemake asked for
the whole study (whose report depends on that output) stops with Snakemake's LockException before any job: the results tree, the first one's lock files and its job are as
they were. The first one is then killed (SIGKILL, no clean-up).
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

REPO = Path(__file__).resolve().parents[1]
TARGET = "results/report/capillary_toroidal_vs_exact.csv"
pytestmark = pytest.mark.timeout(180)


def _tree(folder: Path) -> dict[str, tuple[int, int]]:
    return {p.relative_to(folder).as_posix(): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()} if folder.is_dir() else {}


def _snakemake(workdir: Path, *targets: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "snakemake", "--cores", "1", *targets], cwd=workdir,
                          capture_output=True, text=True, timeout=120)


def _copy(tmp_path: Path) -> Path:
    work = tmp_path / "study"
    work.mkdir()
    shutil.copy(REPO / "Snakefile", work)
    for folder in ("workflow", "config", "envs", "scripts"):
        shutil.copytree(REPO / folder, work / folder)
    (work / "scripts" / "capillary_comparison.py").write_text("import time\ntime.sleep(60)\n")
    return work


def _start_first(work: Path) -> subprocess.Popen:
    """The first Snakemake, once it holds its lock and its job runs."""
    first = subprocess.Popen([sys.executable, "-m", "snakemake", "--cores", "1", TARGET], cwd=work,
                             start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    locks = work / ".snakemake" / "locks"
    deadline = time.monotonic() + 60
    while not (list(locks.glob("*.output.lock")) and list((work / ".snakemake" / "log").glob("*.log"))
               and (work / "results").is_dir()):
        assert first.poll() is None, first.stderr.read()
        assert time.monotonic() < deadline, "the first snakemake did not take its lock"
        time.sleep(0.1)
    time.sleep(1.0)  # its job under way
    return first


def test_a_second_snakemake_on_overlapping_outputs_is_refused_and_touches_nothing(tmp_path):
    work = _copy(tmp_path)
    first = _start_first(work)
    try:
        locks = work / ".snakemake" / "locks"
        results_before, locks_before = _tree(work / "results"), _tree(locks)
        second = _snakemake(work)  # the whole study, as one types it by hand (its report needs that output)
        assert second.returncode != 0, second.stdout + second.stderr
        assert "LockException" in second.stderr and "Directory cannot be locked" in second.stderr, second.stderr
        assert "rule " not in second.stdout + second.stderr  # no job started
        assert _tree(work / "results") == results_before
        assert _tree(locks) == locks_before  # the first one's lock stands
        assert first.poll() is None, "the first snakemake stopped (make its job longer)"
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
        first.wait(timeout=30)


def test_the_lock_of_a_killed_snakemake_is_removed_and_a_live_ones_is_kept(tmp_path):
    from ftmodes.snakemake_lock import clear_stale_lock
    work = _copy(tmp_path)
    locks = work / ".snakemake" / "locks"
    first = _start_first(work)
    try:
        assert "held by a running Snakemake" in clear_stale_lock(work) and list(locks.glob("*.lock"))
    finally:
        os.killpg(first.pid, signal.SIGKILL)
        first.wait(timeout=30)
    assert list(locks.glob("*.lock"))  # what a killed Snakemake leaves
    refused = _snakemake(work, TARGET)  # the same command again
    assert refused.returncode != 0 and "LockException" in refused.stderr, refused.stderr
    done = subprocess.run([sys.executable, "-m", "ftmodes.snakemake_lock"], cwd=work, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0 and "removed a stale Snakemake lock" in done.stderr, done.stderr
    assert not list(locks.glob("*.lock"))
    # the same command now runs (its job, in the copy, only writes its outputs)
    (work / "scripts" / "capillary_comparison.py").write_text(
        "from pathlib import Path\nfor name in snakemake.output:\n    Path(name).write_text('done')\n")
    again = _snakemake(work, TARGET)
    assert again.returncode == 0, again.stderr
    assert (work / TARGET).read_text() == "done" and not list(locks.glob("*.lock"))


def test_a_job_killed_after_writing_its_output_is_run_again_by_the_same_command(tmp_path):
    """A Snakemake killed while a job runs leaves that job's outputs marked incomplete; where the job had
    already written one, the same command would stop with IncompleteFilesException until someone adds
    --rerun-incomplete. The default profile sets it: the output is removed and the job runs again. (The
    study's long jobs lose nothing by it: their checkpoints are no outputs.)"""
    work = _copy(tmp_path)
    shutil.copytree(REPO / "profiles", work / "profiles")
    (work / "scripts" / "capillary_comparison.py").write_text(
        "import time\nfrom pathlib import Path\nfor name in snakemake.output:\n"
        "    Path(name).parent.mkdir(parents=True, exist_ok=True)\n    Path(name).write_text('partial')\n"
        "time.sleep(60)\n")
    first = subprocess.Popen([sys.executable, "-m", "snakemake", "--cores", "1", TARGET], cwd=work,
                             start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 90
    while not (work / TARGET).is_file():
        assert first.poll() is None, first.stderr.read()
        assert time.monotonic() < deadline, "the job never wrote its output"
        time.sleep(0.1)
    os.killpg(first.pid, signal.SIGKILL)
    first.wait(timeout=30)
    assert subprocess.run([sys.executable, "-m", "ftmodes.snakemake_lock"], cwd=work, capture_output=True,
                          timeout=60).returncode == 0
    (work / "scripts" / "capillary_comparison.py").write_text(
        "from pathlib import Path\nfor name in snakemake.output:\n    Path(name).write_text('done')\n")
    without = subprocess.run([sys.executable, "-m", "snakemake", "--cores", "1", "--workflow-profile", "none",
                              TARGET], cwd=work, capture_output=True, text=True, timeout=120)
    assert without.returncode != 0 and "IncompleteFilesException" in without.stderr, without.stderr
    again = _snakemake(work, TARGET)  # the default profile applies
    assert again.returncode == 0, again.stderr
    assert (work / TARGET).read_text() == "done"
