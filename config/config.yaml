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

# ---------------------------------------------------------------- DEM engine (Sec. III A)
# The first three set the result: changing one reruns every compaction.  The rest is run
# control: changing it reruns nothing, and an unfinished compaction resumes from its checkpoint.
engine:
  tol_force: 1.0e-8        # converged when max per-grain |F| / fbar below this [-]
  tol_stress: 1.0e-6       # ... and max |sigma_wall - p| / p below this [-]
  skin: 0.3                # Verlet-list skin [d]
  max_iter: 20000000       # FIRE iteration cap (a run that hits it fails, keeps its checkpoint; rerun with more)
  log_every: 50000         # progress line in the rule's log every this many iterations
  history_every: 1000      # residual-history sampling [iterations]
  checkpoint_every: 200000 # minimiser checkpoint interval [iterations]
  overlap_warn: 0.1        # warn (log + record overlap_warning) if the largest overlap exceeds this [d]:
  #                        # the small-strain validity limit of Hertz / Eqs. 6, 9

# Deposition protocol (src/mechtemp/dem/deposition.py), reduced units: length d, stress E,
# density rho = 1, time tau = d sqrt(rho / E).
deposition:
  phi_start_2d: 0.35       # packing fraction of the random initial gas, 2D [-] (RSA limit 0.547)
  phi_start_3d: 0.20       # ... 3D [-] (RSA limit 0.38)
  gravity: 1.0e-4          # g [E / (rho d)]: bottom pressure ~ rho g H ~ 1e-2 E at H = 70 d
  restitution: 0.2         # normal restitution coefficient of the contact dashpot [-]
  drag: 1.0e-3             # viscous drag rate [1 / tau]
  ke_tol: 1.0e-3           # at rest when kinetic energy per grain < ke_tol * m g d [-]: a grain with
                           # that energy rises 1e-3 d; the quasi-static route below presses and
                           # relaxes the deposit anyway (1e-6: 2.3x the MD steps, same Z, phi, kappa
                           # within the packing-to-packing intervals: docs/engine.md)
  max_time: 1.0e+5         # [tau]
  overlap_tol: 1.0e-9      # strain-free: largest overlap left after relaxation [d]
  dt_safety: 0.15          # deposition dt = dt_safety * sqrt(m_min / k_max) [-]
  # Reading of "the contact forces due to gravity were subsequently relaxed away by switching
  # off the gravity" (Sec. III A), src/mechtemp/dem/deposition.py:
  #   quasistatic: relaxed quasi-statically.  Gravity off, the deposit is pressed
  #     hydrostatically at jam_pressure (a lid on the rough top, the side walls and floor too),
  #     unloaded by decades to unload_pressure, and the remaining overlaps (~1e-7 d) are removed
  #     by a uniform dilation: a strain-free packing at its own jamming point, flat on top.
  #   dynamic: released dynamically (the elastic energy relaxed by FIRE with the top open):
  #     the grains fly apart, the packing is left loose with a rough top and every compaction
  #     must re-jam it: tens to hundreds of times the iterations at low loads.
  strain_free: quasistatic
  jam_pressure: 5.0e-5     # [E] stress of the press (0.01 units in 2D, 0.01 GPa in 3D): inside the
                           # rigid-grain range, where the fresh compactions' Z, phi and kappa no
                           # longer depend on the load (a press at 1 unit, unloaded, gives kappa
                           # 0.08-0.16 instead of 0.21 at 1e-3 units; the 0.01-unit press
                           # against the dynamic route: docs/engine.md)
  unload_pressure: 5.0e-7  # [E] lowest stress of the unloading (1e-4 units), below every scene's
  unload_tol: 1.0e-6       # FIRE tolerance (max force / fbar and wall stress) of each stage [-]: tight,
                           # so that a slow rearrangement left at a looser tolerance (1e-4) is not
                           # resumed, and paid again, by every compaction below the press
  unload_max_iter: 2000000 # FIRE iteration cap of one stage
  # Reading of "a strain-free packing ... 148 d x 70 d" (Sec. III A) as a rectangle: top_cut d of
  # grains more than n_grains fall, and after the release the n_grains grains with the lowest tops
  # are kept (mechtemp.dem.deposition.cut_top), so the lid presses a flat top.  0: no cut, the
  # deposit's own rough top (std ~0.5 d at paper size).  paper2d sets 3 d (below).
  top_cut: 0.0             # [d]

