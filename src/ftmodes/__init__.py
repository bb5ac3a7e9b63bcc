"""ftmodes: force transmission modes of dry and wet granular materials at the critical state.

A reproducible LIGGGHTS DEM parameter study (Wang 2017, Materials 10:1014) run by Snakemake.
"""

__version__ = "0.1.0"
