"""Snakemake script of rule `suction_sweep`: the wet critical state against the suction."""
from ftmodes.report.data import load_report_data
from ftmodes.report.suction_sweep import build_sweep

config = snakemake.params.config  # noqa: F821 (injected by Snakemake)
build_sweep(load_report_data(dict(snakemake.input.items()), snakemake.params.runs, config),  # noqa: F821
            dict(snakemake.output.items()), snakemake.params.overlap_share_limit)  # noqa: F821
