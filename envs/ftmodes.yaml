# Conda description of the Python environment, for users who run Snakemake with --use-conda.
# The default route is a plain venv from the exact pins in envs/requirements.txt (see Makefile).
channels: [conda-forge]
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r requirements.txt
      - -e ..
