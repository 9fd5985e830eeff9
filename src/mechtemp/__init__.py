"""mechtemp: reproduction of A. H. W. Ngan, Phys. Rev. E 68, 011301 (2003).

Where to find things (one physics concept per module):

- ``maxent``      maximum-entropy force distributions: the solver (Sec. II, Eqs. 5, 8, 11)
- ``theory_report`` Tables I-II, disagreements with the print, solver convergence, Figs. 1-2
- ``work``        work done by a Hertzian contact force W(f) (Eqs. 7, 10)
- ``contact``     DEM contact laws: force and energy of one contact (Eqs. 6, 9, textbook Hertz)
- ``neighbours``  cell list + Verlet list
- ``forces``      force/energy assembly over the contact list and the walls
- ``minimize``    FIRE 2.0 static-equilibrium solver with force-controlled walls
- ``integrate``   velocity-Verlet dynamics (deposition)
- ``deposition``  packings: gravity deposition and strain-free relaxation (Sec. III A)
- ``compaction``  hydrostatic compaction of a packing, checkpoint/resume
- ``measure``     rattlers, Z, Love-Weber stress, packing fraction, psi6 / q6
- ``histogram``   force histograms P(f / f-bar) as xarray Datasets
- ``fit``         kappa fits (least squares on the histogram, maximum likelihood, bootstrap)
- ``summary``     per-pressure summary table and theta (Eqs. 12-16)
- ``figures``     Figs. 3-9
- ``comparison``  the paper's numbers beside ours
- ``stability``   stiff and extreme cases (results/stability/cases.csv)
- ``units``       reduced units (length d, stress E) <-> the paper's units
- ``config``      config validation naming every bad key
- ``provenance``  config/code/software/input hashes recorded in every output
- ``io``          atomic netCDF/CSV/figure writers and checked readers
- ``runtime``     logging and thread count for the workflow scripts
"""

__version__ = "0.1.0"
REFERENCE = "A. H. W. Ngan, Phys. Rev. E 68, 011301 (2003), doi:10.1103/PhysRevE.68.011301"

from .runtime import pin_numba_pool as _pin_numba_pool  # noqa: E402

_pin_numba_pool()  # in a Snakemake script job: numba's pool = the rule's threads (before numba loads)
