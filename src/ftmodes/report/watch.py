"""The status tool's watch mode: each running stage's progress, rate and ETA, and the study's core-hours left,
while `make reproduce` runs beside it.

    python -m ftmodes.report.status results --watch            # a live table on a terminal
    python -m ftmodes.report.status results --watch >> watch.log   # a line per stage every few minutes

Progress is a shear's axial strain against its target, a radius-expansion preparation's solid fraction
against the guess it grows towards (:mod:`ftmodes.report.status`), and a compression's or wetting's time
step against the scheduler's estimate of its steps (:func:`ftmodes.job_resources.stage_steps`; a servo
stage ends when its walls hold their stress, not at a step count, so that ETA is an estimate, and a stage
past it gets none). The rate and ETA are observed: the progress a stage made over the last
``RATE_WINDOW_S`` of watching, per hour of wall time. Until a stage has moved under watch, the ETA is its
projected core-hours (measured cost per step, or the scheduler's estimate) on one core, marked ``cpu``.
"""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, TextIO

import pandas as pd

from ftmodes import config as ftconfig
from ftmodes import job_resources, layout
from ftmodes.report import status

#: how often the table is redrawn on a terminal and a line block is written to a log (seconds)
TERMINAL_REFRESH_S = 10.0
LOG_EVERY_S = 300.0
#: the stretch of watching over which a stage's observed rate is taken (it follows changes of the time step
#: or of the load on the machine within about this long)
RATE_WINDOW_S = 1800.0
#: a stage that has not moved for this long under watch gets no ETA (killed, paused or stuck)
STALLED_S = 600.0
CLEAR = "\x1b[H\x1b[2J"  # cursor home, clear the screen: the table is redrawn in place
FINISHED = "every run of the config is finished"
#: the stages whose goal is the scheduler's estimate of their steps (they end when the servo holds its stress)
SERVO_STAGES = ("compress", "wet")


@dataclass
class Stage:
    """One running stage as seen now: ``done`` and ``goal`` in the unit its progress is measured in (axial
    strain, or the solid fraction for a preparation)."""

    kind: str
    name: str
    progress: str
    done: float
    goal: float
    core_h_left: float
    updated_s: float  # seconds since its progress files were last written


@dataclass
class Watcher:
    """Keeps each stage's observations between refreshes, for its observed rate."""

    results: Path
    config: dict
    clock: Callable[[], float] = time.time
    seen: dict[str, list[tuple[float, float]]] = field(default_factory=dict)

    def stages(self) -> tuple[list[Stage], pd.DataFrame]:
        """The stages in progress and the work-left table (:func:`status.work_left`)."""
        shearing = status.shears_in_progress(self.results, self.config)
        preparing = status.preparations_in_progress(self.results, self.config)
        left = status.work_left(self.results, self.config, shearing, preparing,
                                status.study_factors(self.results, self.config, shearing, preparing))
        now = self.clock()
        found = []
        targets = {rid: float(ftconfig.shear_parameters(self.config, run)["shear"]["target_axial_strain"])
                   for rid, run in ftconfig.run_table(self.config).items()}
        for row in shearing.to_dict("records") if not shearing.empty else []:
            target = targets[row["run"]]
            partial = Path(layout.checkpoint_dir(self.results, row["run"])) / "macro.partial"
            found.append(Stage("shear", row["run"], f"ε_a {100 * row['strain']:.2f} % of {100 * target:.0f} %",
                               row["strain"], target, row["core_h_to_target"], _age(partial, now=now)))
        for row in preparing.to_dict("records") if not preparing.empty else []:
            work = Path(layout.work_dir(layout.prepared_summary(self.results, row["sample"]), "prepare"))
            found.append(Stage("prepare", row["sample"],
                               f"φ {row['solid_fraction']:.4f} of {row['solid_fraction_guess']:.4f} (pass {row['pass']})",
                               row["solid_fraction"], row["solid_fraction_guess"],
                               row["core_h_left"], _age(*sorted(work.glob("pass*/progress.txt")), now=now)))
        found += self._servo_stages(now)
        return found, left

    def _servo_stages(self, now: float) -> list[Stage]:
        """The compressions and wettings under way (:func:`status.servo_stages_in_progress`): their step
        against the scheduler's estimate of the stage's steps, and that estimate's core-hours still ahead."""
        servo = status.servo_stages_in_progress(self.results, self.config)
        if servo.empty:
            return []
        # the parameters of the stages under way only (this runs at every refresh)
        tables = {"compress": (ftconfig.compressed_table(self.config), ftconfig.compress_parameters),
                  "wet": (ftconfig.state_table(self.config), ftconfig.wet_parameters)}
        found = []
        for row in servo.to_dict("records"):
            states, parameters = tables[row["stage"]]
            stage_params = parameters(self.config, states[row["state"]])
            estimate = job_resources.stage_steps(row["stage"], stage_params)
            ahead = max(0.0, 1.0 - row["step"] / estimate)
            passes = f", pass {row['passes']}" if row["stage"] == "compress" and row["passes"] > 1 else ""
            progress = (f"step {row['step']:,} of ≈{estimate:,.0f}, p {row['stress_pa'] / 1e3:.3g} kPa, "
                        f"e {row['e']:.4f}, Z {row['Z']:.2f}{passes}")
            kind = "compressed" if row["stage"] == "compress" else "wetted"
            work = Path(layout.work_dir(layout.stage_summary(self.results, kind, row["state"]), row["stage"]))
            found.append(Stage(row["stage"], row["state"], progress, float(row["step"]), estimate,
                               ahead * job_resources.expected_seconds(row["stage"], stage_params) / 3600.0,
                               _age(work / "progress.txt", now=now)))
        return found

    def observe(self, stage: Stage) -> tuple[float, float, str]:
        """(progress per hour, ETA in hours, basis) of ``stage``, recording this observation: the rate over
        the last ``RATE_WINDOW_S`` (from the newest look before it); no ETA once it has not moved for
        ``STALLED_S``; before it has moved under watch, its projected core-hours on one core (``cpu``)."""
        now = self.clock()
        history = self.seen.setdefault(f"{stage.kind} {stage.name}", [])
        history.append((now, stage.done))
        older = [k for k, (t, _) in enumerate(history) if t < now - RATE_WINDOW_S]
        del history[:older[-1] if older else 0]  # keep the newest look before the window as its start
        since, done_then = history[0]
        unchanged = next(t for t, d in history if d == stage.done)  # the first look at this progress
        if now - unchanged >= STALLED_S:
            return 0.0, float("inf"), f"no progress in {_hours((now - unchanged) / 3600.0)}"
        if stage.done > done_then and now > since:
            rate = (stage.done - done_then) / ((now - since) / 3600.0)
            if stage.kind in SERVO_STAGES and stage.done >= stage.goal:
                return rate, float("inf"), "past its estimated steps"
            return rate, max(0.0, stage.goal - stage.done) / rate, "observed"
        return float("nan"), stage.core_h_left, "cpu"


