"""Infrastructure every layer may use: reduced units, atomic file I/O, provenance, logging and
threads, the figures' style.  Imports nothing else of ``mechtemp``."""
