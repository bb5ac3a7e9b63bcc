"""Snakemake script of rule `capillary_comparison`: toroidal approximation vs the exact meniscus."""
from ftmodes.report.capillary import capillary_comparison

capillary_comparison(
    mean_diameter_m=snakemake.params.mean_diameter_m,  # noqa: F821 (injected by Snakemake)
    capillary=snakemake.params.capillary,  # noqa: F821
    suctions_kpa=snakemake.params.suctions_kpa,  # noqa: F821
    out_table=snakemake.output.table,  # noqa: F821
    out_figure=snakemake.output.figure,  # noqa: F821
)
