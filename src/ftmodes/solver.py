"""Locate and run the project's LIGGGHTS binary, on one MPI rank or several.

LIGGGHTS traps SIGTERM, so a hung run ignores a plain ``timeout``: every run here has a hard SIGKILL time
limit, and LIGGGHTS is also SIGKILLed by the kernel if its Python driver dies (even of ``kill -9``), so an
orphaned solver can never keep writing into a run's files while a resumed session runs. On several ranks
the same holds for the launcher (``mpirun`` or ``srun``) and, through ``setpriv --pdeathsig``, for every
rank that ``mpirun`` starts; a time limit kills the launcher's whole process group.
"""

from __future__ import annotations

import json
import os
import resource
import shlex
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
BUILD_SCRIPT = REPO_ROOT / "envs" / "liggghts" / "build.sh"


class SolverError(RuntimeError):
    """LIGGGHTS could not be found, failed, or was killed."""


# per flavour: the variable that overrides the cached build, the build script's flag, the make target
FLAVOURS = {"serial": ("FTMODES_LIGGGHTS", [], "make liggghts"),
            "mpi": ("FTMODES_LIGGGHTS_MPI", ["--mpi"], "make liggghts-mpi")}


def liggghts_binary(flavour: str = "serial") -> Path:
    """Path of the LIGGGHTS binary of ``flavour`` (serial or mpi): $FTMODES_LIGGGHTS (mpi:
    $FTMODES_LIGGGHTS_MPI) if set, else the project's cached build."""
    variable, flags, target = FLAVOURS[flavour]
    env = os.environ.get(variable)
    if env:
        path = Path(env)
        if not (path.is_file() and os.access(path, os.X_OK)):
            raise SolverError(f"{variable}={env} is not an executable file")
        return path
    if BUILD_SCRIPT.is_file():
        out = subprocess.run(["bash", str(BUILD_SCRIPT), *flags, "--print-path", "--no-build"],
                             capture_output=True, text=True)
        if out.returncode == 0 and out.stdout.strip():
            return Path(out.stdout.strip())
    raise SolverError(f"no {flavour} LIGGGHTS binary: run `{target}` (or set {variable})")


def patch_set_binary(without: list[str], flavour: str = "serial", build: bool = False) -> Path:
    """The build of envs/liggghts with the patches ``without`` (file names in patches/) left out, e.g. the
    binary before a patch, to compare against it: envs/liggghts/build.sh run from a copy of the recipe
    without them. The cache key hashes the recipe's files by their relative paths, so the copy's key is
    that of this patch set (the same as the full recipe's was before the patches were added), in the
    shared cache. ``build``: build it if not cached (else SolverError)."""
    recipe = BUILD_SCRIPT.parent
    missing = [name for name in without if not (recipe / "patches" / name).is_file()]
    if missing:
        raise SolverError(f"no patch {', '.join(missing)} in {recipe / 'patches'}")
    with tempfile.TemporaryDirectory(prefix="ftmodes-recipe-") as tmp:
        copy = Path(tmp) / "liggghts"
        copy.mkdir()
        shutil.copy2(BUILD_SCRIPT, copy / "build.sh")
        shutil.copytree(recipe / "models", copy / "models")
        shutil.copytree(recipe / "patches", copy / "patches",
                        ignore=lambda folder, names: [n for n in names if n in without])
        flags = FLAVOURS[flavour][1] + ([] if build else ["--no-build"])
        out = subprocess.run(["bash", str(copy / "build.sh"), *flags, "--print-path"], capture_output=True,
                             text=True)
    if out.returncode != 0 or not out.stdout.strip():
        raise SolverError(f"no {flavour} LIGGGHTS build without {', '.join(without)}: {out.stderr.strip()[-2000:]}")
    return Path(out.stdout.strip())


