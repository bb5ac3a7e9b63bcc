# Statistics of one run (PDFs, K fits, particle stresses, principal directions), then all runs together.


rule analyse_run:
    input:
        macro=f"{RESULTS}/runs/{{run_id}}/macro.nc",
        contacts=f"{RESULTS}/runs/{{run_id}}/contacts.nc",
        particles=f"{RESULTS}/runs/{{run_id}}/particles.nc",
    output:
        f"{RESULTS}/runs/{{run_id}}/analysis.nc",
    params:
        analysis=config["analysis"],
        psd=lambda w: config["psds"][RUNS[w.run_id].state.sample.psd],
    threads: 1
    resources:
        **stage_resources("analyse", shear_params),
    log:
        f"{RESULTS}/logs/analyse_run/{{run_id}}.log",
    conda:
        "../../envs/ftmodes.yaml"
    script:
        "../../scripts/analyse_run.py"


rule aggregate:
    input:
        analyses=expand(f"{RESULTS}/runs/{{run_id}}/analysis.nc", run_id=RUNS),
        macros=expand(f"{RESULTS}/runs/{{run_id}}/macro.nc", run_id=RUNS),
        # the shears' target stress, UFR bound and steps for the test-quality columns (their logs: core-hours)
        shears=expand(f"{RESULTS}/runs/{{run_id}}/shear/snapshots.json", run_id=RUNS),
    output:
        summary=f"{RESULTS}/summary.csv",
        conditions=f"{RESULTS}/summary_by_condition.csv",
        pdfs=f"{RESULTS}/aggregate/pdfs.nc",
    params:
        runs=lambda w: [RUNS[r].describe() for r in RUNS],
        analysis=config["analysis"],
    threads: 1
    resources:
        **stage_resources("aggregate"),
    log:
        f"{RESULTS}/logs/aggregate.log",
    conda:
        "../../envs/ftmodes.yaml"
    script:
        "../../scripts/aggregate.py"
