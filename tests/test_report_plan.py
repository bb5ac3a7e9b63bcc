"""`make report`'s check before any job (ftmodes.report.plan): which DEM stages the DAG would run.

The whole path against a real Snakemake (a finished quick matrix plans none; a shear output removed and the
check names that run) is in tests/test_quick_profile.py."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from ftmodes import job_resources
from ftmodes.report import plan

REPO = Path(__file__).resolve().parents[1]

# the columns `snakemake --summary` (9.x) prints, with rows of each kind of plan
SUMMARY = "\n".join([
    "output_file\tdate\trule\tlog-file(s)\tstatus\tplan",
    "results/summary.csv\tThu Dec 24 09:14:39 2026\taggregate\tresults/logs/aggregate.log\tset of input files changed\tupdate pending",
    "results/runs/r1/analysis.nc\tThu Dec 24 04:00:30 2026\tanalyse_run\t-\tok\tno update",
    "results/runs/r1/shear/macro.txt\tThu Dec 24 04:00:00 2026\tshear\tresults/logs/shear/r1.log\tok\tno update",
    "results/runs/r2/shear/macro.txt\t-\tshear\tresults/logs/shear/r2.log\tmissing\tupdate pending",
    "results/runs/r2/shear/snapshots.json\t-\tshear\tresults/logs/shear/r2.log\tmissing\tupdate pending",
    "results/states/s2-sstar0.001/compressed.json\t-\tcompress_sample\t-\tmissing\tupdate pending",
    "results/samples/s3-seed1/prepared.json\tThu Dec 24 03:00:00 2026\tprepare_sample\t-\tupdated input files\tupdate pending",
    "results/samples/s1-seed1/prepared.json\tThu Dec 24 03:00:00 2026\tprepare_sample\t-\tok\tno update",
])


def test_pending_dem_names_each_item_once_per_rule_and_skips_what_is_up_to_date():
    pending = plan.pending_dem("Building DAG of jobs...\n" + SUMMARY)
    assert pending == {"shear": ["r2"], "compress_sample": ["s2-sstar0.001"], "prepare_sample": ["s3-seed1"]}
    message = plan.refusal(pending)
    assert "3 DEM job(s)" in message and "shear: r2" in message and "make reproduce" in message
    # in the stages' order, however Snakemake orders its rows
    assert message.index("prepare_sample") < message.index("compress_sample") < message.index("shear:")


def test_nothing_pending_is_no_refusal():
    up_to_date = "\n".join(line for line in SUMMARY.splitlines() if "pending" not in line)
    assert plan.pending_dem(up_to_date) == {} and plan.refusal({}) == ""


def test_an_output_that_is_not_the_summary_table_is_an_error():
    with pytest.raises(ValueError, match="snakemake --summary"):
        plan.pending_dem("Error: Directory cannot be locked.\n")


def test_the_dem_rules_are_the_workflows_liggghts_rules():
    """Every rule whose resources are a LIGGGHTS stage's is in DEM_RULES with that stage, and no other."""
    found = {}
    for smk in sorted((REPO / "workflow" / "rules").glob("*.smk")):
        for block in re.split(r"^rule ", smk.read_text(), flags=re.M)[1:]:
            name = block.split(":", 1)[0].strip()
            stage = re.search(r'stage_resources\("(\w+)"', block)
            if stage and stage.group(1) in job_resources.LIGGGHTS_STAGES:
                found[name] = stage.group(1)
    assert found == plan.DEM_RULES
