"""ftmodes.report.status on a results folder made by hand: a shear in progress (checkpoint, partial series,
step record, LIGGGHTS log), a finished run and runs not started. The rates and projections are checked
against numbers worked out by hand from what the files hold."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from ftmodes import config as ftconfig
from ftmodes import job_resources, layout
from ftmodes.protocol import checkpoint
from ftmodes.report import status

REPO = Path(__file__).resolve().parents[1]
RUN = "hertz-narrow-dense-dry-p10kPa-seed1"
HEADER = "# step time axial_strain volumetric_strain sigma1 sigma2 sigma3 p q stress_ratio void_ratio ufr"


def _shear_in_progress(results: Path, step_change: bool) -> None:
    ck = results / "runs" / RUN / "checkpoints"
    ck.mkdir(parents=True)
    # 1000 steps per 1e-4 of strain (1e7 steps per unit strain) up to strain 0.02 at step 200 000
    rows = [f"{s} {s * 1e-9} {s * 1e-7} 0 1 1 1 1 1 1 0.6 0.001" for s in range(0, 200_001, 1000)]
    (ck / "macro.partial").write_text(HEADER + "\n" + "\n".join(rows) + "\n")
    (ck / "ckpt.150000.restart").write_text("restart")
    checkpoint.write_digest(ck / "ckpt.150000.restart")  # sealed: the stand-in restart is taken as whole
    (ck / "ckpt.150000.state").write_text("sstep=150000 xlo=0 yhi=1\n")
    history = [{"from_shear_step": 0, "dt": 1e-9}]
    if step_change:  # the step doubled at 190 000: only 10 rows at it, too few for the rate (rescaled)
        history.append({"from_shear_step": 190_000, "dt": 2e-9})
    (ck / "time_step.json").write_text(json.dumps({"dt": history[-1]["dt"], "history": history}))
    work = results / "runs" / RUN / "shear" / "work"
    work.mkdir(parents=True)
    (work / "shear_0.log").write_text("Loop time of 100 on 1 procs for 10000 steps with 9000 atoms\n")
    # the newest session: 2 x 300 steps in 1.8 s on 1 rank and 1 x 400 steps in 0.6 s on 2 ranks
    (work / "shear_1.log").write_text(
        "Loop time of 0.9 on 1 procs for 300 steps with 9431 atoms, finish time x\nthermo\n"
        "Loop time of 0.9 on 1 procs for 300 steps with 9431 atoms\n"
        "Loop time of 0 on 1 procs for 0 steps with 9431 atoms\n"
        "Loop time of 0.6 on 2 procs for 400 steps with 9431 atoms\n")
    # its CPU record: 3 CPU seconds for the session (the two ranks were not always both on a core)
    (work / "shear_1.log.cpu.json").write_text(json.dumps({"pid": 1, "wall_s": 2.6, "cpu_s": 3.0}))


@pytest.mark.parametrize("step_change", [False, True])
def test_a_shear_in_progress_gets_its_rate_cost_and_projection(tmp_path, step_change):
    cfg = ftconfig.validate_config(ftconfig.load_config("config/config.yaml"))
    _shear_in_progress(tmp_path, step_change)
    table = status.shears_in_progress(tmp_path, cfg)
    assert list(table["run"]) == [RUN]
    row = table.iloc[0]
    assert row["strain"] == pytest.approx(0.02) and row["checkpoint_strain"] == pytest.approx(0.015)
    # 1e5 steps per percent at the old step; half as many at a doubled one
    assert row["steps_per_percent"] == pytest.approx(1e5 / (2 if step_change else 1))
    # the session's 3 CPU seconds over its 1000 steps
    assert row["ms_per_step"] == pytest.approx(3.0)
    assert row["cost_source"] == "measured (1000 steps, cpu record)"
    per_percent = row["steps_per_percent"] * 3e-3 / 3600
    assert row["core_h_per_percent"] == pytest.approx(per_percent, rel=1e-2)  # rounded to 3 decimals
    assert row["core_h_to_target"] == pytest.approx(28 * per_percent, rel=1e-2)  # 2 % of 30 % done

    left = status.work_left(tmp_path, cfg, table)
    assert len(left) == len(ftconfig.run_table(cfg))  # nothing finished, every run is left
    mine = left[left["run"] == RUN].iloc[0]
    # its sample is the σ* run's, listed first: the preparation is counted there; its 10 kPa state is
    # counted here, and again in none of the wet run made from it
    assert mine["left"] == "prepare (shared), compress, shear from 2.00 %"
    state = ftconfig.run_table(cfg)[RUN].state
    compress = job_resources.expected_seconds("compress", ftconfig.compress_parameters(cfg, state)) / 3600
    assert mine["core_h"] == pytest.approx(compress + row["core_h_to_target"], abs=0.06)
    wet = left[left["run"] == "hertz-narrow-dense-wet-s20kPa-p10kPa-seed1"].iloc[0]
    assert wet["left"] == "prepare (shared), compress (shared), wet, shear"


def test_work_left_counts_each_shared_stage_once(tmp_path):
    """Nothing done: the total is every distinct stage once (eight samples, twelve states, two wettings) plus
    the twelve shears, a sum worked out from the stage tables, not from the runs."""
    cfg = ftconfig.validate_config(ftconfig.load_config("config/config.yaml"))
    left = status.work_left(tmp_path, cfg, status.shears_in_progress(tmp_path, cfg))
    runs = ftconfig.run_table(cfg)
    samples = {run.state.sample.sample_id: run.state.sample for run in runs.values()}
    compressed = {run.state.compressed_id: run.state for run in runs.values()}
    wetted = {run.state.state_id: run.state for run in runs.values() if run.state.suction_kpa is not None}
    assert (len(samples), len(compressed), len(wetted)) == (8, 10, 2)
    seconds = (sum(job_resources.expected_seconds("prepare", ftconfig.prepare_parameters(cfg, s)) for s in samples.values())
               + sum(job_resources.expected_seconds("compress", ftconfig.compress_parameters(cfg, s)) for s in compressed.values())
               + sum(job_resources.expected_seconds("wet", ftconfig.wet_parameters(cfg, s)) for s in wetted.values())
               + sum(job_resources.expected_seconds("shear", ftconfig.shear_parameters(cfg, r)) for r in runs.values()))
    assert left["core_h"].sum() == pytest.approx(seconds / 3600, abs=0.05 * len(runs))  # each row rounded to 0.1
    assert sum(row.count("(shared)") for row in left["left"]) == 2 * len(runs) + len(wetted) \
        - len(samples) - len(compressed) - len(wetted)


def test_a_log_without_cpu_record_is_not_taken_as_the_cost(tmp_path):
    """Loop times are wall time: without the CPU the session had, a loaded machine would make the step look
    dearer by the load, so the estimate is used and the wall time only shown."""
    cfg = ftconfig.validate_config(ftconfig.load_config("config/config.yaml"))
    _shear_in_progress(tmp_path, False)
    (tmp_path / "runs" / RUN / "shear" / "work" / "shear_1.log.cpu.json").unlink()
    row = status.shears_in_progress(tmp_path, cfg).iloc[0]
    params = ftconfig.shear_parameters(cfg, ftconfig.run_table(cfg)[RUN])
    estimate = job_resources.expected_seconds("shear", params) / job_resources.stage_steps("shear", params)
    assert row["ms_per_step"] == pytest.approx(1e3 * estimate, abs=0.01)
    # (0.9 + 0.9 + 2 x 0.6) core-seconds of wall time over 1000 steps
    assert row["cost_source"] == "estimate (its log: 3.00 ms wall per step, load unknown)"


def test_no_log_falls_back_to_the_estimate_and_a_finished_run_is_not_left(tmp_path):
    cfg = ftconfig.validate_config(ftconfig.load_config("config/config.yaml"))
    _shear_in_progress(tmp_path, False)
    for log in (tmp_path / "runs" / RUN / "shear" / "work").glob("*.log"):
        log.unlink()
    row = status.shears_in_progress(tmp_path, cfg).iloc[0]
    assert row["cost_source"] == "estimate"
    params = ftconfig.shear_parameters(cfg, ftconfig.run_table(cfg)[RUN])
    estimate = job_resources.expected_seconds("shear", params) / job_resources.stage_steps("shear", params)
    assert row["ms_per_step"] == pytest.approx(1e3 * estimate, abs=0.01)
    assert status.measured_step_cost(tmp_path / "missing.log") is None
    (tmp_path / "runs" / RUN / "shear" / "snapshots.json").write_text("{}")  # finished
    assert status.shears_in_progress(tmp_path, cfg).empty
    assert RUN not in set(status.work_left(tmp_path, cfg, status.shears_in_progress(tmp_path, cfg))["run"])


WIDE = "hooke-wide-dense-seed1"


def _preparation_in_progress(results: Path, rate_per_step: float, phi_at_checkpoint: float) -> float:
    """A radius-expansion pass at its checkpoint of step 300 000 whose solid fraction grows as
    exp(rate_per_step x step), with jam-check rows (their relaxations) in its log and rows past the
    checkpoint (dropped on resume); its session's CPU record: 1500 s for 300 000 steps. Returns the edge."""
    cfg = ftconfig.validate_config(ftconfig.load_config("config/config.yaml"))
    edge = cfg["rve"]["edge_diameters"] * cfg["material"]["mean_diameter_m"]
    folder = results / "samples" / WIDE / "prepare_work" / "pass1"
    (folder / "checkpoints").mkdir(parents=True)
    v_ck = phi_at_checkpoint * edge ** 3
    rows = []
    for step in range(100, 400_001, 100):
        rows.append(f"step={step} phase=1 pwall=1.0 vsolid={v_ck * math.exp(rate_per_step * (step - 300_000))!r} "
                    "coord=2.0 ufr=0.5")
        if step % 50_000 == 0:  # a candidate jam relaxed: the same volume, reported again
            rows.append(rows[-1] + " candidate=1")
    (folder / "progress.txt").write_text("\n".join(rows) + "\n")
    (folder / "checkpoints" / "ckpt.300000.restart").write_text("restart")
    checkpoint.write_digest(folder / "checkpoints" / "ckpt.300000.restart")
    (folder / "checkpoints" / "ckpt.300000.state").write_text("sstep=300000 phase=1 njam=0\n")
    (folder / "prepare.log").write_text("Loop time of 1000 on 1 procs for 300000 steps with 16356 atoms\n")
    (folder / "prepare.log.cpu.json").write_text(json.dumps({"pid": 1, "wall_s": 1600, "cpu_s": 1500.0}))
    return edge


