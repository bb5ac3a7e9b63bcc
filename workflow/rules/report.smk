# The paper's figures, the replication table and the toroidal-vs-exact meniscus comparison.
# Outputs wrapped in report() make up `snakemake --report results/report.html` (figures, the replication
# table and the run table as HTML pages, each with its caption from workflow/report/).

report: "../report/workflow.rst"


rule capillary_comparison:
    output:
        table=f"{RESULTS}/report/capillary_toroidal_vs_exact.csv",
        figure=report(f"{RESULTS}/report/figures/capillary_toroidal_vs_exact.png",
                      caption="../report/capillary.rst", category="Capillary model"),
    params:
        mean_diameter_m=config["material"]["mean_diameter_m"],
        capillary=config["capillary"],
        suctions_kpa=config["suctions_kpa"],
    log:
        f"{RESULTS}/logs/capillary_comparison.log",
    conda:
        "../../envs/ftmodes.yaml"
    script:
        "../../scripts/capillary_comparison.py"


rule report:
    input:
        summary=f"{RESULTS}/summary.csv",
        conditions=f"{RESULTS}/summary_by_condition.csv",
        pdfs=f"{RESULTS}/aggregate/pdfs.nc",
        macros=expand(f"{RESULTS}/runs/{{run_id}}/macro.nc", run_id=RUNS),
        analyses=expand(f"{RESULTS}/runs/{{run_id}}/analysis.nc", run_id=RUNS),
        capillary=f"{RESULTS}/report/capillary_toroidal_vs_exact.csv",
    output:
        replication=f"{RESULTS}/report/replication.md",
        replication_csv=f"{RESULTS}/report/replication.csv",
        replication_html=report(f"{RESULTS}/report/replication.html", caption="../report/replication.rst",
                                category="Tables"),
        summary_html=report(f"{RESULTS}/report/summary.html", caption="../report/summary.rst",
                            category="Tables"),
        figures=report(directory(f"{RESULTS}/report/figures/paper"),
                       patterns=["{name}.png"], caption="../report/figures.rst", category="Figures"),
    params:
        runs=lambda w: [RUNS[r].describe() for r in RUNS],
        config=config,
    threads: 1
    resources:
        **stage_resources("report"),
    log:
        f"{RESULTS}/logs/report.log",
    conda:
        "../../envs/ftmodes.yaml"
    script:
        "../../scripts/report.py"