# ---------------------------------------------------------------- DEM error against run time
# results/convergence/dem_error_vs_runtime.csv (rule convergence_dem, src/mechtemp/studies/convergence.py):
# kappa (MLE), Z (no rattlers), fbar against the FIRE tolerance and the system size, with run
# time.  Packings of its own (square / cubic containers), never a scene's; small enough for one thread.
convergence_dem:
  # FIRE tolerances swept on every packing, loose to tight [-]; the engine's default pair
  # (engine.tol_force / tol_stress) is added if absent.  Errors are relative to the tightest.
  tol_force: [1.0e-2, 1.0e-3, 1.0e-4, 1.0e-5, 1.0e-6, 1.0e-8, 1.0e-10]
  tol_stress_factor: 100.0   # tol_stress = min(tol_stress_factor * tol_force, tol_stress_max) [-]
  tol_stress_max: 1.0e-2     # [-]
  max_iter: 2000000          # FIRE iteration cap of one sweep (the study fails if the tightest is not reached)
  n_boot: 100                # bootstrap replicates of the MLE kappa per packing, default tolerance
  boot_seed: 2003            # bootstrap seed (plus the packing's seed)
  systems:
    2d:
      law: paper2d
      polydispersity: 0.1
      pressure: 1.0            # [units] = 5e-3 E
      n_grains: [100, 300, 1000, 3000]
      seeds: [101, 102, 103]   # one deposition per seed and size
      phi_estimate: 0.80       # settled packing fraction used to size the square container [-]
      # overrides of the top-level deposition block: the dynamic strain-free release, whose
      # re-jamming costs little at 1 unit (the study is about the FIRE tolerance, not the route)
      deposition: {strain_free: dynamic, ke_tol: 1.0e-6}
    3d:
      law: paper3d
      polydispersity: 0.0
      pressure: 1.0            # [GPa] = 5e-3 E
      n_grains: [100, 300, 1000]
      seeds: [201, 202, 203]
      phi_estimate: 0.55       # sizes the cubic container [-]
      deposition: {ke_tol: 1.0e-4, max_time: 3.0e+4, strain_free: dynamic}   # as scenes.paper3d (spheres never fully at rest)

