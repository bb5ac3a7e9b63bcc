"""ftmodes.job_resources against the measured full-size runs (docs/results/2026-12-25-wide-loose/summary.csv,
the samples' prepared.json): the estimates a scheduler gets must bound what the study's runs took, without
being far off."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ftmodes import config as ftconfig
from ftmodes.job_resources import expected_seconds, job_priorities, job_resources, particle_count, stage_steps

CONFIG = ftconfig.load_config(Path(__file__).resolve().parents[1] / "config" / "config.yaml")
BEYOND = Path(__file__).resolve().parents[1] / "config" / "beyond.yaml"
RUNS = ftconfig.run_table(ftconfig.load_config(Path(__file__).resolve().parents[1] / "config" / "config.yaml",
                                               BEYOND))


def params_of(run_id: str, stage: str) -> dict:
    run = RUNS[run_id]
    s = run.state
    config = ftconfig.load_config(Path(__file__).resolve().parents[1] / "config" / "config.yaml", BEYOND)
    if stage == "shear":
        return ftconfig.shear_parameters(config, run)
    params = {**ftconfig.sample_parameters(config, s.sample), "run": run.describe(), "stress_kind": s.stress_kind,
              "stress_value": s.stress_value}
    return ftconfig.for_stage(params, stage)


# measured under today's protocol: (particles, preparation steps, shear steps, shear CPU minutes where the
# run's CPU was recorded: core_hours_basis "record"; the others ran partly before CPU records, or shared
# their cores, and their wall time is not a CPU cost)
MEASURED = {
    "hertz-narrow-dense-dry-sstar0.001-seed1": (9431, 265100, 175922, None),
    "hertz-narrow-loose-dry-sstar0.001-seed1": (8959, 121400, 157865, None),
    "hertz-wide-dense-dry-sstar0.001-seed1": (17139, 343100, 280780, None),
    "hertz-wide-loose-dry-sstar0.001-seed1": (16356, 172700, 251855, None),
    "hertz-wide-loose-pf0.3-dry-sstar0.001-seed1": (16356, 196900, 269317, 28.9),
    "hooke-narrow-dense-dry-sstar0.001-seed1": (9431, 1265000, 220922, None),
    "hooke-narrow-loose-dry-sstar0.001-seed1": (8959, 800700, 243448, 13.9),
    "hooke-wide-dense-dry-sstar0.001-seed1": (17139, 2665900, 523938, None),
    "hooke-wide-loose-pf0.1-dry-sstar0.001-seed1": (16356, 2453400, 508971, 45.6),
    "hertz-narrow-dense-dry-p10kPa-seed1": (9431, 265100, 7907581, None),
    "hertz-narrow-loose-wet-s20kPa-p10kPa-seed1": (8959, 121400, 3631480, None),
    "hertz-narrow-dense-wet-s50kPa-p10kPa-seed1": (9431, 265100, 3209996, 232.7),
}


@pytest.mark.parametrize("run_id", sorted(MEASURED))
def test_estimates_bound_the_measured_runs(run_id):
    particles, prep_steps, shear_steps, shear_cpu_min = MEASURED[run_id]
    shear = params_of(run_id, "shear")
    n = particle_count(shear)
    assert particles <= n <= 1.15 * particles
    assert prep_steps <= 1.1 * stage_steps("prepare", params_of(run_id, "prepare"))
    # the steps within the estimate, and not far below it (the fractions are the lowest measured)
    assert shear_steps <= 1.01 * stage_steps("shear", shear) <= 2.5 * shear_steps
    if shear_cpu_min is not None:  # the time limit holds the measured CPU twice over at least
        assert 2 * shear_cpu_min <= job_resources("shear", shear)["runtime"]


def test_fitted_preparation_and_shear_steps_are_close():
    # In-sample: these runs are the points the constants of ftmodes.job_resources were fitted to (the
    # preparation's two, rounded up; the shear fractions' lowest measured runs, rounded down), so these checks
    # only hold the constants and formulas to the measurements they came from (a changed constant, dt or cap
    # fails), they do not test the model. The out-of-sample check is the Hertz wide dense preparation below, and
    # the bounds of test_estimates_bound_the_measured_runs on the runs not fitted.
    assert stage_steps("prepare", params_of("hertz-narrow-dense-dry-sstar0.001-seed1", "prepare")) == pytest.approx(265100, rel=0.1)
    assert stage_steps("prepare", params_of("hooke-narrow-dense-dry-sstar0.001-seed1", "prepare")) == pytest.approx(1265000, rel=0.1)
    assert stage_steps("shear", params_of("hertz-narrow-dense-dry-sstar0.001-seed1", "shear")) == pytest.approx(175922, rel=0.05)
    assert stage_steps("shear", params_of("hooke-narrow-loose-dry-sstar0.001-seed1", "shear")) == pytest.approx(243448, rel=0.06)
    # Out of sample: the preparation fit's prediction for a run not in it (394 000 against the measured
    # 343 100: the rounding up of the fit is the 15 %)
    assert stage_steps("prepare", params_of("hertz-wide-dense-dry-sstar0.001-seed1", "prepare")) == pytest.approx(343100, rel=0.16)
    # docs/protocol.md, "The 10 kPa chain": about 8.8e6 steps within the UFR bound (in-sample too: the
    # absolute-stress fraction 0.185 was set from it)
    assert stage_steps("shear", params_of("hertz-narrow-dense-dry-p10kPa-seed1", "shear")) == pytest.approx(8.8e6, rel=0.05)
    # the wet 10 kPa shear's own fraction, from the larger of the two measured wet shears (3 669 359 steps)
    assert stage_steps("shear", params_of("hertz-narrow-dense-wet-s20kPa-p10kPa-seed1", "shear")) == pytest.approx(
        3669359, rel=0.02)


def test_ranks_attempts_and_wet_shear():
    shear = params_of("hertz-narrow-dense-dry-p10kPa-seed1", "shear")
    wet = params_of("hertz-narrow-dense-wet-s20kPa-p10kPa-seed1", "shear")
    one, four = job_resources("shear", shear, 1), job_resources("shear", shear, 4)
    assert four["tasks"] == 4 and four["cpus_per_task"] == 1 and one["tasks"] == 1
    assert four["runtime"] == pytest.approx(one["runtime"] / (4 * 0.77), rel=0.01)
    assert four["mem_mb"] > one["mem_mb"]
    assert job_resources("shear", shear, 4, attempt=2)["runtime"] == pytest.approx(2 * four["runtime"], abs=1)
    # a wet step costs 1.36 dry ones, and the wet shear takes 0.185 / 0.44 of the dry one's steps
    assert expected_seconds("shear", wet) == pytest.approx(1.36 * 0.185 / 0.44 * expected_seconds("shear", shear))
    assert job_resources("analyse", shear)["mem_mb"] > job_resources("analyse", params_of(
        "hertz-narrow-dense-dry-p10kPa-seed1", "shear") | {"rve_edge_diameters": 6})["mem_mb"]
    with pytest.raises(ValueError, match="no resource estimate"):
        job_resources("nonsense", shear)


def test_priorities_are_the_longest_chain_of_expected_seconds_after_each_job():
    # a second route to the critical path: each run's own chain (prepare, compress, wet, shear) summed from
    # the stage estimates, the job's priority the longest chain through it from the job on
    config = ftconfig.validate_config(ftconfig.load_config(
        Path(__file__).resolve().parents[1] / "config" / "config.yaml", BEYOND))
    priorities = job_priorities(config)

    def cost(stage, params):
        return math.ceil(expected_seconds(stage, params))

    through = {stage: {} for stage in ("prepare", "compress", "wet", "shear")}
    for run_id, run in ftconfig.run_table(config).items():
        s = run.state
        shear = cost("shear", ftconfig.shear_parameters(config, run))
        wet = cost("wet", ftconfig.wet_parameters(config, s)) if s.suction_kpa is not None else 0
        dry = ftconfig.compressed_table(config)[s.compressed_id]
        compress = cost("compress", ftconfig.compress_parameters(config, dry))
        prepare = cost("prepare", ftconfig.prepare_parameters(config, s.sample))
        chain = {"shear": (run_id, shear), "wet": (s.state_id, wet + shear) if wet else None,
                 "compress": (s.compressed_id, compress + wet + shear),
                 "prepare": (s.sample.sample_id, prepare + compress + wet + shear)}
        for stage, entry in chain.items():
            if entry is not None:
                through[stage][entry[0]] = max(through[stage].get(entry[0], 0), entry[1])
    for stage, expected in through.items():
        for item, seconds in expected.items():
            assert priorities[stage][item] == seconds, (stage, item)
    # the retention curve's wettings end a chain of their own (no shear after them)
    for state in ftconfig.retention_states(config):
        if state.state_id not in through["wet"]:
            assert priorities["wet"][state.state_id] == cost("wet", ftconfig.wet_parameters(config, state))
    # the longest chain of the study is a 10 kPa one: its dry shear's 7.9-8.1e6 steps under the UFR bound at
    # 3.0-3.7 ms are ≈ 7 core-hours alone, a Hooke wide chain's 2.3-2.7e6 preparation steps and 0.5-0.8
    # core-hours of shear ≈ 4; in the quick profile, whose 10 kPa shears are short, a Hooke wide one (its
    # step is the smallest sphere's)
    assert max(priorities["prepare"], key=priorities["prepare"].get) in {"hertz-narrow-dense-seed1",
                                                                         "hertz-narrow-loose-seed1"}
    quick = job_priorities(ftconfig.validate_config(ftconfig.load_config(
        Path(__file__).resolve().parents[1] / "config" / "config.yaml",
        Path(__file__).resolve().parents[1] / "config" / "quick.yaml")))
    assert max(quick["prepare"], key=quick["prepare"].get).startswith("hooke-wide")
    # a finished job's Python stages come before every LIGGGHTS job
    liggghts = max(v for stage in ("prepare", "compress", "wet", "shear") for v in priorities[stage].values())
    for stage in ("convert", "analyse", "retention"):
        assert priorities[stage] and min(priorities[stage].values()) > liggghts
