"""What a scheduler must know about each job of the workflow: MPI ranks, memory and a time limit.

One function, :func:`job_resources`, used by every rule (workflow/rules/common.smk) and so by every
executor: the local one ignores the runtime, SLURM's turns it into ``sbatch -t``. The estimates come from
the run's size (particles from the RVE edge and the PSD) and stage (steps from the time step and the
strain path), times the costs measured on the full-size runs of the study (docs/results/*/status.md,
bench/bench_protocol.py, bench/bench_capillary.py); README.md, "Running on a cluster", tabulates them.

A time limit that is too short kills the job, one that is too long only makes it wait longer in the
queue: the limit is ``RUNTIME_MARGIN`` times the estimate, times Snakemake's attempt number (a retried
job gets twice the time, and a killed shear resumes from its last checkpoint).
"""

from __future__ import annotations

import math

from ftmodes.protocol import numerics

# Solid fraction bound for the particle count (dense jammed packings are 0.60-0.64).
SOLID_FRACTION_MAX = 0.65

# Seconds per particle and time step on one core, per stage: the largest measured full-size cost of
# each stage (docs/results/2026-12-16-hertz-dry/status.md: prepare 2.2-2.9e-7, compress 2.6-3.0e-7, wet
# 1.8-2.3e-6 including the table build and the to_data pass). The shear's 4.0e-7 is the largest CPU record
# of the full-size dry shears (3.3-3.9e-7: Hooke wide loose pf0.1, Hooke narrow loose, Hertz wide loose
# pf0.3; docs/results/2026-12-25-wide-loose/summary.csv, core_hours_basis "record"), rounded up; the 10 kPa
# steps of 3.0-3.7 ms at 9431 particles are 3.2-3.9e-7.
COST_S_PER_PARTICLE_STEP = {"prepare": 2.9e-7, "compress": 3.0e-7, "wet": 2.3e-6, "shear": 4.0e-7}
# a wet step costs 1.25-1.36 dry ones (bench/bench_capillary.py, envs/liggghts/README.md)
WET_STEP_FACTOR = 1.36

# Preparation steps: 1.31e5 + 2.48e-4 s / dt goes through the measured 265 100 (Hertz narrow dense, dt 1.84 ns)
# and 1 265 000 (Hooke narrow dense, dt 0.22 ns); rounded up to 1.5e5 + 2.5e-4 s / dt it predicts 394 000 for
# Hertz wide dense (measured 352 000).
PREPARE_STEPS_FIXED = 1.5e5
PREPARE_TIME_S = 2.5e-4
# Compression steps: the most measured (Hertz narrow loose at 10 kPa, 180 500).
COMPRESS_STEPS = 2.0e5
# Shear: the adaptive rate averages this fraction of the inertial-number cap; the lowest measured per stress
# kind under today's protocol (the twelve runs and the wide loose re-runs, docs/results/2026-12-25-wide-loose/),
# rounded down: Hertz sigma* 0.522-0.656 (Hertz narrow dense the lowest, 175 922 steps to 30 %), Hooke sigma*
# 0.892-1.03 at its own shear step (Hooke narrow loose, 243 448 steps); the 10 kPa runs, about a fifth of the
# cap (0.201-0.206: 7.9-8.1e6 steps, docs/protocol.md "The 10 kPa chain"). The earlier sigma* fractions (0.115,
# Hertz wide dense with eq 15's first-guess stress; 0.145, Hooke narrow dense at the other stages' step) gave
# 4.5-7.1x the steps today's runs take.
SHEAR_CAP_FRACTION = {("dimensionless", "hertz"): 0.50, ("dimensionless", "hooke"): 0.85,
                      ("absolute", "hertz"): 0.185, ("absolute", "hooke"): 0.185}
# A wet shear runs nearer the cap: the two full-size wet 10 kPa shears at s = 20 kPa took 3 669 359 and
# 3 631 480 steps to 30 % (2026-12-22), 0.444 and 0.449 of the cap, where their dry twins took 7.9-8.1e6;
# the bridges' pull damps the unbalanced force that limits the dry rate. The lowest, rounded down, is kept.
WET_SHEAR_CAP_FRACTION = {("absolute", "hertz"): 0.44}
# Parallel efficiency for several ranks: measured on 2 (bench/bench_mpi_shear.py, full-size Hertz narrow
# dense 10 kPa shear on idle cores: speedup 1.53); more ranks are assumed to do no worse.
PARALLEL_EFFICIENCY = 0.77
RUNTIME_MARGIN = 2.0
MIN_RUNTIME_MIN = 10

