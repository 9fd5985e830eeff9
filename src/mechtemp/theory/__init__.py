"""The paper's theory (Sec. II): maximum-entropy force distributions (``maxent``), the work done
by a Hertzian contact force and the mechanical temperature (``work``), Tables I-II and
Figs. 1-2 (``report``).  Uses only :mod:`mechtemp.core`."""
