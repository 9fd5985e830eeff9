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
required: [material, theory]
