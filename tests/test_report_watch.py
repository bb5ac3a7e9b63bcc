"""The status tool's watch mode (ftmodes.report.watch) on a shear in progress made by hand (the files of
test_report_status.py): the observed rate and ETA against the progress written between two looks, the
projected ETA before any, the live table on a terminal (a pseudo-terminal) and the lines of a log. The
quick profile's run is watched the same way in test_quick_profile.py."""

from __future__ import annotations

import os
import pty
import re
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ftmodes import config as ftconfig
from ftmodes import job_resources, layout
from ftmodes.report import watch

from test_report_status import HEADER, RUN, _shear_in_progress

REPO = Path(__file__).resolve().parents[1]
STATUS = [sys.executable, "-m", "ftmodes.report.status"]


def _advance(results: Path, to_strain: float) -> None:
    """Append rows of the shear's partial series (1e7 steps per unit strain, as the hand-made files) up to
    ``to_strain``."""
    partial = results / "runs" / RUN / "checkpoints" / "macro.partial"
    last = int(partial.read_text().splitlines()[-1].split()[0])
    rows = [f"{s} {s * 1e-9} {s * 1e-7} 0 1 1 1 1 1 1 0.6 0.001"
            for s in range(last + 1000, int(round(to_strain * 1e7)) + 1, 1000)]
    with open(partial, "a") as handle:
        handle.write("\n".join(rows) + "\n")


@pytest.fixture()
def shearing(tmp_path):
    _shear_in_progress(tmp_path, step_change=False)
    assert (tmp_path / "runs" / RUN / "checkpoints" / "macro.partial").read_text().startswith(HEADER)
    return tmp_path


def test_observed_rate_and_eta(shearing):
    cfg = ftconfig.load_config(REPO / "config" / "config.yaml")
    start = time.time()
    clock = [start]
    watcher = watch.Watcher(shearing, cfg, clock=lambda: clock[0])
    first, study = watch.rows(watcher)
    row = first.iloc[0]
    assert (row["stage"], row["id"], row["progress"]) == ("shear", RUN, "ε_a 2.00 % of 30 %")
    # before it moved under watch: its projected core-hours on one core (test_report_status checks those)
    assert row["rate"] == "–" and row["ETA"] == f"{row['core_h_left']:.1f} h (cpu)"
    assert re.fullmatch(r"study: [0-9.]+ core-hours left in 12 runs", study)

    # half an hour later it is at 2.5 %: 1 % per hour, 27.5 % to go
    _advance(shearing, 0.025)
    clock[0] = start + 1800.0
    second = watch.rows(watcher)[0].iloc[0]
    assert second["progress"] == "ε_a 2.50 % of 30 %"
    assert second["rate"] == "1.000 %/h"
    assert second["ETA"] == "27.5 h (observed)"
    # then no progress for the window's length: its oldest look in the window is the one at 2.5 %
    clock[0] = start + 1800.0 + watch.RATE_WINDOW_S
    third = watch.rows(watcher)[0].iloc[0]
    assert (third["rate"], third["ETA"]) == ("0.000 %/h", "– (no progress in 30 min)")
    # and moving again: 0.5 % in the 30 min since that look
    _advance(shearing, 0.030)
    clock[0] = start + 1800.0 + watch.RATE_WINDOW_S + 1.0
    fourth = watch.rows(watcher)[0].iloc[0]
    assert fourth["rate"] == "0.999 %/h" and fourth["ETA"] == "27.0 h (observed)"


