# Sweeps (config sweeps:): seeds x pressures x sizes.  Each size is an ordinary scene
# <sweep>_<size> (packings -> compactions -> measurements, histograms, kappa_fit, summary,
# pooled over its seeds); this rule pools the sizes.  Wiring only.


rule sweep_pool:
    """Every size's summary (pooled over seeds, per pressure) in one table, with the seed mean
    and spread of the per-packing MLE kappa."""
    input:
        summaries=lambda wc: [f"results/{s}/summary.csv" for s in sweep_size_scenes(wc.sweep).values()],
        fits=lambda wc: [f"results/{s}/kappa_fits.csv" for s in sweep_size_scenes(wc.sweep).values()],
    output:
        csv="results/sweeps/{sweep}/pooled.csv",
        provenance="results/sweeps/{sweep}/pooled.csv.json",
    log:
        "logs/sweep_pool/{sweep}.log",
    benchmark:
        "benchmarks/sweep_pool/{sweep}.tsv"
    wildcard_constraints:
        sweep="[A-Za-z][A-Za-z0-9]*",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        sweep=lambda wc: canonical(config["sweeps"][wc.sweep]),
        scenes=lambda wc: sweep_size_scenes(wc.sweep),
        code=code_version("sweep_pool.py"),
    script:
        "../scripts/sweep_pool.py"
