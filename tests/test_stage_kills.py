"""SIGKILL at seeded random instants of the stages without checkpoints: compression and wetting (LIGGGHTS),
conversion, analysis, aggregation and the report (Python), on small inputs.

Each stage is started as the workflow runs it (its driver in a process of its own, with LIGGGHTS below it)
and its whole process group killed at instants drawn over the length of an uninterrupted run. Then:

* no file under one of the stage's output names is partial: each output is either absent or exactly the
  uninterrupted run's (every stage writes its outputs under a temporary name and renames them);
* its inputs (what earlier stages made) are untouched;
* the same call run again completes, and its outputs equal the uninterrupted run's bit for bit: compression
  and wetting start again from their input state and are deterministic (same binary, same machine: the
  restart files are byte-identical and the summaries equal apart from the wall time); conversion, analysis
  (seeded bootstrap), aggregation and the report tables are deterministic functions of their inputs (the
  netCDF files are compared by content, the figures by name: a PNG's bytes carry no run-dependent data but
  matplotlib's rendering is not what this test is about).

The LIGGGHTS stages run on a 5 d̄ RVE (Hertz narrow dense, σ* = 0.001 and 10 kPa, wetted at 20 kPa). The
Python stages run on the LIGGGHTS-format output of ftmodes.io.synthetic (5³ spheres per snapshot), as
tests/test_report_pipeline.py does; what is killed there is the project's own conversion, analysis and
report code, not the solver.
"""
from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from ftmodes import config as ftconfig
from ftmodes.io.restart import restart_problem
from ftmodes.protocol import stages

KILLS = 3  # instants per stage
TIMING_FIELDS = {"wall_time_s"}

CONFIG = {"rve": {"edge_diameters": 5}, "suctions_kpa": [20],
          "studies": {"dry": {"contact_models": ["hertz"], "psds": ["narrow"], "densities": ["dense"]},
                      "wet": {"densities": ["dense"]}}}


