"""The cost record of a stage: one JSON line per LIGGGHTS run (each session of a shear), kept with the stage's
saved state, so that its cost travels with the study to every machine that continues it.

A LIGGGHTS run's own CPU record (``<log>.cpu.json``, ``ftmodes.solver``) and log stay in the work folder of
the machine that ran it, which the study state does not keep; this record (``cost.jsonl`` beside a shear's
outputs, ``RECORD_NAME``) is one of the files a save keeps as a plain file beside its archive
(``ftmodes.study_state.APPENDED_LOGS``): each run appends a line, so git stores each save's version as a
small delta. Each line: ``input`` (the run's name, ``shear_<session>``), ``cpu_s`` (CPU seconds of the run's
process tree), ``wall_s``, ``steps`` (Σ of its "Loop time ... for N steps" lines), ``ranks``, ``machine``
(host name), ``cpu_model``, ``date`` (UTC, when it ended), ``ended`` (ok, or the error that stopped it) and
``source``: ``measured`` (written when the run ended), or ``backfilled`` (a run before the record existed,
or one whose driver was killed, taken from this machine's log and CPU sample when the next run starts).
"""

from __future__ import annotations

import json
import os
import platform
import re
import socket
import time
from pathlib import Path

from ftmodes import solver

RECORD_NAME = "cost.jsonl"
LOOP_STEPS = re.compile(r"^Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps", re.MULTILINE)


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def log_steps(log_path: Path) -> tuple[int, float, int]:
    """(steps, Σ loop time × procs in s, procs) of a LIGGGHTS log's "Loop time ... for N steps" lines."""
    try:
        loops = LOOP_STEPS.findall(Path(log_path).read_text(errors="replace"))
    except OSError:
        return 0, 0.0, 0
    return (sum(int(n) for _, _, n in loops), sum(float(t) * int(p) for t, p, _ in loops),
            max((int(p) for _, p, _ in loops), default=0))


def entry(log_path: Path, name: str, wall_s: float | None, ranks: int, ended: str, source: str) -> dict:
    """The record line of the LIGGGHTS run that wrote ``log_path``: its CPU seconds from its CPU record, else
    its loop times × procs (``cpu_from``)."""
    steps, loop_s, procs = log_steps(log_path)
    cpu = solver.read_cpu_seconds(Path(log_path))
    cpu_from = "cpu record"
    if cpu is None:
        cpu, cpu_from = (loop_s if loop_s > 0 else None), "loop time"
    if wall_s is None:
        try:
            wall_s = float(json.loads(solver.cpu_record_path(Path(log_path)).read_text())["wall_s"])
        except (OSError, ValueError, KeyError, TypeError):
            wall_s = None
    try:
        ended_at = os.stat(log_path).st_mtime
    except OSError:
        ended_at = time.time()
    return {"input": name, "cpu_s": None if cpu is None else round(float(cpu), 3), "cpu_from": cpu_from,
            "wall_s": None if wall_s is None else round(float(wall_s), 3), "steps": steps,
            "ranks": int(ranks or procs or 1), "machine": socket.gethostname(), "cpu_model": _cpu_model(),
            "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(ended_at)), "ended": ended, "source": source}


def read(record: Path) -> list[dict]:
    """The record's lines (a line a killed append left unfinished is skipped; none: empty)."""
    try:
        text = Path(record).read_text()
    except OSError:
        return []
    entries = []
    for line in text.splitlines():
        try:
            value = json.loads(line)
        except ValueError:
            continue
        if isinstance(value, dict) and isinstance(value.get("input"), str):
            entries.append(value)
    return entries


def append(record: Path, line: dict) -> None:
    """Append one line, on the disk before this returns. A line of a name already recorded is not added
    (a run is recorded once)."""
    record = Path(record)
    if any(e["input"] == line["input"] for e in read(record)):
        return
    record.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(line, sort_keys=True) + "\n"
    with open(record, "ab") as handle:
        if handle.tell() > 0:  # a killed append may have left a line without its end
            with open(record, "rb") as check:
                check.seek(-1, os.SEEK_END)
                if check.read(1) != b"\n":
                    text = "\n" + text
        handle.write(text.encode())
        handle.flush()
        os.fsync(handle.fileno())


def backfill(record: Path, work: Path, prefix: str, logger=None) -> list[str]:
    """Record the runs ``work/<prefix>*.log`` whose names the record lacks (a run before the record existed,
    or one whose driver was killed before it could append); returns their names."""
    known = {e["input"] for e in read(record)}
    added = []
    for log in sorted(Path(work).glob(f"{prefix}*.log"), key=lambda p: _session_of(p.stem, prefix)):
        if log.stem in known:
            continue
        append(record, entry(log, log.stem, None, 0, "unknown", "backfilled"))
        added.append(log.stem)
    if added and logger is not None:
        logger.info("cost record %s: added %s from this machine's logs", record, ", ".join(added))
    return added


def _session_of(name: str, prefix: str) -> int:
    tail = name[len(prefix):]
    return int(tail) if tail.isdigit() else -1


def sessions_cost(record: Path, work: Path | None, sessions: int | None, prefix: str = "shear_") -> dict:
    """What is known of the CPU cost of the ``sessions`` runs ``<prefix>0`` ... of a stage: from its record,
    and for the runs it lacks from the logs in ``work`` (this machine's). Returns ``core_hours`` (Σ of what
    is known; NaN when nothing is), ``sessions_known`` and ``basis``: ``record`` (every session from the
    record), ``record+logs`` (every session, some from this machine's logs), ``partial`` (some sessions
    unknown: a lower bound) or ``none``."""
    import math

    recorded = {e["input"]: e for e in read(record) if e["input"].startswith(prefix) and e.get("cpu_s")}
    from_logs = {}
    if work is not None:
        for log in Path(work).glob(f"{prefix}*.log"):
            if log.stem not in recorded:
                line = entry(log, log.stem, None, 0, "unknown", "log")
                if line["cpu_s"]:
                    from_logs[log.stem] = line
    known = {**from_logs, **recorded}
    if not known:
        return {"core_hours": math.nan, "sessions_known": 0, "basis": "none"}
    expected = {f"{prefix}{i}" for i in range(sessions)} if sessions else set(known)
    complete = expected <= set(known)
    basis = ("record" if complete and expected <= set(recorded) else "record+logs" if complete else "partial")
    return {"core_hours": sum(float(e["cpu_s"]) for e in known.values()) / 3600.0,
            "sessions_known": len(set(known) & expected) if sessions else len(known), "basis": basis}
