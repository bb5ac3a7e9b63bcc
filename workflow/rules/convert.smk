# LIGGGHTS output -> self-describing netCDF (one set per run).


rule convert_run:
    input:
        macro=f"{RESULTS}/runs/{{run_id}}/shear/macro.txt",
        snapshots=f"{RESULTS}/runs/{{run_id}}/shear/snapshots.json",
    output:
        macro=f"{RESULTS}/runs/{{run_id}}/macro.nc",
        contacts=f"{RESULTS}/runs/{{run_id}}/contacts.nc",
        particles=f"{RESULTS}/runs/{{run_id}}/particles.nc",
    params:
        run=run_description,
    threads: 1
    resources:
        **stage_resources("convert", shear_params),
    log:
        f"{RESULTS}/logs/convert_run/{{run_id}}.log",
    conda:
        "../../envs/ftmodes.yaml"
    script:
        "../../scripts/convert_run.py"