# ---------------------------------------------------------------- scenes
# Each scene: dimension, contact law, grain-size spread, pressures (2D in the paper's
# "units" = pressure_unit_2d x E; 3D in GPa with material.E_GPa), its packings (each an
# independent deposition: n_grains, container width(s) along the non-vertical axes [d], seed)
# and the outputs it needs (`outputs:`, any of summary, fig3 ... fig9; a scene builds only these).
scenes:
  smoke2d:
    outputs: [summary, fig3, fig4, fig5, fig6, fig9]   # what this scene builds (figures/tables)
    dim: 2
    law: paper2d
    polydispersity: 0.1
    pressures: [0.01, 1.0, 10.0]
    packings:
      a: {n_grains: 300, width: [15.0], seed: 11}
  smoke3d:
    outputs: [summary, fig7, fig8]   # what this scene builds (figures/tables)
    deposition: {ke_tol: 1.0e-6, unload_pressure: 5.0e-6}   # as paper3d: the quasi-static route to 1e-3 GPa
    undo_dilation: true
    dim: 3
    law: paper3d
    polydispersity: 0.0
    pressures: [0.01, 1.0, 10.0]
    packings:
      a: {n_grains: 300, width: [6.0, 6.0], seed: 12}
  paper2d:
    outputs: [summary, fig3, fig4, fig5, fig6, fig9]   # what this scene builds (figures/tables)
    dim: 2
    law: paper2d
    polydispersity: 0.1
    pressures: [1.0e-4, 1.0e-3, 0.01, 0.1, 1.0, 10.0]
    # a flat top (deposition.top_cut above): ~3 rows more fall and are cut off, so the press at
    # jam_pressure does not re-jam a rough surface (fewer FIRE iterations for the packing; Z, phi,
    # fbar/p, kappa and P(f/fbar) within the packing-to-packing intervals: docs/engine.md)
    deposition: {top_cut: 3.0}
    # every compaction starts from the strain-free packing compressed back by the uniform dilation
    # that made it strain-free (the unloading's state at 1e-4 units, its contacts closed): the same
    # Z, phi, fbar/p, kappa and P(f/fbar) as from the dilated packing, without re-jamming an opened
    # network (docs/engine.md); false: from the strain-free packing as it is
    undo_dilation: true
    packings:
      w148: {n_grains: 11112, width: [148.0], seed: 2003}   # 148 d x ~70 d, as in the paper
      w102: {n_grains: 10176, width: [102.0], seed: 2004}   # 102 d x ~93 d, same area fraction
  paper3d:
    outputs: [summary, fig7, fig8]   # what this scene builds (figures/tables)
    # 5,000 frictionless monodisperse spheres under gravity never come fully to rest (the
    # kinetic energy per grain keeps fluctuating between 3e-10 and 4e-9 up to t = 1.8e4 tau:
    # slow rearrangement); stop once below 1e-4 m g d (that level is first reached at t ~ 5e3
    # tau); the strain-free route after gravity is switched off does the rest.  The quasi-static
    # route as in 2D (the press at 0.01 GPa), unloaded to the scene's lowest pressure, 1e-3 GPa,
    # and every compaction from that state (undo_dilation): against the dynamic release on 10
    # paired 1,000-sphere packings the same phi, fbar/p, kappa and P(f/fbar) within the
    # packing-to-packing intervals, Z too except at 0.01 GPa (-0.010 +- 0.009, 0.2 %), and the
    # 1e-3 GPa compaction 43x cheaper (docs/engine.md).  (A press at 1 GPa,
    # unloaded, broadens P(f): kappa 0.01 instead of 0.36 at 1e-3 GPa; strain_free: dynamic
    # gives the dynamic release.)
    deposition: {ke_tol: 1.0e-4, max_time: 3.0e+4, unload_pressure: 5.0e-6}
    undo_dilation: true
    dim: 3
    law: paper3d
    polydispersity: 0.0
    pressures: [0.001, 0.01, 0.1, 1.0, 10.0]
    packings:
      cube: {n_grains: 5000, width: [16.0, 16.0], seed: 3003}  # reading "5x10^3" of the OCR's "§10°"
  # Bulk packings without walls (not the paper's container): a periodic cell in every direction,
  # jammed from a random gas by the quasi-static route of the walled packings (pressed at
  # jam_pressure, unloaded by decades, dilated strain-free): the field's jamming protocol, not
  # the paper's deposition (docs/readings.md).  No wall layer: every grain is bulk.
  bulk2d:
    outputs: [summary, fig3, fig4, fig5, fig6, fig9]
    boundary: periodic
    undo_dilation: true
    dim: 2
    law: paper2d
    polydispersity: 0.1
    pressures: [1.0e-4, 1.0e-3, 0.01, 0.1, 1.0, 10.0]
    # 4,000 disks (a square cell ~65 d wide), not the paper's 11,112: jamming 11,112 periodic disks
    # from a gas at 0.01 units took more than 450 k FIRE iterations (docs/engine.md)
    packings:
      a: {n_grains: 4000, seed: 4001}
      b: {n_grains: 4000, seed: 4002}
  bulk3d:
    outputs: [summary, fig7, fig8]
    boundary: periodic
    undo_dilation: true
    deposition: {unload_pressure: 5.0e-6}   # as paper3d: unloaded to 1e-3 GPa
    dim: 3
    law: paper3d
    polydispersity: 0.0
    pressures: [0.001, 0.01, 0.1, 1.0, 10.0]
    packings:
      a: {n_grains: 5000, seed: 5001}    # paper3d's 5,000 spheres, a cubic cell ~20 d wide
      b: {n_grains: 5000, seed: 5002}
  smoke2d_periodic:
    outputs: [summary, fig3, fig4, fig5]
    boundary: periodic
    undo_dilation: true
    dim: 2
    law: paper2d
    polydispersity: 0.1
    pressures: [0.01, 1.0, 10.0]
    packings:
      a: {n_grains: 300, seed: 11}
  smoke3d_periodic:
    outputs: [summary, fig7, fig8]
    boundary: periodic
    undo_dilation: true
    deposition: {unload_pressure: 5.0e-6}
    dim: 3
    law: paper3d
    polydispersity: 0.0
    pressures: [0.01, 1.0, 10.0]
    packings:
      a: {n_grains: 300, seed: 12}
  # The same packings under the "unload" protocol (not the paper's): each pressure starts from
  # the converged state at the next higher pressure, so the low loads need no re-jamming.
  # Far cheaper at 1e-4 units; compare with paper2d / paper3d for the protocol dependence.
  paper2d_unload:
    outputs: [summary, fig3, fig6, fig9]
    protocol: unload
    packings_from: paper2d
    dim: 2
    law: paper2d
    polydispersity: 0.1
    pressures: [1.0e-4, 1.0e-3, 0.01, 0.1, 1.0, 10.0]
    packings:
      w148: {n_grains: 11112, width: [148.0], seed: 2003}
      w102: {n_grains: 10176, width: [102.0], seed: 2004}
  paper3d_unload:
    outputs: [summary, fig7]
    protocol: unload
    packings_from: paper3d
    dim: 3
    law: paper3d
    polydispersity: 0.0
    pressures: [0.001, 0.01, 0.1, 1.0, 10.0]
    packings:
      cube: {n_grains: 5000, width: [16.0, 16.0], seed: 3003}
  smoke2d_unload:
    outputs: [summary]
    protocol: unload
    packings_from: smoke2d
    dim: 2
    law: paper2d
    polydispersity: 0.1
    pressures: [0.01, 1.0, 10.0]
    packings:
      a: {n_grains: 300, width: [15.0], seed: 11}

