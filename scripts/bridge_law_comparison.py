"""Snakemake script of rule `bridge_law_comparison`: toroidal against exact bridges on the same states."""
from ftmodes.report.bridge_law import build_comparison
from ftmodes.report.data import load_report_data

config = snakemake.params.config  # noqa: F821 (injected by Snakemake)
build_comparison(load_report_data(dict(snakemake.input.items()), snakemake.params.runs, config),  # noqa: F821
                 dict(snakemake.output.items()), config)  # noqa: F821
