"""What the DAG would run before the report: ``make report`` refuses, naming them, when that includes DEM.

The report needs every run of the configuration finished. After ``make restore-state`` of a finished study
that is true and Snakemake plans only the analysis and the report (minutes); while a run is unfinished the
same call would first run hours to days of LIGGGHTS. So ``make report`` asks Snakemake first
(``snakemake --summary``: one row per output file, with the rule that makes it and its plan) and stops before
any job, saying which samples and runs are missing and how to compute them, if a DEM stage is pending.

    python -m ftmodes.report.plan [-- SNAKEMAKE ARGS...]     # e.g. -- --configfile config/quick.yaml
"""
from __future__ import annotations

import argparse
import csv
import io
import subprocess
import sys
from pathlib import Path

#: the Snakemake rules that run LIGGGHTS, and the stage of each (ftmodes.job_resources.LIGGGHTS_STAGES);
#: tests/test_report_plan.py holds this to workflow/rules/*.smk
DEM_RULES = {"prepare_sample": "prepare", "compress_sample": "compress", "wet_sample": "wet", "shear": "shear"}

#: the results folder each DEM rule's outputs lie in (ftmodes.layout), followed by the item's id
_ITEM_FOLDERS = ("samples", "states", "runs")


def _item_of(output: str) -> str:
    """The sample, state or run an output file belongs to (the folder after samples/, states/ or runs/)."""
    parts = Path(output).parts
    for k, part in enumerate(parts[:-1]):
        if part in _ITEM_FOLDERS and k + 1 < len(parts) - 1:
            return parts[k + 1]
    return output


def pending_dem(summary_tsv: str) -> dict[str, list[str]]:
    """Per DEM rule, the items (sample, state or run ids) with an output the plan would (re)make, from the
    table ``snakemake --summary`` prints (tab-separated, a header row with ``rule`` and ``plan``)."""
    lines = [line for line in summary_tsv.splitlines() if line.count("\t") >= 2]
    if not lines or not lines[0].startswith("output_file\t"):
        raise ValueError("not the table of `snakemake --summary` (no header row starting with output_file)")
    pending: dict[str, list[str]] = {}
    for row in csv.DictReader(io.StringIO("\n".join(lines)), delimiter="\t"):
        rule, plan = row.get("rule", ""), row.get("plan", "")
        if rule in DEM_RULES and plan.strip() != "no update":
            items = pending.setdefault(rule, [])
            item = _item_of(row["output_file"])
            if item not in items:
                items.append(item)
    return pending


def refusal(pending: dict[str, list[str]]) -> str:
    """What ``make report`` says when DEM is pending (empty when none is)."""
    if not pending:
        return ""
    lines = [f"make report: the report needs every run of the configuration, and {sum(map(len, pending.values()))} "
             "DEM job(s) would run first (hours to days of LIGGGHTS); nothing was started:"]
    lines += [f"  {rule}: {', '.join(pending[rule])}" for rule in DEM_RULES if rule in pending]
    lines.append("Compute them with `make reproduce` (it resumes from study-state/; `python -m ftmodes.report.status "
                 "results` says how long they take), or report a part of the matrix with a config of its own "
                 "(docs/results/README.md).")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("snakemake_args", nargs="*", help="passed to `snakemake --summary` (after --)")
    args = parser.parse_args(argv)
    # --nolock: the summary only reads, and a running study's Snakemake must not make it fail
    done = subprocess.run([sys.executable, "-m", "snakemake", "--nolock", "--summary", *args.snakemake_args],
                          capture_output=True, text=True)
    if done.returncode != 0:
        sys.stderr.write(done.stdout + done.stderr)
        print("make report: `snakemake --summary` failed (above); nothing was started", file=sys.stderr)
        return done.returncode
    message = refusal(pending_dem(done.stdout))
    if message:
        print(message, file=sys.stderr)
        return 3
    print("make report: no DEM job pending; the analysis and the report run")
    return 0


if __name__ == "__main__":
    sys.exit(main())
