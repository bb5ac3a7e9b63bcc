"""The paper's stated values that this project compares against (Wang 2017, "Force transmission modes of
non-cohesive and cohesive materials at the critical state"): one home for the replication table, the status
tool and the capillary comparison. The study's own parameters (Table 1) are the schema's defaults."""

# void ratio after preparation, by (PSD, density) (paper 2.5: "about 0.63", "around 0.73", ...)
PREP_VOID_RATIO = {("narrow", "dense"): 0.63, ("narrow", "loose"): 0.73,
                   ("wide", "dense"): 0.54, ("wide", "loose"): 0.63}

# degree of saturation of the wet samples at the suction it is quoted for (paper 4.1)
DEGREE_OF_SATURATION = 0.10
DEGREE_OF_SATURATION_SUCTION_KPA = 20.0

# the capillary bridge of the paper's figures: equal spheres of the mean diameter 0.02 mm, water
PARTICLE_RADIUS_M = 1e-5
SURFACE_TENSION_N_PER_M = 0.073
SUCTIONS_PA = (5e3, 20e3, 50e3, 200e3)