def test_a_preparation_in_progress_gets_its_growth_cost_and_projection(tmp_path):
    cfg = ftconfig.validate_config(ftconfig.load_config("config/config.yaml"))
    rate, phi = 1.9e-7, 0.57  # 0.019 in ln(phi) per 100 000 steps, as the full-size Hooke wide passes
    _preparation_in_progress(tmp_path, rate, phi)
    table = status.preparations_in_progress(tmp_path, cfg)
    assert list(table["sample"]) == [WIDE]
    row = table.iloc[0]
    assert (row["pass"], row["step"]) == (1, 300_000)
    assert row["solid_fraction"] == pytest.approx(phi, abs=1e-4)
    assert row["dlnphi_per_100k_steps"] == pytest.approx(0.019, abs=1e-4)
    guess = 0.60 + 0.03 * (1.5 - 0.5)  # dense's guess plus the wide PSD's bonus (config defaults)
    assert row["solid_fraction_guess"] == pytest.approx(guess)
    steps_left = math.log(guess / phi) / rate  # 526 700 steps
    assert row["steps_left"] == pytest.approx(steps_left, rel=1e-3) and row["steps_left_basis"] == "to the guess at its rate"
    assert row["ms_per_step"] == pytest.approx(5.0) and row["cost_source"] == "measured (300000 steps, cpu record)"
    assert row["core_h_left"] == pytest.approx(steps_left * 5e-3 / 3600, abs=0.006)

    left = status.work_left(tmp_path, cfg, status.shears_in_progress(tmp_path, cfg), table)
    mine = left[left["run"].str.startswith("hooke-wide-dense")]
    assert len(mine) == 1 and mine.iloc[0]["left"] == "prepare from pass 1 step 300000, compress, shear"
    run = ftconfig.run_table(cfg)[mine.iloc[0]["run"]]
    rest = (job_resources.expected_seconds("compress", ftconfig.compress_parameters(cfg, run.state))
            + job_resources.expected_seconds("shear", ftconfig.shear_parameters(cfg, run))) / 3600
    assert mine.iloc[0]["core_h"] == pytest.approx(row["core_h_left"] + rest, abs=0.06)


