# The bridge-law comparison at the quick size (with config/quick.yaml): the wet study only (Hertz, narrow,
# dense and loose at 10 kPa: the dry references and s = 20 kPa), each wet state wetted and sheared with the
# toroidal and the exact bridge, three seeds.
#   snakemake --cores 2 --configfile config/quick.yaml config/quick-bridge-law.yaml
seeds: [1, 2, 3]
results_dir: results/quick-bridge-law
studies:
  dry: {enabled: false}
  wet: {}
capillary: {surface_tension_n_per_m: 0.073, contact_angle_deg: 0.0, model: [toroidal, exact]}