def _age(*paths: Path, now: float) -> float:
    times = [p.stat().st_mtime for p in paths if p.is_file()]
    return max(0.0, now - max(times)) if times else float("nan")  # 0: written since this look began


def _hours(value: float) -> str:
    if not math.isfinite(value):
        return "–"
    if value < 1.0 / 60.0:
        return f"{3600 * value:.0f} s"
    if value < 1.0:
        return f"{60 * value:.0f} min"
    return f"{value:.1f} h" if value < 48 else f"{value / 24:.1f} d"


def _rate(stage: Stage, rate: float) -> str:
    if not math.isfinite(rate):
        return "–"
    if stage.kind in SERVO_STAGES:
        return f"{rate:,.0f} steps/h"
    return f"{100 * rate:.3f} %/h" if stage.kind == "shear" else f"φ +{rate:.4f}/h"


def rows(watcher: Watcher) -> tuple[pd.DataFrame, str]:
    """The table of running stages now and the line of the study's work left."""
    stages, left = watcher.stages()
    table = []
    for stage in stages:
        rate, eta, basis = watcher.observe(stage)
        table.append({"stage": stage.kind, "id": stage.name, "progress": stage.progress,
                      "rate": _rate(stage, rate), "ETA": f"{_hours(eta)} ({basis})",
                      "core_h_left": round(stage.core_h_left, 2), "updated": _hours(stage.updated_s / 3600.0)
                      + " ago" if math.isfinite(stage.updated_s) else "–"})
    total = float(left["core_h"].sum()) if not left.empty else 0.0
    study = (f"study: {total:.{2 if total < 10 else 1}f} core-hours left in {len(left)} runs" if not left.empty
             else f"study: {FINISHED}")
    return pd.DataFrame(table), study


def _stamp(now: float) -> str:
    return datetime.fromtimestamp(now, timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def render_terminal(table: pd.DataFrame, study: str, now: float, refresh_s: float) -> str:
    head = f"{_stamp(now)}  running stages (refreshed every {refresh_s:g} s; Ctrl-C stops)\n\n"
    body = table.to_string(index=False) if not table.empty else "(no stage in progress)"
    return CLEAR + head + body + "\n\n" + study + "\n"


def render_log(table: pd.DataFrame, study: str, now: float) -> str:
    stamp = _stamp(now)
    lines = [f"{stamp} {r['stage']} {r['id']}: {r['progress']}, rate {r['rate']}, ETA {r['ETA']}, "
             f"{r['core_h_left']} core-h left, updated {r['updated']}" for r in table.to_dict("records")]
    if table.empty:
        lines.append(f"{stamp} no stage in progress")
    return "\n".join(lines + [f"{stamp} {study}"]) + "\n"


def watch(results: Path, config: dict, interval_s: float | None = None, out: TextIO | None = None,
          terminal: bool | None = None, iterations: int | None = None) -> int:
    """Refresh until interrupted (or ``iterations`` refreshes): a table redrawn in place on a terminal, a
    block of lines every ``interval_s`` (default ``LOG_EVERY_S``) otherwise. Stops by itself once every run
    of the config is finished."""
    out = out or sys.stdout
    terminal = out.isatty() if terminal is None else terminal
    interval_s = interval_s or (TERMINAL_REFRESH_S if terminal else LOG_EVERY_S)
    watcher = Watcher(Path(results), config)
    count = 0
    try:
        while True:
            now = watcher.clock()
            try:
                table, study = rows(watcher)
            except Exception as err:  # noqa: BLE001 - a file caught mid-write: say so, look again next time
                table, study = pd.DataFrame(), f"watch: could not read {results} this time ({type(err).__name__}: {err})"
            out.write(render_terminal(table, study, now, interval_s) if terminal else render_log(table, study, now))
            out.flush()
            count += 1
            if study.endswith(FINISHED) or (iterations is not None and count >= iterations):
                return 0
            time.sleep(interval_s)
    except KeyboardInterrupt:
        return 0
    except BrokenPipeError:  # `... --watch | head`
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
