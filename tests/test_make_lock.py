"""Two `make reproduce` (or `make restore-state`) on one results/: the second says so and touches nothing.

The Makefile holds an flock(1) lock (LOCK_FILE, results/.reproduce.lock) for the whole recipe. Here another
flock(1) holder stands for the first `make reproduce`; the second make must fail at once (its recipe with 75),
name the lock, run neither the restore nor Snakemake and leave results/ as it was (the makes run in a scratch
checkout linked to this one: the repository's own results/ may hold a study running). Once the holder and its
children are killed (SIGKILL: no clean-up runs), the lock is free again: a killed run leaves no stale lock.
(While a child of a killed make, Snakemake, still runs, it keeps the lock: results/ is still in use.)
"""
from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.timeout(120)


def _tree(folder: Path) -> dict[str, int]:
    return {p.relative_to(folder).as_posix(): p.stat().st_mtime_ns for p in folder.rglob("*")} if folder.is_dir() else {}


def _held(lock: Path) -> bool:
    fd = os.open(lock, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return False
    except BlockingIOError:
        return True
    finally:
        os.close(fd)


def _checkout(root: Path) -> Path:
    """A checkout of its own for the makes of this test: the repository's Makefile, environment and config
    linked into ``root``, with an empty results/ (the repository's own results/ may hold a study running)."""
    for name in ("Makefile", ".venv", "envs", "pyproject.toml", "config", "src"):
        (root / name).symlink_to(REPO / name)
    (root / "results").mkdir()
    return root


def _make(target: str, checkout: Path, lock: Path, state: Path) -> subprocess.CompletedProcess:
    return subprocess.run(["make", "--no-print-directory", target, f"LOCK_FILE={lock}", f"STATE={state}"],
                          cwd=checkout, capture_output=True, text=True, timeout=90)


def test_a_second_reproduce_stops_at_the_lock_and_a_killed_holder_frees_it(tmp_path):
    (tmp_path / "checkout").mkdir()
    checkout = _checkout(tmp_path / "checkout")
    lock, state = checkout / "results" / ".reproduce.lock", tmp_path / "study-state"
    lock.touch()
    (checkout / "results" / "samples").mkdir()
    (checkout / "results" / "samples" / "prepared.json").write_text("{}")  # what a restore would overwrite
    holder = subprocess.Popen(["flock", str(lock), "sleep", "60"], start_new_session=True)
    try:
        deadline = time.monotonic() + 10
        while not _held(lock):
            assert time.monotonic() < deadline, "flock(1) did not take the lock"
            time.sleep(0.05)
        before = _tree(checkout / "results")
        for target in ("reproduce", "restore-state"):
            done = _make(target, checkout, lock, state)
            assert done.returncode != 0 and "Error 75" in done.stderr, done.stdout + done.stderr
            assert "in use by another make reproduce" in done.stderr and str(lock) in done.stderr
            assert "snakemake" not in done.stdout and "study_state" not in done.stdout
        assert _tree(checkout / "results") == before
    finally:
        os.killpg(holder.pid, signal.SIGKILL)  # the holder and what it runs (which inherits the lock)
        holder.wait(timeout=10)
    deadline = time.monotonic() + 10  # the killed processes close their files as they exit
    while _held(lock):
        assert time.monotonic() < deadline, "the lock outlived its killed holder"
        time.sleep(0.05)
    done = _make("restore-state", checkout, lock, state)  # an empty state folder: restores nothing
    assert done.returncode == 0, done.stdout + done.stderr
