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
  # a 6 d̄ RVE at 10 kPa has an unbalanced-force ratio of ~0.007 even at 2 % of the rate cap (few, rattling
  # particles), so the paper's 0.01 would stall the quick profile; 0.03 keeps it quasi-static enough to look.
  ufr_limit: 0.03
studies:
  dry: {}
  wet: {}
analysis:
  critical_window_strain: 0.03
  interior_margin_diameters: 1.0    # a 6 d̄ cube: a 2 d̄ wall band would leave ~8 interior particles
# Faster numerics for the small RVE (the full study keeps the defaults): quicker quasi-static growth and
# an axial-rate cap of inertial number 1e-2 instead of 1e-3 in shear (the UFR bound still holds; the
# lateral servo's speed limit scales with the cap, so it tracks the faster dilation in proportion).
numerics:
  # a 6 d̄ cube jams looser than 20 d̄ (wall layers): 0.53/0.50 lands every quick sample within the edge
  # tolerance in one radius-expansion pass, where the study's 0.60/0.57 needed a second pass for 7 of 8.
  # Slow growth at I = 0.1 jams the quick Hooke wide samples at the solid fraction of I = 0.05 (0.5157 and
  # 0.5156 dense, 0.5107 and 0.5102 loose) in half the steps.
  prep: {slow_inertial_number: 0.1, jam_relax_steps: 500, solid_fraction_guess: {dense: 0.53, loose: 0.50}}
  # a 10x faster servo wall cap: the P servo's approach and its closing both scale with it
  compress: {inertial_number: 1.0e-2}
  wet: {min_steps: 5000}
# Lateral servo: the full study's wave-crossing design (stable by construction; the older per-step design
# lost a quick Hooke wide dense sample in CI). The lateral walls of a 6 d̄ RVE carry ~40 contacts each and
# their stress fluctuates by several %, so the lateral pause rule is off here (with it at 5 % the quick
# 10 kPa runs paused a quarter of the time); the full study keeps the 2 % of the specification.
# The quick profile keeps the damped-wall servo of before 2026-12-16 evening: with the full study's
# elastic-wall, faster loop (docs/protocol.md) the 6 d̄ Hertz narrow dense 10 kPa run paused 26 % of the time
# (UFR median 0.022, quick limit 0.03) and needed ~1.0e6 steps to 7.1 % strain, against 20 %, 0.020 and
# 0.70e6 with this servo: ~1.45x the steps, too close to the quick test's 28 min on a slow VM.
  shear: {inertial_number_max: 1.0e-2, checkpoint_every: 5000, lateral_tolerance: 0,
          wall_damping_scale: 1.0, servo_crossings: 1.0, servo_integral_crossings: 0.5}
