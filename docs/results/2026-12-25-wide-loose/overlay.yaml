# the paper's matrix plus the two wide loose dry runs prepared at the paper's density (issue 34 part 4)
preparation:
  friction:
    loose:
      hooke: {narrow: 0.3, wide: [0.3, 0.1]}
      hertz: {narrow: 0.9, wide: [0.9, 0.3]}
