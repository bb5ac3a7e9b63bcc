"""Snakemake script of rule `convert_run`: LIGGGHTS output of one run -> macro/contacts/particles netCDF."""
from ftmodes.io.convert import convert_run

convert_run(
    shear_macro=snakemake.input.macro,  # noqa: F821 (injected by Snakemake)
    shear_snapshots=snakemake.input.snapshots,  # noqa: F821
    run=snakemake.params.run,  # noqa: F821
    out_macro=snakemake.output.macro,  # noqa: F821
    out_contacts=snakemake.output.contacts,  # noqa: F821
    out_particles=snakemake.output.particles,  # noqa: F821
)