# Memory: LIGGGHTS' baseline and per-particle share (atoms, neighbour lists, contact history, capillary
# table), the Python driver's, and for the analysis the float64 rows of every contact snapshot (a wet
# packing lists ~4 pairs per particle: 35 225 bridges for 9431 particles) held a few times over.
LIGGGHTS_BASE_MB = 150
LIGGGHTS_MB_PER_PARTICLE = 0.02
PYTHON_DRIVER_MB = 400
ROWS_PER_PARTICLE = 4.0
CONTACT_COLUMNS = 22
ANALYSIS_COPIES = 4
PYTHON_STAGE_MB = {"convert": 1000, "analyse": 1500, "aggregate": 2000, "report": 3000}
PYTHON_STAGE_MIN = {"convert": 20, "analyse": 30, "aggregate": 30, "report": 60}

LIGGGHTS_STAGES = ("prepare", "compress", "wet", "shear")


def particle_count(params: dict) -> int:
    """Upper bound on the particles of a run: the RVE at SOLID_FRACTION_MAX over the PSD's mean volume
    (uniform by weight: number density ∝ d⁻³ between the ratios, so ⟨d³⟩ = (b − a) / ((a⁻² − b⁻²) / 2))."""
    a, b = float(params["psd_min_ratio"]), float(params["psd_max_ratio"])
    mean_d3 = a ** 3 if b <= a else (b - a) / (0.5 * (a ** -2 - b ** -2))
    edge = float(params["rve_edge_diameters"])
    return int(math.ceil(SOLID_FRACTION_MAX * edge ** 3 / (math.pi / 6.0 * mean_d3)))


def _shear_stress(params: dict) -> float:
    if params["stress_kind"] == "absolute":
        return 1e3 * float(params["stress_value"])
    if params["contact_model"] == "hooke":
        return numerics.hooke_stress(float(params["stress_value"]), params)
    return numerics.hertz_stress_guess(float(params["stress_value"]), params)


def stage_steps(stage: str, params: dict) -> float:
    """Estimated time steps of one LIGGGHTS stage."""
    dt = numerics.time_step(params)
    if stage == "prepare":
        return PREPARE_STEPS_FIXED + PREPARE_TIME_S / dt
    if stage == "compress":
        return COMPRESS_STEPS
    if stage == "wet":
        wet = params["numerics"]["wet"]
        return max(float(wet["min_steps"]), 2e4) + params["numerics"]["compress"]["undamped_hold_steps"]
    if stage == "shear":
        if params["contact_model"] == "hooke":  # the Hooke shear has a step of its own
            dt = numerics.hooke_shear_time_step(params)["dt"]
        cap_per_step = numerics.inertial_rate(params["numerics"]["shear"]["inertial_number_max"],
                                              _shear_stress(params), params) * dt
        kind = (params["stress_kind"], params["contact_model"])
        wet = params.get("suction_kpa") is not None and kind in WET_SHEAR_CAP_FRACTION
        fraction = (WET_SHEAR_CAP_FRACTION if wet else SHEAR_CAP_FRACTION)[kind]
        return float(params["shear"]["target_axial_strain"]) / (fraction * cap_per_step)
    raise ValueError(f"no step estimate for stage '{stage}'")


def expected_seconds(stage: str, params: dict, ranks: int = 1) -> float:
    """Expected wall time of one LIGGGHTS stage on ``ranks`` MPI ranks of free cores."""
    cost = COST_S_PER_PARTICLE_STEP[stage]
    if stage == "shear" and params.get("suction_kpa") is not None:
        cost *= WET_STEP_FACTOR
    serial = cost * particle_count(params) * stage_steps(stage, params)
    return serial if ranks <= 1 else serial / (ranks * PARALLEL_EFFICIENCY)


def _snapshot_mb(params: dict) -> float:
    rows = ROWS_PER_PARTICLE * particle_count(params) * len(params["shear"]["snapshot_strains"])
    return rows * CONTACT_COLUMNS * 8 / 2 ** 20


