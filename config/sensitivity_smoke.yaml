# A small kappa sensitivity budget (docs/sensitivity.md): 3 packings of 300 disks and of 300
# spheres, a selection of factors.  Writes the same files as the full study
# (results/sensitivity/); a run without this file rebuilds them at the config's size (the
# cache keeps the packings of each size apart).
#     snakemake -j2 --configfile config/sensitivity_smoke.yaml -- results/sensitivity/kappa_budget.csv
sensitivity:
  n_packings: 3
  systems:
    2d: {scene: paper2d, n_grains: 300, width: [15.0], first_seed: 16001}
    3d: {scene: paper3d, n_grains: 300, width: [6.0, 6.0], first_seed: 17001, n_packings: 3}
  factors:
    n_grains: {2d: [150, 300, 600]}
    aspect: {3d: [0.9, 1.0, 1.1]}    # the 9 d container's 0.7 and 1.4 would not hold 300 spheres
  budget: [2d/n_grains, 2d/restitution, 2d/strain_free, 2d/law, 2d/route, 2d/rattlers, 2d/wall_contacts,
           2d/region, 2d/bin_width, 2d/fit_range, 2d/weighting, 2d/estimator, 2d/fbar,
           3d/law, 3d/rattlers, 3d/wall_contacts, 3d/estimator]
