"""The cost record (ftmodes.cost_record): each LIGGGHTS run of a shear appends its CPU seconds, steps,
machine and date to ``shear/cost.jsonl``, which the study state keeps beside the run's archive, so that
``core_hours`` is the sum over every session on any machine, and a fresh clone's is the same. With LIGGGHTS,
tests/test_protocol_restart.py checks the record of a real shear killed and resumed."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import pytest
from test_study_state import FINISHED, PARTIAL, _study, _write

from ftmodes import study_state
from ftmodes.analysis.quality import shear_quality
from ftmodes.io.dumps import read_macro
from ftmodes import cost_record

LOG = "Loop time of 10.5 on 1 procs for 200 steps with 9000 atoms\n\nLoop time of 4.5 on 1 procs for 100 steps\n"


def _session_log(work: Path, session: int, cpu_s: float | None, log: str = LOG) -> Path:
    work.mkdir(parents=True, exist_ok=True)
    path = work / f"shear_{session}.log"
    path.write_text(log)
    if cpu_s is not None:
        (work / f"shear_{session}.log.cpu.json").write_text(json.dumps({"wall_s": 2 * cpu_s, "cpu_s": cpu_s}))
    return path


def test_a_line_holds_the_runs_cpu_seconds_steps_machine_and_date(tmp_path):
    log = _session_log(tmp_path, 0, 12.0)
    line = cost_record.entry(log, "shear_0", 30.0, 1, "ok", "measured")
    assert line["cpu_s"] == 12.0 and line["cpu_from"] == "cpu record"
    assert line["steps"] == 300 and line["wall_s"] == 30.0 and line["ranks"] == 1
    assert line["machine"] == socket.gethostname() and line["date"].endswith("Z") and line["source"] == "measured"
    # without a CPU record: the loop times x procs (the wall time of the loops)
    bare = cost_record.entry(_session_log(tmp_path, 1, None), "shear_1", None, 1, "ok", "backfilled")
    assert bare["cpu_s"] == 15.0 and bare["cpu_from"] == "loop time" and bare["wall_s"] is None


def test_a_run_is_recorded_once_and_a_cut_line_does_not_spoil_the_next(tmp_path):
    record = tmp_path / "cost.jsonl"
    first = {"input": "shear_0", "cpu_s": 1.0}
    cost_record.append(record, first)
    cost_record.append(record, {**first, "cpu_s": 99.0})
    assert cost_record.read(record) == [first]
    with open(record, "a") as handle:  # an append killed halfway
        handle.write('{"input": "shear_1", "cpu')
    cost_record.append(record, {"input": "shear_2", "cpu_s": 3.0})
    assert [e["input"] for e in cost_record.read(record)] == ["shear_0", "shear_2"]


def test_backfill_takes_the_sessions_the_record_lacks_from_this_machines_logs(tmp_path):
    work, record = tmp_path / "work", tmp_path / "cost.jsonl"
    for session, cpu in ((0, 100.0), (1, 200.0), (2, 300.0)):
        _session_log(work, session, cpu)
    cost_record.append(record, cost_record.entry(work / "shear_1.log", "shear_1", 5.0, 1, "ok", "measured"))
    assert cost_record.backfill(record, work, "shear_") == ["shear_0", "shear_2"]
    lines = {e["input"]: e for e in cost_record.read(record)}
    assert {k: (v["cpu_s"], v["source"]) for k, v in lines.items()} == {
        "shear_0": (100.0, "backfilled"), "shear_1": (200.0, "measured"), "shear_2": (300.0, "backfilled")}
    assert cost_record.backfill(record, work, "shear_") == []


def test_the_cost_says_what_it_rests_on(tmp_path):
    record, work = tmp_path / "cost.jsonl", tmp_path / "work"
    assert cost_record.sessions_cost(record, work, 2)["basis"] == "none"
    for session, cpu in ((0, 3600.0), (1, 7200.0)):
        cost_record.append(record, {"input": f"shear_{session}", "cpu_s": cpu})
    assert cost_record.sessions_cost(record, work, 2) == {"core_hours": 3.0, "sessions_known": 2, "basis": "record"}
    partial = cost_record.sessions_cost(record, work, 3)
    assert partial == {"core_hours": 3.0, "sessions_known": 2, "basis": "partial"}
    _session_log(work, 2, 1800.0)  # the missing session's log is on this machine
    assert cost_record.sessions_cost(record, work, 3) == {"core_hours": 3.5, "sessions_known": 3,
                                                          "basis": "record+logs"}


def _with_records(results: Path) -> dict[str, float]:
    """The study of test_study_state with cost records: the partial shear ran two sessions on two machines,
    the finished run three; returns each run's recorded core-hours."""
    t0 = 1.7e9 + 200
    expected = {}
    for run_id, sessions in ((PARTIAL, [("machine-a", 5400.0), ("machine-b", 1800.0)]),
                             (FINISHED, [("machine-a", 3600.0), ("machine-c", 720.0), ("machine-a", 36.0)])):
        lines = [json.dumps({"input": f"shear_{i}", "cpu_s": cpu, "machine": host, "steps": 1000, "source": "measured"})
                 for i, (host, cpu) in enumerate(sessions)]
        _write(results / "runs" / run_id / study_state.SHEAR_COST_RECORD, "\n".join(lines) + "\n", t0)
        expected[run_id] = sum(cpu for _, cpu in sessions) / 3600.0
    _write(results / "runs" / FINISHED / "shear" / "snapshots.json", json.dumps({"sessions": 3}), t0)
    return expected


