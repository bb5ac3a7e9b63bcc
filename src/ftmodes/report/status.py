"""What a results folder holds so far: prepared samples, compressed/wetted states, shears in progress
with their rate and what is left, finished shears.

    python -m ftmodes.report.status results [--markdown] [--brief] [--config config/config.yaml]
    python -m ftmodes.report.status results --watch [SECONDS]   # follow the running stages (ftmodes.report.watch)

For a study that runs in chunks (Snakemake resumes), this prints the numbers already computed: void ratios
after preparation (paper: narrow dense 0.63, loose 0.73; wide 0.54 / 0.63), compression and wetting states,
and per finished shear the strain reached, q/p at peak and at the end, the final void ratio and the lateral
stress deviation from σ3 (raw maximum, 95th percentile and after a 20-check moving average). For each
compression or wetting under way: its servo's newest step, mean wall stress, UFR, void ratio and
coordination, and its CPU so far (these stages are not checkpointed: a stopped one starts again).

For each shear in progress: the strain of its newest row and checkpoint, the recent rate (shear steps per
percent of axial strain over the last ``RECENT_STRAIN``, at its current step), the cost of a step measured
in its newest LIGGGHTS log on this machine, as CPU time (or, without one, ``ftmodes.job_resources``'
estimate), and from
them core-hours per percent and to the target strain. For each radius-expansion preparation in progress:
its pass and checkpoint step, the solid fraction there, its recent growth and the steps (and core-hours)
to the solid-fraction guess at that growth. Then the runs of the config not finished yet, each
with its projected core-hours (measured rates where a shear runs, the scheduler's estimates otherwise), and
the total: how long the study still needs on one core.
"""

from __future__ import annotations

import argparse
import glob
import json
from pathlib import Path

import numpy as np
import pandas as pd

import re

from ftmodes import config as ftconfig
from ftmodes import job_resources, layout, paper, solver
from ftmodes.config import schema_default
from ftmodes.io.dumps import DumpFormatError, read_macro
from ftmodes.protocol.checkpoint import latest_checkpoint
from ftmodes.protocol.runner import parse_keyvalues
from ftmodes.protocol.shear import step_history

# the strain over which the recent rate of a shear in progress is measured
RECENT_STRAIN = 0.005
# LIGGGHTS' line after every run command: wall time and steps of that run
LOOP_LINE = re.compile(r"^Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps")



def _found(pattern: str) -> list[Path]:
    return sorted(Path(p) for p in glob.glob(pattern))


def samples(results: Path) -> pd.DataFrame:
    rows = []
    for path in _found(layout.prepared_summary(results, "*")):
        s = json.loads(path.read_text())
        sample = layout.parse_sample_id(path.parent.name)
        psd, density = sample["psd"], sample["density"]
        rows.append({"sample": path.parent.name, "n_particles": s["n_particles"],
                     "edge_d": round(s["edge_diameters"], 2), "prep_friction": s["prep_friction"],
                     "e_prepared": round(s["void_ratio"], 3),
                     "e_interior": round(s["void_ratio_interior"], 3) if "void_ratio_interior" in s else None,
                     "e_paper": paper.PREP_VOID_RATIO.get((psd, density)),
                     "steps": s["steps"], "wall_min": round(s["wall_time_s"] / 60, 1)})
    return pd.DataFrame(rows)


def states(results: Path) -> pd.DataFrame:
    rows = []
    for pattern in (layout.compressed_summary(results, "*"), layout.wetted_summary(results, "*")):
        for path in _found(pattern):
            s = json.loads(path.read_text())
            rows.append({"state": path.parent.name, "stage": s["stage"],
                         "stress_pa": float(np.mean(s["stresses_pa"])), "max_stress_dev": s["max_stress_deviation"],
                         "e": round(s["void_ratio"], 4), "Z": round(s["coordination_number"], 2),
                         "S_r": s.get("degree_of_saturation"), "n_bridges": s.get("n_bridges"),
                         "ufr": s.get("ufr"),
                         # steps of the undamped hold (None: made before it existed, or no damping)
                         "undamped_steps": s.get("undamped_steps"),
                         "steps": s["steps"], "wall_min": round(s["wall_time_s"] / 60, 1)})
    return pd.DataFrame(rows)


