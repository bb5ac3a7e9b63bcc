# LIGGGHTS output -> self-describing netCDF (one set per run).


rule convert_run:
    input:
        macro=layout.shear_macro(RESULTS, "{run_id}"),
        snapshots=layout.shear_snapshots(RESULTS, "{run_id}"),
    output:
        macro=layout.run_file(RESULTS, "{run_id}", "macro.nc"),
        contacts=layout.run_file(RESULTS, "{run_id}", "contacts.nc"),
        particles=layout.run_file(RESULTS, "{run_id}", "particles.nc"),
    log:
        layout.log_file(RESULTS, "convert_run", "{run_id}"),
    priority: priority_of("convert", "run_id")
    conda:
        "../../envs/ftmodes.yaml"
    threads: 1
    resources:
        **stage_resources("convert", shear_params),
    params:
        run=run_description,
    script:
        "../../scripts/convert_run.py"
