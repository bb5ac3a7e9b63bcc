# The study's second act, laid over config/config.yaml (the paper's matrix stays as it is and re-runs nothing):
#   make reproduce OVERLAY=config/beyond.yaml        (or: snakemake --cores 2 --configfile config/config.yaml config/beyond.yaml)
#   make report OVERLAY=config/beyond.yaml
# config/README.md ("The second act") says what each part adds and what it costs.

# The wet study's suctions (kPa): the paper's 20 and a full-size sweep (Hertz, narrow, 10 kPa, toroidal).
suctions_kpa: [20, 50, 100, 200]

capillary:
  # each wet state with the toroidal meniscus and, at 20 kPa only, the exact Young-Laplace meniscus
  model: [toroidal, exact]
  model_suctions_kpa: {exact: [20]}

studies:
  # the water-retention curve of the pendular regime: both 10 kPa Hertz narrow states (dense, loose) wetted at
  # 10-1000 kPa with both laws, the wetting alone (schema defaults: suctions and laws)
  retention: {enabled: true}

preparation:
  friction:
    loose:
      # the wide loose samples at the paper's density (config/friction-scan.yaml, full size, e 0.63 ± 0.03):
      # Hertz friction 0.3 gives interior e 0.636 (the paper's 0.9: 0.680), Hooke 0.1 gives 0.613 (the
      # paper's 0.3: 0.674). The paper's frictions stay for the narrow samples and beside them for the wide
      # ones, so the paper's runs keep their ids and results.
      hooke: {narrow: 0.3, wide: [0.3, 0.1]}
      hertz: {narrow: 0.9, wide: [0.9, 0.3]}
