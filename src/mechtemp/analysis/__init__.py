"""From compactions to the paper's results: force histograms (``histogram``), kappa fits
(``fit``), the per-pressure summary and theta (``summary``), Figs. 3-9 (``figures``), the
paper's numbers beside ours (``comparison``), export for OVITO / ParaView (``export``).
Uses every layer below (core, theory, measure, dem)."""