def test_a_preparation_past_its_guess_falls_back_to_the_scheduler(tmp_path):
    cfg = ftconfig.validate_config(ftconfig.load_config("config/config.yaml"))
    _preparation_in_progress(tmp_path, 1.9e-7, 0.64)  # past the guess 0.63 and not jammed yet
    row = status.preparations_in_progress(tmp_path, cfg).iloc[0]
    params = ftconfig.prepare_parameters(cfg, ftconfig.sample_table(cfg)[WIDE])
    assert row["steps_left_basis"] == "scheduler"
    assert row["steps_left"] == pytest.approx(max(0.0, job_resources.stage_steps("prepare", params) - 300_000), abs=1)
    (tmp_path / "samples" / WIDE / "prepared.json").write_text("{}")  # prepared: nothing in progress
    assert status.preparations_in_progress(tmp_path, cfg).empty


def test_stages_without_a_measured_cost_are_projected_at_this_machines_speed(tmp_path):
    """A shear measured at 3.0 ms a step where the scheduler expects E ms: this machine is 3.0/E of the
    reference, and every stage not begun (and a preparation in progress without a CPU record) is projected
    at that fraction of its estimate; the measured shear keeps its own projection."""
    cfg = ftconfig.validate_config(ftconfig.load_config("config/config.yaml"))
    _shear_in_progress(tmp_path, False)
    _preparation_in_progress(tmp_path, 1.9e-7, 0.57)
    (tmp_path / "samples" / WIDE / "prepare_work" / "pass1" / "prepare.log.cpu.json").unlink()  # estimated
    progress, preparing = status.shears_in_progress(tmp_path, cfg), status.preparations_in_progress(tmp_path, cfg)
    params = ftconfig.shear_parameters(cfg, ftconfig.run_table(cfg)[RUN])
    estimate_ms = 1e3 * job_resources.expected_seconds("shear", params) / job_resources.stage_steps("shear", params)
    factors = status.machine_factors(progress, preparing)  # the preparation is not measured: not in them
    # from the unrounded costs, not the 2-decimal ms columns (which are 1 % off at an estimate of ~1 ms)
    assert factors == pytest.approx({"shear": 3.0 / estimate_ms, "all": 3.0 / estimate_ms}, rel=1e-4)
    assert progress.iloc[0]["cost_vs_estimate"] == pytest.approx(3.0 / estimate_ms, rel=1e-4)
    factor = factors["shear"]
    assert status.machine_factors(pd.DataFrame(), None) == {}

    plain = status.work_left(tmp_path, cfg, progress, preparing).set_index("run")["core_h"]
    scaled = status.work_left(tmp_path, cfg, progress, preparing, factors).set_index("run")["core_h"]
    assert scaled[RUN] == pytest.approx(plain[RUN], abs=0.06)  # its compress is small; its shear is measured
    unbegun = "hertz-wide-loose-dry-sstar0.001-seed1"  # prepare, compress, shear: all estimates
    assert scaled[unbegun] == pytest.approx(factor * plain[unbegun], abs=0.06)
    wide = next(r for r in scaled.index if r.startswith("hooke-wide-dense"))
    assert scaled[wide] == pytest.approx(factor * plain[wide], abs=0.06)
    # a stage that has its own measured factor takes it, not the shear's
    own = status.work_left(tmp_path, cfg, progress, preparing, {"shear": factor, "prepare": 1.0, "all": factor})
    prep = preparing.iloc[0]["core_h_left"]
    assert own.set_index("run")["core_h"][wide] == pytest.approx(prep + factor * (plain[wide] - prep), abs=0.06)


