# The workflow's default profile (Snakemake reads profiles/default by itself; `--workflow-profile none`
# skips it). A job re-runs when an output is missing or older than its inputs, when the parameters it reads
# changed, or when its set of inputs changed; not because a thin script or an environment file was edited:
# that must not re-run days of DEM (a finished sample, state or shear is only ever redone on purpose,
# with --forcerun).
rerun-triggers: [mtime, params, input]
# A job killed with its Snakemake (SIGKILL, a lost machine) leaves its outputs marked incomplete; the same
# command then removes them and runs the job again instead of stopping. The study's long jobs keep their
# checkpoints outside their outputs, so a re-run resumes where they were.
rerun-incomplete: true