def test_log_mode_writes_a_line_per_stage(shearing):
    out = subprocess.run([*STATUS, str(shearing), "--watch", "0.2", "--count", "2"], cwd=REPO,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert len(lines) == 4 and "\x1b" not in out.stdout
    stamp = r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ"
    assert re.fullmatch(rf"{stamp} shear {RUN}: ε_a 2.00 % of 30 %, rate –, ETA [0-9.]+ h \(cpu\), "
                        r"[0-9.]+ core-h left, updated \d+ (s|min) ago", lines[0]), lines[0]
    assert re.fullmatch(rf"{stamp} study: [0-9.]+ core-hours left in 12 runs", lines[1]), lines[1]


def test_terminal_mode_redraws_a_table_in_place(shearing):
    controller, terminal = pty.openpty()
    proc = subprocess.Popen([*STATUS, str(shearing), "--watch", "0.3", "--count", "2"], cwd=REPO,
                            stdout=terminal, stderr=subprocess.PIPE)
    os.close(terminal)
    shown = b""
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        ready, _, _ = select.select([controller], [], [], 1.0)
        if ready:
            try:
                chunk = os.read(controller, 65536)
            except OSError:  # the program closed the terminal
                break
            if not chunk:
                break
            shown += chunk
        elif proc.poll() is not None:
            break
    os.close(controller)
    assert proc.wait(timeout=30) == 0, proc.stderr.read().decode()
    text = shown.decode()
    assert text.count(watch.CLEAR) == 2  # the table drawn twice, each time over the last
    screen = text.split(watch.CLEAR)[-1]
    header = screen.splitlines()[2]
    assert header.split() == ["stage", "id", "progress", "rate", "ETA", "core_h_left", "updated"]
    assert RUN in screen and "core-hours left in 12 runs" in screen


def test_a_compression_under_way_is_watched_against_its_estimated_steps(tmp_path):
    cfg = ftconfig.load_config(REPO / "config" / "config.yaml")
    state_id = "hertz-narrow-dense-seed1-p10kPa"
    state = ftconfig.compressed_table(cfg)[state_id]
    estimate = job_resources.stage_steps("compress", ftconfig.compress_parameters(cfg, state))
    work = Path(layout.compressed_summary(tmp_path, state_id)).parent / "compress_work"
    work.mkdir(parents=True)
    progress = work / "progress.txt"
    progress.write_text("step=20000 sxx=9e3 syy=1e4 szz=1.1e4 ufr=0.02 coord=4.1 voidratio=0.70\n")
    start = time.time()
    clock = [start]
    watcher = watch.Watcher(tmp_path, cfg, clock=lambda: clock[0])
    row = watch.rows(watcher)[0].set_index("id").loc[state_id]
    assert row["stage"] == "compress"
    assert row["progress"] == f"step 20,000 of ≈{estimate:,.0f}, p 10 kPa, e 0.7000, Z 4.10"
    # the part of the scheduler's estimate still ahead, on one core, until it has moved under watch
    full_h = job_resources.expected_seconds("compress", ftconfig.compress_parameters(cfg, state)) / 3600.0
    assert row["core_h_left"] == pytest.approx(round(full_h * (1 - 20000 / estimate), 2))
    assert row["rate"] == "–" and row["ETA"] == f"{watch._hours(full_h * (1 - 20000 / estimate))} (cpu)"
    # 10 000 steps in 30 min: 20 000 steps/h, and the estimate's rest at that rate
    with open(progress, "a") as handle:
        handle.write("step=30000 sxx=1e4 syy=1e4 szz=1e4 ufr=0.01 coord=4.2 voidratio=0.69\n")
    clock[0] = start + 1800.0
    row = watch.rows(watcher)[0].set_index("id").loc[state_id]
    assert row["rate"] == "20,000 steps/h"
    assert row["ETA"] == f"{watch._hours((estimate - 30000) / 20000)} (observed)"
    # past the estimate it is still shown, moving, but with no ETA: a servo stage ends when its stress holds
    with open(progress, "a") as handle:
        handle.write(f"step={int(estimate) + 5000} sxx=1e4 syy=1e4 szz=1e4 ufr=0.01 coord=4.2 voidratio=0.69\n")
    clock[0] = start + 3600.0
    row = watch.rows(watcher)[0].set_index("id").loc[state_id]
    assert row["ETA"] == "– (past its estimated steps)" and row["core_h_left"] == 0.0
    assert row["rate"].endswith("steps/h") and row["rate"] != "–"
