# Sample preparation (radius expansion), isotropic compression, and wetting (paper 2.5, 3.1, 4.1).


rule prepare_sample:
    input:
        # ancient: a rebuilt solver (same or new key) does not invalidate finished simulations; see README
        solver=ancient(rules.build_liggghts.output),
    output:
        restart=f"{RESULTS}/samples/{{sample_id}}/prepared.restart",
        summary=f"{RESULTS}/samples/{{sample_id}}/prepared.json",
    params:
        sample=sample_params,
    threads: 1
    resources:
        **stage_resources("prepare", sample_params),
    log:
        f"{RESULTS}/logs/prepare_sample/{{sample_id}}.log",
    conda:
        "../../envs/ftmodes.yaml"
    script:
        "../../scripts/prepare_sample.py"


rule compress_sample:
    input:
        # ancient: a rebuilt solver (same or new key) does not invalidate finished simulations; see README
        solver=ancient(rules.build_liggghts.output),
        restart=lambda w: f"{RESULTS}/samples/{COMPRESSED[w.compressed_id].sample.sample_id}/prepared.restart",
        summary=lambda w: f"{RESULTS}/samples/{COMPRESSED[w.compressed_id].sample.sample_id}/prepared.json",
    output:
        restart=f"{RESULTS}/states/{{compressed_id}}/compressed.restart",
        summary=f"{RESULTS}/states/{{compressed_id}}/compressed.json",
    params:
        state=compress_params,
    threads: 1
    resources:
        **stage_resources("compress", compress_params),
    log:
        f"{RESULTS}/logs/compress_sample/{{compressed_id}}.log",
    conda:
        "../../envs/ftmodes.yaml"
    script:
        "../../scripts/compress_sample.py"


rule wet_sample:
    input:
        # ancient: a rebuilt solver (same or new key) does not invalidate finished simulations; see README
        solver=ancient(rules.build_liggghts.output),
        restart=f"{RESULTS}/states/{{compressed_id}}/compressed.restart",
        summary=f"{RESULTS}/states/{{compressed_id}}/compressed.json",
    output:
        restart=f"{RESULTS}/states/{{compressed_id}}-s{{suction_tag}}kPa/wetted.restart",
        summary=f"{RESULTS}/states/{{compressed_id}}-s{{suction_tag}}kPa/wetted.json",
    wildcard_constraints:
        suction_tag=r"[0-9.]+",
    params:
        state=wet_params,
    threads: 1
    resources:
        **stage_resources("wet", wet_params),
    log:
        f"{RESULTS}/logs/wet_sample/{{compressed_id}}-s{{suction_tag}}kPa.log",
    conda:
        "../../envs/ftmodes.yaml"
    script:
        "../../scripts/wet_sample.py"
