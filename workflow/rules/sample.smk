# Sample preparation (radius expansion), isotropic compression, and wetting (paper 2.5, 3.1, 4.1).


rule prepare_sample:
    input:
        # ancient: a rebuilt solver (same or new key) does not invalidate finished simulations; see README
        solver=ancient(rules.build_liggghts.output),
    output:
        restart=layout.prepared_restart(RESULTS, "{sample_id}"),
        summary=layout.prepared_summary(RESULTS, "{sample_id}"),
    log:
        layout.log_file(RESULTS, "prepare_sample", "{sample_id}"),
    priority: priority_of("prepare", "sample_id")
    conda:
        "../../envs/ftmodes.yaml"
    threads: 1
    resources:
        **stage_resources("prepare", sample_params),
    params:
        sample=sample_params,
    script:
        "../../scripts/prepare_sample.py"


rule compress_sample:
    input:
        # ancient: a rebuilt solver (same or new key) does not invalidate finished simulations; see README
        solver=ancient(rules.build_liggghts.output),
        restart=lambda w: layout.prepared_restart(RESULTS, COMPRESSED[w.compressed_id].sample.sample_id),
        summary=lambda w: layout.prepared_summary(RESULTS, COMPRESSED[w.compressed_id].sample.sample_id),
    output:
        restart=layout.compressed_restart(RESULTS, "{compressed_id}"),
        summary=layout.compressed_summary(RESULTS, "{compressed_id}"),
    log:
        layout.log_file(RESULTS, "compress_sample", "{compressed_id}"),
    priority: priority_of("compress", "compressed_id")
    conda:
        "../../envs/ftmodes.yaml"
    threads: 1
    resources:
        **stage_resources("compress", compress_params),
    params:
        state=compress_params,
    script:
        "../../scripts/compress_sample.py"


rule wet_sample:
    input:
        # ancient: a rebuilt solver (same or new key) does not invalidate finished simulations; see README
        solver=ancient(rules.build_liggghts.output),
        restart=lambda w: layout.compressed_restart(RESULTS, wet_source(w)),
        summary=lambda w: layout.compressed_summary(RESULTS, wet_source(w)),
    output:
        restart=layout.wetted_restart(RESULTS, "{wet_state_id}"),
        summary=layout.wetted_summary(RESULTS, "{wet_state_id}"),
    log:
        layout.log_file(RESULTS, "wet_sample", "{wet_state_id}"),
    priority: priority_of("wet", "wet_state_id")
    conda:
        "../../envs/ftmodes.yaml"
    threads: 1
    resources:
        **stage_resources("wet", wet_params),
    params:
        state=wet_params,
    script:
        "../../scripts/wet_sample.py"
