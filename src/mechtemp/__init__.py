"""mechtemp: reproduction of A. H. W. Ngan, Phys. Rev. E 68, 011301 (2003).

Where to find things (one physics concept per module):

- ``maxent``      maximum-entropy force distributions, Tables I-II (Sec. II, Eqs. 5, 8, 11)
- ``work``        work done by a Hertzian contact force W(f) (Eqs. 7, 10)
- ``contact``     DEM contact laws: force and energy of one contact (Eqs. 6, 9, textbook Hertz)
- ``neighbours``  cell list + Verlet list
- ``forces``      force/energy assembly over the contact list and the walls
- ``minimize``    FIRE 2.0 static-equilibrium solver with force-controlled walls
- ``integrate``   velocity-Verlet dynamics (deposition)
- ``measure``     rattlers, Z, Love-Weber stress, crystallinity, histograms
- ``fit``         kappa fits (least squares and maximum likelihood)
- ``units``       reduced units (length d, stress E) <-> the paper's units
- ``provenance``  config/code/software/input hashes recorded in every output
- ``io``          atomic netCDF/CSV/figure writers and checked readers
"""

__version__ = "0.1.0"
REFERENCE = "A. H. W. Ngan, Phys. Rev. E 68, 011301 (2003), doi:10.1103/PhysRevE.68.011301"