def test_work_left_counts_the_retention_states_once(tmp_path):
    """studies.retention adds its wettings to the work left: each state not wetted once, none of those a run
    shears (they are counted in the run's row), with the compression shared with the runs not again."""
    cfg = ftconfig.load_config("config/config.yaml", "config/beyond.yaml")
    left = status.work_left(tmp_path, cfg, pd.DataFrame())
    retention = left[left["run"].str.endswith("(retention)")]
    run_states = {r.state.state_id for r in ftconfig.run_table(cfg).values()}
    expected = {s.state_id for s in ftconfig.retention_states(cfg)} - run_states
    assert {r.removesuffix(" (retention)") for r in retention["run"]} == expected
    assert set(retention["left"]) == {"wet"}  # every compression is a run's, counted there
    wet_hours = job_resources.expected_seconds("wet", ftconfig.wet_parameters(
        cfg, ftconfig.state_table(cfg)[sorted(expected)[0]])) / 3600
    assert retention["core_h"].iloc[0] == pytest.approx(round(wet_hours, 2))


def test_finished_wettings_set_the_cost_of_the_wettings_to_come(tmp_path):
    """A wetting is never seen in progress: its CPU records (the wet run and the to_data pass) after it finished
    are this machine's wet cost. Two wettings at 100 and 140 CPU s give the factor of their median over the
    scheduler's estimate; every retention wetting still to do is projected at it; one without a record, and
    the shear's own factor ("all"), are untouched by them."""
    cfg = ftconfig.validate_config(ftconfig.load_config("config/config.yaml", "config/beyond.yaml"))
    states = [s for s in ftconfig.retention_states(cfg)]
    for state, cpu in zip(states[:3], (100.0, 140.0, None)):
        work = tmp_path / "states" / state.state_id / "wet_work"
        work.mkdir(parents=True)
        (work.parent / "wetted.json").write_text("{}")
        if cpu is not None:
            (work / "compress_wet.log.cpu.json").write_text(json.dumps({"pid": 1, "wall_s": cpu, "cpu_s": cpu - 0.5}))
            (work / "to_data.log.cpu.json").write_text(json.dumps({"pid": 2, "wall_s": 0.6, "cpu_s": 0.5}))
    finished = status.finished_wettings(tmp_path, cfg)
    assert list(finished["state"]) == [s.state_id for s in states[:2]]
    estimate = job_resources.expected_seconds("wet", ftconfig.wet_parameters(cfg, states[0]))
    assert list(finished["cpu_s"]) == [100.0, 140.0]
    factors = status.study_factors(tmp_path, cfg, pd.DataFrame(), None)
    assert factors == pytest.approx({"wet": 120.0 / estimate}, rel=1e-3)  # no shear measured: no "all"
    left = status.work_left(tmp_path, cfg, pd.DataFrame(), None, factors).set_index("run")
    todo = f"{states[3].state_id} (retention)"
    assert left.loc[todo, "core_h"] == pytest.approx(round(120.0 / 3600, 2))
    assert f"{states[2].state_id} (retention)" not in left.index  # wetted: nothing left, record or not


