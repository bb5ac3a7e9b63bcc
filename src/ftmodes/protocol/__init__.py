"""LIGGGHTS protocol of the study: sample preparation, isotropic compression, wetting and triaxial shear.

`stages` holds the four stage functions the Snakemake scripts call; `geometry` generates the particle
list and wall meshes; `numerics` derives time steps, contact parameters and reduced stresses;
`runner` renders the input templates (templates/*.in, package data) and runs LIGGGHTS with blow-up checks.
"""
