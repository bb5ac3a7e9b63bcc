"""Snakemake script of rule `retention_curve`: the table and figure of ftmodes.report.retention."""
from ftmodes.report.retention import retention_curve

retention_curve(
    state_summaries=list(snakemake.input.states),  # noqa: F821 (injected by Snakemake)
    states=snakemake.params.states,  # noqa: F821
    overlap_share_limit=snakemake.params.overlap_share_limit,  # noqa: F821
    paper_suction_kpa=snakemake.params.paper_suction_kpa,  # noqa: F821
    out_table=snakemake.output.table,  # noqa: F821
    out_figure=snakemake.output.figure,  # noqa: F821
    out_markdown=snakemake.output.markdown,  # noqa: F821
)