def _sha(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _tree(folder: Path) -> dict[str, str]:
    """Every file under ``folder`` (relative name: sha256)."""
    return {p.relative_to(folder).as_posix(): _sha(p) for p in sorted(Path(folder).rglob("*")) if p.is_file()}


def _summary(path: Path) -> dict:
    return {k: v for k, v in json.loads(Path(path).read_text()).items() if k not in TIMING_FIELDS}


def _run_killed(code: str, args: list[str], instant: float, work: Path) -> bool:
    """Run ``code`` in a process group of its own and SIGKILL the group ``instant`` s after it has begun the
    stage (its "go" line, printed after the imports, as the uninterrupted run is timed); True when the kill
    landed mid-stage: the stage had not ended and LIGGGHTS had started (a log in the stage's ``work``
    folder), False when it had already finished."""
    proc = subprocess.Popen([sys.executable, "-c", code, *args], start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    assert proc.stdout.readline().strip() == "go"
    try:
        proc.wait(timeout=instant)
        return False
    except subprocess.TimeoutExpired:
        pass
    in_liggghts = any(work.glob("*.log"))
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=30)
    return in_liggghts


def _instants(seed: int, duration: float) -> list[float]:
    # over the whole run: start-up (imports, rendering), LIGGGHTS, the writing of the outputs
    return sorted(np.random.default_rng(seed).uniform(0.1, 0.95, KILLS) * duration)


# ---------------------------------------------------------------------------------------------- LIGGGHTS stages

LIGGGHTS_DRIVER = """
import json, sys
from ftmodes.protocol import stages
stage, params, inputs, outputs, log = sys.argv[1], *map(json.loads, sys.argv[2:5]), sys.argv[5]
print("go", flush=True)
getattr(stages, stage)(params, inputs, outputs, log, {})
"""


@pytest.fixture(scope="module")
def matrix(liggghts_path):
    os.environ["FTMODES_LIGGGHTS"] = str(liggghts_path)
    cfg = ftconfig.validate_config(CONFIG)
    wet_state = next(s for s in ftconfig.state_table(cfg).values() if s.suction_kpa is not None)
    dry = ftconfig.compressed_table(cfg)[wet_state.compressed_id]
    return cfg, dry, wet_state


@pytest.fixture(scope="module")
def prepared(matrix, stage_cache):
    """The compression's input: the session's cached sample (the test checks that it stays untouched)."""
    cfg, dry, _ = matrix
    work = stage_cache.prepared(cfg, dry.sample)
    return {"restart": work / "p.restart", "summary": work / "p.json"}


def _outputs_in(folder: Path) -> dict:
    return {"restart": folder / "out.restart", "summary": folder / "out.json"}


def _uninterrupted(stage: str, params: dict, inputs: dict, folder: Path) -> tuple[dict, float]:
    outputs = _outputs_in(folder)
    start = time.monotonic()
    getattr(stages, stage)(params, inputs, outputs, folder / "log", {})
    return outputs, time.monotonic() - start


def _kill_and_rerun(stage: str, params: dict, inputs: dict, plain: dict, duration: float, tmp_path: Path,
                    seed: int) -> None:
    """The stage killed at KILLS instants of its uninterrupted run (``plain``, ``duration``) and run again,
    each time in a fresh folder."""
    inputs_before = {k: _sha(v) for k, v in inputs.items()}
    reference = _sha(plain["restart"]), _summary(plain["summary"])
    instants, reruns, mid_stage = _instants(seed, duration), [], []
    work = {"compress_sample": "compress_work", "wet_sample": "wet_work"}[stage]  # common.work_folder
    for k, instant in enumerate(instants):
        out = _outputs_in(tmp_path / f"killed{k}")
        args = [stage, json.dumps(params), json.dumps({k_: str(v) for k_, v in inputs.items()}),
                json.dumps({k_: str(v) for k_, v in out.items()}), str(tmp_path / f"killed{k}.log")]
        killed = _run_killed(LIGGGHTS_DRIVER, args, instant, out["restart"].parent / work)
        mid_stage.append(killed)
        # nothing partial under an output's name: absent, or the uninterrupted run's
        if out["restart"].exists():
            assert restart_problem(out["restart"]) is None and _sha(out["restart"]) == reference[0], instant
        if out["summary"].exists():
            assert out["restart"].exists() and _summary(out["summary"]) == reference[1], instant
        assert {k_: _sha(v) for k_, v in inputs.items()} == inputs_before  # earlier stages' files untouched
        start = time.monotonic()
        getattr(stages, stage)(params, inputs, out, tmp_path / f"killed{k}.log", {})
        reruns.append(time.monotonic() - start)
        # a compression or wetting is deterministic from its input state: bit for bit
        assert _sha(out["restart"]) == reference[0], f"{stage} killed at {instant:.2f} s ({killed=})"
        assert _summary(out["summary"]) == reference[1], f"{stage} killed at {instant:.2f} s"
    # else only the rerun would be tested: the instants (within 95 % of the uninterrupted run, timed from the
    # same point) must put kills inside LIGGGHTS
    assert any(mid_stage), f"every kill of the {stage} came after it had ended or before LIGGGHTS started"
    print(f"{stage} of {duration:.1f} s killed at {[round(float(t), 1) for t in instants]} s (mid-stage: "
          f"{mid_stage}): reruns {[round(t, 1) for t in reruns]} s")


@pytest.fixture(scope="module")
def compressed(matrix, prepared, tmp_path_factory):
    """The uninterrupted compression (σ* = 0.001 would do as well; 10 kPa is the wet runs' state)."""
    cfg, dry, _ = matrix
    return _uninterrupted("compress_sample", ftconfig.compress_parameters(cfg, dry), prepared,
                          tmp_path_factory.mktemp("compressed"))


@pytest.mark.liggghts
@pytest.mark.timeout(600)
def test_a_compression_killed_at_any_instant_reruns_to_the_same_state(matrix, prepared, compressed, tmp_path):
    cfg, dry, _ = matrix
    _kill_and_rerun("compress_sample", ftconfig.compress_parameters(cfg, dry), prepared, *compressed, tmp_path,
                    seed=221)


@pytest.mark.liggghts
@pytest.mark.timeout(600)
def test_a_wetting_killed_at_any_instant_reruns_to_the_same_state(matrix, compressed, tmp_path):
    cfg, _, wet_state = matrix
    params = ftconfig.wet_parameters(cfg, wet_state)
    plain, duration = _uninterrupted("wet_sample", params, compressed[0], tmp_path / "plain")
    _kill_and_rerun("wet_sample", params, compressed[0], plain, duration, tmp_path, seed=222)


# ------------------------------------------------------------------------------------------------ Python stages

SYNTHETIC_CONFIG = {
    "suctions_kpa": [20], "shear": {"target_axial_strain": 0.1, "snapshot_strains": [0.0, 0.02, 0.05, 0.1]},
    "studies": {"dry": {"contact_models": ["hertz"], "psds": ["narrow"], "densities": ["dense"]},
                "wet": {"densities": ["dense"]}},
    # the synthetic cubes are a few d̄ wide: a 1 d̄ wall band leaves an interior
    "analysis": {"interior_margin_diameters": 1.0, "bootstrap_replicates": 50}}

PYTHON_DRIVER = """
import json, sys
sys.path.insert(0, sys.argv[1])
import test_stage_kills as t
stage, args = sys.argv[2], json.loads(sys.argv[3])
t.PREPARE[stage]()
print("go", flush=True)
t.STAGES[stage](**args)
"""


def _report_style():
    from ftmodes.report import style
    style.SAVE_FORMATS = ("png",)
    style.RC_PARAMS["savefig.dpi"] = 60


PREPARE = {"convert": lambda: None, "analyse": lambda: None, "aggregate": lambda: None, "report": _report_style}


def _convert(results: str, run: str, description: dict) -> None:
    from ftmodes.io.convert import convert_run
    run_dir = Path(results) / "runs" / run
    convert_run(run_dir / "shear" / "macro.txt", run_dir / "shear" / "snapshots.json", description,
                run_dir / "macro.nc", run_dir / "contacts.nc", run_dir / "particles.nc")


def _analyse(results: str, run: str, analysis: dict, psd: dict) -> None:
    from ftmodes.analysis.run import analyse_run
    run_dir = Path(results) / "runs" / run
    analyse_run(run_dir / "macro.nc", run_dir / "contacts.nc", run_dir / "particles.nc", analysis, psd,
                run_dir / "analysis.nc")


def _aggregate(results: str, runs: list[dict], analysis: dict) -> None:
    from ftmodes.analysis.aggregate import aggregate
    results = Path(results)
    aggregate([results / "runs" / r["run_id"] / "analysis.nc" for r in runs],
              [results / "runs" / r["run_id"] / "macro.nc" for r in runs], runs, analysis,
              results / "summary.csv", results / "summary_by_condition.csv", results / "aggregate" / "pdfs.nc")


def _report(results: str, runs: list[dict], config: dict) -> None:
    from ftmodes.report.build import build_report
    results = Path(results)
    report = results / "report"
    inputs = {"summary": results / "summary.csv", "pdfs": results / "aggregate" / "pdfs.nc",
              "conditions": results / "summary_by_condition.csv", "capillary": report / "capillary.csv",
              "macros": [str(results / "runs" / r["run_id"] / "macro.nc") for r in runs],
              "analyses": [str(results / "runs" / r["run_id"] / "analysis.nc") for r in runs]}
    build_report({k: v if isinstance(v, list) else str(v) for k, v in inputs.items()},
                 {"replication": str(report / "replication.md"), "replication_csv": str(report / "replication.csv"),
                  "replication_html": str(report / "replication.html"), "summary_html": str(report / "summary.html"),
                  "figures": str(report / "figures")}, runs, config)


STAGES = {"convert": _convert, "analyse": _analyse, "aggregate": _aggregate, "report": _report}
# each stage's outputs, under results/ (a folder: every file in it)
OUTPUTS = {"convert": lambda run: [f"runs/{run}/{n}.nc" for n in ("macro", "contacts", "particles")],
           "analyse": lambda run: [f"runs/{run}/analysis.nc"],
           "aggregate": lambda run: ["summary.csv", "summary_by_condition.csv", "aggregate/pdfs.nc"],
           "report": lambda run: ["report"]}


def _timed_run(stage: str, args: dict, instant: float | None = None) -> tuple[float, bool]:
    """The stage in a process of its own; its work (after the imports) timed, or killed ``instant`` s into
    it. Returns the work's time (up to the kill) and whether it was killed before it ended."""
    proc = subprocess.Popen([sys.executable, "-c", PYTHON_DRIVER, str(Path(__file__).parent), stage,
                             json.dumps(args)], start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    assert proc.stdout.readline().strip() == "go"
    start = time.monotonic()
    try:
        proc.wait(timeout=instant if instant is not None else 600)
        assert proc.returncode == 0, f"{stage} failed"
        return time.monotonic() - start, False
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        return time.monotonic() - start, True


def _content(path: Path):
    """What an output holds: a netCDF's data and attributes, any other file's bytes."""
    if path.suffix == ".nc":
        with xr.open_dataset(path) as ds:
            return ds.load()
    return path.read_bytes()


def _same(a, b) -> bool:
    """Equal contents: netCDF data, coordinates and attributes identical (NaN where NaN), other files' bytes."""
    if isinstance(a, xr.Dataset) or isinstance(b, xr.Dataset):
        return isinstance(a, xr.Dataset) and isinstance(b, xr.Dataset) and a.identical(b)
    return a == b


def _all_same(found: dict, expected: dict) -> bool:
    return set(found) == set(expected) and all(_same(found[n], expected[n]) for n in found)


def _outputs(results: Path, stage: str, run: str) -> dict[str, object]:
    found = {}
    for name in OUTPUTS[stage](run):
        path = results / name
        files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
        for file in files:
            if file.exists():
                found[file.relative_to(results).as_posix()] = _content(file)
    return found


@pytest.fixture(scope="module")
def synthetic_study(tmp_path_factory):
    """A results/ with every run's shear output (ftmodes.io.synthetic; one larger run, so that its
    conversion and analysis last long enough to be killed in their middle) and the uninterrupted run of
    every stage: its outputs (by stage) and its time."""
    from ftmodes.io import synthetic
    results = tmp_path_factory.mktemp("synthetic") / "results"
    cfg = ftconfig.validate_config({**SYNTHETIC_CONFIG, "results_dir": str(results)})
    runs = ftconfig.expand_runs(cfg)
    descriptions = [r.describe() for r in runs]
    for k, (run, d) in enumerate(zip(runs, descriptions)):
        synthetic.make_shear_output(results / "runs" / d["run_id"] / "shear", wet=d["moisture"] == "wet",
                                    n_side=12 if k == 0 else 5, seed=k)
    big = descriptions[0]["run_id"]
    args, durations = {}, {}

    def timed(stage: str, stage_args: dict) -> None:
        start = time.monotonic()
        STAGES[stage](**stage_args)
        durations[stage] = time.monotonic() - start

    for run, d in zip(runs, descriptions):
        params = {**ftconfig.sample_parameters(cfg, run.state.sample), "contact_model": "hooke",
                  "contact": cfg["contact_models"]["hooke"]}  # the synthetic dumps' contact law
        if run.state.suction_kpa is not None:
            params.update(suction_kpa=run.state.suction_kpa, capillary=cfg["capillary"])
        convert_args = {"results": str(results), "run": d["run_id"], "description": {**d, "config": json.dumps(params)}}
        analyse_args = {"results": str(results), "run": d["run_id"], "analysis": cfg["analysis"],
                        "psd": cfg["psds"][d["psd"]]}
        if d["run_id"] == big:
            args.update(convert=convert_args, analyse=analyse_args)
        timed("convert", convert_args)
        timed("analyse", analyse_args)
    args["aggregate"] = {"results": str(results), "runs": descriptions, "analysis": cfg["analysis"]}
    args["report"] = {"results": str(results), "runs": descriptions, "config": cfg}
    for stage in ("convert", "analyse"):  # the big run's, once more: their time
        timed(stage, args[stage])
    timed("aggregate", args["aggregate"])
    from ftmodes.report import style
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(style, "SAVE_FORMATS", ("png",))  # as in the killed process (_report_style)
        patch.setitem(style.RC_PARAMS, "savefig.dpi", 60)
        timed("report", args["report"])
    reference = {stage: _outputs(results, stage, big) for stage in STAGES}
    assert all(reference.values()), reference.keys()
    return results, big, args, reference, durations


@pytest.mark.timeout(600)
@pytest.mark.parametrize("stage", list(STAGES))
def test_a_python_stage_killed_at_any_instant_reruns_to_the_same_outputs(synthetic_study, stage, monkeypatch):
    from ftmodes.report import style
    monkeypatch.setattr(style, "SAVE_FORMATS", ("png",))  # as in the killed process (_report_style)
    monkeypatch.setitem(style.RC_PARAMS, "savefig.dpi", 60)
    results, big, args, reference, durations = synthetic_study
    others = {p.relative_to(results).as_posix(): _sha(p) for p in results.rglob("*") if p.is_file()
              and p.relative_to(results).as_posix() not in reference[stage]}
    seed = 230 + list(STAGES).index(stage)
    instants = _instants(seed, durations[stage])
    killed, reruns = [], []
    for instant in instants:
        for name in reference[stage]:  # the stage's outputs as Snakemake leaves them when it reruns a job
            (results / name).unlink()
        _, was_killed = _timed_run(stage, args[stage], instant)
        killed.append(was_killed)
        left = _outputs(results, stage, big)
        for name, content in left.items():  # no partial file under an output's name (only temporaries)
            if Path(name).name.startswith("."):
                continue
            assert name in reference[stage], f"{stage} killed at {instant:.2f} s left {name}"
            assert _same(content, reference[stage][name]), f"{stage} killed at {instant:.2f} s: {name} is partial"
        now = {p.relative_to(results).as_posix(): _sha(p) for p in results.rglob("*") if p.is_file()
               and p.relative_to(results).as_posix() not in reference[stage]}
        stray = {n for n in set(now) - set(others) if not Path(n).name.startswith(".")}
        assert not stray, f"{stage} killed at {instant:.2f} s left {stray}"
        assert {n: now[n] for n in others} == others  # earlier stages' files untouched
        start = time.monotonic()
        STAGES[stage](**args[stage])  # the same call again (a temporary left by the kill is removed)
        reruns.append(time.monotonic() - start)
        assert _all_same(_outputs(results, stage, big), reference[stage]), f"{stage} killed at {instant:.2f} s"
    assert any(killed), f"every kill came after the {stage} had ended (make it longer)"
    print(f"{stage} of {durations[stage]:.2f} s killed at {[round(float(t), 2) for t in instants]} s "
          f"(in its run: {killed}): reruns {[round(t, 2) for t in reruns]} s")
