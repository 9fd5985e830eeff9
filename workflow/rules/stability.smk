# Numerical stability on stiff and extreme cases (loads, few grains, bad starts, time step,
# stiffness ratio, precision floor, degenerate theory inputs).  Wiring only; the cases are
# in mechtemp.studies.stability.  Not part of `all`: run `snakemake -j1 stability`.


rule stability:
    """One row per case: outcome (converged / warning / clear error), iterations, residual,
    stress error, largest overlap and where, enthalpy trend, the case's analytic check."""
    output:
        csv="results/stability/cases.csv",
        provenance="results/stability/cases.csv.json",
    log:
        "logs/stability/cases.log",
    benchmark:
        "benchmarks/stability/cases.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        scale="table",
        # every config value the cases read (mechtemp.studies.stability_settings.Settings): a
        # change reruns the study; a scene stability.packings names that is not there is named here
        settings=stability_settings,
        code=code_version("stability_cases.py"),
    script:
        "../scripts/stability_cases.py"
