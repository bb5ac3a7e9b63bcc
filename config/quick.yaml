# Quick profile: the full study matrix on a small RVE and a shorter shear, for a fast end-to-end look and
# for CI. Physics and parameters are the paper's; only the RVE size and the strain path are reduced, so the
# numbers are noisy and are not the study's results.
suctions_kpa: [20]
seeds: [1]
results_dir: results/quick
rve:
  edge_diameters: 6
shear:
  target_axial_strain: 0.10
  snapshot_strains: [0.0, 0.02, 0.05, 0.10]
studies:
  dry: {}
  wet: {}
analysis:
  critical_window_strain: 0.03
