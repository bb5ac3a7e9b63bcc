"""Shared pytest setup: tests marked `liggghts` skip (with the reason) when no project binary exists;
`slow` tests are collected first.

Under ``CI=true`` (what CI services set, and .ci/run) a dependency that the suite installs or builds itself
(the LIGGGHTS builds of `make test`, the OpenMPI build, the SLURM daemons of tests/test_slurm.py) must be
there: a test that would skip for want of one fails instead (``skip_unless_ci``), so that a failed install
cannot turn a green CI into a run that tested nothing."""

from __future__ import annotations

import hashlib
import json
import os
import resource
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
from filelock import FileLock

from ftmodes.solver import SolverError, liggghts_binary

IN_CI = os.environ.get("CI", "").strip().lower() == "true"


def skip_unless_ci(reason: str) -> None:
    """Skip, saying why; under CI=true fail instead: ``reason`` names a dependency that the suite installs or
    builds itself (make test, tests/test_slurm.py), so its absence there is a broken install, not a machine
    without the feature."""
    if IN_CI:
        pytest.fail(f"{reason} [CI=true: the suite installs this itself, so missing it is a failure]",
                    pytrace=False)
    pytest.skip(reason)


def _binary_or_reason():
    try:
        return liggghts_binary(), None
    except SolverError as err:
        return None, str(err)


_BINARY, _REASON = _binary_or_reason()


def pytest_collection_modifyitems(config, items):
    # Longest first: `make test` runs the files on parallel workers (pytest-xdist, --dist loadfile), which
    # take them in this order, so the quick-profile run starts at once and the rest runs beside it.
    items.sort(key=lambda item: "slow" not in item.keywords)
    if _BINARY is not None or IN_CI:  # CI: make test builds it first; _liggghts_needed fails its tests
        return
    skip = pytest.mark.skip(reason=f"needs LIGGGHTS: {_REASON}")
    for item in items:
        if "liggghts" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(autouse=True)
def _liggghts_needed(request):
    """Under CI=true a test marked `liggghts` fails without the binary (elsewhere it is skipped at
    collection), whether or not it asks for liggghts_path."""
    if _BINARY is None and request.node.get_closest_marker("liggghts") is not None:
        skip_unless_ci(f"needs LIGGGHTS: {_REASON}")


@pytest.fixture(scope="session")
def liggghts_path():
    """Absolute path of the project's LIGGGHTS binary."""
    if _BINARY is None:
        skip_unless_ci(f"needs LIGGGHTS: {_REASON}")
    return _BINARY


@pytest.fixture(scope="session")
def liggghts_mpi_path():
    """Absolute path of the project's OpenMPI LIGGGHTS binary (envs/liggghts/build.sh --mpi)."""
    try:
        return liggghts_binary("mpi")
    except SolverError as err:
        reason = f"needs the MPI LIGGGHTS build: {err}"
    skip_unless_ci(reason)


def binary_without_patch(patch: str) -> Path:
    """The cached build of the recipe without ``patch`` (ftmodes.solver.patch_set_binary), to compare the
    project's build with. The patch must be in the recipe: a renamed or removed one fails here (else the
    comparison would skip for ever). Only a build not in the cache skips (it is made on request, not by
    `make test`: patch_set_binary(..., build=True))."""
    from ftmodes.solver import BUILD_SCRIPT, patch_set_binary

    patches = BUILD_SCRIPT.parent / "patches"
    assert (patches / patch).is_file(), f"no patch {patch} in {patches}: renamed or removed? name it here anew"
    try:
        return patch_set_binary([patch])
    except SolverError as err:
        reason = f"no build without {patch}: {str(err)[-300:]} (ftmodes.solver.patch_set_binary(..., build=True))"
    pytest.skip(reason)


