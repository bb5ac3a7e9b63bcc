"""The compression's creep criterion (numerics.compress.creep_tolerance) on a small RVE (edge 5 d̄).

After the equilibration damping goes off, the stress and UFR criteria must hold for a window of
undamped_hold_steps, and the void ratio may drift by at most creep_tolerance, |de|/(1+e), over the window;
a window that drifts more starts a new one. The drift LIGGGHTS judged is recomputed here from the void
ratios it printed at the window's two ends (progress.txt), independently of its own variable.
"""
import re

import pytest

from ftmodes import config as ftconfig
from ftmodes.protocol import runner, stages

CREEPING = re.compile(r"creeping at step (\d+): void ratio drift (\S+) over the undamped window from step (\d+)")


def _void_ratios(progress: str) -> dict[int, float]:
    rows = {}
    for line in progress.splitlines():
        if line.startswith("step="):
            values = dict(token.split("=", 1) for token in line.split())
            rows[int(float(values["step"]))] = float(values["voidratio"])
    return rows


def _drift(e_rows: dict[int, float], start: int, end: int) -> float:
    return abs(e_rows[end] - e_rows[start]) / (1.0 + e_rows[start])


@pytest.fixture(scope="module")
def prepared(tmp_path_factory, liggghts_path, stage_cache):
    mp = pytest.MonkeyPatch()
    mp.setenv("FTMODES_LIGGGHTS", str(liggghts_path))
    cfg = ftconfig.validate_config({"studies": {"dry": {}, "wet": {}}, "rve": {"edge_diameters": 5}})
    sample = ftconfig.Sample("hertz", "narrow", "dense", 1)
    sp = ftconfig.sample_parameters(cfg, sample)
    # the compressions below write beside the sample: a copy of the session's cached one
    tmp = stage_cache.copy_into(stage_cache.prepared(cfg, sample), tmp_path_factory.mktemp("creep"))
    yield tmp, sp
    mp.undo()


def _compress(tmp, sp, name, **compress):
    numerics = {**sp["numerics"], "compress": {**sp["numerics"]["compress"], **compress}}
    params = {**sp, "numerics": numerics, "stress_kind": "absolute", "stress_value": 10.0}
    out = tmp / name
    return stages.compress_sample(params, {"restart": tmp / "p.restart", "summary": tmp / "p.json"},
                                  {"restart": out / "compressed.restart", "summary": out / "compressed.json"},
                                  tmp / f"{name}.log", {}), out


@pytest.mark.liggghts
@pytest.mark.timeout(900)
def test_accepted_window_drift_is_below_the_tolerance(prepared):
    tmp, sp = prepared
    hold, tolerance = 5000, 5e-6
    summary, out = _compress(tmp, sp, "default", undamped_hold_steps=hold, creep_tolerance=tolerance)
    progress = (out / "compress_work" / "progress.txt").read_text()
    e_rows = _void_ratios(progress)
    end, start = max(e_rows), summary["accepted_window_from_step"]
    assert end - start >= hold
    assert summary["accepted_window_drift"] < tolerance
    assert summary["accepted_window_drift"] == pytest.approx(_drift(e_rows, start, end), rel=1e-6, abs=1e-12)
    # every rejected window drifted beyond the tolerance, by the printed void ratios
    rejected = CREEPING.findall(progress)
    assert len(rejected) == summary["creep_windows"]
    for step, drift, window_from in rejected:
        assert float(drift) >= tolerance
        assert float(drift) == pytest.approx(_drift(e_rows, int(window_from), int(step)), rel=1e-6)


@pytest.mark.liggghts
@pytest.mark.timeout(900)
def test_a_creep_tolerance_no_packing_meets_is_named_when_the_steps_run_out(prepared):
    tmp, sp = prepared
    # a drift of 1e-13 is below the round-off of the void ratio: every window is rejected
    with pytest.raises(runner.BlowUpError, match="undamped windows drifted too far"):
        _compress(tmp, sp, "strict", undamped_hold_steps=2000, creep_tolerance=1e-13, max_steps=60000)
    progress = (tmp / "strict" / "compress_work" / "progress.txt").read_text()
    e_rows = _void_ratios(progress)
    rejected = CREEPING.findall(progress)
    assert len(rejected) >= 2
    for step, drift, window_from in rejected:
        assert int(step) - int(window_from) >= 2000
        assert float(drift) == pytest.approx(_drift(e_rows, int(window_from), int(step)), rel=1e-6, abs=1e-15)
