# mechtemp configuration: every parameter, with units.  Validated against
# workflow/schemas/config.schema.yaml before any job starts.
#
# Reduced units inside the code: length in mean grain diameters d, stress in E.

# ---------------------------------------------------------------- material (Sec. III A)
material:
  E_GPa: 200.0          # Young's modulus [GPa]; sets the 3D GPa axis (paper: 200 GPa)
  nu: 0.3               # Poisson's ratio [-] (paper: 0.3)
  d_length_units: 3.0   # mean grain diameter in the paper's length units [-] (2D: "three length units")

# 1 unit of 2D pressure, in units of E.  Reading of the OCR: "1 unit = 5x10^-3 E; for
# E = 200 GPa, 1 unit = 1 GPa" (Sec. III A, Fig. 3 caption).
pressure_unit_2d: 5.0e-3

# ---------------------------------------------------------------- theory (Sec. II)
theory:
  # kappa values of Tables I and II [-]
  kappas: [0.01, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
  # kappa values drawn in Figs. 1 and 2 [-]
  figure_kappas: [0.01, 0.2, 0.4, 1, 2, 5, 10]
  x_max: 10.0           # upper end of the plotted normalised force x = f/fbar [-]
  # Reading of Eq. (7): the printed small-force limit W ~ 2 f^2 / (3 pi E*) does NOT follow from
  # the exact Eq. (7), whose limit is f^2 / (pi E*) (tests/test_work.py, sympy).  The paper
  # defines kappa_2D, theta (Eq. 12) and Table I's energy unit with the printed 2/(3 pi):
  # 'paper' keeps that definition (theta comparable with Fig. 9), 'derived' uses 1/pi
  # (theta of the exact contact law, 3/2 x the 'paper' value).  Tables are unaffected.
  work_prefactor_2d: paper
  n_quad_3d: 64         # Gauss-Legendre nodes of the 3D solver (from theory_error_vs_runtime)
  convergence:          # 3D solver error vs run time against mpmath (results/convergence/)
    kappas: [1.0e-4, 0.01, 1, 10, 1.0e+4]
    n_quad: [8, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256]
    dps: 32             # digits of the mpmath reference
    repeats: 5          # timing: best of this many uncached solves