# ---------------------------------------------------------------- sweeps (cluster-size studies)
# A sweep multiplies seeds x pressures x sizes: sweep <name> stands for one scene per size,
# <name>_<size>, whose packings s<seed> are independent depositions, each compacted at every
# pressure and analysed like any scene (measurements, histograms, kappa_fit, summary pooled
# over its seeds); results/sweeps/<name>/pooled.csv puts every size's summary in one table with
# the seed mean and spread of kappa.  Never built by `snakemake` alone (not in `reproduce`):
#     snakemake --profile profiles/slurm results/sweeps/sweep2d/pooled.csv
# sweep2d: 3 sizes x 20 seeds x 5 pressures = 300 compactions, 373 jobs; at most ~13 CPU-hours
# by the runtime model of workflow/rules/common.smk (an upper envelope), most of it the 4,800-disk
# compactions at 1e-3 units.  A sweep may set `boundary: periodic` (as a scene: each size a periodic
# cell sized by n_grains, no width).
sweeps:
  sweep2d:
    dim: 2
    law: paper2d
    polydispersity: 0.1
    pressures: [1.0e-3, 0.01, 0.1, 1.0, 10.0]   # [units] = pressure_unit_2d E
    seeds: {first: 5000, count: 20}              # seeds 5000 ... 5019, one packing per seed and size
    sizes:                                        # container width [d] ~ aspect 1.3 of smoke2d
      n300: {n_grains: 300, width: [15.0]}
      n1200: {n_grains: 1200, width: [30.0]}
      n4800: {n_grains: 4800, width: [60.0]}

# ---------------------------------------------------------------- force histograms
histogram:
  x_max: 6.0               # upper edge of the last bin of x = f / fbar [-] (Fig. 3 axis)
  n_bins: 30               # number of equal bins on [0, x_max]

