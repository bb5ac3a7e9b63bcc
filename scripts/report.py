"""Snakemake script of rule `report`: the paper's figures and the replication table."""
from ftmodes.report.build import build_report

build_report(
    inputs=dict(snakemake.input.items()),  # noqa: F821 (injected by Snakemake)
    outputs=dict(snakemake.output.items()),  # noqa: F821
    runs=snakemake.params.runs,  # noqa: F821
    config=snakemake.params.config,  # noqa: F821
)