def servo_stages_in_progress(results: Path, config: dict) -> pd.DataFrame:
    """The compressions and wettings of ``config`` under way: where the servo stands from the newest line of
    its work folder's progress file (LIGGGHTS prints it every check), and the CPU its LIGGGHTS runs have had.
    Neither is checkpointed, so a stopped one starts again; this says how far it got. A compression to
    sigma* runs once per iteration on the measured overlap (``passes``)."""
    rows = []
    stages = [("compress", state_id, layout.compressed_summary(results, state_id))
              for state_id in ftconfig.compressed_table(config)]
    stages += [("wet", state_id, layout.wetted_summary(results, state_id))
               for state_id, state in ftconfig.state_table(config).items() if state.suction_kpa is not None]
    for stage, state_id, summary in stages:
        work = Path(layout.work_dir(summary, stage))
        progress = work / "progress.txt"
        if Path(summary).is_file() or not progress.is_file():
            continue
        lines = [line for line in progress.read_text().splitlines() if line.startswith("step=")]
        if not lines:
            continue
        last = parse_keyvalues(lines[-1])
        logs = sorted(work.glob(f"{stage}_*.log"))
        cpu = [solver.read_cpu_seconds(log) for log in logs]
        rows.append({"state": state_id, "stage": stage, "passes": len(logs), "step": int(last["step"]),
                     "stress_pa": float(np.mean([last["sxx"], last["syy"], last["szz"]])),
                     "ufr": last.get("ufr"), "e": round(float(last["voidratio"]), 4),
                     "Z": round(float(last["coord"]), 2),
                     "cpu_min": round(sum(c for c in cpu if c) / 60, 1) if any(cpu) else None})
    return pd.DataFrame(rows)


def shears(results: Path) -> pd.DataFrame:
    rows = []
    for path in _found(layout.shear_snapshots(results, "*")):
        meta = json.loads(path.read_text())
        macro = read_macro(path.parent / "macro.txt")
        sigma3 = meta["sigma3_target_pa"]
        lateral = macro[["sigma2", "sigma3"]] / sigma3 - 1.0
        smooth = macro[["sigma2", "sigma3"]].rolling(20, min_periods=1).mean() / sigma3 - 1.0
        deviation = lateral.abs().max(axis=1)
        rows.append({"run": path.parents[1].name, "strain": round(float(macro["axial_strain"].iloc[-1]), 3),
                     "q_p_peak": round(float(macro["stress_ratio"].max()), 3),
                     "q_p_end": round(float(macro["stress_ratio"].iloc[-20:].mean()), 3),
                     "e_end": round(float(macro["void_ratio"].iloc[-1]), 4),
                     "ev_end": round(float(macro["volumetric_strain"].iloc[-1]), 4),
                     "lat_dev_max": round(float(deviation.max()), 3),
                     "lat_dev_p95": round(float(deviation.quantile(0.95)), 3),
                     "lat_rows_beyond_tol": round(float((deviation > meta.get("lateral_tolerance", schema_default("numerics.shear.lateral_tolerance"))).mean()), 3),
                     "lat_dev_smoothed_max": round(float(smooth.abs().max(axis=1).max()), 3),
                     "lat_dev_interval_mean_max": (round(float(meta["lateral_stress_max_deviation_interval_mean"]), 3)
                                                   if "lateral_stress_max_deviation_interval_mean" in meta else None),
                     "ufr_median": float(macro["ufr"].median()), "paused_fraction": round(float((macro["loading"] == 0).mean()), 2),
                     "steps": meta["steps"], "wall_min": round(meta["wall_time_s_last_session"] / 60, 1),
                     "sessions": meta.get("sessions", 1)})
    return pd.DataFrame(rows)


def measured_step_cost(log: Path | None, last_runs: int = 400) -> tuple[float, int, str] | None:
    """Core-seconds per step of a LIGGGHTS session, the steps it rests on and how it was measured: the CPU
    seconds the session had (its ``.cpu.json``, else the live process) over every step its log reports
    (the same stretch of time); without either, LIGGGHTS' loop times of the newest ``last_runs`` runs x
    ranks (``wall``: wall time, an overestimate on a loaded machine). None without a log or a run."""
    if log is None or not log.is_file():
        return None
    runs = [m for m in (LOOP_LINE.match(line) for line in log.read_text(errors="replace").splitlines()) if m]
    runs = [(float(m[1]), int(m[2]), int(m[3])) for m in runs if int(m[3]) > 0]
    steps = sum(r[2] for r in runs)
    if steps == 0:
        return None
    cpu, how = solver.read_cpu_seconds(log), "cpu record"
    if cpu is None:
        cpu, how = solver.live_cpu_seconds(log), "live process"
    if cpu is not None:
        return cpu / steps, steps, how
    recent = runs[-last_runs:]
    recent_steps = sum(r[2] for r in recent)
    return sum(r[0] * r[1] for r in recent) / recent_steps, recent_steps, "wall"


