# The paper's figures, the replication table and the toroidal-vs-exact meniscus comparison.
# Outputs wrapped in report() make up `snakemake --report results/report.html` (figures, the replication
# table and the run table as HTML pages, each with its caption from workflow/report/).


report: "../report/workflow.rst"


rule capillary_comparison:
    output:
        table=layout.results_file(RESULTS, "report/capillary_toroidal_vs_exact.csv"),
        figure=report(
            layout.results_file(RESULTS, "report/figures/capillary_toroidal_vs_exact.png"),
            caption="../report/capillary.rst",
            category="Capillary model",
        ),
    log:
        layout.log_file(RESULTS, "capillary_comparison"),
    conda:
        "../../envs/ftmodes.yaml"
    params:
        mean_diameter_m=config["material"]["mean_diameter_m"],
        capillary=ftconfig.capillary_parameters(config, layout.DEFAULT_BRIDGE_LAW),
        suctions_kpa=config["suctions_kpa"],
    script:
        "../../scripts/capillary_comparison.py"


rule report:
    input:
        summary=layout.results_file(RESULTS, "summary.csv"),
        conditions=layout.results_file(RESULTS, "summary_by_condition.csv"),
        pdfs=layout.results_file(RESULTS, "aggregate/pdfs.nc"),
        macros=expand(layout.run_file(RESULTS, "{run_id}", "macro.nc"), run_id=RUNS),
        analyses=expand(layout.run_file(RESULTS, "{run_id}", "analysis.nc"), run_id=RUNS),
        # each shear's target σ3 and UFR bound (Fig 16)
        shears=expand(layout.shear_snapshots(RESULTS, "{run_id}"), run_id=RUNS),
        capillary=layout.results_file(RESULTS, "report/capillary_toroidal_vs_exact.csv"),
    output:
        replication=layout.results_file(RESULTS, "report/replication.md"),
        replication_csv=layout.results_file(RESULTS, "report/replication.csv"),
        replication_html=report(
            layout.results_file(RESULTS, "report/replication.html"),
            caption="../report/replication.rst",
            category="Tables",
        ),
        summary_html=report(
            layout.results_file(RESULTS, "report/summary.html"), caption="../report/summary.rst", category="Tables"
        ),
        figures=report(
            directory(layout.results_file(RESULTS, "report/figures/paper")),
            patterns=["{name}.png"],
            caption="../report/figures.rst",
            category="Figures",
        ),
    log:
        layout.log_file(RESULTS, "report"),
    conda:
        "../../envs/ftmodes.yaml"
    threads: 1
    resources:
        **stage_resources("report"),
    params:
        runs=lambda w: [RUNS[r].describe() for r in RUNS],
        config=report_config(),
    script:
        "../../scripts/report.py"


# Where the wet runs have two suctions at least: the wet critical state against the suction
# (ftmodes.report.suction_sweep), its tables and figure; each wetted state's pendular validity where the
# retention curve looks at it.
rule suction_sweep:
    input:
        summary=layout.results_file(RESULTS, "summary.csv"),
        macros=expand(layout.run_file(RESULTS, "{run_id}", "macro.nc"), run_id=RUNS),
        analyses=expand(layout.run_file(RESULTS, "{run_id}", "analysis.nc"), run_id=RUNS),
        retention=[layout.retention_summary(RESULTS, state_id) for state_id in SWEEP_RETENTION],
    output:
        per_run=layout.results_file(RESULTS, "report/suction_sweep/per_run.csv"),
        table=layout.results_file(RESULTS, "report/suction_sweep/sweep.csv"),
        markdown=layout.results_file(RESULTS, "report/suction_sweep/sweep.md"),
        figure=report(
            layout.results_file(RESULTS, "report/suction_sweep/suction_sweep.png"),
            caption="../report/suction_sweep.rst",
            category="Capillary model",
        ),
    log:
        layout.log_file(RESULTS, "suction_sweep"),
    conda:
        "../../envs/ftmodes.yaml"
    threads: 1
    resources:
        **stage_resources("report"),
    params:
        runs=lambda w: [RUNS[r].describe() for r in RUNS],
        config=report_config(),
        overlap_share_limit=config["studies"]["retention"]["overlap_share_limit"],
    script:
        "../../scripts/suction_sweep.py"


# Where capillary.model lists both laws: the exact meniscus against the paper's toroidal bridge on the same
# compressed states (ftmodes.report.bridge_law), its table and figure.
rule bridge_law_comparison:
    input:
        summary=layout.results_file(RESULTS, "summary.csv"),
        macros=expand(layout.run_file(RESULTS, "{run_id}", "macro.nc"), run_id=RUNS),
        analyses=expand(layout.run_file(RESULTS, "{run_id}", "analysis.nc"), run_id=RUNS),
    output:
        per_seed=layout.results_file(RESULTS, "report/bridge_law/per_seed.csv"),
        table=layout.results_file(RESULTS, "report/bridge_law/comparison.csv"),
        markdown=layout.results_file(RESULTS, "report/bridge_law/comparison.md"),
        figure=report(
            layout.results_file(RESULTS, "report/bridge_law/bridge_law.png"),
            caption="../report/bridge_law.rst",
            category="Capillary model",
        ),
    log:
        layout.log_file(RESULTS, "bridge_law_comparison"),
    conda:
        "../../envs/ftmodes.yaml"
    threads: 1
    resources:
        **stage_resources("report"),
    params:
        runs=lambda w: [RUNS[r].describe() for r in RUNS],
        config=report_config(),
    script:
        "../../scripts/bridge_law_comparison.py"
