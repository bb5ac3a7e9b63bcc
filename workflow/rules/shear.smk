# Conventional triaxial shear at constant lateral stress to the target axial strain, quasi-static
# (unbalanced-force ratio bound). Killed runs resume from their last checkpoint when re-run.


rule shear:
    input:
        # ancient: a rebuilt solver (same or new key) does not invalidate finished simulations; see README
        solver=ancient(rules.build_liggghts.output),
        restart=lambda w: state_restart(w.run_id),
    output:
        macro=f"{RESULTS}/runs/{{run_id}}/shear/macro.txt",
        snapshots=f"{RESULTS}/runs/{{run_id}}/shear/snapshots.json",
    params:
        run=shear_params,
        checkpoint_dir=lambda w: f"{RESULTS}/runs/{w.run_id}/checkpoints",
    threads: 1
    resources:
        **stage_resources("shear", shear_params),
    log:
        f"{RESULTS}/logs/shear/{{run_id}}.log",
    conda:
        "../../envs/ftmodes.yaml"
    script:
        "../../scripts/shear.py"
