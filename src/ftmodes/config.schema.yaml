$schema: "https://json-schema.org/draft/2020-12/schema"
title: ftmodes study configuration
description: >
  The DEM parameter study of Wang (2017), "Force transmission modes of non-cohesive and cohesive materials
  at the critical state". Defaults reproduce the paper (sections 2.5, 3.1, 4.1; Table 1).
type: object
additionalProperties: false
required: [studies]
$defs:
  name:
    description: >
      A name the config gives (a PSD's, a density's): it becomes part of ids, of paths under results_dir and
      of the LIGGGHTS inputs, so it holds only lower-case letters, digits and _, starting with a letter
      (config/README.md, "Names").
    type: string
    pattern: "^[a-z][a-z0-9_]*$"
    maxLength: 40
  prep_friction:
    description: >
      The preparation friction of one density and contact law: a number in [0, 2] for every PSD, or a mapping
      PSD name -> a number in [0, 2] or a list of distinct numbers in [0, 2] (one sample per friction). A
      mapping names every PSD the studies prepare with that density and law. A sample of another friction
      than the paper's (this key's default) is another sample: its id and those of its states and runs carry
      "-pf<friction>" (config/README.md, "Preparation friction").
    type: [number, object]
    minimum: 0
    maximum: 2
    minProperties: 1
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties:
      type: [number, array]
      minimum: 0
      maximum: 2
      minItems: 1
      uniqueItems: true
      items: {type: number, minimum: 0, maximum: 2}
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
  liggghts_flavour:
    description: >
      LIGGGHTS build the simulations use: serial (MPI stubs, one rank per run) or mpi (OpenMPI, needed
      for a rule run on several ranks, e.g. `--set-threads shear=4`; profiles/slurm sets it). Switching
      re-runs only the solver rule: finished simulations are kept.
    type: string
    enum: [serial, mpi]
    default: serial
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
    propertyNames: {$ref: "#/$defs/name"}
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
        description: >
          Inter-particle friction during radius expansion; sets the density (paper 2.5). Per density and
          contact law: one number, or one per PSD (#/$defs/prep_friction). The defaults are the paper's.
        type: object
        additionalProperties: false
        default: {}
        properties:
          dense:
            type: object
            additionalProperties: false
            default: {}
            properties:
              hooke: {$ref: "#/$defs/prep_friction", default: 0.0}
              hertz: {$ref: "#/$defs/prep_friction", default: 0.0}
          loose:
            type: object
            additionalProperties: false
            default: {}
            properties:
              hooke: {$ref: "#/$defs/prep_friction", default: 0.3}
              hertz: {$ref: "#/$defs/prep_friction", default: 0.9}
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
            items: {$ref: "#/$defs/name"}
            default: [narrow, wide]
          densities:
            type: array
            minItems: 1
            uniqueItems: true
            items: {enum: [dense, loose]}
            default: [dense, loose]
          model_seeds:
            description: >
              The seeds of one contact model's dry runs, in place of the top-level seeds: {hertz: [1, 2]} adds a
              second seed of the Hertz runs alone (replicates where a claim needs the seed-to-seed scatter, at a
              fraction of the cost of a second seed of everything). Each model named must be in
              contact_models. Left out: every model at the top-level seeds. It enters no stage's parameters.
            type: object
            additionalProperties: false
            properties:
              hooke: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 1}}
              hertz: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 1}}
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
            items: {$ref: "#/$defs/name"}
            default: [narrow]
          densities:
            type: array
            minItems: 1
            uniqueItems: true
            items: {enum: [dense, loose]}
            default: [dense, loose]
          dry_reference: {type: boolean, default: true, description: "also shear the dry samples at the same stress"}
      retention:
        description: >
          The water-retention curve of the pendular regime: the wet study's compressed states (its contact
          model, PSDs, densities, confining stress and seeds) wetted at each suction with each bridge law, the
          wetting stage alone (no shear); report/retention/ (ftmodes.report.retention). Wet states it shares
          with the wet study's runs are wetted once.
        type: object
        additionalProperties: false
        default: {}
        properties:
          enabled: {type: boolean, default: false}
          suctions_kpa:
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: number, exclusiveMinimum: 0}
            default: [10, 15, 20, 30, 50, 100, 200, 500, 1000]
          models:
            type: array
            minItems: 1
            uniqueItems: true
            items: {enum: [toroidal, exact]}
            default: [toroidal, exact]
          overlap_share_limit: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.05, description: "share of particles with two meeting menisci above which the figure marks a state as beyond the pendular regime"}
  capillary:
    type: object
    additionalProperties: false
    default: {}
    properties:
      surface_tension_n_per_m: {type: number, exclusiveMinimum: 0, default: 0.073}
      contact_angle_deg: {type: number, minimum: 0, maximum: 90, default: 0.0}
      model:
        description: >
          Bridge law of the wet runs: toroidal (the paper's toroidal meniscus, LIGGGHTS capillary/toroidal) or
          exact (the exact Young-Laplace meniscus, capillary/exact, tabulated by ftmodes.capillary.young_laplace
          at stage time); a list runs each wet state with every law named (toroidal runs keep their ids,
          exact runs and states carry "-exact"). Exact needs contact_angle_deg < 90. Left out: toroidal (no
          default is filled in, so that a configuration without the key is the one of before the choice).
        oneOf:
          - {enum: [toroidal, exact]}
          - {type: array, minItems: 1, uniqueItems: true, items: {enum: [toroidal, exact]}}
      model_suctions_kpa:
        description: >
          Restricts a law of capillary.model to some suctions: {exact: [20]} runs the exact bridge at 20 kPa
          only while the other laws run at every suction of suctions_kpa. Each law named must be in
          capillary.model and each suction in suctions_kpa. Left out: every law at every suction. It enters
          no stage's parameters (a run's key is its own law and suction).
        type: object
        additionalProperties: false
        properties:
          toroidal: {type: array, minItems: 1, uniqueItems: true, items: {type: number, exclusiveMinimum: 0}}
          exact: {type: array, minItems: 1, uniqueItems: true, items: {type: number, exclusiveMinimum: 0}}
  numerics:
    description: Solver numerics of the LIGGGHTS protocol (time step, servo, rates, checkpoints); docs/protocol.md.
    type: object
    additionalProperties: false
    default: {}
    properties:
      size_classes: {type: integer, minimum: 1, default: 5, description: "particle diameter classes (atom types); Hooke damping is set per class pair"}
      dt_fraction_rayleigh: {type: number, exclusiveMinimum: 0, maximum: 0.5, default: 0.2, description: "Hertz: dt = this x Rayleigh time of the smallest sphere"}
      dt_fraction_hooke: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.025, description: "Hooke: dt = this x sqrt(m_min/k_n) (0.1 passed the single-pair check but heated dense 20 d̄ samples at 10 MPa)"}
      hooke_dt_coordination: {type: number, minimum: 1, default: 10, description: "Hooke dt check: contacts of a caged sphere (stiffness and damping add up)"}
      hooke_dt_safety: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.5, description: "Hooke dt must stay below this x the damped (normal and tangential) stability limit"}
      hooke_tangential_damping: {type: boolean, default: true, description: "paper: gamma_t = damping ratio 0.7 as for the normal direction"}
      skin_diameters: {type: number, exclusiveMinimum: 0, default: 0.1, description: "neighbour skin in d̄"}
      domain_factor: {type: number, minimum: 1.5, default: 1.7, description: "simulation domain edge / initial RVE edge"}
      wall_extent_factor: {type: number, minimum: 1.2, default: 1.5, description: "wall square edge / initial RVE edge (walls overlap at the edges)"}
      timeout_s: {type: number, exclusiveMinimum: 0, default: 36000, description: "hard (SIGKILL) limit of one LIGGGHTS process; a limit only (config.STAGE_CAPS): raising it re-keys no checkpoint and re-runs no finished stage, and a shear it stopped resumes from its checkpoint"}
      prep:
        type: object
        additionalProperties: false
        default: {}
        properties:
          solid_fraction_guess:
            type: object
            propertyNames: {$ref: "#/$defs/name"}
            additionalProperties: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.75}
            default: {dense: 0.60, loose: 0.57}
            description: "jamming solid fraction used to choose N for the target edge (refined by a second pass)"
          psd_solid_fraction_bonus: {type: number, default: 0.03, description: "added to the guess per unit of (max_ratio - min_ratio) (wider PSDs pack denser)"}
          initial_solid_fraction: {type: number, exclusiveMinimum: 0, maximum: 0.3, default: 0.2}
          expansion_steps: {type: integer, minimum: 100, default: 20000, description: "steps to grow radii from the initial size to the guessed jamming size"}
          check_every: {type: integer, minimum: 1, default: 100, description: "steps between radius increments and jamming checks"}
          jam_stress_hooke: {type: number, exclusiveMinimum: 0, default: 1.0e-6, description: "Hooke: wall stress x R̄/k_n that marks jamming"}
          jam_stress_hertz: {type: number, exclusiveMinimum: 0, default: 1.0e-8, description: "Hertz: wall stress / E* that marks jamming"}
          slow_coordination: {type: number, minimum: 0, default: 1.0, description: "growth switches from fast to slow (and velocities are zeroed) once the mean coordination exceeds this"}
          slow_inertial_number: {type: number, exclusiveMinimum: 0, default: 2.0e-2, description: "slow-phase radius growth rate as an inertial number at the jamming stress"}
          jam_coordination: {type: number, minimum: 0, default: 3.0, description: "jamming also needs this mean contacts per particle (a gas of colliding spheres has ~0)"}
          jam_checks: {type: integer, minimum: 1, default: 2, description: "consecutive checks above jam_stress"}
          relax_steps: {type: integer, minimum: 0, default: 2000, description: "relaxation of the rescaled packing with the shear friction (settle)"}
          jam_relax_steps: {type: integer, minimum: 1, default: 2000, description: "relaxation without growth that confirms a candidate jam"}
          edge_tolerance: {type: number, exclusiveMinimum: 0, default: 0.04, description: "accepted |edge/target - 1| after rescaling; else a second pass with the measured fraction"}
          max_passes: {type: integer, minimum: 1, default: 2}
          max_steps: {type: integer, minimum: 1000, default: 5000000, description: "a pass that has not jammed within this many steps stops with an error; a cap only (config.STAGE_CAPS): raising it re-keys nothing, re-runs no finished stage, and a pass it stopped resumes from its checkpoint. Full-size Hooke wide passes (16 356 spheres at 9.0e-11 s) need more than 2 000 000, the default until 2026-12-18: the slow growth starts at coordination 1 (solid fraction 0.30) and grows 0.019 in ln(solid fraction) per 100 000 steps with its jam checks"}
      compress:
        type: object
        additionalProperties: false
        default: {}
        properties:
          check_every: {type: integer, minimum: 1, default: 500}
          stress_tolerance: {type: number, exclusiveMinimum: 0, default: 0.01, description: "all |sigma_i/target - 1| below this"}
          ufr_limit: {type: number, exclusiveMinimum: 0, default: 0.01, description: "equilibrium: unbalanced-force ratio below this"}
          stable_checks: {type: integer, minimum: 1, default: 3}
          inertial_number: {type: number, exclusiveMinimum: 0, default: 1.0e-3, description: "servo wall speed cap as an inertial number at the target stress"}
          servo_kp: {type: number, exclusiveMinimum: 0, default: 0.3, description: "proportional gain of the six servo walls (wall speed = vel_max x kp x relative force error); 1.0 limit-cycles at 10 kPa (Hertz overlaps ~1e-10 m)"}
          servo_integral_steps: {type: number, minimum: 0, default: 5000, description: "integral time of the six servo walls in time steps, switched on once every wall stress is within integral_band of the target (a P-only servo lags a creeping loose sample: full-size Hertz narrow loose at 10 kPa sat 2-5 % below target for 100 000+ steps); 0 = P only"}
          integral_band: {type: number, exclusiveMinimum: 0, default: 0.1, description: "relative stress error below which the compression servo's integral action starts (no wind-up during the approach)"}
          damping_time_steps: {type: number, minimum: 0, default: 2000, description: "global viscous damping during compression and wetting (fix viscous, time constant in steps for a d̄ sphere; 0 = off); never in shear"}
          undamped_hold_steps: {type: integer, minimum: 0, default: 10000, description: "after the damped stage has converged, the damping is switched off and the stress and UFR criteria must hold again, for at least this many steps: a particle drifting at its viscous terminal speed has no net force, so under damping a creeping loose packing passes the UFR test (full-size Hertz narrow loose at 10 kPa then crept by de = -0.002 in 40 000 steps of shear at rest, UFR 0.010-0.016); 0 = no undamped hold"}
          creep_tolerance: {type: number, exclusiveMinimum: 0, default: 5.0e-6, description: "largest void-ratio drift |de|/(1+e) over one undamped window of undamped_hold_steps; a window that drifts more starts a new one (full-size Hertz narrow at 10 kPa: dense 1.6e-6, loose 1.3e-5 in its first window, and that loose state then crept under the shear at rest; wetted states 1e-7)"}
          sigma_star_tolerance: {type: number, exclusiveMinimum: 0, default: 0.01, description: "Hertz: |sigma*/target - 1| of eq 15"}
          sigma_star_iterations: {type: integer, minimum: 1, default: 6}
          max_steps: {type: integer, minimum: 1000, default: 3000000, description: "a stage that has not reached its state within this many steps stops with an error; a cap only (config.STAGE_CAPS): raising it re-runs no finished stage"}
      wet:
        type: object
        additionalProperties: false
        default: {}
        properties:
          min_steps: {type: integer, minimum: 0, default: 20000}
          max_steps: {type: integer, minimum: 1000, default: 3000000, description: "a stage that has not reached its state within this many steps stops with an error; a cap only (config.STAGE_CAPS): raising it re-runs no finished stage"}
      shear:
        type: object
        additionalProperties: false
        default: {}
        properties:
          check_every: {type: integer, minimum: 1, default: 200, description: "steps between UFR checks / macro rows"}
          hertz_dt: {type: string, enum: [contact_stiffness, rayleigh], default: contact_stiffness, description: "Hertz shear time step. contact_stiffness: from the tangent stiffness of the starting state's contacts (each sphere a damped oscillator on its own contacts, overlaps x dt_overlap_growth, x dt_safety, between the Rayleigh step and dt_max_fraction_rayleigh x the Rayleigh time); the run stops if the largest overlap outgrows what the step was derived for. rayleigh: numerics.dt_fraction_rayleigh x the Rayleigh time, as every other stage (docs/protocol.md)"}
          dt_overlap_growth: {type: number, minimum: 1, default: 4.0, description: "contact_stiffness step: the overlaps of the starting state are multiplied by this (the stiffness by its square root) to cover the larger forces of the peak; a particle overlap beyond this x the largest starting one stops the run"}
          dt_safety: {type: number, exclusiveMinimum: 0, maximum: 3, default: 1.5, description: "contact_stiffness step: this x the worst sphere's velocity-Verlet limit with the overlaps grown by dt_overlap_growth (with 4: 1.06 x its limit without growth). 1.5: measured on the full-size 10 kPa states held between fixed walls, the onset of numerical heating lies at 1.3-1.6 x the limit without growth on the isotropic ones and at 2.5 x the Rayleigh step or beyond on the sheared ones, except the loose wet state, whose residual energy grows from 2 x on; from the same checkpoint of that state 1.5 and 1 give the same macro response (docs/protocol.md, 2026-12-18). A change moves a shear in progress to the new step at its next resume (recorded), it does not restart it"}
          dt_max_fraction_rayleigh: {type: number, exclusiveMinimum: 0, default: 1.0, description: "contact_stiffness step: never above this x the Rayleigh time of the smallest sphere"}
          hooke_dt_factor: {type: number, exclusiveMinimum: 0, default: 2.0, description: "Hooke shear step = this x the step of the other stages (numerics.dt_fraction_hooke); it may use the hooke_dt_safety margin but never exceed the damped stability limit of a sphere caged by hooke_dt_coordination contacts (2.2x with the defaults). 2: the full-size Hooke narrow loose state at σ* = 0.001, held between fixed walls, keeps its kinetic energy and UFR (7.6e-6) unchanged at 1-3x and heats at 4x (docs/protocol.md). Only Hooke runs carry it (as only Hertz runs carry hertz_dt and its keys), so a change does not touch a Hertz shear's checkpoints"}
          adaptive: {type: boolean, default: true, description: "adapt the axial rate to the UFR; false: fixed rate = fixed_rate_fraction x inertial cap"}
          inertial_number_max: {type: number, exclusiveMinimum: 0, default: 1.0e-3, description: "cap of the axial strain rate, I = rate d̄ sqrt(rho/p)"}
          initial_rate_fraction: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.1}
          fixed_rate_fraction: {type: number, exclusiveMinimum: 0, maximum: 1, default: 1.0}
          rate_min_fraction: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.02, description: "floor of the adaptive axial rate as a fraction of the inertial cap (pauses, not an ever-smaller rate, keep the UFR bound)"}
          rate_up: {type: number, minimum: 1, default: 1.1, description: "rate factor per check while UFR < rate_up_below x limit"}
          rate_up_below: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.5}
          rate_down: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.5, description: "rate factor when UFR exceeds the limit (loading pauses)"}
          resume_below: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.8, description: "paused loading resumes when UFR < this x limit"}
          max_paused_checks: {type: integer, minimum: 1, default: 200, description: "UFR that never recovers within this many checks fails the run"}
          servo_speed_factor: {type: number, exclusiveMinimum: 0, default: 20.0, description: "lateral servo vel_max = this x axial wall speed at the rate cap"}
          servo_design: {type: string, enum: [acoustic, overlap], default: acoustic, description: "lateral servo gains. acoustic: closed-loop time constant = servo_crossings wave-crossing times of the sample, integral time = servo_integral_crossings crossings; both scale with the RVE; overlap: the older per-step design (servo_loop_gain, servo_ki_steps), unstable at 20 d̄; docs/protocol.md"}
          servo_crossings: {type: number, exclusiveMinimum: 0, default: 0.5, description: "acoustic design: closed-loop time constant of the lateral servo in compression-wave crossing times L/c (raised where servo_local_gain_max or, with wall damping, servo_damping_gain_max requires). With servo_integral_crossings the damping ratio of the PI loop is 0.5 sqrt(integral/time constant): 0.59 for the defaults (docs/protocol.md)"}
          servo_integral_crossings: {type: number, exclusiveMinimum: 0, default: 0.7, description: "acoustic design: integral time of the lateral servo in wave-crossing times (the integral supplies the wall speed that dilation or contraction needs)"}
          servo_local_gain_max: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.08, description: "acoustic design: the loop is slowed down (more crossings) so that it never corrects more than this fraction of a wall-contact force error per time step"}
          wall_damping_scale: {type: number, minimum: 0, maximum: 1, default: 0.0, description: "damping coefficient of the particle-wall contacts in shear as a fraction of the particles' own (Hertz: via the wall pairs' restitution; Hooke: gamma). 0 (default): elastic wall contacts, so a moving wall adds no damping force and servo_damping_gain_max does not slow the lateral loop; the particles' own contacts stay damped. 1: the particles' damping, as before 2026-12-16 evening (docs/protocol.md)"}
          servo_damping_gain_max: {type: number, exclusiveMinimum: 0, default: 0.5, description: "acoustic design: the loop is slowed down so that the damping force a moving wall adds to its contacts, gain x gamma / mean contact force, stays below this (above ~1 the walls lose the sample)"}
          servo_loop_gain: {type: number, exclusiveMinimum: 0, maximum: 0.5, default: 0.01, description: "overlap design: fraction of the force error corrected per time step (wall speed from the mean overlap)"}
          servo_ki_steps: {type: number, minimum: 0, default: 2000, description: "overlap design: ki = 1/(this x dt) (LIGGGHTS does not scale ki by kp; 0: P only)"}
          lateral_tolerance: {type: number, minimum: 0, default: 0.02, description: "the axial rate is cut (lateral_rate_down per check, loading does not pause) while a lateral stress, averaged over the last check_every steps, is off its target by more than this fraction; 0 disables"}
          lateral_rate_down: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.9, description: "rate factor per check while a lateral stress is off by more than lateral_tolerance: about 1/rate_up, because much of that deviation is contact-network noise that a slower rate does not remove (at 10 kPa its interval-mean p90 is ~2 %); halving on it drove the rate to 6 % of the cap (docs/protocol.md)"}
          checkpoint_every: {type: integer, minimum: 1, default: 20000, description: "steps between write_restart checkpoints"}
          max_volumetric_strain: {type: number, exclusiveMinimum: 0, default: 0.4, description: "|volumetric strain| beyond this = sample exploding"}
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
      interior_margin_diameters: {type: number, exclusiveMinimum: 0, default: 2.0, description: "width (in d̄) of the wall band left out of the interior void ratio and of every interior fabric and force statistic (docs/analysis.md)"}
      bootstrap_replicates: {type: integer, minimum: 2, default: 400, description: "bootstrap resamples behind every K interval"}
      bootstrap_seed: {type: integer, minimum: 0, default: 2017, description: "seed of numpy's Generator for the bootstrap (reproducible intervals)"}
      confidence: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.95, description: "level of the K intervals"}
      weak_force_fraction: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0.01, description: "weakest share of the fit sample dropped for the K sensitivity (K_*_without_weakest)"}
      strong_force_threshold: {type: number, exclusiveMinimum: 0, default: 1.0, description: "strong network: normal contact force above this multiple of the region's mean (docs/analysis.md, Micromechanics)"}
      sliding_tolerance: {type: number, minimum: 0, exclusiveMaximum: 1, default: 1.0e-4, description: "a contact slides when |F_t| >= (1 - tolerance) mu |F_n|"}
