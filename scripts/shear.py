"""Snakemake script of rule `shear`: a thin call into ftmodes.protocol.stages."""
from ftmodes.protocol.stages import shear
from ftmodes.solver import Launch

shear(
    params=snakemake.params.run,  # noqa: F821 (injected by Snakemake)
    inputs=dict(snakemake.input.items()),  # noqa: F821
    outputs=dict(snakemake.output.items()),  # noqa: F821
    log=snakemake.log[0],  # noqa: F821
    extra=dict(snakemake.params.items()),  # noqa: F821
    launch=Launch.from_resources(snakemake.resources),  # noqa: F821 (MPI ranks: resources tasks, mpi)
)
