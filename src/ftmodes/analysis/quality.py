"""How good a triaxial test was as a test: lateral stress control, quasi-static checks, pauses, cost.

From the shear's macro series (macro.nc: one row per check of ``check_every`` steps; the row's ``loading``
is the state during the interval that ends at it, shear.in prints before it decides the next one) and its
``snapshots.json`` (target σ3, UFR bound, steps) plus the LIGGGHTS logs of its sessions (work/shear_*.log).

- lateral deviation of a check: max over the two lateral axes of |σ/σ3_target − 1|, from the single-step
  wall stresses (``sigma2``, ``sigma3``) and from the interval means over the check (``sigma*_interval_mean``,
  what the rate rule judges); the largest and the 99th percentile over every check of the shear, and the
  interval means' two over the critical window alone (``_critical``: the checks the critical-state numbers
  are taken from, ``ftmodes.analysis.critical.critical_window``), so that a run missing the 2 % goal says
  whether its critical state is touched;
- ``ufr_above_limit_fraction``: share of the checks whose UFR exceeds the bound;
- ``paused_step_fraction``: share of the shear's steps spent in intervals with the axial loading paused;
- ``core_hours``: summed over every session (so killed and resumed sessions count), the CPU seconds the
  session had, from the shear's cost record (``shear/cost.jsonl``, ``ftmodes.cost_record``: it
  travels with the study state, so any machine's sessions count on every machine), and for a session the
  record lacks from this machine's log: its ``.cpu.json`` (``ftmodes.solver``), else its LIGGGHTS "Loop
  time of T on P procs" lines' T × P (wall time: too long on a loaded machine); without either, the last
  session's wall time. ``core_hours_basis`` says what it rests on: ``record`` (every session from the
  record), ``record+logs`` (every session, some from this machine's logs), ``wall_time`` (one serial
  session's wall time), ``partial`` (only ``core_hours_sessions_known`` of ``shear_sessions`` sessions are
  known: a lower bound; runs finished before the record existed, on a machine without their logs) or
  ``none`` (NaN: nothing of any session is known).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from ftmodes import cost_record

LOOP_TIME = re.compile(r"^Loop time of ([0-9.eE+-]+) on (\d+) procs", re.MULTILINE)
#: units and description of each quality column (summary.csv; the study dataset's attributes)
QUALITY_ATTRS = {
    "lateral_deviation_max": ("1", "largest lateral deviation max(|sigma2/sigma3_target - 1|, "
                                   "|sigma3/sigma3_target - 1|) over every check, single-step wall stresses"),
    "lateral_deviation_p99": ("1", "99th percentile of the lateral deviation over every check, single-step wall "
                                   "stresses"),
    "lateral_deviation_interval_mean_max": ("1", "largest lateral deviation over every check, interval-mean wall "
                                                 "stresses (what the rate rule judges)"),
    "lateral_deviation_interval_mean_p99": ("1", "99th percentile of the lateral deviation over every check, "
                                                 "interval-mean wall stresses"),
    "lateral_deviation_interval_mean_max_critical": ("1", "largest lateral deviation over the critical window's "
                                                          "checks, interval-mean wall stresses"),
    "lateral_deviation_interval_mean_p99_critical": ("1", "99th percentile of the lateral deviation over the "
                                                          "critical window's checks, interval-mean wall stresses"),
    "ufr_above_limit_fraction": ("1", "share of the checks whose unbalanced force ratio exceeds the shear's bound"),
    "paused_step_fraction": ("1", "share of the shear's steps spent with the axial loading paused"),
    "shear_steps": ("1", "LIGGGHTS steps of the shear"),
    "shear_sessions": ("1", "LIGGGHTS sessions the shear ran in (a killed and resumed shear has several)"),
    "core_hours": ("h", "CPU time of every session of the shear, in core-hours (a lower bound where "
                        "core_hours_basis says partial)"),
    "core_hours_sessions_known": ("1", "sessions of the shear whose CPU time the cost record holds"),
    "core_hours_basis": ("1", "what core_hours rests on: record, record+logs, wall_time, partial (a lower "
                              "bound) or none (module docstring of ftmodes.analysis.quality)"),
}
QUALITY_COLUMNS = list(QUALITY_ATTRS)


def read_shear_index(path: str | Path | None) -> dict[str, Any]:
    """``snapshots.json`` of a shear ({} when there is none)."""
    if path is None or not Path(path).is_file():
        return {}
    try:
        return json.loads(Path(path).read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{path}: not JSON ({err})") from None


def lateral_deviation(macro, target_pa: float, suffix: str = "") -> np.ndarray:
    """Per check: max over the y and x walls of |σ/target − 1| (``suffix`` "_interval_mean": interval means)."""
    names = [f"sigma2{suffix}", f"sigma3{suffix}"]
    if not all(name in macro for name in names) or not (target_pa > 0):
        return np.array([])
    lateral = np.column_stack([np.asarray(macro[name].values, dtype=float) for name in names])
    return np.max(np.abs(lateral / target_pa - 1.0), axis=1)


def session_core_hours(shear_dir: str | Path, sessions: int | None = None) -> dict:
    """What is known of the CPU cost of a shear's sessions (``ftmodes.cost_record.sessions_cost``:
    its cost record, and this machine's logs in ``work/`` for the sessions the record lacks)."""
    shear_dir = Path(shear_dir)
    return cost_record.sessions_cost(shear_dir / cost_record.RECORD_NAME, shear_dir / "work", sessions)