def _estimated_step_cost(stage: str, params: dict) -> float:
    """The scheduler's core-seconds per step of ``stage`` (ftmodes.job_resources: costs measured on a reference
    machine of the study)."""
    return job_resources.expected_seconds(stage, params) / job_resources.stage_steps(stage, params)


def _step_cost(log: Path | None, stage: str, params: dict) -> tuple[float, str]:
    """Core-seconds per step of ``stage`` and where the number comes from: measured as CPU time in ``log``,
    else the scheduler's estimate (a wall time of unknown load, a session of before CPU records not running
    now, would overstate it: only shown)."""
    measured = measured_step_cost(log)
    if measured is not None and measured[2] != "wall":
        return measured[0], f"measured ({measured[1]} steps, {measured[2]})"
    estimate = _estimated_step_cost(stage, params)
    return estimate, "estimate" if measured is None else \
        f"estimate (its log: {1e3 * measured[0]:.2f} ms wall per step, load unknown)"


def machine_factors(*tables: pd.DataFrame) -> dict[str, float]:
    """This machine against the scheduler's reference: per stage (``prepare``, ``shear``) the median of
    measured / estimated cost per step over the stages in progress whose cost is measured (rows of
    :func:`shears_in_progress` and :func:`preparations_in_progress`), and under ``"all"`` the median over
    all of them. Empty when none is measured. Machines of one kind differ by 3x in this project's records
    (1.4 and 4.5 ms for the same 10 kPa step), so a stage not begun is projected at this machine's speed."""
    ratios: dict[str, list[float]] = {}
    for table in tables:
        if table is None or table.empty or "cost_vs_estimate" not in table:
            continue
        for row in table.to_dict("records"):
            # the ratio of the unrounded costs (the ms columns are rounded for display)
            if str(row["cost_source"]).startswith("measured") and np.isfinite(row["cost_vs_estimate"]):
                ratios.setdefault(row["stage"], []).append(float(row["cost_vs_estimate"]))
    factors = {stage: float(np.median(values)) for stage, values in ratios.items()}
    if ratios:
        factors["all"] = float(np.median([v for values in ratios.values() for v in values]))
    return factors


def finished_wettings(results: Path, config: dict) -> pd.DataFrame:
    """The wettings of ``config`` finished here whose work folder kept its LIGGGHTS runs' CPU records: per
    state, their CPU seconds against the scheduler's estimate. A wetting lasts minutes and is never seen in
    progress, so these are the only measure of this machine's wet cost (the scheduler's wet estimate is a
    time limit with the exact table's build in it, ~5x a wetting's CPU here)."""
    rows = []
    for state_id, state in ftconfig.state_table(config).items():
        summary = Path(layout.wetted_summary(results, state_id))
        if state.suction_kpa is None or not summary.is_file():
            continue
        records = sorted(Path(layout.work_dir(summary, "wet")).glob("*.log.cpu.json"))
        cpu = [solver.read_cpu_seconds(Path(str(r).removesuffix(".cpu.json"))) for r in records]
        if not records or any(c is None for c in cpu):
            continue
        estimate = job_resources.expected_seconds("wet", ftconfig.wet_parameters(config, state))
        rows.append({"state": state_id, "stage": "wet", "cpu_s": round(sum(cpu), 1),
                     "estimate_s": round(estimate, 1), "cost_source": "measured (cpu record)",
                     "cost_vs_estimate": _cost_ratio(sum(cpu), estimate)})
    return pd.DataFrame(rows)


def study_factors(results: Path, config: dict, progress: pd.DataFrame,
                  preparing: pd.DataFrame | None) -> dict[str, float]:
    """:func:`machine_factors` of the stages in progress, with the wet stage's from the finished wettings
    (:func:`finished_wettings`; not in ``"all"``: a wetting is no guide to a shear's cost)."""
    factors = machine_factors(progress, preparing)
    wet = machine_factors(finished_wettings(results, config))
    factors.update({stage: value for stage, value in wet.items() if stage != "all"})
    return factors


