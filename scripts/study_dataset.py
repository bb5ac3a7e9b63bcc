"""Snakemake script of rule `study_dataset`: every run side by side in results/study.nc (ftmodes.study)."""
from ftmodes.study import build_study

build_study(
    summary_csv=snakemake.input.summary,  # noqa: F821 (injected by Snakemake)
    macros=list(snakemake.input.macros),  # noqa: F821
    analyses=list(snakemake.input.analyses),  # noqa: F821
    pdfs=snakemake.input.pdfs,  # noqa: F821
    out=snakemake.output.study,  # noqa: F821
    shear_indexes=list(snakemake.input.shears),  # noqa: F821
    config=snakemake.params.config,  # noqa: F821
    retention_summaries=list(snakemake.input.retention),  # noqa: F821
    retention_states=snakemake.params.retention_states,  # noqa: F821
)
