"""Snakemake script of rule `compress_sample`: a thin call into ftmodes.protocol.stages."""
from ftmodes.protocol.stages import compress_sample

compress_sample(
    params=snakemake.params.state,  # noqa: F821 (injected by Snakemake)
    inputs=dict(snakemake.input.items()),  # noqa: F821
    outputs=dict(snakemake.output.items()),  # noqa: F821
    log=snakemake.log[0],  # noqa: F821
    extra=dict(snakemake.params.items()),  # noqa: F821
)