def _cost_ratio(cost_s: float, estimate_s: float) -> float:
    """Measured / estimated cost per step from the unrounded costs (4 decimals); NaN without an estimate."""
    return round(cost_s / estimate_s, 4) if estimate_s > 0 else float("nan")


def _in_progress(items: dict, finished, progress) -> pd.DataFrame:
    """The rows ``progress(id, item)`` gives for the items of ``items`` whose ``finished(id)`` file is absent."""
    rows = (progress(key, item) for key, item in items.items() if not Path(finished(key)).is_file())
    return pd.DataFrame([row for row in rows if row is not None])


def _newest_log(work: Path) -> Path | None:
    logs = sorted(work.glob("shear_*.log"), key=lambda p: int(p.stem.split("_")[1]))
    return logs[-1] if logs else None


def shear_progress(results: Path, run_id: str, params: dict) -> dict | None:
    """Where a shear in progress stands and what it still costs, from its checkpoint folder and log."""
    ckdir = Path(layout.checkpoint_dir(results, run_id))
    ck = latest_checkpoint(ckdir) if ckdir.is_dir() else None
    if ck is None:
        return None
    try:
        macro = read_macro(ckdir / "macro.partial", complete_rows_only=True)
    except DumpFormatError:
        return None
    target = float(params["shear"]["target_axial_strain"])
    strain = float(macro["axial_strain"].iloc[-1])
    step_file = ckdir / "time_step.json"
    history = step_history(json.loads(step_file.read_text())) if step_file.is_file() else []
    dt_now = float(history[-1]["dt"]) if history else float("nan")
    # the rate at the current step: rows since the last change of step, else rescaled to it
    since = history[-1]["from_shear_step"] if len(history) > 1 else 0
    recent = macro[macro["axial_strain"] >= strain - RECENT_STRAIN]
    rescale = 1.0
    if len(history) > 1 and (macro["step"] > since).sum() > 10 and \
            float(macro[macro["step"] > since]["axial_strain"].iloc[0]) <= strain - 0.2 * RECENT_STRAIN:
        recent = recent[recent["step"] > since]
    elif len(history) > 1:
        rescale = float(history[-2]["dt"]) / dt_now  # fewer steps per strain at a larger step
    d_strain = float(recent["axial_strain"].iloc[-1] - recent["axial_strain"].iloc[0])
    steps_per_percent = (rescale * float(recent["step"].iloc[-1] - recent["step"].iloc[0]) / (100 * d_strain)
                         if d_strain > 0 else float("nan"))
    cost, source = _step_cost(_newest_log(Path(layout.run_dir(results, run_id)) / "shear" / "work"), "shear", params)
    estimate = _estimated_step_cost("shear", params)
    core_h_per_percent = steps_per_percent * cost / 3600.0
    return {"run": run_id, "strain": round(strain, 5), "checkpoint_strain": round(float(
                macro[macro["step"] <= ck["sstep"] + 0.5]["axial_strain"].iloc[-1]), 5),
            "shear_step": int(ck["sstep"]), "dt_s": dt_now, "steps_per_percent": round(steps_per_percent),
            "ms_per_step": round(1e3 * cost, 2), "cost_source": source, "stage": "shear",
            "estimate_ms_per_step": round(1e3 * estimate, 2), "cost_vs_estimate": _cost_ratio(cost, estimate),
            "core_h_per_percent": round(core_h_per_percent, 3),
            "core_h_to_target": round(max(0.0, target - strain) * 100 * core_h_per_percent, 2)}


# the stretch of a radius-expansion pass's growth log over which its recent growth rate is measured
RECENT_PREPARE_STEPS = 200_000


