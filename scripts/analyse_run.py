"""Snakemake script of rule `analyse_run`: the paper's statistics of one run."""
from ftmodes.analysis.run import analyse_run

analyse_run(
    macro=snakemake.input.macro,  # noqa: F821 (injected by Snakemake)
    contacts=snakemake.input.contacts,  # noqa: F821
    particles=snakemake.input.particles,  # noqa: F821
    analysis_config=snakemake.params.analysis,  # noqa: F821
    psd=snakemake.params.psd,  # noqa: F821
    out=snakemake.output[0],  # noqa: F821
)
