# The wide loose samples' preparation friction against their interior void ratio (issue: the paper's wide
# loose e 0.63 ± 0.03; the paper's frictions 0.3 Hooke / 0.9 Hertz give 0.674 / 0.680 at full size). Laid
# over config/config.yaml; only the preparations are asked for (a full-size Hertz one costs minutes, a Hooke
# wide one ~2 M steps, ~1.5 core-hours, its step set by the smallest sphere; the scan is at full size, the box
# the study uses, rather than on smaller boxes whose wall layers shift e):
#   snakemake --cores 2 --configfile config/config.yaml config/friction-scan.yaml -- \
#     results/samples/hooke-wide-loose-pf0.1-seed1/prepared.json results/samples/hooke-wide-loose-pf0.2-seed1/prepared.json \
#     results/samples/hertz-wide-loose-pf0.3-seed1/prepared.json results/samples/hertz-wide-loose-pf0.5-seed1/prepared.json
# The chosen frictions go into config/beyond.yaml (config/README.md, "The second act").
preparation:
  friction:
    loose:
      hooke: {narrow: 0.3, wide: [0.3, 0.1, 0.2]}
      hertz: {narrow: 0.9, wide: [0.9, 0.3, 0.5]}