# ---------------------------------------------------------------- stiff and extreme cases
# results/stability/cases.csv (rule stability, src/mechtemp/studies/stability.py; not part of `all`).
# The cases also read material, pressure_unit_2d, engine (tol_force, tol_stress, skin,
# history_every, overlap_warn), the deposition block, theory.n_quad_3d, histogram and fit (bins,
# bounds, weighting) from this file; these are their own parameters.
stability:
  table:                     # sizes of the table's cases (tests/test_stability.py passes smaller ones)
    n2d: 300                 # grains of the deposited 2D packing
    w2d: 15.0                # its container width [d]
    n3d: 250                 # grains of the deposited 3D packing
    w3d: 5.0                 # its container widths [d]
    lattice: 6               # lattice side of the 2D lattice cases (initial overlap, precision floor);
                             # the 3D initial overlap: 2 less, at least 3
    max_iter: 3000000        # FIRE iteration cap of one packing case
  packings:                  # deposited packings (the deposition block above; not the scenes' overrides)
    scene_2d: paper2d        # the law, polydispersity and pressures of these scenes: compacted at the
    scene_3d: paper3d        # lowest and the highest pressure
    seed: 1                  # deposition seed
    below_lowest: 10.0       # 2D also at the lowest pressure / this
    above_highest: 3.0       # also at this x the highest pressure
    mid_pressure_2d: 1.0     # [units] the monodisperse and the very polydisperse 2D packing
    high_polydispersity: 0.3 # the very polydisperse one [-]
  enthalpy_every: 100        # the cases below sample the enthalpy every this many FIRE iterations [-]
  single_grain: {pressure: 1.0e-3, box: 2.0, max_iter: 200000}     # N = 1 (paper2d, hertz3d): p [E], starting box [d]
  wall_onto_grain: {pressure: 0.5, box: 10.0, max_iter: 200000}    # N = 1 under more than paper2d holds (pi E_* R / 4)
  few_grains: {n_grains: [2, 3], pressure: 1.0e-3, max_iter: 200000}   # paper2d grains in a row, p [E]
  initial_overlap: {overlap: 0.3, pressure: 1.0e-3, max_iter: 500000}  # lattices started overlapping [d], p [E]
  dt_safety:                 # FIRE's dt_safety above its stability limit 2 (a jammed linear2d gas)
    slightly_above: 2.5      # refused by FireParams; also set on a built one (FIRE's dt control recovers)
    far_above: 50.0          # set on a built FireParams: the divergence detector, or convergence
    far_dt_start: 1.0        # ... and with this starting dt (fraction of dt_max): diverges at once
    n_grains: 64
    pressure: 1.0e-2         # [E]
    max_iter: 20000
  stiffness_ratio:           # two hertz3d chains between fixed walls (mechtemp.studies.stability_stiff)
    n_grains: 4              # grains per chain
    overlap: 1.0e-2          # chain A's overlaps [d]
    decades: 12              # chain B's overlaps this many decades smaller: stiffness ratio 10^(decades/2)
    max_iter: 500000
  precision_floor:           # a 2D lattice (side table.lattice) far from the origin, with tiny overlaps
    offset: 100.0            # distance from the origin [d]
    overlap: 1.0e-9          # [d]
    max_iter: 500000
  maxent_kappas: [1.0e-4, 1.0e+4]   # the maxent solver at these kappa (the ends of its tested range)

# ---------------------------------------------------------------- kappa fits (Figs. 3, 7, 9)
# src/mechtemp/analysis/fit.py.  Changing any of these reruns only kappa_fit -> summary -> figures.
fit:
  weighting: poisson       # LSQ residual weights: poisson (observed counts) | pearson (model) | none | log
  n_boot: 200              # bootstrap replicates over contacts (CI of kappa)
  seed: 2003               # bootstrap seed (each row seeded by (seed, row index))
  ci_level: 0.95           # two-sided percentile interval
  kappa_bounds: [1.0e-3, 1.0e+3]   # search interval of kappa [-]
  n_gl: 8                  # Gauss-Legendre nodes per histogram bin (bin-averaged model)
  primary: mle             # estimator behind kappa_lo/hi, theta and the red curves: mle | lsq
  # load range where the paper finds P(x) invariant (Sec. III B): pooled fit over p <= this
  pooled_max_pressure_2d: 1.0   # [units]  (paper: "up to about 1 unit")
  pooled_max_pressure_3d: 1.0   # [GPa]    (paper: 0.001 .. 1 GPa)

# ---------------------------------------------------------------- figures 3-9
figures:
  n_pictures: 3            # pressures pictured in Figs. 4, 5, 8 (lowest, top of invariant range, highest)
  region_size_d: 30.0      # side of the central region pictured [d] (clipped to the box)
  slab_thickness_d: 1.5    # Fig. 8: thickness of the central slab normal to y [d]
  network_linewidth: 1.0   # Figs. 5, 8: line width [pt] per unit of f / (p d^(D-1))

# ---------------------------------------------------------------- comparison with the paper
comparison:
  scene_2d: paper2d        # scenes compared in results/comparison.{csv,md}
  scene_3d: paper3d
  n_table_rows: 3          # largest disagreements listed per printed table
  # The kappa sensitivity budget (its own target: docs/sensitivity.md), cited by
  # results/comparison.md when this file exists and its systems are the compared scenes;
  # null: never cited
  sensitivity_budget: results/sensitivity/kappa_budget.csv
  # periodic scenes set beside the walled ones, per pressure (results/boundary.{csv,md},
  # results/figures/boundary.png and a section of results/comparison.md); null: none
  periodic_2d: bulk2d
  periodic_3d: bulk3d

