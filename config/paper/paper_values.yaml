# The paper's printed numbers: A. H. W. Ngan, Phys. Rev. E 68, 011301 (2003).
# Used ONLY for comparison columns; nothing in src/ reads this file to produce a result.
# Transcribed from the OCR text ../shared/seed/000_b0cf8b7ed52dc4be.txt (see docs/readings.md).
reference: "A. H. W. Ngan, Phys. Rev. E 68, 011301 (2003), doi:10.1103/PhysRevE.68.011301"

# Table I: 2D, P(x) = A exp[-kappa (x - f0)^2]; U in units of 2 fbar^2 / (3 pi E*).
# Reading: the OCR prints A at kappa = 0.01 as "1.03028 10%°"; we read 1.03028e10
# (the only power of ten that satisfies the normalisation with the printed f0).
table1:
  columns: [kappa, f0, A, S, U]
  rows:
    - [0.01, -48.0365, 1.03028e10, 0.999823, 2.10601]
    - [0.1, -3.22845, 2.39813, 0.990447, 1.77155]
    - [0.2, -0.841848, 0.848929, 0.973891, 1.65815]
    - [0.3, -0.0843688, 0.652012, 0.955138, 1.58230]
    - [0.4, 0.275758, 0.597287, 0.935470, 1.52576]
    - [0.5, 0.481058, 0.582599, 0.915435, 1.48106]
    - [0.6, 0.611026, 0.583967, 0.895306, 1.44436]
    - [0.7, 0.69914, 0.593048, 0.875240, 1.41343]
    - [0.8, 0.761838, 0.606237, 0.855331, 1.38684]
    - [0.9, 0.808085, 0.621752, 0.835638, 1.36364]
    - [1, 0.843156, 0.638622, 0.816198, 1.34316]
    - [2, 0.968629, 0.819483, 0.638307, 1.21863]
    - [3, 0.991399, 0.984671, 0.489865, 1.15807]
    - [4, 0.997355, 1.13109, 0.366268, 1.12236]
    - [5, 0.999142, 1.26256, 0.262571, 1.09914]
    - [6, 0.999713, 1.38253, 0.174389, 1.08319]
    - [7, 0.999903, 1.49284, 0.098638, 1.07133]
    - [8, 0.999967, 1.59582, 0.0323445, 1.06247]
    - [9, 0.999988, 1.69259, -0.0263644, 1.05554]
    - [10, 0.999996, 1.78413, -0.0789714, 1.05000]

# Table II: 3D, P(x) = A exp[-kappa (x^(5/3) - lambda x)];
# U in units of (2 fbar^(5/3) / (5R)) (3R / (8 E*))^(2/3).
table2:
  columns: [kappa, lambda, A, S, U]
  rows:
    - [0.01, -97.5038, 0.990098, 0.999966, 1.49769]
    - [0.1, -7.58609, 0.910329, 0.997393, 1.44835]
    - [0.2, -2.65166, 0.835727, 0.991587, 1.40900]
    - [0.3, -1.03582, 0.771267, 0.984020, 1.37851]
    - [0.4, -0.244008, 0.714411, 0.975338, 1.35360]
    - [0.5, 0.220947, 0.663589, 0.965903, 1.33257]
    - [0.6, 0.524021, 0.617730, 0.955939, 1.31441]
    - [0.7, 0.735547, 0.576058, 0.945593, 1.29847]
    - [0.8, 0.890488, 0.537983, 0.934972, 1.28429]
    - [0.9, 1.00814, 0.503040, 0.924153, 1.27155]
    - [1, 1.10001, 0.470857, 0.913195, 1.26000]
    - [2, 1.47197, 0.251574, 0.802442, 1.18318]
    - [3, 1.56771, 0.138202, 0.697786, 1.14062]
    - [4, 1.60532, 0.076447, 0.602646, 1.11321]
    - [5, 1.62347, 0.0422501, 0.517210, 1.09406]
    - [6, 1.63353, 0.0232564, 0.440699, 1.08015]
    - [7, 1.63970, 0.0127356, 0.372198, 1.06950]
    - [8, 1.64383, 0.00693731, 0.310593, 1.06126]
    - [9, 1.64679, 0.00375993, 0.254903, 1.05477]
    - [10, 1.64901, 0.00202857, 0.20110, 1.04936]

# Printed small-force limits of the work functions (Eqs. 7 and 10), as prefactors c in
# W ~ c * f^2 / E* (2D) and W ~ c * f^(5/3) * R^(-1) * (R / E*)^(2/3) (3D).
work_limits:
  w2d_prefactor_printed: 0.2122065907891938   # 2 / (3 pi), as printed in Eq. 7
  w3d_prefactor_printed: 0.20800838230519042   # (2/5) (3/8)^(2/3), Eq. 10 / Eq. 11

# Simulation results quoted in the text (Sec. III B and IV).
simulation:
  2d:
    kappa_invariant: 0.2          # P(x) invariant from 1e-4 to ~1 unit
    invariant_up_to_units: 1.0
    kappa_highest: 0.7            # at 10 units
    Z_low: 4.0                    # rigid-grain limit, p <= ~1 unit
    Z_1unit: 4.3
    Z_highest: 5.2                # 10 units, polycrystalline domains
    zf_over_pi_d_p: 1.0           # Z fbar = pi d p (Fig. 6)
    mean_force_drop_highest: 0.30 # fbar 30 % below the proportionality line at 10 units
    system: "11,112 (one 148 d x 70 d packing; repeated on 102 d x 93 d)"   # as printed (2D set-up)
  3d:
    kappa_invariant: 0.7          # 0.001 .. 1 GPa
    invariant_up_to_GPa: 1.0
    kappa_highest: 1.2            # 10 GPa
    Z_low: 6.0                    # 0.001 GPa
    Z_1GPa: 7.5
    Z_highest: 9.8                # 10 GPa, polycrystallisation
    deformation_highest: 0.088    # 8.8 % at 10 GPa
    system: "a few thousand (OCR)"   # OCR garbles the number ("§10° grains")
