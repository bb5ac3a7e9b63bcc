"""Snakemake script of rule `shear`: a thin call into ftmodes.protocol.stages."""
from ftmodes.protocol.stages import shear

shear(
    params=snakemake.params.run,  # noqa: F821 (injected by Snakemake)
    inputs=dict(snakemake.input.items()),  # noqa: F821
    outputs=dict(snakemake.output.items()),  # noqa: F821
    log=snakemake.log[0],  # noqa: F821
    extra=dict(snakemake.params.items()),  # noqa: F821
)