def _core_hours(results: Path, run_id: str, sessions: int) -> dict:
    shear_dir = results / "runs" / run_id / "shear"
    macro = read_macro(results / "runs" / run_id / "checkpoints" / "macro.partial") if run_id == PARTIAL else None
    q = shear_quality(macro if macro is not None else {}, {"sessions": sessions}, shear_dir)
    return {k: q[k] for k in ("core_hours", "core_hours_basis", "core_hours_sessions_known")}


@pytest.mark.timeout(300)
def test_the_record_travels_with_the_state_to_a_fresh_clone(tmp_path):
    source, state_dir, fresh = tmp_path / "results", tmp_path / "study-state", tmp_path / "fresh"
    _study(source)
    expected = _with_records(source)
    study_state.save(source, state_dir)
    manifest = study_state.read_manifest(state_dir)
    for run_id in (PARTIAL, FINISHED):
        name = f"runs/{run_id}{study_state.ARCHIVE_SUFFIX}"
        # a plain file beside the archive (git deltas it), not inside
        assert study_state.SHEAR_COST_RECORD.replace("shear", f"runs/{run_id}/shear", 1) in manifest["items"][name]["logs"]
        record = f"runs/{run_id}/{study_state.SHEAR_COST_RECORD}"
        assert all((state_dir / copy).is_file()
                   for copy, _ in study_state.log_copies(name, record, manifest["items"][name]["logs"][record]))
    study_state.restore(state_dir, fresh)
    for run_id, sessions in ((PARTIAL, 2), (FINISHED, 3)):
        there, here = _core_hours(source, run_id, sessions), _core_hours(fresh, run_id, sessions)
        assert here == there
        assert here["core_hours"] == pytest.approx(expected[run_id]) and here["core_hours_basis"] == "record"
    # and the restored state saves as it was: nothing rewritten
    assert all(line.startswith("unchanged") for line in study_state.save(fresh, state_dir))


@pytest.mark.timeout(300)
def test_a_run_finished_before_the_record_keeps_its_archive_and_an_honest_marker(tmp_path):
    """Saved without a record (the runs finished before it existed): a save under this code rewrites
    nothing, and a fresh clone's core_hours is the last session's wall time, marked partial."""
    source, state_dir, fresh = tmp_path / "results", tmp_path / "study-state", tmp_path / "fresh"
    _study(source)
    _write(source / "runs" / FINISHED / "shear" / "snapshots.json",
           json.dumps({"sessions": 2, "wall_time_s_last_session": 1800.0}), 1.7e9 + 90)
    study_state.save(source, state_dir)
    before = {p: p.read_bytes() for p in state_dir.rglob("*") if p.is_file()}
    assert all(line.startswith("unchanged") for line in study_state.save(source, state_dir))
    assert {p: p.read_bytes() for p in state_dir.rglob("*") if p.is_file()} == before
    study_state.restore(state_dir, fresh)
    index = json.loads((fresh / "runs" / FINISHED / "shear" / "snapshots.json").read_text())
    q = shear_quality({}, index, fresh / "runs" / FINISHED / "shear")
    assert q["core_hours"] == 0.5 and q["core_hours_basis"] == "partial" and q["core_hours_sessions_known"] == 1
