# The water-retention curve of the pendular regime (studies.retention): each retention state is wetted by
# rule wet_sample (sample.smk) and looked at here, without a step: its bridges, their water and the share of
# particles on which two menisci meet (ftmodes.protocol.retention); then the curve (ftmodes.report.retention).


rule retention_state:
    input:
        # ancient: a rebuilt solver does not invalidate a finished look (as for the DEM stages)
        solver=ancient(rules.build_liggghts.output),
        restart=layout.wetted_restart(RESULTS, "{wet_state_id}"),
        summary=layout.wetted_summary(RESULTS, "{wet_state_id}"),
    output:
        summary=layout.retention_summary(RESULTS, "{wet_state_id}"),
    log:
        layout.log_file(RESULTS, "retention_state", "{wet_state_id}"),
    priority: priority_of("retention", "wet_state_id")
    conda:
        "../../envs/ftmodes.yaml"
    threads: 1
    resources:
        **stage_resources("report"),
    params:
        state=wet_params,
    script:
        "../../scripts/retention_state.py"


rule retention_curve:
    input:
        states=expand(layout.retention_summary(RESULTS, "{wet_state_id}"), wet_state_id=RETENTION_STATES),
    output:
        table=layout.results_file(RESULTS, "report/retention/retention.csv"),
        markdown=layout.results_file(RESULTS, "report/retention/retention.md"),
        figure=report(
            layout.results_file(RESULTS, "report/retention/retention.png"),
            caption="../report/retention.rst",
            category="Capillary model",
        ),
    log:
        layout.log_file(RESULTS, "retention_curve"),
    conda:
        "../../envs/ftmodes.yaml"
    params:
        states=lambda w: retention_descriptions(),
        overlap_share_limit=config["studies"]["retention"]["overlap_share_limit"],
        paper_suction_kpa=20.0,
    script:
        "../../scripts/retention_curve.py"