class StageCache:
    """Small samples that several test files start from (prepared; compressed), made once per test session
    for all its pytest-xdist workers: each is keyed by its stage's parameters (the rule's params, as the
    workflow passes them) and the binary, so two files share a sample exactly when they would have made the
    same one (serial LIGGGHTS is deterministic), and a file whose parameters differ makes its own. The folders
    are read-only to tests: a test that writes beside a cached file copies it first (``copy_into``)."""

    DONE = "done.json"

    def __init__(self, root: Path, binary: Path):
        self.root, self.binary = Path(root), Path(binary)

    def _once(self, kind: str, key: dict, make) -> Path:
        key = {"kind": kind, "binary": str(self.binary), **key}
        digest = hashlib.sha256(json.dumps(key, sort_keys=True, default=str).encode()).hexdigest()[:16]
        folder = self.root / f"{kind}-{digest}"
        self.root.mkdir(parents=True, exist_ok=True)
        with FileLock(f"{folder}.lock"):  # another worker making it: wait for it
            if not (folder / self.DONE).is_file():
                shutil.rmtree(folder, ignore_errors=True)  # a worker that failed half-way
                folder.mkdir()
                previous = os.environ.get("FTMODES_LIGGGHTS")
                os.environ["FTMODES_LIGGGHTS"] = str(self.binary)
                try:
                    make(folder)
                finally:
                    if previous is None:
                        os.environ.pop("FTMODES_LIGGGHTS")
                    else:
                        os.environ["FTMODES_LIGGGHTS"] = previous
                (folder / self.DONE).write_text(json.dumps(key, sort_keys=True, default=str))
        return folder

    def prepared(self, config: dict, sample) -> Path:
        """A folder with ``p.restart`` and ``p.json``: ``sample`` prepared under ``config``."""
        from ftmodes import config as ftconfig
        from ftmodes.protocol import stages

        params = ftconfig.prepare_parameters(config, sample)

        def make(folder: Path) -> None:
            outputs = {"restart": folder / "p.restart", "summary": folder / "p.json"}
            stages.prepare_sample(params, {}, outputs, folder / "log", {})

        return self._once("prepared", {"params": params}, make)

    def compressed(self, config: dict, state) -> Path:
        """A folder with ``c.restart`` and ``c.json``: the dry ``state`` compressed from its cached sample."""
        from ftmodes import config as ftconfig
        from ftmodes.protocol import stages

        prepared = self.prepared(config, state.sample)
        params = ftconfig.compress_parameters(config, state)
        inputs = {"restart": prepared / "p.restart", "summary": prepared / "p.json"}

        def make(folder: Path) -> None:
            outputs = {"restart": folder / "c.restart", "summary": folder / "c.json"}
            stages.compress_sample(params, inputs, outputs, folder / "log", {})

        return self._once("compressed", {"params": params, "from": prepared.name}, make)

    @staticmethod
    def copy_into(folder: Path, work: Path) -> Path:
        """The cached files of ``folder`` (restarts and summaries) copied into ``work``; ``work``."""
        work.mkdir(parents=True, exist_ok=True)
        for path in folder.glob("*.restart"):
            shutil.copy2(path, work / path.name)
        for path in folder.glob("[pc].json"):
            shutil.copy2(path, work / path.name)
        return work


@pytest.fixture(scope="session")
def stage_cache(tmp_path_factory, liggghts_path) -> StageCache:
    """The session's StageCache, in a folder every xdist worker of the run shares (the parent of the
    workers' base temporary folders; the base folder itself without xdist)."""
    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    return StageCache(shared / "stage-cache", liggghts_path)


MODEL_HEADERS = Path(__file__).resolve().parents[1] / "envs" / "liggghts" / "models"


def compile_model_check(source: Path, folder: Path) -> Path:
    """Compile a standalone check program against the model headers (envs/liggghts/models); skips without g++."""
    import shutil
    import subprocess

    compiler = shutil.which("g++")
    if compiler is None:
        pytest.skip("needs g++")
    exe = folder / source.stem
    subprocess.run([compiler, "-O2", "-std=c++11", "-I", str(MODEL_HEADERS), str(source), "-o", str(exe)],
                   check=True, capture_output=True, text=True, timeout=120)
    return exe


def kill_after_checkpoints(proc, ckdir: Path, count: int, what: str, timeout_s: float, poll_s: float = 0.05,
                           pattern: str = "ckpt.*.state") -> None:
    """SIGKILL the process group of ``proc`` (a driver started with start_new_session=True, and LIGGGHTS)
    once ``ckdir`` holds ``count`` files matching ``pattern`` (complete checkpoint state files; digests:
    sealed checkpoints), so that it dies well inside the stage."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list(Path(ckdir).glob(pattern))) >= count:
            break
        time.sleep(poll_s)
    assert proc.poll() is None, f"the {what} finished before it could be killed (make it longer)"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)


NO_SMALL_FILESYSTEM = "cannot mount a small tmpfs for the disk-full test"


#: how many tests the CPU-time table at the end of a run names (beside --durations' wall times)
CPU_TABLE_ROWS = 25
_CPU_MARK = pytest.StashKey[float]()


def _cpu_seconds() -> float:
    """User + system CPU of this process and of its children that have been waited for (a snakemake's
    LIGGGHTS and Python jobs count once the snakemake is reaped; a daemon left running does not)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_protocol(item, nextitem):
    item.stash[_CPU_MARK] = _cpu_seconds()
    yield


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    # the CPU of each phase (a module fixture's setup counts in the first test that needs it, as in
    # --durations), carried on the report so that pytest-xdist brings it to the controller
    outcome = yield
    now = _cpu_seconds()
    outcome.get_result().user_properties.append(("cpu_s", now - item.stash.get(_CPU_MARK, now)))
    item.stash[_CPU_MARK] = now