def preparation_progress(results: Path, sample_id: str, params: dict) -> dict | None:
    """Where a radius-expansion preparation in progress stands and what it still costs: its running pass's
    newest checkpoint, the solid fraction there and its growth (d ln(phi) per 100 000 steps, jam checks and
    their relaxations included) over the last ``RECENT_PREPARE_STEPS``, and the steps to the solid-fraction
    guess N was chosen from (the protocol's expected jamming fraction) at that rate. None if no pass has a
    checkpoint (or every pass finished: the settle is all that is left)."""
    from ftmodes.protocol import prepare

    passes = prepare.pass_dirs(Path(layout.work_dir(layout.prepared_summary(results, sample_id), "prepare")))
    running = next(((i, p) for i, p in enumerate(passes, 1) if not (p / "pass.json").is_file()), None)
    ck = prepare.latest_pass_checkpoint(running[1]) if running else None
    if ck is None:
        return None
    index, folder = running
    step = int(ck["sstep"])
    rows = [r for r in prepare.growth_log(folder) if r["step"] <= step and "candidate" not in r]
    edge = float(params["rve_edge_diameters"]) * float(params["material"]["mean_diameter_m"])
    phi = rows[-1]["vsolid"] / edge ** 3 if rows else float("nan")
    recent = [r for r in rows if r["step"] >= step - RECENT_PREPARE_STEPS]
    rate = (1e5 * np.log(recent[-1]["vsolid"] / recent[0]["vsolid"]) / (recent[-1]["step"] - recent[0]["step"])
            if len(recent) > 1 and recent[-1]["step"] > recent[0]["step"] else float("nan"))
    guess = prepare.first_solid_fraction_guess(params)
    cost, source = _step_cost(folder / "prepare.log", "prepare", params)
    estimate = _estimated_step_cost("prepare", params)
    if rate > 0 and phi < guess:
        steps_left, basis = 1e5 * np.log(guess / phi) / rate, "to the guess at its rate"
    else:  # not growing (or past the guess): the scheduler's steps of a pass, less those done
        steps_left, basis = max(0.0, job_resources.stage_steps("prepare", params) - step), "scheduler"
    return {"sample": sample_id, "pass": index, "step": step, "solid_fraction": round(phi, 4),
            "solid_fraction_guess": round(guess, 4), "dlnphi_per_100k_steps": round(rate, 4),
            "steps_left": int(round(steps_left)), "steps_left_basis": basis, "ms_per_step": round(1e3 * cost, 2),
            "cost_source": source, "stage": "prepare",
            "estimate_ms_per_step": round(1e3 * estimate, 2), "cost_vs_estimate": _cost_ratio(cost, estimate),
            "core_h_left": round(steps_left * cost / 3600.0, 2)}


def preparations_in_progress(results: Path, config: dict) -> pd.DataFrame:
    return _in_progress(ftconfig.sample_table(config), lambda sid: layout.prepared_summary(results, sid),
                        lambda sid, sample: preparation_progress(results, sid, ftconfig.prepare_parameters(config, sample)))


def shears_in_progress(results: Path, config: dict) -> pd.DataFrame:
    return _in_progress(ftconfig.run_table(config), lambda rid: layout.shear_snapshots(results, rid),
                        lambda rid, run: shear_progress(results, rid, ftconfig.shear_parameters(config, run)))


