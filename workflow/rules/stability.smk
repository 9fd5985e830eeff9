# Numerical stability on stiff and extreme cases (loads, few grains, bad starts, time step,
# stiffness ratio, precision floor, degenerate theory inputs).  Wiring only; the cases are
# in mechtemp.studies.stability.  Not part of `all`: run `snakemake -j1 stability`.


rule stability:
    """One row per case: outcome (converged / warning / clear error), iterations, residual,
    stress error, largest overlap and where, enthalpy trend, the case's analytic check."""
    output:
        csv="results/stability/cases.csv",
        provenance="results/stability/cases.csv.json",
    params:
        scale="table",
        config=lambda wc: {"material": {k: config["material"][k] for k in ("nu", "E_GPa")},
                           "pressure_unit_2d": config["pressure_unit_2d"],
                           "engine": {k: config["engine"][k] for k in ("tol_force", "tol_stress", "overlap_warn")},
                           "deposition": {k: config["deposition"][k] for k in ("phi_start_2d", "phi_start_3d")},
                           "stability": config["stability"]},
        code=code_version("stability_cases.py"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    log:
        "logs/stability/cases.log",
    benchmark:
        "benchmarks/stability/cases.tsv"
    script:
        "../scripts/stability_cases.py"
