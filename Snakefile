# The force-transmission-modes DEM study (Wang 2017) as a Snakemake DAG.
#   snakemake --cores 2                                  full study (config/config.yaml)
#   snakemake --cores 2 --configfile config/quick.yaml   quick profile (small RVE)
# Rules live in workflow/rules/, one concern each; logic lives in the ftmodes package (src/ftmodes).

from snakemake.utils import min_version

# the DAG relies on Snakemake 9's ancient() + rerun-trigger behaviour (see the Makefile); tested with 9.27.1
min_version("9.27")


configfile: "config/config.yaml"


include: "workflow/rules/common.smk"
include: "workflow/rules/solver.smk"
include: "workflow/rules/sample.smk"
include: "workflow/rules/shear.smk"
include: "workflow/rules/convert.smk"
include: "workflow/rules/analysis.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/retention.smk"


# on the submitting machine (e.g. a cluster's login node): a cached build is instant, and compute nodes may
# lack the compilers
localrules:
    build_liggghts,


rule all:
    default_target: True
    input:
        f"{RESULTS}/summary.csv",
        f"{RESULTS}/report/replication.md",
        # every run side by side (ftmodes.open_study)
        layout.study_dataset(RESULTS),
        # the bridge-law comparison where capillary.model lists both laws
        [f"{RESULTS}/report/bridge_law/comparison.md"] if len(ftconfig.bridge_laws(config)) > 1 else [],
        # the suction sweep where the wet runs have two suctions at least
        [f"{RESULTS}/report/suction_sweep/sweep.md"] if len(SWEEP_SUCTIONS) > 1 else [],
        # the water-retention curve where studies.retention is enabled
        [f"{RESULTS}/report/retention/retention.csv"] if RETENTION_STATES else [],
