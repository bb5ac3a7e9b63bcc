"""Snakemake script of rule `aggregate`: all runs -> summary tables and the PDFs side by side."""
from ftmodes.analysis.aggregate import aggregate

aggregate(
    analyses=list(snakemake.input.analyses),  # noqa: F821 (injected by Snakemake)
    macros=list(snakemake.input.macros),  # noqa: F821
    runs=snakemake.params.runs,  # noqa: F821
    analysis_config=snakemake.params.analysis,  # noqa: F821
    out_summary=snakemake.output.summary,  # noqa: F821
    out_conditions=snakemake.output.conditions,  # noqa: F821
    out_pdfs=snakemake.output.pdfs,  # noqa: F821
    shear_indexes=list(snakemake.input.shears),  # noqa: F821
)
