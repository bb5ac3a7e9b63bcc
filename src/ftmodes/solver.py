"""Locate and run the project's LIGGGHTS binary.

LIGGGHTS traps SIGTERM, so a hung run ignores a plain ``timeout``: every run here has a hard SIGKILL time
limit, and LIGGGHTS is also SIGKILLed by the kernel if its Python driver dies (even of ``kill -9``), so an
orphaned solver can never keep writing into a run's files while a resumed session runs.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
BUILD_SCRIPT = REPO_ROOT / "envs" / "liggghts" / "build.sh"


class SolverError(RuntimeError):
    """LIGGGHTS could not be found, failed, or was killed."""


def liggghts_binary() -> Path:
    """Path of the LIGGGHTS binary: $FTMODES_LIGGGHTS if set, else the project's cached build."""
    env = os.environ.get("FTMODES_LIGGGHTS")
    if env:
        path = Path(env)
        if not (path.is_file() and os.access(path, os.X_OK)):
            raise SolverError(f"FTMODES_LIGGGHTS={env} is not an executable file")
        return path
    if BUILD_SCRIPT.is_file():
        out = subprocess.run(["bash", str(BUILD_SCRIPT), "--print-path", "--no-build"],
                             capture_output=True, text=True)
        if out.returncode == 0 and out.stdout.strip():
            return Path(out.stdout.strip())
    raise SolverError("no LIGGGHTS binary: run `make liggghts` (or set FTMODES_LIGGGHTS)")


def log_tail(log_path: Path, n_lines: int = 30) -> str:
    try:
        return "\n".join(Path(log_path).read_text(errors="replace").splitlines()[-n_lines:])
    except OSError:
        return "(no log)"


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    import ctypes
    import signal
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    libc.prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG


def run_hard_limited(cmd: list[str], cwd: Path, timeout_s: float) -> subprocess.CompletedProcess:
    """Run ``cmd`` (LIGGGHTS) with a SIGKILL time limit; the child dies with its parent (PR_SET_PDEATHSIG).

    This replaces ``timeout -s KILL``, whose child sits in another process group and is orphaned (and keeps
    running) when the driver is killed. Returns the CompletedProcess; returncode -9 after a timeout.
    """
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_die_with_parent if os.name == "posix" else None)
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()  # SIGKILL: LIGGGHTS ignores SIGTERM
        out, err = proc.communicate()
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def run_liggghts(input_path: Path, workdir: Path, log_path: Path, timeout_s: float,
                 variables: dict[str, object] | None = None,
                 binary: Path | None = None) -> subprocess.CompletedProcess:
    """Run one LIGGGHTS input in ``workdir`` with a hard (SIGKILL) time limit.

    ``variables`` become ``-var name value`` (index-style variables in the input).
    Raises SolverError with the log tail on a non-zero exit or a timeout.
    """
    binary = Path(binary) if binary else liggghts_binary()
    cmd = [str(binary),
           "-in", str(Path(input_path).resolve()), "-log", str(Path(log_path).resolve()),
           "-echo", "none", "-screen", "none"]
    for name, value in (variables or {}).items():
        cmd += ["-var", str(name), str(value)]
    workdir.mkdir(parents=True, exist_ok=True)
    proc = run_hard_limited(cmd, workdir, timeout_s)
    if proc.returncode == 137 or proc.returncode == -9:
        raise SolverError(f"LIGGGHTS killed after {timeout_s:.0f} s (input {input_path}); "
                          f"log {log_path}:\n{log_tail(log_path)}")
    if proc.returncode != 0:
        raise SolverError(f"LIGGGHTS failed with exit code {proc.returncode} (input {input_path}); "
                          f"log {log_path}:\n{log_tail(log_path)}\n{proc.stderr[-2000:]}")
    return proc
