"""Studies around the reproduction: stiff and extreme cases (``stability``: the case list and
``run_all``; its settings from the config in ``stability_settings``, table rows in
``stability_rows``, the engine cases in ``stability_engine`` and ``stability_stiff``, the theory
and fit cases in ``stability_theory``), DEM error against run time (``convergence``), the kappa
sensitivity budget (``sensitivity``: factors, measurements, one factor's run;
``sensitivity_cache``: packings and compactions on disk; ``sensitivity_budget``: the pooled
table; ``sensitivity_figure``: its dot plot).  The top layer: may use everything, nothing uses
it."""
