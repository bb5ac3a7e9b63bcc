# Sample preparation (radius expansion), isotropic compression, and wetting (paper 2.5, 3.1, 4.1).


rule prepare_sample:
    input:
        # ancient: a rebuilt solver (same or new key) does not invalidate finished simulations; see README
        solver=ancient(rules.build_liggghts.output),
    output:
        restart=layout.prepared_restart(RESULTS, "{sample_id}"),
        summary=layout.prepared_summary(RESULTS, "{sample_id}"),
    params:
        sample=sample_params,
    threads: 1
    resources:
        **stage_resources("prepare", sample_params),
    log:
        layout.log_file(RESULTS, "prepare_sample", "{sample_id}"),
    conda:
        "../../envs/ftmodes.yaml"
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
    params:
        state=compress_params,
    threads: 1
    resources:
        **stage_resources("compress", compress_params),
    log:
        layout.log_file(RESULTS, "compress_sample", "{compressed_id}"),
    conda:
        "../../envs/ftmodes.yaml"
    script:
        "../../scripts/compress_sample.py"


rule wet_sample:
    input:
        # ancient: a rebuilt solver (same or new key) does not invalidate finished simulations; see README
        solver=ancient(rules.build_liggghts.output),
        restart=layout.compressed_restart(RESULTS, "{compressed_id}"),
        summary=layout.compressed_summary(RESULTS, "{compressed_id}"),
    output:
        restart=layout.wetted_restart(RESULTS, layout.wet_state_id("{compressed_id}", "{suction_tag}")),
        summary=layout.wetted_summary(RESULTS, layout.wet_state_id("{compressed_id}", "{suction_tag}")),
    wildcard_constraints:
        suction_tag=r"[0-9.]+",
    params:
        state=wet_params,
    threads: 1
    resources:
        **stage_resources("wet", wet_params),
    log:
        layout.log_file(RESULTS, "wet_sample", layout.wet_state_id("{compressed_id}", "{suction_tag}")),
    conda:
        "../../envs/ftmodes.yaml"
    script:
        "../../scripts/wet_sample.py"
