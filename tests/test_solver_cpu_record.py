"""The CPU record of a run (ftmodes.solver): the CPU seconds a process tree really had, beside its wall time.

Children burn a fixed amount of CPU time (``time.process_time``), so what the record must say is known
whatever the machine's load: the wall time may stretch, the CPU time may not.
"""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
import time

import pytest

from ftmodes import solver

BURN = "import time, sys\nwhile time.process_time() < {cpu}: pass\n"


def _burner(cpu_s: float, sleep_s: float = 0.0) -> list[str]:
    return [sys.executable, "-c", f"import time; time.sleep({sleep_s})\n" + BURN.format(cpu=cpu_s)]


@pytest.mark.skipif(not solver.Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
def test_the_record_holds_the_cpu_time_of_the_whole_tree(tmp_path, monkeypatch):
    monkeypatch.setattr(solver, "CPU_SAMPLE_S", 0.2)
    record = tmp_path / "run.log.cpu.json"
    # a shell with two burners (the ranks of a launcher) of 0.6 s CPU each, one after a 1 s sleep
    script = (f"{shlex.join((_burner(0.6)))} & {shlex.join((_burner(0.6, 1.0)))}; wait")
    started = time.monotonic()
    proc = solver.run_hard_limited(["bash", "-c", script], tmp_path, timeout_s=120, cpu_record=record)
    wall = time.monotonic() - started
    assert proc.returncode == 0, proc.stderr
    final = json.loads(record.read_text())
    # 1.2 s of burning plus two interpreter start-ups; never the wall time of the sleep
    assert 1.2 <= final["cpu_s"] <= 1.2 + 0.6
    assert final["wall_s"] == pytest.approx(wall, abs=0.3) and final["wall_s"] >= 1.6


@pytest.mark.skipif(not solver.Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
def test_a_live_sample_counts_the_running_children(tmp_path):
    proc = subprocess.Popen(["bash", "-c", f"{shlex.join((_burner(30.0)))} & wait"])
    try:
        deadline = time.monotonic() + 60
        while solver.process_tree_cpu_s(proc.pid) < 0.5:  # the burner is a grandchild: only the tree has it
            assert time.monotonic() < deadline, "the burner never ran"
            time.sleep(0.05)
        own = solver._proc_cpu_s(proc.pid)[0]
        assert own < 0.2  # bash itself only waits
    finally:
        subprocess.run(["pkill", "-KILL", "-P", str(proc.pid)], check=False)
        proc.kill()
        proc.wait()


def test_the_cpu_seconds_are_read_from_the_record_or_a_live_run_found_by_its_log(tmp_path):
    log = tmp_path / "shear_0.log"
    assert solver.read_cpu_seconds(log) is None  # no record
    solver.cpu_record_path(log).write_text(json.dumps({"wall_s": 120.0, "cpu_s": 30.0}))
    assert solver.read_cpu_seconds(log) == pytest.approx(30.0)
    solver.cpu_record_path(log).write_text(json.dumps({"wall_s": 1.0, "cpu_s": 0.0}))
    assert solver.read_cpu_seconds(log) is None  # nothing measured yet
    solver.cpu_record_path(log).write_text("{cut")
    assert solver.read_cpu_seconds(log) is None

    assert solver.live_cpu_seconds(log) is None  # nothing runs with this log
    proc = subprocess.Popen([*_burner(30.0), "-log", str(log)])
    try:
        started = time.monotonic()
        time.sleep(1.5)
        cpu = solver.live_cpu_seconds(log)
        # one burner: at most one core for the time it has run; under load less, but it ran
        assert cpu is not None and 0.01 < cpu <= 1.05 * (time.monotonic() - started) + 0.3
    finally:
        proc.kill()
        proc.wait()
