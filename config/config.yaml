# The study of Wang (2017), "Force transmission modes of non-cohesive and cohesive materials at the
# critical state", Materials 10:1014. Every value below is the paper's (sections 2.5, 3.1, 4.1; Table 1).
# Keys left out take the defaults of src/ftmodes/config.schema.yaml (which are the same values); config/README.md
# explains every key.

# Matric suctions of the wet study (kPa): one wet run per suction and density. Add one to extend the study.
suctions_kpa: [20]

# Random seeds of the particle insertion; more seeds give replicates of every run.
seeds: [1]

material:
  mean_diameter_m: 2.0e-5          # d̄ = 0.02 mm
  particle_density_kg_m3: 2500
  friction: 0.5                     # μ in compression and shear

contact_models:
  hertz: {youngs_modulus_pa: 7.0e+10, poisson_ratio: 0.25, restitution: 0.2}
  hooke: {kn_n_per_m: 1.0e+5, kt_n_per_m: 1.0e+5, damping_ratio: 0.7}

psds:                               # uniform by weight, in multiples of d̄
  narrow: {min_ratio: 0.9, max_ratio: 1.1}
  wide: {min_ratio: 0.5, max_ratio: 1.5}

preparation:
  friction:                         # friction during radius expansion sets the density
    dense: {hooke: 0.0, hertz: 0.0}
    loose: {hooke: 0.3, hertz: 0.9}

rve:
  edge_diameters: 20                # cubic RVE, ≈9000 spheres

shear:
  target_axial_strain: 0.30
  snapshot_strains: [0.0, 0.02, 0.05, 0.10, 0.20, 0.30]
  ufr_limit: 0.01                   # unbalanced-force ratio bound (quasi-static)

studies:
  dry:                              # paper 3.1: 2 models × 2 PSDs × 2 densities = 8 runs
    dimensionless_stress: 0.001     # σ* of eq 14 (Hooke) and eq 15 (Hertz)
    contact_models: [hooke, hertz]
    psds: [narrow, wide]
    densities: [dense, loose]
  wet:                              # paper 4.1: Hertz, narrow, 10 kPa; dry references + one run per suction
    confining_stress_kpa: 10
    contact_model: hertz
    psds: [narrow]
    densities: [dense, loose]
    dry_reference: true

capillary:
  surface_tension_n_per_m: 0.073    # water
  contact_angle_deg: 0.0

analysis:
  pdf_bins: 60                      # 60 equal bins over 0–3 (paper 3.2)
  pdf_range: [0.0, 3.0]
  critical_window_strain: 0.05      # the last 5 % of axial strain define the critical state
  peak_strain: 0.02
