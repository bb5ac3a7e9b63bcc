# Statistics of one run (PDFs, K fits, particle stresses, principal directions), then all runs together.


rule analyse_run:
    input:
        macro=layout.run_file(RESULTS, "{run_id}", "macro.nc"),
        contacts=layout.run_file(RESULTS, "{run_id}", "contacts.nc"),
        particles=layout.run_file(RESULTS, "{run_id}", "particles.nc"),
    output:
        layout.run_file(RESULTS, "{run_id}", "analysis.nc"),
    log:
        layout.log_file(RESULTS, "analyse_run", "{run_id}"),
    priority: priority_of("analyse", "run_id")
    conda:
        "../../envs/ftmodes.yaml"
    threads: 1
    resources:
        **stage_resources("analyse", shear_params),
    params:
        analysis=config["analysis"],
        psd=lambda w: config["psds"][RUNS[w.run_id].state.sample.psd],
    script:
        "../../scripts/analyse_run.py"


rule aggregate:
    input:
        analyses=expand(layout.run_file(RESULTS, "{run_id}", "analysis.nc"), run_id=RUNS),
        macros=expand(layout.run_file(RESULTS, "{run_id}", "macro.nc"), run_id=RUNS),
        # the shears' target stress, UFR bound and steps for the test-quality columns (their logs: core-hours)
        shears=expand(layout.shear_snapshots(RESULTS, "{run_id}"), run_id=RUNS),
    output:
        summary=layout.results_file(RESULTS, "summary.csv"),
        conditions=layout.results_file(RESULTS, "summary_by_condition.csv"),
        pdfs=layout.results_file(RESULTS, "aggregate/pdfs.nc"),
    log:
        layout.log_file(RESULTS, "aggregate"),
    conda:
        "../../envs/ftmodes.yaml"
    threads: 1
    resources:
        **stage_resources("aggregate"),
    params:
        runs=lambda w: [RUNS[r].describe() for r in RUNS],
        analysis=config["analysis"],
    script:
        "../../scripts/aggregate.py"


# Every run side by side in one netCDF4 file (groups by kind of data, conditions as coordinates on `run`):
# ftmodes.open_study(results_dir) opens it (ftmodes.study, docs/study-dataset.md).
rule study_dataset:
    input:
        summary=layout.results_file(RESULTS, "summary.csv"),
        pdfs=layout.results_file(RESULTS, "aggregate/pdfs.nc"),
        macros=expand(layout.run_file(RESULTS, "{run_id}", "macro.nc"), run_id=RUNS),
        analyses=expand(layout.run_file(RESULTS, "{run_id}", "analysis.nc"), run_id=RUNS),
        # the σ3 each shear held
        shears=expand(layout.shear_snapshots(RESULTS, "{run_id}"), run_id=RUNS),
        # the retention curve's states (studies.retention; none without it)
        retention=[layout.retention_summary(RESULTS, state_id) for state_id in RETENTION_STATES],
    output:
        study=layout.study_dataset(RESULTS),
    log:
        layout.log_file(RESULTS, "study_dataset"),
    conda:
        "../../envs/ftmodes.yaml"
    threads: 1
    resources:
        **stage_resources("aggregate"),
    params:
        config=report_config(),
        retention_states=lambda w: retention_descriptions(),
    script:
        "../../scripts/study_dataset.py"
