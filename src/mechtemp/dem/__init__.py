"""The discrete-element engine, bottom to top: the contact laws (``contact``), cell and Verlet
lists (``neighbours``), force assembly (``forces``), the FIRE minimiser with force-controlled
walls (``minimize``), velocity-Verlet dynamics (``integrate``), packings (``deposition``) and
hydrostatic compactions (``compaction``).  Uses :mod:`mechtemp.core` and :mod:`mechtemp.measure`."""