# Scenes `snakemake -j2` builds (their declared outputs, results/figures/fig3-9 and the
# comparison) in addition to the theory targets.  Tests and CI never build these.
reproduce: [paper2d, paper3d, bulk2d, bulk3d]

# ---------------------------------------------------------------- kappa sensitivity budget
# results/sensitivity/kappa_budget.{csv,png,pdf} (workflow/rules/sensitivity.smk,
# src/mechtemp/studies/sensitivity.py; not part of `all`; docs/sensitivity.md).  One unstated protocol
# choice varied at a time around a base protocol per dimension: the law, grain-size spread and
# deposition overrides of `scene`, in a container of its own (a system's `boundary: periodic`: a
# periodic cell sized by n_grains, its width only the boundary factor's walls container); every
# level on n_packings packings (seeds first_seed ... first_seed + n_packings - 1, the same at every
# level), each compacted fresh at every load.  A factor's base level (the base protocol's) is added
# if absent.  The boundary factor's levels share no packing, so its delta has a Welch interval.
sensitivity:
  n_packings: 10              # independent packings per level (>= 2: packing-to-packing t-interval); a system may set its own
  loads: [1.0e-3, 10.0]       # [units of pressure_unit_2d E (2D) / GPa (3D)]: low load and the highest
  systems:
    2d: {scene: paper2d, n_grains: 1000, width: [30.0], first_seed: 16001, top_cut: 0.0}   # the budget's base: an uncut top
    # 3D: ~2x the cost per packing; the budget's base is the dynamic release (paper3d itself uses
    # the quasi-static route), so that the budget of docs/sensitivity.md stays comparable
    3d: {scene: paper3d, n_grains: 1000, width: [9.0, 9.0], first_seed: 17001, n_packings: 6, strain_free: dynamic}
  # budget: [2d/rattlers, ...]   # the <dim>/<factor> jobs kappa_budget pools (default: all below)
  factors:                    # factor: {2d: levels, 3d: levels}; a dimension left out is not studied
    polydispersity: {2d: [0.0, 0.05, 0.1, 0.2], 3d: [0.0, 0.1, 0.2]}   # half-width of the uniform diameters
    n_grains: {2d: [250, 500, 1000, 2000], 3d: [250, 500, 1000, 2000]} # widths scaled as N^(1/D)
    aspect: {2d: [0.5, 1.0, 2.0], 3d: [0.7, 1.0, 1.4]}                 # widths x level, same N
    restitution: {2d: [0.05, 0.2, 0.8], 3d: [0.05, 0.2, 0.8]}
    drag: {2d: [0.0, 1.0e-3, 1.0e-2], 3d: [0.0, 1.0e-3, 1.0e-2]}       # [1 / tau]
    gravity: {2d: [3.0e-5, 1.0e-4, 3.0e-4], 3d: [3.0e-5, 1.0e-4, 3.0e-4]}   # [E / (rho d)]
    strain_free: {2d: [quasistatic, dynamic], 3d: [dynamic, quasistatic]}
    boundary: {2d: [walls, periodic], 3d: [walls, periodic]}           # periodic: a cell sized by N (unpaired: Welch)
    law: {2d: [paper2d, linear2d], 3d: [paper3d, hertz3d]}             # law of the compaction
    route: {2d: [fresh, unload], 3d: [fresh, unload]}                  # unload: low load from the highest
    rattlers: {2d: [in, out], 3d: [in, out]}                           # rattlers' contacts in P(f)
    wall_contacts: {2d: [out, in], 3d: [out, in]}                      # grain-wall contacts in P(f)
    region: {2d: [all, bulk], 3d: [all, bulk]}                         # bulk: > 2 d from every wall
    bin_width: {2d: [0.1, 0.2, 0.4], 3d: [0.1, 0.2, 0.4]}              # LSQ histogram bins [x]
    bin_range: {2d: [3.0, 6.0, 10.0], 3d: [3.0, 6.0, 10.0]}            # LSQ histogram range [0, x_max]
    weighting: {2d: [none, poisson, pearson, log], 3d: [none, poisson, pearson, log]}
    fit_range: {2d: [2.0, 3.0, 4.0, 6.0], 3d: [2.0, 3.0, 4.0, 6.0]}    # LSQ on the bins below x
    estimator: {2d: [mle, lsq], 3d: [mle, lsq]}
    fbar: {2d: [all, load_bearing], 3d: [all, load_bearing]}           # fbar over all / non-rattler contacts
