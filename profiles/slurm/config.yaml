# Workflow profile for a SLURM cluster: `snakemake --workflow-profile profiles/slurm` (or
# `make reproduce PROFILE=slurm`). Every job becomes one sbatch job through snakemake-executor-plugin-slurm
# (pinned in envs/requirements.txt). Times and memory come from each rule's resources, estimated per run
# by ftmodes.job_resources from the run's size and stage (README.md, "Running on a cluster").
executor: slurm
jobs: 100                 # jobs queued or running at a time (the default study has 60)
latency-wait: 60          # shared file systems may show a job's outputs late
retries: 1                # a retry gets twice the time limit; a shear resumes from its checkpoint
rerun-incomplete: true

# The simulations run on OpenMPI LIGGGHTS (envs/liggghts/build.sh --mpi). A `--config ...` given on the
# command line replaces this block: add liggghts_flavour=mpi to it.
config:
  liggghts_flavour: mpi

# MPI ranks per job (= sbatch --ntasks, one CPU each): the shear is ~80 % of the study's core hours and
# the preparation of the Hooke wide PSD samples the next longest single job.
set-threads:
  shear: 4
  prepare_sample: 4
  wet_sample: 2

# Site settings: uncomment and fill in. `mpi` is the rank launcher of the LIGGGHTS rules run on several
# ranks (default mpirun on the job's one node; e.g. "srun --mpi=pmix" where SLURM has PMIx).
# default-resources:
#   slurm_account: "my_account"
#   slurm_partition: "compute"
# set-resources:
#   shear:
#     mpi: "srun --mpi=pmix"
# Without SLURM accounting (sacct says "accounting storage is disabled") poll with squeue instead:
# slurm-status-command: squeue
# as profiles/default: edits of thin scripts or environment files never re-run finished DEM stages
rerun-triggers: [mtime, params, input]