def work_left(results: Path, config: dict, progress: pd.DataFrame,
              preparing: pd.DataFrame | None = None, factors: dict[str, float] | None = None) -> pd.DataFrame:
    """Per unfinished run of ``config``: the stages still to do and their projected core-hours. A stage that
    several runs share (a sample's preparation, a compressed state) is counted once, in the first run that
    needs it, and named in the others as ``(shared)``; a preparation in progress (``preparing``) is counted
    from where it stands. A stage not begun takes the scheduler's estimate times ``factors`` (of
    :func:`machine_factors`: its stage's, else ``"all"``, else 1)."""
    factors = factors or {}

    def factor(stage: str) -> float:
        return factors.get(stage, factors.get("all", 1.0))

    def scaled(stage: str, params: dict) -> float:
        return job_resources.expected_seconds(stage, params) / 3600.0 * factor(stage)

    def in_progress_hours(row: dict, stage: str, column: str) -> float:  # its own cost if measured
        return row[column] * (1.0 if str(row["cost_source"]).startswith("measured") else factor(stage))

    measured = {row["run"]: row for row in progress.to_dict("records")} if not progress.empty else {}
    partial = {row["sample"]: row for row in preparing.to_dict("records")} if preparing is not None and \
        not preparing.empty else {}
    counted: set[str] = set()  # the summary files of the stages already counted
    rows = []
    for run_id, run in ftconfig.run_table(config).items():
        if Path(layout.shear_snapshots(results, run_id)).is_file():
            continue
        state = run.state
        stages, hours = [], 0.0
        todo = [("prepare", layout.prepared_summary(results, state.sample.sample_id),
                 ftconfig.prepare_parameters(config, state.sample)),
                ("compress", layout.compressed_summary(results, state.compressed_id),
                 ftconfig.compress_parameters(config, state))]
        if state.suction_kpa is not None:
            todo.append(("wet", layout.wetted_summary(results, state.state_id), ftconfig.wet_parameters(config, state)))
        for stage, summary, params in todo:
            if Path(summary).is_file():
                continue
            sample_id = state.sample.sample_id
            if stage == "prepare" and sample_id in partial:
                row = partial[sample_id]
                label = f"prepare from pass {row['pass']} step {row['step']}"
                stage_hours = in_progress_hours(row, "prepare", "core_h_left")
            else:
                label, stage_hours = stage, scaled(stage, params)
            if str(summary) in counted:
                stages.append(f"{label} (shared)")
                continue
            counted.add(str(summary))
            stages.append(label)
            hours += stage_hours
        if run_id in measured:
            stages.append(f"shear from {100 * measured[run_id]['strain']:.2f} %")
            hours += in_progress_hours(measured[run_id], "shear", "core_h_to_target")
        else:
            stages.append("shear")
            hours += scaled("shear", ftconfig.shear_parameters(config, run))
        rows.append({"run": run_id, "left": ", ".join(stages), "core_h": round(hours, 2)})
    # the retention curve's wetted states that no run shears (studies.retention): their compression (if
    # not counted above) and their wetting
    for state in ftconfig.retention_states(config):
        todo = [("compress", layout.compressed_summary(results, state.compressed_id),
                 ftconfig.compress_parameters(config, state)),
                ("wet", layout.wetted_summary(results, state.state_id), ftconfig.wet_parameters(config, state))]
        stages, hours = [], 0.0
        for stage, summary, params in todo:
            if Path(summary).is_file() or str(summary) in counted:
                continue
            counted.add(str(summary))
            stages.append(stage)
            hours += scaled(stage, params)
        if stages:
            rows.append({"run": f"{state.state_id} (retention)", "left": ", ".join(stages),
                         "core_h": round(hours, 2)})
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", type=Path)
    parser.add_argument("--markdown", action="store_true")
    parser.add_argument("--config", nargs="+", default=["config/config.yaml"],
                        help="the study whose work left is projected (a config and its overlays, in order)")
    parser.add_argument("--watch", nargs="?", type=float, const=0.0, default=None, metavar="SECONDS",
                        help="follow the running stages (progress, rate, ETA) and the core-hours left: a table "
                             "redrawn in place on a terminal (every 10 s), else a line per stage every 5 min "
                             "(SECONDS: another interval); ftmodes.report.watch")
    parser.add_argument("--count", type=int, default=None, help="with --watch: stop after this many refreshes")
    parser.add_argument("--brief", action="store_true",
                        help="only what runs and what is left: the stages under way and the work left (not the "
                             "samples, states and shears already made)")
    args = parser.parse_args(argv)
    config = ftconfig.validate_config(ftconfig.load_config(*args.config))
    if args.watch is not None:
        from ftmodes.report import watch

        return watch.watch(args.results, config, interval_s=args.watch or None, iterations=args.count)
    progress = shears_in_progress(args.results, config)
    preparing = preparations_in_progress(args.results, config)
    factors = study_factors(args.results, config, progress, preparing)
    left = work_left(args.results, config, progress, preparing, factors)
    # (title, its table, one of the things already made: left out by --brief, so not even computed there)
    sections = [("Prepared samples", lambda: samples(args.results), True),
                ("Preparations in progress", lambda: preparing, False),
                ("Compressed and wetted states", lambda: states(args.results), True),
                ("Compressions and wettings in progress", lambda: servo_stages_in_progress(args.results, config),
                 False),
                ("Shears in progress", lambda: progress, False),
                ("Finished shears", lambda: shears(args.results), True),
                ("Work left (core-hours on one core)", lambda: left, False)]
    for title, table_of, already_made in sections:
        if already_made and args.brief:
            continue
        table = table_of()
        print(f"\n### {title}\n" if args.markdown else f"== {title}")
        if table.empty:
            print("(none yet)")
        else:
            print(table.to_markdown(index=False) if args.markdown else table.to_string(index=False))
    if not left.empty:
        retention = int(left["run"].str.endswith("(retention)").sum())
        items = f"{len(left) - retention} runs" + (f" and {retention} retention states" if retention else "")
        print(f"\ntotal left: {left['core_h'].sum():.1f} core-hours in {items} "
              f"({left['core_h'].sum() / 2:.1f} h on two cores)")
        if factors:
            print("stages without a measured cost: the scheduler's estimates x this machine's measured / "
                  "estimated cost per step of the stages in progress or, for the wettings, of those finished (" + ", ".join(f"{k} {v:.2f}" for k, v in factors.items()) + ")")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