def binary_flavour(binary: Path) -> str:
    """"mpi" or "serial": the BUILD_INFO that envs/liggghts/build.sh writes next to bin/, else whether the
    executable links an MPI library (a serial build links the MPI STUBS statically)."""
    binary = Path(binary)
    info = binary.resolve().parent.parent / "BUILD_INFO"
    if info.is_file():
        for line in info.read_text().splitlines():
            if line.startswith("flavour="):
                return line.split("=", 1)[1].strip()
    with open(binary, "rb") as handle:
        return "mpi" if b"libmpi.so" in handle.read() else "serial"


# what LIGGGHTS patch 0007 adds to the stress servo (fix_modify ID servo/integral_from_velocity vx vy vz)
SERVO_RESUME_KEYWORD = b"integral_from_velocity"


def supports_servo_resume(binary: Path) -> bool:
    """Whether ``binary`` has patch 0007 (the stress servo's wall velocity and ``fix_modify ...
    servo/integral_from_velocity``): its keyword is in the executable. A build from before the patch (a
    study's solver path written before it, or $FTMODES_LIGGGHTS pointing at one) gets the shear input without
    them. True for a path that is not a file (nothing will run it)."""
    binary = Path(binary)
    if not binary.is_file():
        return True
    with open(binary, "rb") as handle:
        return SERVO_RESUME_KEYWORD in handle.read()


@dataclass(frozen=True)
class Launch:
    """How many MPI ranks a LIGGGHTS run gets and what starts them.

    ``launcher`` is the command that starts the ranks (the SLURM executor plugin's `mpi` resource, e.g.
    "srun --mpi=pmix" where the site's SLURM speaks PMIx); None is OpenMPI's ``mpirun``, which also runs
    inside a one-node SLURM job. One rank runs the binary itself, exactly as a serial run.
    """

    ranks: int = 1
    launcher: str | None = None

    def __post_init__(self):
        if int(self.ranks) < 1:
            raise SolverError(f"MPI ranks must be >= 1, got {self.ranks}")

    @classmethod
    def from_resources(cls, resources) -> "Launch":
        """From a Snakemake job's resources: `tasks` ranks, started by the `mpi` resource if given."""
        get = resources.get if hasattr(resources, "get") else (lambda k, d=None: getattr(resources, k, d))
        launcher = get("mpi", None)
        return cls(ranks=int(get("tasks", 1) or 1), launcher=str(launcher) if launcher else None)

    def command(self, binary: Path, args: list[str]) -> list[str]:
        """The command line running ``binary args`` on this many ranks."""
        if self.ranks == 1:
            return [str(binary), *args]
        if binary_flavour(binary) != "mpi":
            raise SolverError(
                f"{self.ranks} MPI ranks requested but {binary} is a serial LIGGGHTS build (MPI STUBS): "
                f"{self.ranks} copies would run the same input side by side. Build the OpenMPI flavour "
                f"(envs/liggghts/build.sh --mpi; in the workflow: config liggghts_flavour: mpi) or run on 1 rank")
        launcher = self.launcher or "mpirun"
        words = shlex.split(launcher)
        name = Path(words[0]).name
        if shutil.which(words[0]) is None:
            raise SolverError(f"MPI launcher '{words[0]}' not found (needed for {self.ranks} ranks)")
        if name == "mpirun" or name == "mpiexec":
            # no binding: runs side by side on one machine would all pin their ranks to the first cores;
            # yield when idle: a rank waiting for another spins otherwise, which on cores shared with other
            # work halved the steps per second (a 221-particle compression on 2 ranks: 925 against 500 /s)
            words += ["-np", str(self.ranks), "--bind-to", "none", "--mca", "mpi_yield_when_idle", "1"]
            if os.geteuid() == 0:
                words.append("--allow-run-as-root")
            if os.environ.get("SLURM_JOB_ID") and not os.environ.get("SLURM_JOB_NODELIST"):
                # a SLURM job step whose SLURM_* variables were dropped (the executor plugin does that):
                # OpenMPI's SLURM support would fail to read the allocation; the job has one node (the
                # rules ask for nodes=1), so start the ranks here
                words += ["--mca", "ras", "^slurm", "--mca", "plm", "^slurm"]
            # mpirun's ranks are its children, not ours: each dies with its parent too
            if shutil.which("setpriv"):
                words += ["setpriv", "--pdeathsig", "KILL"]
        elif name == "srun":
            words += ["--ntasks", str(self.ranks)]
        else:
            words += ["-n", str(self.ranks)]
        return [*words, str(binary), *args]


