$schema: "https://json-schema.org/draft/2020-12/schema"
title: ftmodes study configuration
description: >
  The DEM parameter study of Wang (2017), "Force transmission modes of non-cohesive and cohesive materials
  at the critical state". Defaults reproduce the paper (sections 2.5, 3.1, 4.1; Table 1).
type: object
additionalProperties: false
required: [studies]
properties:
  seeds:
    description: Random seeds of the particle insertion; several seeds give replicates of every run.
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 1}
    default: [1]
  suctions_kpa:
    description: Matric suctions (kPa) of the wet study; one wet run per suction and density.
    type: array
    uniqueItems: true
    items: {type: number, exclusiveMinimum: 0}
    default: [20]
  results_dir:
    description: Where every output lands (relative to the working directory).
    type: string
    default: results
  material:
    type: object
    additionalProperties: false
    default: {}
    properties:
      mean_diameter_m: {type: number, exclusiveMinimum: 0, default: 2.0e-5, description: "mean particle diameter d̄ (m)"}
      particle_density_kg_m3: {type: number, exclusiveMinimum: 0, default: 2500}
      friction: {type: number, minimum: 0, default: 0.5, description: "inter-particle friction μ during compression and shear"}
      wall_friction: {type: number, minimum: 0, maximum: 0, default: 0.0, description: "walls are smooth (frictionless)"}
  contact_models:
    description: Parameters of the two contact laws (Table 1).
    type: object
    additionalProperties: false
    default: {}
    properties:
      hertz:
        type: object
        additionalProperties: false
        default: {}
        properties:
          youngs_modulus_pa: {type: number, exclusiveMinimum: 0, default: 7.0e+10}
          poisson_ratio: {type: number, minimum: 0, exclusiveMaximum: 0.5, default: 0.25}
          restitution: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.2}
      hooke:
        type: object
        additionalProperties: false
        default: {}
        properties:
          kn_n_per_m: {type: number, exclusiveMinimum: 0, default: 1.0e+5}
          kt_n_per_m: {type: number, exclusiveMinimum: 0, default: 1.0e+5}
          damping_ratio: {type: number, minimum: 0, maximum: 1, default: 0.7}
  psds:
    description: Particle size distributions, uniform by weight between min and max (multiples of d̄).
    type: object
    default:
      narrow: {min_ratio: 0.9, max_ratio: 1.1}
      wide: {min_ratio: 0.5, max_ratio: 1.5}
    minProperties: 1
    additionalProperties:
      type: object
      additionalProperties: false
      required: [min_ratio, max_ratio]
      properties:
        min_ratio: {type: number, exclusiveMinimum: 0}
        max_ratio: {type: number, exclusiveMinimum: 0}
  preparation:
    type: object
    additionalProperties: false
    default: {}
    properties:
      friction:
        description: Inter-particle friction during radius expansion; sets the density (paper 2.5).
        type: object
        additionalProperties: false
        default: {}
        properties:
          dense:
            type: object
            additionalProperties: false
            default: {}
            properties:
              hooke: {type: number, minimum: 0, default: 0.0}
              hertz: {type: number, minimum: 0, default: 0.0}
          loose:
            type: object
            additionalProperties: false
            default: {}
            properties:
              hooke: {type: number, minimum: 0, default: 0.3}
              hertz: {type: number, minimum: 0, default: 0.9}
  rve:
    type: object
    additionalProperties: false
    default: {}
    properties:
      edge_diameters: {type: number, minimum: 3, default: 20, description: "cubic RVE edge in mean diameters"}
  shear:
    type: object
    additionalProperties: false
    default: {}
    properties:
      target_axial_strain: {type: number, exclusiveMinimum: 0, maximum: 0.6, default: 0.30}
      snapshot_strains:
        type: array
        minItems: 1
        items: {type: number, minimum: 0, maximum: 0.6}
        default: [0.0, 0.02, 0.05, 0.10, 0.20, 0.30]
      ufr_limit: {type: number, exclusiveMinimum: 0, default: 0.01, description: "max unbalanced-force ratio"}
  studies:
    type: object
    additionalProperties: false
    required: [dry, wet]
    properties:
      dry:
        description: Dry study from the same dimensionless stress (paper 3.1).
        type: object
        additionalProperties: false
        default: {}
        properties:
          enabled: {type: boolean, default: true}
          dimensionless_stress: {type: number, exclusiveMinimum: 0, default: 0.001, description: "σ* of eq 14 (Hooke) / eq 15 (Hertz)"}
          contact_models:
            type: array
            minItems: 1
            uniqueItems: true
            items: {enum: [hooke, hertz]}
            default: [hooke, hertz]
          psds:
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: string}
            default: [narrow, wide]
          densities:
            type: array
            minItems: 1
            uniqueItems: true
            items: {enum: [dense, loose]}
            default: [dense, loose]
      wet:
        description: Wet study at an absolute confining stress (paper 4.1).
        type: object
        additionalProperties: false
        default: {}
        properties:
          enabled: {type: boolean, default: true}
          confining_stress_kpa: {type: number, exclusiveMinimum: 0, default: 10}
          contact_model: {enum: [hooke, hertz], default: hertz}
          psds:
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: string}
            default: [narrow]
          densities:
            type: array
            minItems: 1
            uniqueItems: true
            items: {enum: [dense, loose]}
            default: [dense, loose]
          dry_reference: {type: boolean, default: true, description: "also shear the dry samples at the same stress"}
  capillary:
    type: object
    additionalProperties: false
    default: {}
    properties:
      surface_tension_n_per_m: {type: number, exclusiveMinimum: 0, default: 0.073}
      contact_angle_deg: {type: number, minimum: 0, maximum: 90, default: 0.0}
  numerics:
    description: Solver numerics of the LIGGGHTS protocol (time step, servo, rates, checkpoints).
    type: object
    default: {}
  analysis:
    type: object
    additionalProperties: false
    default: {}
    properties:
      pdf_bins: {type: integer, minimum: 2, default: 60}
      pdf_range: {type: array, items: {type: number, minimum: 0}, minItems: 2, maxItems: 2, default: [0.0, 3.0]}
      critical_window_strain: {type: number, exclusiveMinimum: 0, default: 0.05, description: "last strain span defining the critical state"}
      peak_strain: {type: number, minimum: 0, default: 0.02}
      direction_bins: {type: integer, minimum: 2, default: 18}