def test_a_compression_and_a_wetting_under_way_are_shown_from_their_progress_files(tmp_path):
    config = ftconfig.validate_config(ftconfig.load_config(REPO / "config" / "config.yaml"))
    compressed = "hertz-narrow-dense-seed1-p10kPa"
    wetted = next(sid for sid, s in ftconfig.state_table(config).items() if s.suction_kpa is not None)
    work = Path(layout.compressed_summary(tmp_path, compressed)).parent / "compress_work"
    work.mkdir(parents=True)
    # two passes; the newest line counts (mean wall stress (1 + 2 + 3) / 3 MPa)
    (work / "progress.txt").write_text("step=500 sxx=1 syy=1 szz=1 ufr=0.5 coord=1 voidratio=0.9\n"
                                       "step=1000 sxx=1e6 syy=2e6 szz=3e6 ufr=0.002 coord=4.25 voidratio=0.68\n")
    for tag, cpu_s in ((0, 60.0), (1, 30.0)):
        (work / f"compress_{tag}.log").write_text("")
        (work / f"compress_{tag}.log.cpu.json").write_text(json.dumps({"pid": 1, "wall_s": 99, "cpu_s": cpu_s}))
    wet_work = Path(layout.wetted_summary(tmp_path, wetted)).parent / "wet_work"
    wet_work.mkdir(parents=True)
    (wet_work / "progress.txt").write_text("step=20 sxx=1e4 syy=1e4 szz=1e4 ufr=0.1 coord=4 voidratio=0.7\n")
    table = status.servo_stages_in_progress(tmp_path, config).set_index("state")
    row = table.loc[compressed]
    assert (row["stage"], row["passes"], row["step"]) == ("compress", 2, 1000)
    assert row["stress_pa"] == pytest.approx(2e6) and row["e"] == 0.68 and row["Z"] == 4.25
    assert row["cpu_min"] == pytest.approx(1.5)
    assert table.loc[wetted, "stage"] == "wet" and table.loc[wetted, "step"] == 20
    assert table.loc[wetted, "cpu_min"] is None or math.isnan(table.loc[wetted, "cpu_min"])
    # a finished one is not under way
    Path(layout.compressed_summary(tmp_path, compressed)).write_text("{}")
    assert compressed not in set(status.servo_stages_in_progress(tmp_path, config)["state"])


def test_brief_prints_only_what_runs_and_what_is_left(tmp_path, capsys):
    _shear_in_progress(tmp_path, step_change=False)
    assert status.main([str(tmp_path), "--config", str(REPO / "config" / "config.yaml")]) == 0
    full = capsys.readouterr().out
    assert status.main([str(tmp_path), "--brief", "--config", str(REPO / "config" / "config.yaml")]) == 0
    brief = capsys.readouterr().out
    for title in ("Prepared samples", "Compressed and wetted states", "Finished shears"):
        assert f"== {title}" in full and title not in brief
    for title in ("Preparations in progress", "Compressions and wettings in progress", "Shears in progress",
                  "Work left"):
        assert f"== {title}" in brief
    assert RUN in brief and "total left:" in brief
