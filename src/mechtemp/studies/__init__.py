"""Studies around the reproduction: stiff and extreme cases (``stability``), DEM error against
run time (``convergence``), the kappa sensitivity budget (``sensitivity``, its figure
``sensitivity_figure``).  The top layer: may use everything, nothing uses it."""
