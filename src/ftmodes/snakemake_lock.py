"""A Snakemake lock left behind by a killed Snakemake: found and removed, when no Snakemake runs here.

Snakemake locks its working directory with files in ``.snakemake/locks`` and removes them when it ends; a
Snakemake killed with SIGKILL (a killed ``make reproduce``, a lost machine) leaves them, and the same
command run again stops with ``LockException`` until someone runs ``snakemake --unlock``. ``make reproduce``
holds ``results/.reproduce.lock`` (no second one runs), and runs this module first: if no live Snakemake
has this directory as its working directory, a lock there is stale and is removed (what ``--unlock``
does); if one does (a ``snakemake`` started by hand), the lock stands and Snakemake refuses to start beside
it, as it should.

    python -m ftmodes.snakemake_lock [DIRECTORY]
"""
from __future__ import annotations

import os
import sys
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


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    message = clear_stale_lock(args[0] if args else ".")
    if message != "no Snakemake lock":
        print(f"snakemake_lock: {message}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
