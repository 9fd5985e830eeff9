$schema: "https://json-schema.org/draft/2020-12/schema"
description: mechtemp configuration (config/config.yaml)
type: object
additionalProperties: false
properties:
  material:
    type: object
    additionalProperties: false
    properties:
      E_GPa: {type: number, exclusiveMinimum: 0, default: 200.0, description: "Young's modulus [GPa]"}
      nu: {type: number, exclusiveMinimum: -1, exclusiveMaximum: 0.5, default: 0.3, description: "Poisson's ratio"}
      d_length_units: {type: number, exclusiveMinimum: 0, default: 3.0, description: "mean diameter in paper length units"}
    default: {}
  pressure_unit_2d: {type: number, exclusiveMinimum: 0, default: 5.0e-3, description: "1 unit of 2D pressure / E"}
  theory:
    type: object
    additionalProperties: false
    properties:
      kappas:
        type: array
        minItems: 1
        items: {type: number, exclusiveMinimum: 0}
      figure_kappas:
        type: array
        minItems: 1
        items: {type: number, exclusiveMinimum: 0}
      x_max: {type: number, exclusiveMinimum: 0, default: 10.0}
      work_prefactor_2d:
        type: string
        enum: [paper, derived]
        default: paper
        description: "small-force W ~ c f^2/E* in 2D: paper c = 2/(3 pi) (as printed), derived c = 1/pi"
      n_quad_3d: {type: integer, minimum: 4, default: 64, description: "Gauss-Legendre nodes, 3D maxent solver"}
      convergence:
        type: object
        additionalProperties: false
        properties:
          kappas: {type: array, minItems: 1, items: {type: number, exclusiveMinimum: 0}}
          n_quad: {type: array, minItems: 1, items: {type: integer, minimum: 4}}
          dps: {type: integer, minimum: 20, default: 32}
          repeats: {type: integer, minimum: 1, default: 5}
        default: {kappas: [1.0e-4, 0.01, 1, 10, 1.0e+4], n_quad: [8, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256]}
    required: [kappas, figure_kappas]
  engine:
    type: object
    additionalProperties: false
    properties:
      tol_force: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 1.0e-8, description: "relative to the mean force, in (0, 1)"}
      tol_stress: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 1.0e-6, description: "relative to p, in (0, 1)"}
      max_iter: {type: integer, minimum: 1, default: 20000000}
      skin: {type: number, exclusiveMinimum: 0, maximum: 2, default: 0.3, description: "Verlet skin [d]; a larger one lists far more pairs than touch"}
      log_every: {type: integer, minimum: 1, default: 50000}
      history_every: {type: integer, minimum: 1, default: 1000}
      checkpoint_every: {type: integer, minimum: 1, default: 200000}
      overlap_warn: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.1, description: "warn if the largest overlap exceeds this [d]"}
      # defaults: those of mechtemp.dem.compaction.CompactionParams (tests/test_reruns.py checks it);
      # max_iter, the three intervals and overlap_warn are run control, no rerun trigger
    default: {}
  deposition:
    type: object
    additionalProperties: false
    properties:
      phi_start_2d: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.54, default: 0.35}
      phi_start_3d: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.38, default: 0.2}
      gravity: {type: number, exclusiveMinimum: 0, default: 1.0e-4}
      restitution: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.2}
      drag: {type: number, minimum: 0, default: 1.0e-3}
      ke_tol: {type: number, exclusiveMinimum: 0, default: 1.0e-3}
      max_time: {type: number, exclusiveMinimum: 0, default: 1.0e+5}
      overlap_tol: {type: number, exclusiveMinimum: 0, default: 1.0e-9}
      dt_safety: {type: number, exclusiveMinimum: 0, maximum: 0.5, default: 0.15}
      strain_free: {type: string, enum: [quasistatic, dynamic], default: quasistatic}
      jam_pressure: {type: number, exclusiveMinimum: 0, maximum: 0.05, default: 5.0e-5}
      unload_pressure: {type: number, exclusiveMinimum: 0, maximum: 0.05, default: 5.0e-7}
      unload_tol: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 1.0e-6}
      unload_max_iter: {type: integer, minimum: 1, default: 2000000}
      top_cut: {type: number, minimum: 0, maximum: 1000, default: 0.0, description: "depth of extra grains deposited and cut off the top after the release [d]; 0: no cut"}
    default: {}
  histogram:
    type: object
    additionalProperties: false
    properties:
      x_max: {type: number, exclusiveMinimum: 0, default: 6.0}
      n_bins: {type: integer, minimum: 1, default: 30}
    default: {}
  convergence_dem:
    type: object
    additionalProperties: false
    description: "DEM error against run time (rule convergence_dem)"
    properties:
      tol_force:
        type: array
        minItems: 2
        uniqueItems: true
        items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
        description: "FIRE force tolerances swept, relative to fbar"
      tol_stress_factor: {type: number, exclusiveMinimum: 0, default: 100.0}
      tol_stress_max: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 1.0e-2}
      max_iter: {type: integer, minimum: 1, default: 2000000}
      n_boot: {type: integer, minimum: 0, maximum: 100000, default: 100}
      boot_seed: {type: integer, minimum: 0, default: 2003}
      systems:
        type: object
        additionalProperties: false
        minProperties: 1
        properties:
          2d:
            type: object
            additionalProperties: false
            properties:
              law: {type: string, description: "a contact law, a name of mechtemp.dem.laws.REGISTRY of this dimension (mechtemp.config checks it)"}
              polydispersity: {type: number, minimum: 0, exclusiveMaximum: 1}
              pressure: {type: number, exclusiveMinimum: 0, description: "[units of pressure_unit_2d E]"}
              n_grains: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 10, maximum: 100000}}
              seeds: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 0}}
              phi_estimate: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.9069, description: "settled packing fraction sizing the container"}
              deposition:
                type: object
                additionalProperties: false
                description: "overrides of the top-level deposition block"
                properties:
                  ke_tol: {type: number, exclusiveMinimum: 0}
                  max_time: {type: number, exclusiveMinimum: 0}
                  drag: {type: number, minimum: 0}
                  restitution: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
                  gravity: {type: number, exclusiveMinimum: 0}
                  strain_free: {type: string, enum: [quasistatic, dynamic]}
                default: {}
            required: [law, polydispersity, pressure, n_grains, seeds, phi_estimate]
          3d:
            type: object
            additionalProperties: false
            properties:
              law: {type: string, description: "a contact law, a name of mechtemp.dem.laws.REGISTRY of this dimension (mechtemp.config checks it)"}
              polydispersity: {type: number, minimum: 0, exclusiveMaximum: 1}
              pressure: {type: number, exclusiveMinimum: 0, description: "[GPa]"}
              n_grains: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 10, maximum: 100000}}
              seeds: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 0}}
              phi_estimate: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.7405, description: "settled packing fraction sizing the container"}
              deposition:
                type: object
                additionalProperties: false
                description: "overrides of the top-level deposition block"
                properties:
                  ke_tol: {type: number, exclusiveMinimum: 0}
                  max_time: {type: number, exclusiveMinimum: 0}
                  drag: {type: number, minimum: 0}
                  restitution: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
                  gravity: {type: number, exclusiveMinimum: 0}
                  strain_free: {type: string, enum: [quasistatic, dynamic]}
                default: {}
            required: [law, polydispersity, pressure, n_grains, seeds, phi_estimate]
    required: [tol_force, systems]
  scenes:
    type: object
    minProperties: 1
    propertyNames: {pattern: "^[A-Za-z][A-Za-z0-9_]*$"}
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        outputs:
          type: array
          uniqueItems: true
          items: {type: string, enum: [summary, fig3, fig4, fig5, fig6, fig7, fig8, fig9]}
          default: [summary]
          description: "the tables (summary) and figures this scene builds: the figures are the rows of mechtemp.analysis.figure_registry.FIGURES, each for the dimensions its row names"
        dim: {type: integer, enum: [2, 3]}
        law: {type: string, description: "a contact law, a name of mechtemp.dem.laws.REGISTRY of this dimension (mechtemp.config checks it)"}
        polydispersity: {type: number, minimum: 0, exclusiveMaximum: 1}
        boundary:
          type: string
          enum: [walls, periodic]
          default: walls
          description: "walls: the paper's container (gravity deposition, force-controlled walls); periodic: a periodic cell in every direction (a random gas jammed quasi-statically; the cell's sides carry p)"
        protocol:
          type: string
          enum: [fresh, unload]
          description: "fresh: every pressure from the strain-free packing (the paper's); unload: from the next higher pressure's state"
        undo_dilation:
          type: boolean
          description: "start each compaction from the strain-free packing compressed back by the dilation recorded with it (quasi-static packings: the last unloading state); false or absent: from the strain-free packing as it is"
        deposition:
          type: object
          description: "per-scene overrides of the top-level deposition block (same keys)"
          additionalProperties: false
          properties:
            ke_tol: {type: number, exclusiveMinimum: 0}
            max_time: {type: number, exclusiveMinimum: 0}
            drag: {type: number, minimum: 0}
            restitution: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
            gravity: {type: number, exclusiveMinimum: 0}
            strain_free: {type: string, enum: [quasistatic, dynamic]}
            jam_pressure: {type: number, exclusiveMinimum: 0, maximum: 0.05}
            unload_pressure: {type: number, exclusiveMinimum: 0, maximum: 0.05}
            unload_tol: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
            unload_max_iter: {type: integer, minimum: 1}
            top_cut: {type: number, minimum: 0, maximum: 1000}
        packings_from:
          type: string
          description: "use the packings of this other scene (same dim, law, polydispersity, packings)"
        pressures:
          type: array
          minItems: 1
          uniqueItems: true
          items: {type: number, exclusiveMinimum: 0}
        packings:
          type: object
          minProperties: 1
          propertyNames: {pattern: "^[A-Za-z][A-Za-z0-9_]*$"}
          additionalProperties:
            type: object
            additionalProperties: false
            description: "a deposition (n_grains, width, seed) or a file (file, length_unit; mechtemp.dem.importers)"
            properties:
              n_grains: {type: integer, minimum: 1}
              width: {type: array, minItems: 1, maxItems: 2, items: {type: number, exclusiveMinimum: 0}, description: "container width [d] (walls only: a periodic cell is square / cubic, sized by n_grains)"}
              seed: {type: integer, minimum: 0}
              file: {type: string, minLength: 1, description: "the packing as a file (GSD, extended XYZ, LAMMPS data with atom_style sphere), relative to the working directory"}
              format: {type: string, enum: [gsd, extxyz, lammps-data], description: "the file's format; default: the one its suffix names (.gsd, .xyz / .extxyz, .data / .lmp / .lammps)"}
              length_unit:
                description: "the file's length unit: mean_diameter (divide by the file's mean diameter) or its length in d"
                anyOf:
                  - {type: string, enum: [mean_diameter]}
                  - {type: number, exclusiveMinimum: 0}
              frame: {type: integer, description: "which frame of a GSD / XYZ trajectory (default -1: the last)"}
              max_overlap: {type: number, exclusiveMinimum: 0, description: "largest grain-grain or grain-wall overlap accepted [d] (default 0.1)"}
              sha256: {type: string, description: "the file's SHA-256, filled in by the workflow (mechtemp.config.resolve_packing_files)"}
      required: [dim, law, polydispersity, pressures, packings]
  stability:
    type: object
    additionalProperties: false
    description: "stiff and extreme cases (rule stability, mechtemp.studies.stability); not part of all"
    properties:
      table:
        type: object
        additionalProperties: false
        properties:
          n2d: {type: integer, minimum: 1, default: 300}
          w2d: {type: number, exclusiveMinimum: 0, default: 15.0, description: "[d]"}
          n3d: {type: integer, minimum: 1, default: 250}
          w3d: {type: number, exclusiveMinimum: 0, default: 5.0, description: "[d]"}
          lattice: {type: integer, minimum: 3, default: 6}
          max_iter: {type: integer, minimum: 1, default: 3000000}
        default: {}
      packings:
        type: object
        additionalProperties: false
        properties:
          scene_2d: {type: string, pattern: "^[A-Za-z][A-Za-z0-9_]*$", default: paper2d, description: "law, polydispersity, pressures of this 2D scene"}
          scene_3d: {type: string, pattern: "^[A-Za-z][A-Za-z0-9_]*$", default: paper3d, description: "... of this 3D scene"}
          seed: {type: integer, minimum: 0, default: 1}
          below_lowest: {type: number, exclusiveMinimum: 1, default: 10.0, description: "2D also at the lowest pressure / this"}
          above_highest: {type: number, exclusiveMinimum: 1, default: 3.0, description: "also at this x the highest pressure"}
          mid_pressure_2d: {type: number, exclusiveMinimum: 0, default: 1.0, description: "[units of pressure_unit_2d E]"}
          high_polydispersity: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0.3}
        default: {}
      enthalpy_every: {type: integer, minimum: 1, default: 100, description: "[FIRE iterations]"}
      single_grain:
        type: object
        additionalProperties: false
        properties:
          pressure: {type: number, exclusiveMinimum: 0, default: 1.0e-3, description: "[E]"}
          box: {type: number, exclusiveMinimum: 1, default: 2.0, description: "starting box side [d] (holds the grain)"}
          max_iter: {type: integer, minimum: 1, default: 200000}
        default: {}
      wall_onto_grain:
        type: object
        additionalProperties: false
        properties:
          pressure: {type: number, exclusiveMinimum: 0, default: 0.5, description: "[E]"}
          box: {type: number, exclusiveMinimum: 1, default: 10.0, description: "starting box side [d]"}
          max_iter: {type: integer, minimum: 1, default: 200000}
        default: {}
      few_grains:
        type: object
        additionalProperties: false
        properties:
          n_grains: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 2}, default: [2, 3]}
          pressure: {type: number, exclusiveMinimum: 0, default: 1.0e-3, description: "[E]"}
          max_iter: {type: integer, minimum: 1, default: 200000}
        default: {}
      initial_overlap:
        type: object
        additionalProperties: false
        properties:
          overlap: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.3, description: "[d]"}
          pressure: {type: number, exclusiveMinimum: 0, default: 1.0e-3, description: "[E]"}
          max_iter: {type: integer, minimum: 1, default: 500000}
        default: {}
      dt_safety:
        type: object
        additionalProperties: false
        properties:
          slightly_above: {type: number, minimum: 2, default: 2.5, description: "at or above FIRE's stability limit 2"}
          far_above: {type: number, minimum: 2, default: 50.0}
          far_dt_start: {type: number, exclusiveMinimum: 0, maximum: 1, default: 1.0, description: "fraction of dt_max"}
          n_grains: {type: integer, minimum: 2, default: 64}
          pressure: {type: number, exclusiveMinimum: 0, default: 1.0e-2, description: "[E]"}
          max_iter: {type: integer, minimum: 1, default: 20000}
        default: {}
      stiffness_ratio:
        type: object
        additionalProperties: false
        properties:
          n_grains: {type: integer, minimum: 2, default: 4, description: "grains per chain"}
          overlap: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.25, default: 1.0e-2, description: "chain A [d]"}
          decades: {type: integer, minimum: 1, default: 12, description: "chain B's overlaps this many decades smaller"}
          max_iter: {type: integer, minimum: 1, default: 500000}
        default: {}
      precision_floor:
        type: object
        additionalProperties: false
        properties:
          offset: {type: number, minimum: 0, default: 100.0, description: "[d]"}
          overlap: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.25, default: 1.0e-9, description: "[d]"}
          max_iter: {type: integer, minimum: 1, default: 500000}
        default: {}
      maxent_kappas:
        type: array
        minItems: 1
        items: {type: number, exclusiveMinimum: 0}
        default: [1.0e-4, 1.0e+4]
    default: {}
  fit:
    type: object
    additionalProperties: false
    properties:
      weighting: {type: string, enum: [poisson, pearson, none, log], default: poisson}
      n_boot: {type: integer, minimum: 0, maximum: 100000, default: 200}
      seed: {type: integer, minimum: 0, default: 2003}
      ci_level: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.95}
      kappa_bounds:
        type: array
        minItems: 2
        maxItems: 2
        items: {type: number, minimum: 1.0e-4, maximum: 1.0e+4}
        default: [1.0e-3, 1.0e+3]
      n_gl: {type: integer, minimum: 1, maximum: 64, default: 8}
      primary: {type: string, enum: [mle, lsq], default: mle}
      pooled_max_pressure_2d: {type: number, exclusiveMinimum: 0, default: 1.0, description: "[units]"}
      pooled_max_pressure_3d: {type: number, exclusiveMinimum: 0, default: 1.0, description: "[GPa]"}
    default: {}
  figures:
    type: object
    additionalProperties: false
    properties:
      n_pictures: {type: integer, minimum: 2, maximum: 8, default: 3}
      region_size_d: {type: number, exclusiveMinimum: 0, default: 30.0}
      slab_thickness_d: {type: number, exclusiveMinimum: 0, default: 1.5}
      network_linewidth: {type: number, exclusiveMinimum: 0, default: 1.0}
    default: {}
  comparison:
    type: object
    additionalProperties: false
    properties:
      scene_2d: {type: string, pattern: "^[A-Za-z][A-Za-z0-9_]*$", default: paper2d}
      scene_3d: {type: string, pattern: "^[A-Za-z][A-Za-z0-9_]*$", default: paper3d}
      n_table_rows: {type: integer, minimum: 0, default: 3}
      sensitivity_budget: {type: ["string", "null"], description: "kappa budget cited when the file exists (null: never)"}
      periodic_2d: {type: ["string", "null"], pattern: "^[A-Za-z][A-Za-z0-9_]*$", default: null, description: "periodic 2D scene set beside scene_2d in results/boundary.* and results/comparison.md (null: none)"}
      periodic_3d: {type: ["string", "null"], pattern: "^[A-Za-z][A-Za-z0-9_]*$", default: null, description: "... 3D, beside scene_3d"}
    default: {}
  sweeps:
    type: object
    description: "seeds x pressures x sizes: one scene <sweep>_<size> per size (packings s<seed>), pooled in results/sweeps/<sweep>/pooled.csv"
    propertyNames: {pattern: "^[A-Za-z][A-Za-z0-9]*$"}
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        dim: {type: integer, enum: [2, 3]}
        law: {type: string, description: "a contact law, a name of mechtemp.dem.laws.REGISTRY of this dimension (mechtemp.config checks it)"}
        polydispersity: {type: number, minimum: 0, exclusiveMaximum: 1}
        boundary:
          type: string
          enum: [walls, periodic]
          description: "as a scene's (no default filled in: a walled sweep's params stay as they were): walls (each size a container, width required) or periodic (a periodic cell sized by n_grains, width refused)"
        pressures:
          type: array
          minItems: 1
          uniqueItems: true
          items: {type: number, exclusiveMinimum: 0}
          description: "2D: units of pressure_unit_2d E; 3D: GPa"
        seeds:
          type: object
          additionalProperties: false
          properties:
            first: {type: integer, minimum: 0}
            count: {type: integer, minimum: 1, maximum: 100000}
          required: [first, count]
          description: "deposition seeds first, first + 1, ..., first + count - 1 (one packing each, every size)"
        sizes:
          type: object
          minProperties: 1
          propertyNames: {pattern: "^[A-Za-z0-9]+$"}
          additionalProperties:
            type: object
            additionalProperties: false
            properties:
              n_grains: {type: integer, minimum: 1}
              width: {type: array, minItems: 1, maxItems: 2, items: {type: number, exclusiveMinimum: 0}, description: "[d]; walls only (checked by mechtemp.config)"}
            required: [n_grains]
        deposition:
          type: object
          description: "overrides of the top-level deposition block (same keys as a scene's)"
          additionalProperties: false
          properties:
            ke_tol: {type: number, exclusiveMinimum: 0}
            max_time: {type: number, exclusiveMinimum: 0}
            drag: {type: number, minimum: 0}
            restitution: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
            gravity: {type: number, exclusiveMinimum: 0}
            strain_free: {type: string, enum: [quasistatic, dynamic]}
            jam_pressure: {type: number, exclusiveMinimum: 0, maximum: 0.05}
            unload_pressure: {type: number, exclusiveMinimum: 0, maximum: 0.05}
            unload_tol: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
            unload_max_iter: {type: integer, minimum: 1}
            top_cut: {type: number, minimum: 0, maximum: 1000}
      required: [dim, law, polydispersity, pressures, seeds, sizes]
    default: {}
  sensitivity:
    type: object
    additionalProperties: false
    description: "kappa sensitivity budget (workflow/rules/sensitivity.smk, mechtemp.studies.sensitivity); not part of all"
    properties:
      n_packings: {type: integer, minimum: 2, maximum: 1000, description: "packings per level (t-interval needs 2)"}
      loads:
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: number, exclusiveMinimum: 0}
        description: "2D: units of pressure_unit_2d E; 3D: GPa"
      systems:
        type: object
        additionalProperties: false
        minProperties: 1
        properties:
          2d:
            type: object
            additionalProperties: false
            properties:
              scene: {type: string, pattern: "^[A-Za-z][A-Za-z0-9_]*$", description: "law, spread and deposition overrides from this scene"}
              n_grains: {type: integer, minimum: 10, maximum: 100000}
              width: {type: array, minItems: 1, maxItems: 1, items: {type: number, exclusiveMinimum: 0}, description: "the walled container [d] (a periodic system: that of the boundary factor's walls level only)"}
              boundary: {type: string, enum: [walls, periodic], description: "the base packings (default walls): walls (the paper's container) or a periodic cell sized by n_grains (the budget measures the bulk)"}
              first_seed: {type: integer, minimum: 0}
              n_packings: {type: integer, minimum: 2, maximum: 1000, description: "this system's packings per level (default sensitivity.n_packings)"}
              top_cut: {type: number, minimum: 0, maximum: 1000, description: "the base protocol's deposition.top_cut [d] (default the scene's)"}
              strain_free: {type: string, enum: [quasistatic, dynamic], description: "the base protocol's deposition.strain_free (default the scene's)"}
            required: [scene, n_grains, first_seed]
          3d:
            type: object
            additionalProperties: false
            properties:
              scene: {type: string, pattern: "^[A-Za-z][A-Za-z0-9_]*$", description: "law, spread and deposition overrides from this scene"}
              n_grains: {type: integer, minimum: 10, maximum: 100000}
              width: {type: array, minItems: 2, maxItems: 2, items: {type: number, exclusiveMinimum: 0}, description: "the walled container [d] (a periodic system: that of the boundary factor's walls level only)"}
              boundary: {type: string, enum: [walls, periodic], description: "the base packings (default walls): walls (the paper's container) or a periodic cell sized by n_grains (the budget measures the bulk)"}
              first_seed: {type: integer, minimum: 0}
              n_packings: {type: integer, minimum: 2, maximum: 1000, description: "this system's packings per level (default sensitivity.n_packings)"}
              top_cut: {type: number, minimum: 0, maximum: 1000, description: "the base protocol's deposition.top_cut [d] (default the scene's)"}
              strain_free: {type: string, enum: [quasistatic, dynamic], description: "the base protocol's deposition.strain_free (default the scene's)"}
            required: [scene, n_grains, first_seed]
      factors:
        type: object
        additionalProperties: false
        description: "factor: {2d: levels, 3d: levels} (mechtemp.studies.sensitivity.FACTORS)"
        properties:
          polydispersity:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: number, minimum: 0, exclusiveMaximum: 1}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: number, minimum: 0, exclusiveMaximum: 1}}
          n_grains:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 10, maximum: 100000}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 10, maximum: 100000}}
          aspect:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: number, exclusiveMinimum: 0}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: number, exclusiveMinimum: 0}}
          restitution:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}}
          drag:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: number, minimum: 0}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: number, minimum: 0}}
          gravity:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: number, exclusiveMinimum: 0}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: number, exclusiveMinimum: 0}}
          strain_free:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [quasistatic, dynamic]}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [quasistatic, dynamic]}}
          boundary:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [walls, periodic]}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [walls, periodic]}}
          law:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, description: "a contact law, a name of mechtemp.dem.laws.REGISTRY of this dimension (mechtemp.config checks it)"}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, description: "a contact law, a name of mechtemp.dem.laws.REGISTRY of this dimension (mechtemp.config checks it)"}}
          route:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [fresh, unload]}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [fresh, unload]}}
          rattlers:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [in, out]}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [in, out]}}
          wall_contacts:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [in, out]}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [in, out]}}
          region:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [all, bulk]}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [all, bulk]}}
          bin_width:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: number, exclusiveMinimum: 0, maximum: 2}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: number, exclusiveMinimum: 0, maximum: 2}}
          bin_range:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: number, exclusiveMinimum: 0, maximum: 50}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: number, exclusiveMinimum: 0, maximum: 50}}
          weighting:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [poisson, pearson, none, log]}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [poisson, pearson, none, log]}}
          fit_range:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: number, exclusiveMinimum: 0}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: number, exclusiveMinimum: 0}}
          estimator:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [mle, lsq]}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [mle, lsq]}}
          fbar:
            type: object
            additionalProperties: false
            properties:
              2d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [all, load_bearing]}}
              3d: {type: array, minItems: 1, uniqueItems: true, items: {type: string, enum: [all, load_bearing]}}
      budget:
        type: array
        uniqueItems: true
        items: {type: string, pattern: "^[23]d/[a-z][a-z_]*$"}
        description: "the <dim>/<factor> jobs kappa_budget pools (default: every configured one)"
    required: [n_packings, loads, systems, factors]
  reproduce:
    type: array
    uniqueItems: true
    items: {type: string, pattern: "^[A-Za-z][A-Za-z0-9_]*$"}
    default: []
    description: "scenes that `snakemake` (rule all) builds besides the theory targets"
required: [material, theory]
