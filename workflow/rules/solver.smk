# LIGGGHTS 3.8.0 from Debian's source package, patched, with our capillary model; cached outside the
# clone by a hash of the recipe (envs/liggghts/), so this is instant once built.


rule build_liggghts:
    input:
        LIGGGHTS_RECIPE,
    output:
        f"{RESULTS}/solver/liggghts.path",
    log:
        f"{RESULTS}/logs/build_liggghts.log",
    conda:
        "../../envs/ftmodes.yaml"
    shell:
        "bash envs/liggghts/build.sh --print-path > {output} 2> {log}"