def job_resources(stage: str, params: dict | None = None, ranks: int = 1, attempt: int = 1) -> dict:
    """Resources of one job: ``runtime`` (minutes, the time limit), ``mem_mb`` (the whole job), ``tasks``
    (MPI ranks) and ``cpus_per_task`` (1: the ranks are the parallelism; LIGGGHTS is not threaded).

    ``stage``: prepare, compress, wet, shear (``params``: the rule's stage parameters) or convert, analyse
    (``params``: the run's shear parameters), aggregate, report.
    """
    ranks, attempt = max(1, int(ranks)), max(1, int(attempt))
    if stage in LIGGGHTS_STAGES:
        minutes = RUNTIME_MARGIN * expected_seconds(stage, params, ranks) / 60.0
        n = particle_count(params)
        mem = PYTHON_DRIVER_MB + ranks * LIGGGHTS_BASE_MB + LIGGGHTS_MB_PER_PARTICLE * n
    elif stage in ("convert", "analyse"):
        minutes = PYTHON_STAGE_MIN[stage]
        mem = PYTHON_STAGE_MB[stage] + ANALYSIS_COPIES * _snapshot_mb(params)
    elif stage in PYTHON_STAGE_MB:
        minutes, mem = PYTHON_STAGE_MIN[stage], PYTHON_STAGE_MB[stage]
    else:
        raise ValueError(f"no resource estimate for stage '{stage}'")
    return {"runtime": int(math.ceil(max(MIN_RUNTIME_MIN, minutes) * attempt)),
            "mem_mb": int(math.ceil(mem)), "tasks": ranks, "cpus_per_task": 1}


def job_priorities(config: dict) -> dict[str, dict[str, int]]:
    """Each job's scheduling priority (Snakemake's ``priority``, higher first), by stage and then by the rule's
    wildcard (sample, compressed state, wetted state, run id).

    A LIGGGHTS job's priority is its expected seconds plus those of the longest chain of LIGGGHTS jobs that
    waits on it (prepare, compress, wet, shear): on fewer cores than ready jobs the longest chains start first
    (list scheduling by critical path), so that the last hours of a study are not one long chain on one core
    while the others idle (a Hooke wide preparation left to the end adds its whole chain to the study's
    wall time). On a cluster with a core per job it changes nothing. The Python stages of a finished job
    (convert, analyse, the retention look: ``retention``, by wetted state) come before every LIGGGHTS job:
    they take seconds to minutes and make what a running study shows, run by run. The other rules (the
    solver build, the aggregate and the report, which wait on every run) keep Snakemake's 0.
    """
    from ftmodes import config as ftconfig  # the config imports nothing of this module; only this needs it

    runs = ftconfig.run_table(config)
    wet_states = {sid: s for sid, s in ftconfig.state_table(config).items() if s.suction_kpa is not None}
    compressed = ftconfig.compressed_table(config)
    samples = ftconfig.sample_table(config)

    def seconds(stage: str, params: dict) -> int:
        return int(math.ceil(expected_seconds(stage, params)))

    shear = {rid: seconds("shear", ftconfig.shear_parameters(config, run)) for rid, run in runs.items()}
    wet = {}
    for sid, state in wet_states.items():
        after = [shear[rid] for rid, run in runs.items() if run.state.state_id == sid]
        wet[sid] = seconds("wet", ftconfig.wet_parameters(config, state)) + max(after, default=0)
    compress = {}
    for cid, state in compressed.items():
        after = [shear[rid] for rid, run in runs.items() if run.state.state_id == cid]
        after += [wet[sid] for sid, s in wet_states.items() if s.compressed_id == cid]
        compress[cid] = seconds("compress", ftconfig.compress_parameters(config, state)) + max(after, default=0)
    prepare = {}
    for sample_id, sample in samples.items():
        after = [compress[cid] for cid, s in compressed.items() if s.sample.sample_id == sample_id]
        prepare[sample_id] = seconds("prepare", ftconfig.prepare_parameters(config, sample)) + max(after, default=0)
    first = 1 + max([*prepare.values(), *compress.values(), 0])
    retention = {s.state_id for s in ftconfig.retention_states(config)}
    return {"prepare": prepare, "compress": compress, "wet": wet, "shear": shear,
            "convert": dict.fromkeys(runs, first), "analyse": dict.fromkeys(runs, first),
            "retention": dict.fromkeys(retention, first)}