def _cpu_table(terminalreporter) -> None:
    """The tests that cost the most CPU, and the run's total: on a 2-core machine the suite's wall time is
    bounded below by its CPU over 2, which --durations (wall, with the workers sharing the cores) hides."""
    per_test: dict[str, float] = {}
    for reports in terminalreporter.stats.values():
        for report in reports:
            for name, value in getattr(report, "user_properties", None) or []:
                if name == "cpu_s":
                    per_test[report.nodeid] = per_test.get(report.nodeid, 0.0) + float(value)
    if not per_test:
        return
    terminalreporter.section(f"largest {CPU_TABLE_ROWS} CPU times (user + system, with subprocesses)")
    for nodeid, seconds in sorted(per_test.items(), key=lambda item: -item[1])[:CPU_TABLE_ROWS]:
        terminalreporter.line(f"{seconds:8.2f}s  {nodeid}")
    terminalreporter.line(f"total CPU {sum(per_test.values()):.0f} s over {len(per_test)} tests")


def pytest_terminal_summary(terminalreporter):
    """The CPU-time table; then name, loudly, the disk-full tests that did not run (no mount rights: an
    unprivileged CI). Their second way, ENOSPC injected at the write, runs everywhere only for the
    study-state save (tests/test_study_state_faults.py); the conversion's and the shear's need the real
    full disk (the netCDF library and LIGGGHTS write below Python)."""
    _cpu_table(terminalreporter)
    skipped = [r for r in terminalreporter.stats.get("skipped", []) if NO_SMALL_FILESYSTEM in str(r.longrepr)]
    if skipped:
        terminalreporter.section("DISK-FULL TESTS NOT RUN", sep="!", red=True, bold=True)
        for report in skipped:
            terminalreporter.line(f"{report.nodeid}: no small file system could be mounted (needs root with "
                                  "mount rights)", red=True)


@pytest.fixture()
def small_filesystem(tmp_path):
    """A function that mounts a tmpfs of a given size (bytes) at a new folder of ``tmp_path`` and returns
    it; ``resize(folder, size)`` frees space by growing it. Unmounted after the test. Skips, saying why,
    where mounting is impossible (not root, no mount permission in this container); the run's summary then
    names those tests in a section of its own (pytest_terminal_summary)."""
    mounted = []

    def mount(size: int, name: str = "small-fs") -> Path:
        folder = tmp_path / name
        folder.mkdir()
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                              capture_output=True, text=True)
        if done.returncode != 0:
            pytest.skip(f"{NO_SMALL_FILESYSTEM} ({done.stderr.strip() or 'mount failed'})")
        mounted.append(folder)
        return folder

    def resize(folder: Path, size: int) -> None:
        subprocess.run(["mount", "-o", f"remount,size={size}", str(folder)], check=True)

    mount.resize = resize
    yield mount
    for folder in mounted:
        subprocess.run(["umount", "-l", str(folder)], check=False)


def run_walls_input(binary: Path, workdir: Path, input_path: Path, half: float, extra: str = "") -> Path:
    """Run a LIGGGHTS input of tests/liggghts_inputs that shears a small granular gas between six STL wall
    planes at +-``half`` (``${walls}``, ``${seed}``, ``${nsteps}`` filled in, ``extra`` appended) in
    ``workdir``; returns it."""
    from ftmodes.protocol import geometry, runner

    workdir.mkdir(parents=True)
    box = {f"{a}{s}": sign * half for a in "xyz" for s, sign in (("lo", -1.0), ("hi", 1.0))}
    geometry.write_walls(workdir / "walls", box, 2.4 * half)
    text = input_path.read_text().replace("${walls}", str(workdir / "walls")).replace("${seed}", "12347")
    (workdir / "in.walls").write_text(text.replace("${nsteps}", "3000") + extra)
    # the screen goes to a file: 3.8.0 segfaults on STL walls with -screen none (ftmodes.protocol.runner)
    runner._run(workdir / "in.walls", workdir, workdir / "log.liggghts", workdir / "screen.txt", 240, binary)
    return workdir

