# Conventional triaxial shear at constant lateral stress to the target axial strain, quasi-static
# (unbalanced-force ratio bound). Killed runs resume from their last checkpoint when re-run.


rule shear:
    input:
        # ancient: a rebuilt solver (same or new key) does not invalidate finished simulations; see README
        solver=ancient(rules.build_liggghts.output),
        restart=lambda w: state_restart(w.run_id),
    output:
        macro=layout.shear_macro(RESULTS, "{run_id}"),
        snapshots=layout.shear_snapshots(RESULTS, "{run_id}"),
    log:
        layout.log_file(RESULTS, "shear", "{run_id}"),
    priority: priority_of("shear", "run_id")
    conda:
        "../../envs/ftmodes.yaml"
    threads: 1
    resources:
        **stage_resources("shear", shear_params),
    params:
        run=shear_params,
        checkpoint_dir=lambda w: layout.checkpoint_dir(RESULTS, w.run_id),
    script:
        "../../scripts/shear.py"
