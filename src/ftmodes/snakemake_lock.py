"""What a killed Snakemake leaves behind: its lock, found and removed when no Snakemake runs here; its
"incomplete" marks on outputs that a restore has since replaced by finished ones.

Snakemake locks its working directory with files in ``.snakemake/locks`` and removes them when it ends; a
Snakemake killed with SIGKILL (a killed ``make reproduce``, a lost machine) leaves them, and the same
command run again stops with ``LockException`` until someone runs ``snakemake --unlock``. ``make reproduce``
holds ``results/.reproduce.lock`` (no second one runs), and runs this module first: if no live Snakemake
has this directory as its working directory, a lock there is stale and is removed (what ``--unlock``
does); if one does (a ``snakemake`` started by hand), the lock stands and Snakemake refuses to start beside
it, as it should.

A Snakemake killed while a job runs also leaves that job's outputs marked incomplete
(``.snakemake/incomplete``). If a restore (``ftmodes.study_state``) then puts a finished version of those
outputs in place, the next Snakemake (``rerun-incomplete: true``, the profiles) deletes them and runs the
stage again: hours of a preparation lost to a mark about a job that no longer matters. The restore clears
the marks of exactly the files it placed (:func:`clear_incomplete_marks`). Snakemake keeps one file per
output there, named by the output's path as the rule spells it (``snakemake.persistence.file``);
``tests/test_study_state_snakemake.py`` kills a real Snakemake to hold this to the installed version.

    python -m ftmodes.snakemake_lock [DIRECTORY]
"""
from __future__ import annotations

import os
import sys
from base64 import urlsafe_b64encode
from pathlib import Path


def _is_snakemake(argv: list[str]) -> bool:
    """True for the command line of a Snakemake process (its script, ``python -m snakemake``)."""
    for k, word in enumerate(argv[:3]):
        if os.path.basename(word) == "snakemake" or word.endswith("snakemake/__main__.py"):
            return True
        if word == "-m" and k + 1 < len(argv) and argv[k + 1] == "snakemake":
            return True
    return False


def live_snakemakes(directory: str | Path) -> list[int]:
    """The process ids of the Snakemake processes whose working directory is ``directory``."""
    directory = Path(directory).resolve()
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit() or int(proc.name) == os.getpid():
            continue
        try:
            argv = [a.decode(errors="replace") for a in (proc / "cmdline").read_bytes().split(b"\0") if a]
            if _is_snakemake(argv) and Path(os.readlink(proc / "cwd")).resolve() == directory:
                found.append(int(proc.name))
        except OSError:  # gone, or not ours to look at
            continue
    return found


def clear_stale_lock(directory: str | Path = ".") -> str:
    """Remove the lock files of ``directory/.snakemake/locks`` if no Snakemake runs there; say what was done."""
    locks = sorted((Path(directory) / ".snakemake" / "locks").glob("*.lock"))
    if not locks:
        return "no Snakemake lock"
    running = live_snakemakes(directory)
    if running:
        return (f"the Snakemake lock in {locks[0].parent} is held by a running Snakemake (pid "
                f"{', '.join(map(str, running))}): left alone")
    for lock in locks:
        lock.unlink(missing_ok=True)
    return (f"removed a stale Snakemake lock ({len(locks)} file(s) in {locks[0].parent}, left by a Snakemake "
            "that was killed; no Snakemake runs in this directory)")


def workdir_of(path: str | Path) -> Path | None:
    """The Snakemake working directory ``path`` lies in: its nearest folder (itself included) that holds a
    ``.snakemake``; None where no Snakemake has run."""
    path = Path(os.path.abspath(path))
    return next((folder for folder in (path, *path.parents) if (folder / ".snakemake").is_dir()), None)


def _mark_path(directory: Path, key: str) -> Path:
    """Snakemake's incomplete mark of the output ``key`` (the path as the rule spells it): its base64 name,
    cut into folder names of at most the file system's name length (Snakemake's own scheme)."""
    subject = directory / ".snakemake" / "incomplete"
    limit = (os.pathconf(subject, "PC_NAME_MAX") if subject.is_dir() else 255) or 255
    name = urlsafe_b64encode(key.encode()).decode()
    parts = [name[i:i + limit - 1] for i in range(0, len(name), limit - 1)]
    return subject.joinpath(*["@" + part for part in parts[:-1]], parts[-1])


def incomplete_marks(directory: str | Path, files: list[str | Path]) -> dict[Path, list[Path]]:
    """The ``files`` that Snakemake in ``directory`` has marked incomplete, each with its marks. A file counts
    under either spelling a rule may give it: relative to ``directory`` or absolute (symbolic links not
    followed: Snakemake keys a path as spelled)."""
    directory = Path(os.path.abspath(directory))
    found: dict[Path, list[Path]] = {}
    for file in files:
        path = Path(os.path.abspath(file))
        keys = [str(path)] + ([path.relative_to(directory).as_posix()] if path.is_relative_to(directory) else [])
        marks = [mark for mark in (_mark_path(directory, key) for key in keys) if mark.is_file()]
        if marks:
            found[path] = marks
    return found


def clear_incomplete_marks(files: list[str | Path]) -> str | None:
    """Remove Snakemake's incomplete marks from ``files`` (outputs just replaced by finished ones), if no
    Snakemake runs in their working directory; say what was done, or None where there was nothing to do. A
    live Snakemake may be running the marked job itself: its marks stand."""
    directory = workdir_of(Path(files[0]).parent) if files else None
    marks = incomplete_marks(directory, files) if directory is not None else {}
    if not marks:
        return None
    running = live_snakemakes(directory)
    if running:
        return (f"{len(marks)} restored file(s) marked incomplete by a running Snakemake (pid "
                f"{', '.join(map(str, running))}): marks left alone; that Snakemake may redo their stage")
    for mark in (m for found in marks.values() for m in found):
        mark.unlink(missing_ok=True)
    return (f"cleared Snakemake's incomplete mark of {len(marks)} restored file(s), left by a Snakemake killed "
            f"while their job ran (else the next one would delete them and redo the stage): "
            f"{', '.join(sorted(p.name for p in marks))}")


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    message = clear_stale_lock(args[0] if args else ".")
    if message != "no Snakemake lock":
        print(f"snakemake_lock: {message}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
