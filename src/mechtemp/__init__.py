"""mechtemp: reproduction of A. H. W. Ngan, Phys. Rev. E 68, 011301 (2003).

Layers, bottom to top (a module imports only from its own layer and those below it;
tests/test_layers.py checks the import graph):

- ``core``       reduced units (``units``), atomic netCDF / CSV / figure writers and checked
                 readers (``io``), provenance of every output (``provenance``), logging and
                 threads (``runtime``), the figures' style (``style``)
- ``theory``     maximum-entropy force distributions, the solver (``maxent``: Sec. II, Eqs. 5,
                 8, 11); work of a Hertzian contact and theta (``work``: Eqs. 7, 10, 12-16);
                 Tables I-II, disagreements with the print, Figs. 1-2 (``report``)
- ``measure``    measurements on a static packing: volumes and packing fraction
                 (``geometry``), rattlers and Z (``network``), Love-Weber stress (``stress``),
                 psi6 / q6 (``order``), one table row (``packing``)
- ``dem``        the engine: contact laws (``contact``: Eqs. 6, 9, textbook Hertz), cell and
                 Verlet lists (``neighbours``), force assembly (``forces``), the FIRE 2.0
                 static solver with force-controlled walls (``minimize``: the driver; what it
                 minimises in ``problem``, the compiled step in ``fire_kernels``), velocity
                 Verlet (``integrate``), packings (``deposition``: Sec. III A), compactions with
                 checkpoints (``compaction``), closed-form starting states (``states``)
- ``analysis``   force histograms (``histogram``), kappa fits (``fit``: least squares, maximum
                 likelihood, bootstrap), summary table and theta (``summary``), Figs. 3-9
                 (``figures``), the paper's numbers beside ours (``comparison``), export for
                 OVITO / ParaView (``export``)
- ``config``     the config checked at the door, every bad key named (a module)
- ``studies``    stiff and extreme cases (``stability`` and its ``stability_*``), DEM error against run time
                 (``convergence``), the kappa sensitivity budget (``sensitivity``)
"""

__version__ = "0.1.0"
REFERENCE = "A. H. W. Ngan, Phys. Rev. E 68, 011301 (2003), doi:10.1103/PhysRevE.68.011301"

from mechtemp.core.runtime import drop_stale_numba_caches as _drop_stale_numba_caches  # noqa: E402
from mechtemp.core.runtime import pin_numba_pool as _pin_numba_pool  # noqa: E402

_drop_stale_numba_caches()  # before any kernel loads from a cache written by other sources
_pin_numba_pool()  # in a Snakemake script job: numba's pool = the rule's threads (before numba loads)