def shear_quality(macro, index: dict[str, Any], shear_dir: str | Path | None = None,
                  critical_window_strain: float | None = None) -> dict[str, float]:
    """The QUALITY_COLUMNS of one run (NaN where the inputs do not record what a column needs; the
    ``_critical`` ones also without ``critical_window_strain`` or an ``axial_strain`` series)."""
    from ftmodes.analysis.critical import critical_window

    out = {name: math.nan for name in QUALITY_COLUMNS}
    target = float(index.get("sigma3_target_pa", math.nan))
    for suffix, name in (("", "lateral_deviation"), ("_interval_mean", "lateral_deviation_interval_mean")):
        deviation = lateral_deviation(macro, target, suffix)
        if deviation.size:
            out[f"{name}_max"] = float(deviation.max())
            out[f"{name}_p99"] = float(np.quantile(deviation, 0.99))
            if suffix and critical_window_strain is not None and "axial_strain" in macro:
                window = deviation[critical_window(macro["axial_strain"].values, float(critical_window_strain))]
                out[f"{name}_max_critical"] = float(window.max())
                out[f"{name}_p99_critical"] = float(np.quantile(window, 0.99))
    limit = float(index.get("ufr_limit", math.nan))
    if "ufr" in macro and math.isfinite(limit):
        out["ufr_above_limit_fraction"] = float(np.mean(np.asarray(macro["ufr"].values) > limit))
    step = np.asarray(macro["step"].values, dtype=float) if "step" in macro else np.array([])
    if "loading" in macro and step.size > 1:
        interval = np.diff(step)  # the steps of the interval ending at each row after the first
        paused = np.asarray(macro["loading"].values)[1:] == 0
        out["paused_step_fraction"] = float(interval[paused].sum() / interval.sum())
    if "steps" in index:
        out["shear_steps"] = float(index["steps"])
    elif step.size:
        out["shear_steps"] = float(step[-1])
    out["shear_sessions"] = float(index.get("sessions", math.nan))
    sessions = int(index["sessions"]) if "sessions" in index else None
    cost = {"core_hours": math.nan, "sessions_known": 0, "basis": "none"}
    if shear_dir is not None:
        cost = session_core_hours(shear_dir, sessions)
    if not math.isfinite(cost["core_hours"]) and "wall_time_s_last_session" in index:
        # one serial session: its wall time is its cost; of several, the last one's is a lower bound
        cost = {"core_hours": float(index["wall_time_s_last_session"]) / 3600.0, "sessions_known": 1,
                "basis": "wall_time" if sessions == 1 else "partial"}
    out.update(core_hours=cost["core_hours"], core_hours_sessions_known=float(cost["sessions_known"]),
               core_hours_basis=cost["basis"])
    return out