SERIAL = Launch()


def check_ranks(log_path: Path, ranks: int) -> None:
    """The processor grids LIGGGHTS logged use ``ranks`` ranks: a launcher without MPI wiring (e.g. srun
    without PMI) starts ``ranks`` independent 1-rank copies instead, which must not pass as a parallel run."""
    grids = [line.split() for line in Path(log_path).read_text(errors="replace").splitlines()
             if line.strip().endswith("MPI processor grid")]
    used = {int(w[0]) * int(w[2]) * int(w[4]) for w in grids if len(w) >= 5 and w[1] == w[3] == "by"}
    if used and used != {ranks}:
        raise SolverError(f"{log_path}: LIGGGHTS ran on {sorted(used)} ranks, {ranks} were requested (is the MPI "
                          f"launcher wired to this MPI library?)")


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


# --------------------------------------------------------------------- the CPU time a run really had
# LIGGGHTS' "Loop time" is wall time: on a shared machine (two studies on two cores, a test suite beside
# them) it overstates the cost of a step by the load. While a run goes, its CPU seconds (the process tree's
# utime + stime from /proc) are written next to its log every CPU_SAMPLE_S, so a cost per step can be told
# from the load it ran under.
CPU_SAMPLE_S = 30.0
_CLOCK_TICKS = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def cpu_record_path(log_path: Path) -> Path:
    """``<log>.cpu.json``: wall and CPU seconds of the run writing ``log_path`` (latest sample)."""
    return Path(f"{log_path}.cpu.json")


def _proc_cpu_s(pid: int) -> tuple[float, list[int]]:
    """utime + stime (s) of ``pid`` and of its reaped children, and the pids of its live children."""
    stat = Path(f"/proc/{pid}/stat").read_text()
    fields = stat[stat.rindex(")") + 2:].split()  # after the command name, which may hold spaces
    utime, stime, cutime, cstime = (int(fields[i]) for i in (11, 12, 13, 14))
    children: list[int] = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            children += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return (utime + stime + cutime + cstime) / _CLOCK_TICKS, children


def process_tree_cpu_s(pid: int) -> float:
    """CPU seconds used so far by ``pid`` and every process below it (the ranks of a launcher)."""
    total, todo = 0.0, [pid]
    while todo:
        try:
            cpu, children = _proc_cpu_s(todo.pop())
        except (OSError, ValueError, IndexError):  # exited between the listing and the read
            continue
        total += cpu
        todo += children
    return total


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _write_cpu_record(path: Path, pid: int, started: float, cpu_s: float | None = None) -> None:
    """``cpu_s`` None: sample the live process tree of ``pid``."""
    record = {"pid": pid, "wall_s": round(time.monotonic() - started, 3),
              "cpu_s": round(process_tree_cpu_s(pid) if cpu_s is None else cpu_s, 3), "sampled_at": time.time()}
    temporary = path.with_name(f".{path.name}.tmp")
    try:
        temporary.write_text(json.dumps(record))
        temporary.replace(path)
    except OSError:  # a full disk: the record is information, the run goes on
        temporary.unlink(missing_ok=True)


