"""The discrete-element engine, bottom to top: the contact laws (``contact``; each law one
module of ``laws`` and one row of its registry), cell and Verlet lists (``neighbours``), force
assembly (``forces``), the static solver — what it minimises and its parameters (``problem``),
the compiled FIRE 2.0 step and evaluation (``fire_kernels``), the driver loop with its stopping
rule, logging and divergence checks (``minimize``) —, velocity-Verlet dynamics (``integrate``),
packings (``deposition``), hydrostatic compactions (``compaction``), and small closed-form
starting states for studies and tests (``states``).
Uses :mod:`mechtemp.core` and :mod:`mechtemp.measure`."""
