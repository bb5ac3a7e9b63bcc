"""Snakemake script of rule `prepare_sample`: a thin call into ftmodes.protocol.stages."""
from ftmodes.config import with_config_caps
from ftmodes.protocol.stages import prepare_sample
from ftmodes.solver import Launch

prepare_sample(
    # the rule's params hold the stage limits fixed (workflow/rules/common.smk): the config's values back
    params=with_config_caps(snakemake.params.sample, snakemake.config),  # noqa: F821 (injected by Snakemake)
    inputs=dict(snakemake.input.items()),  # noqa: F821
    outputs=dict(snakemake.output.items()),  # noqa: F821
    log=snakemake.log[0],  # noqa: F821
    extra=dict(snakemake.params.items()),  # noqa: F821
    launch=Launch.from_resources(snakemake.resources),  # noqa: F821 (MPI ranks: resources tasks, mpi)
)
