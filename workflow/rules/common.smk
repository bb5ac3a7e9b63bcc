# Helpers shared by every rule: the validated config and the run matrix.

from ftmodes import config as ftconfig
from ftmodes import layout
from ftmodes.job_resources import LIGGGHTS_STAGES, job_priorities, job_resources

try:
    # Validate (defaults filled in) before any job is planned; the message names the offending key.
    config = ftconfig.validate_config(config)
except ftconfig.ConfigError as err:
    raise WorkflowError(str(err))

RESULTS = config["results_dir"]
RUNS = ftconfig.run_table(config)
STATES = ftconfig.state_table(config)
COMPRESSED = ftconfig.compressed_table(config)
SAMPLES = ftconfig.sample_table(config)
# what the build's cache key hashes (envs/liggghts/build.sh): a README edit must not re-run the study
LIGGGHTS_RECIPE = sorted(
    ["envs/liggghts/build.sh"]
    + [str(p) for d in ("patches", "models") for p in Path("envs/liggghts", d).rglob("*") if p.is_file()]
)


WET_STATES = {sid: s for sid, s in STATES.items() if s.suction_kpa is not None}
RETENTION_STATES = {s.state_id: s for s in ftconfig.retention_states(config)}
# the suction sweep (rule suction_sweep) where the wet runs have two suctions at least; the retention curve's
# look at their wetted states (pendular validity) where it has them
SWEEP_SUCTIONS = sorted({r.state.suction_kpa for r in RUNS.values() if r.state.suction_kpa is not None})
SWEEP_RETENTION = sorted(
    {r.state.state_id for r in RUNS.values() if r.state.suction_kpa is not None} & set(RETENTION_STATES)
)


wildcard_constraints:
    sample_id="|".join(SAMPLES) or "NONE",
    compressed_id="|".join(COMPRESSED) or "NONE",
    wet_state_id="|".join(WET_STATES) or "NONE",
    run_id="|".join(RUNS) or "NONE",


# The LIGGGHTS stages' params carry their limits (step caps, the time limit) at fixed values: a limit raised
# in the config must not re-run finished stages (rerun-triggers: params); each script puts the config's value
# back (ftconfig.workflow_params, ftconfig.with_config_caps).
def sample_params(wildcards):
    return ftconfig.workflow_params(ftconfig.prepare_parameters(config, SAMPLES[wildcards.sample_id]))


def compress_params(wildcards):
    return ftconfig.workflow_params(ftconfig.compress_parameters(config, COMPRESSED[wildcards.compressed_id]))


def wet_params(wildcards):
    return ftconfig.workflow_params(ftconfig.wet_parameters(config, WET_STATES[wildcards.wet_state_id]))


def retention_descriptions():
    """The retention curve's states as its table and the study dataset name them: each description with its
    sample's preparation friction (the paper's too)."""
    return {
        sid: {**ftconfig.describe_state(s), "prep_friction": s.sample.prep_friction}
        for sid, s in RETENTION_STATES.items()
    }


def report_config():
    """The config the report rules read, its limits held as the stages' are: a raised limit re-runs no report."""
    return ftconfig.workflow_params(config)


def wet_source(wildcards):
    """The compressed state a wetted state (of either bridge law) starts from."""
    return WET_STATES[wildcards.wet_state_id].compressed_id


def state_restart(run_id):
    """The restart file a run shears from: the compressed sample, or its wetted version."""
    return str(ftconfig.shear_start_restart(RESULTS, RUNS[run_id]))


def shear_params(wildcards):
    return ftconfig.workflow_params(ftconfig.shear_parameters(config, RUNS[wildcards.run_id]))


def run_description(wildcards):
    return ftconfig.run_description(config, RUNS[wildcards.run_id])


# the longest chains of LIGGGHTS jobs first, and a finished job's Python stages before them (job_priorities)
PRIORITIES = job_priorities(config)


def priority_of(stage, wildcard):
    """A rule's priority: its job's entry in PRIORITIES, by the rule's wildcard."""
    return lambda wildcards: PRIORITIES[stage][wildcards[wildcard]]


def stage_resources(stage, params_of=None):
    """Resources of a stage's jobs (ftmodes.job_resources): time limit and memory from the run's size and
    stage, MPI tasks = the rule's threads (1 unless raised, e.g. by profiles/slurm or --set-threads shear=4) at
    one CPU each, and for several ranks the `mpi` resource that tells the SLURM executor plugin to leave the
    launch (mpirun, or what a profile's set-resources names) to the job itself."""

    def estimate(wildcards, threads, attempt=1):
        return job_resources(stage, params_of(wildcards) if params_of else None, threads, attempt)

    resources = dict(
        runtime=lambda wildcards, threads, attempt: estimate(wildcards, threads, attempt)["runtime"],
        mem_mb=lambda wildcards, threads: estimate(wildcards, threads)["mem_mb"],
        tasks=lambda wildcards, threads: threads,
        cpus_per_task=1,
    )
    if stage in LIGGGHTS_STAGES:
        resources["mpi"] = lambda wildcards, threads: "mpirun" if threads > 1 else ""
        resources["nodes"] = 1  # the ranks share one node (mpirun starts them there)
    return resources