def read_cpu_seconds(log_path: Path) -> float | None:
    """CPU seconds the run that wrote ``log_path`` has had (its ``.cpu.json``: the whole run once it ended,
    else up to its latest sample); None without a usable record."""
    try:
        cpu = float(json.loads(cpu_record_path(log_path).read_text())["cpu_s"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return cpu if cpu > 0 else None


def live_cpu_seconds(log_path: Path) -> float | None:
    """CPU seconds so far of a LIGGGHTS process running now on this machine with ``-log log_path`` (a run
    started before CPU records existed); None when there is none."""
    wanted = str(Path(log_path).resolve()).encode()
    try:
        pids = [int(p.name) for p in Path("/proc").iterdir() if p.name.isdigit()]
    except OSError:
        return None
    for pid in pids:
        try:
            args = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if wanted in args and b"-log" in args:
            cpu = process_tree_cpu_s(pid)
            return cpu if cpu > 0 else None
    return None


def run_hard_limited(cmd: list[str], cwd: Path, timeout_s: float,
                     own_group: bool = False, cpu_record: Path | None = None) -> subprocess.CompletedProcess:
    """Run ``cmd`` (LIGGGHTS) with a SIGKILL time limit; the child dies with its parent (PR_SET_PDEATHSIG).

    This replaces ``timeout -s KILL``, whose child sits in another process group and is orphaned (and keeps
    running) when the driver is killed. ``own_group`` (an MPI launcher): the child leads a process group of
    its own and the time limit SIGKILLs that whole group, ranks included. ``cpu_record``: a file that holds
    the child's wall and CPU seconds, rewritten every ``CPU_SAMPLE_S`` and when it ends. Returns the
    CompletedProcess; returncode -9 after a timeout.
    """
    started, reaped_before = time.monotonic(), _children_cpu_s()
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_die_with_parent if os.name == "posix" else None,
                            start_new_session=own_group)
    done = threading.Event()
    sampler = None
    if cpu_record is not None and Path("/proc").is_dir():
        def sample():
            while not done.wait(CPU_SAMPLE_S):
                _write_cpu_record(cpu_record, proc.pid, started)
        sampler = threading.Thread(target=sample, name=f"cpu {cpu_record.name}", daemon=True)
        sampler.start()
    try:
        out, err = _communicate(proc, timeout_s, own_group)
    finally:
        done.set()
        if sampler is not None:
            sampler.join()
            # the child is reaped: its whole CPU time is in this process's children's usage now
            _write_cpu_record(cpu_record, proc.pid, started, _children_cpu_s() - reaped_before)
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def _communicate(proc: subprocess.Popen, timeout_s: float, own_group: bool) -> tuple[str, str]:
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        if own_group:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        proc.kill()  # SIGKILL: LIGGGHTS ignores SIGTERM
        out, err = proc.communicate()
    return out, err


def run_liggghts(input_path: Path, workdir: Path, log_path: Path, timeout_s: float,
                 variables: dict[str, object] | None = None,
                 binary: Path | None = None, launch: Launch = SERIAL) -> subprocess.CompletedProcess:
    """Run one LIGGGHTS input in ``workdir`` with a hard (SIGKILL) time limit, on ``launch.ranks`` ranks.

    ``variables`` become ``-var name value`` (index-style variables in the input).
    Raises SolverError with the log tail on a non-zero exit or a timeout.
    """
    binary = Path(binary) if binary else liggghts_binary()
    args = ["-in", str(Path(input_path).resolve()), "-log", str(Path(log_path).resolve()),
            "-echo", "none", "-screen", "none"]
    for name, value in (variables or {}).items():
        args += ["-var", str(name), str(value)]
    cmd = launch.command(binary, args)
    workdir.mkdir(parents=True, exist_ok=True)
    proc = run_hard_limited(cmd, workdir, timeout_s, own_group=launch.ranks > 1,
                            cpu_record=cpu_record_path(Path(log_path).resolve()))
    if proc.returncode == 137 or proc.returncode == -9:
        raise SolverError(f"LIGGGHTS killed after {timeout_s:.0f} s (input {input_path}); "
                          f"log {log_path}:\n{log_tail(log_path)}")
    if proc.returncode != 0:
        raise SolverError(f"LIGGGHTS failed with exit code {proc.returncode} (input {input_path}); "
                          f"log {log_path}:\n{log_tail(log_path)}\n{proc.stderr[-2000:]}")
    if launch.ranks > 1:
        check_ranks(log_path, launch.ranks)
    return proc
