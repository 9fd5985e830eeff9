# Numerical stability on stiff and extreme cases (loads, few grains, bad starts, time step,
# stiffness ratio, precision floor, degenerate theory inputs).  Wiring only; the cases are
# in mechtemp.stability.  Not part of `all`: run `snakemake -j1 stability`.


rule stability:
    """One row per case: outcome (converged / warning / clear error), iterations, residual,
    stress error, largest overlap and where, enthalpy trend, the case's analytic check."""
    output:
        csv="results/stability/cases.csv",
    params:
        scale="table",
        config=lambda wc: {k: config[k] for k in ("material", "pressure_unit_2d")},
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
