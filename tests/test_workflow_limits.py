"""A stage limit raised in the config (a step cap, the time limit of a LIGGGHTS process: config.STAGE_CAPS)
re-runs no finished stage and re-keys no checkpoint; the stage itself runs under the raised value.

Snakemake re-runs a job whose recorded params differ from today's (``rerun-triggers: params``), comparing
their repr, in which key order counts. Before: raising ``numerics.prep.max_steps`` for a preparation
stopped by it re-ran every finished preparation whose metadata this machine holds, and with it every state
and shear made from it; raising ``numerics.timeout_s`` also changed every shear's checkpoint key, so the
shears in progress started again from zero.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from ftmodes import config as ftconfig
from ftmodes.protocol import checkpoint, prepare

REPO = Path(__file__).resolve().parents[1]
RAISED = {"timeout_s": 72000, "size_classes": 5,  # a default spelled out, ahead of the others
          "prep": {"max_steps": 6_000_000}, "compress": {"max_steps": 4_000_000}, "wet": {"max_steps": 4_000_000}}


def _raised_raw() -> dict:
    raw = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    return {"numerics": RAISED, **raw}  # the section a user adds, first


def _rule_params(config: dict) -> list[str]:
    """What Snakemake records of each LIGGGHTS rule's params and of the conversion's: their repr."""
    out = [repr(ftconfig.workflow_params(ftconfig.prepare_parameters(config, s)))
           for s in ftconfig.sample_table(config).values()]
    out += [repr(ftconfig.workflow_params(ftconfig.compress_parameters(config, s)))
            for s in ftconfig.compressed_table(config).values()]
    out += [repr(ftconfig.workflow_params(ftconfig.wet_parameters(config, s)))
            for s in ftconfig.state_table(config).values() if s.suction_kpa is not None]
    for run in ftconfig.run_table(config).values():
        out += [repr(ftconfig.workflow_params(ftconfig.shear_parameters(config, run))),
                repr(ftconfig.run_description(config, run))]
    out.append(repr(ftconfig.workflow_params(config)))  # the report rules' (common.smk, report_config)
    return out


def test_raised_limits_change_no_rule_params_and_no_checkpoint_key(tmp_path):
    default_raw = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    default, raised = ftconfig.validate_config(default_raw), ftconfig.validate_config(_raised_raw())
    assert raised["numerics"]["timeout_s"] == 72000 and raised["numerics"]["prep"]["max_steps"] == 6_000_000
    assert _rule_params(raised) == _rule_params(default)
    # the stage gets the config's values back
    sample = next(iter(ftconfig.sample_table(raised).values()))
    handed = ftconfig.workflow_params(ftconfig.prepare_parameters(raised, sample))
    assert handed["numerics"]["prep"]["max_steps"] == ftconfig.schema_default("numerics.prep.max_steps")
    run_under = ftconfig.with_config_caps(handed, _raised_raw())
    assert run_under == ftconfig.prepare_parameters(raised, sample)
    assert run_under["numerics"]["prep"]["max_steps"] == 6_000_000 and run_under["numerics"]["timeout_s"] == 72000
    assert ftconfig.with_config_caps(handed, default_raw) == ftconfig.prepare_parameters(default, sample)
    # the checkpoint keys: a preparation pass's, a shear's (dry and wet)
    assert prepare.pass_key(ftconfig.prepare_parameters(raised, sample), 0.6) == \
        prepare.pass_key(ftconfig.prepare_parameters(default, sample), 0.6)
    restart = tmp_path / "state.restart"
    restart.write_bytes(b"a restart")
    for run_id, run in ftconfig.run_table(raised).items():
        wet = run.state.suction_kpa is not None
        assert checkpoint.checkpoint_key(ftconfig.shear_parameters(raised, run), restart, wet) == \
            checkpoint.checkpoint_key(ftconfig.shear_parameters(default, run), restart, wet), run_id
    # a key that does change what a stage computes still changes both
    other_raw = {"numerics": {"prep": {"jam_checks": 3}}, **default_raw}
    other = ftconfig.validate_config(other_raw)
    assert _rule_params(other) != _rule_params(default)
    assert prepare.pass_key(ftconfig.prepare_parameters(other, sample), 0.6) != \
        prepare.pass_key(ftconfig.prepare_parameters(default, sample), 0.6)


@pytest.mark.timeout(300)
def test_snakemake_re_runs_no_finished_stage_for_a_raised_cap_and_the_stage_runs_under_it(tmp_path):
    """The workflow is copied into a folder of the test; its preparation script, in the copy, only writes
    its outputs and the cap it runs under."""
    work = tmp_path / "study"
    work.mkdir()
    shutil.copy(REPO / "Snakefile", work)
    for folder in ("workflow", "config", "envs", "scripts", "profiles"):
        shutil.copytree(REPO / folder, work / folder)
    (work / "scripts" / "prepare_sample.py").write_text(
        "import json\nfrom pathlib import Path\nfrom ftmodes.config import with_config_caps\n"
        "params = with_config_caps(snakemake.params.sample, snakemake.config)\n"
        "Path(snakemake.output.restart).write_text('restart')\n"
        "Path(snakemake.output.summary).write_text(json.dumps(params['numerics']))\n")
    solver = work / "results" / "solver" / "liggghts.path"
    solver.parent.mkdir(parents=True)
    solver.write_text("/usr/bin/liggghts\n")
    target = "results/samples/hertz-narrow-dense-seed1/prepared.json"
    (work / "raised.yaml").write_text(yaml.safe_dump(_raised_raw(), sort_keys=False))
    (work / "other.yaml").write_text(yaml.safe_dump(
        {"numerics": {"prep": {"jam_checks": 3}}, **yaml.safe_load((REPO / "config/config.yaml").read_text())},
        sort_keys=False))

    def snakemake(*args: str) -> subprocess.CompletedProcess:
        done = subprocess.run([sys.executable, "-m", "snakemake", "--cores", "1", target, *args], cwd=work,
                              capture_output=True, text=True, timeout=180)
        assert done.returncode == 0, done.stderr
        return done

    snakemake()
    assert json.loads((work / target).read_text())["prep"]["max_steps"] == 5_000_000
    assert "Nothing to be done" in snakemake("-n", "--configfile", "raised.yaml").stdout
    planned = snakemake("-n", "--configfile", "other.yaml").stdout  # the trigger is on
    assert "prepare_sample" in planned and "Params have changed" in planned, planned
    snakemake("--forcerun", "prepare_sample", "--configfile", "raised.yaml")
    ran_under = json.loads((work / target).read_text())
    assert ran_under["prep"]["max_steps"] == 6_000_000 and ran_under["timeout_s"] == 72000
