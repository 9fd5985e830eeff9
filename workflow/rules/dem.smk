# DEM (Sec. III): seed -> packing -> compaction at each pressure -> measurements, histograms.
# Wiring only; the work is in mechtemp.dem.deposition / .compaction / .measure / .histogram.


rule packing:
    """Gravity deposition and strain-free relaxation of one packing (a pure function of its
    config and seed), or a packing read from a file (config `file:`, mechtemp.dem.importers)."""
    input:
        unpack(packing_inputs),
    output:
        "results/{scene}/packings/{packing}.nc",
    log:
        "logs/packing/{scene}-{packing}.log",
    benchmark:
        "benchmarks/packing/{scene}-{packing}.tsv"
    priority: PACKING_PRIORITY
    threads: 1
    resources:
        mem_mb=packing_mem_mb,
        runtime=packing_runtime,
    params:
        packing=packing_params,
        code=code_version("packing.py"),
    script:
        "../scripts/packing.py"


rule compaction:
    """Hydrostatic compaction of a packing at one pressure to static equilibrium.  The
    checkpoint (.p{pressure}.checkpoint.npz) is the one file a rule writes without declaring
    it: it must outlive a failed job, whose declared outputs Snakemake deletes."""
    input:
        unpack(compaction_inputs),
    output:
        "results/{scene}/compactions/{packing}/p{pressure}.nc",
    log:
        "logs/compaction/{scene}-{packing}-p{pressure}.log",
    benchmark:
        "benchmarks/compaction/{scene}-{packing}-p{pressure}.tsv"
    priority: compaction_runtime
    threads: compaction_threads
    resources:
        mem_mb=dem_mem_mb,
        runtime=compaction_runtime,
    params:
        compaction=compaction_params,
        code=code_version("compaction.py"),
        checkpoint=lambda wc: f"results/{wc.scene}/compactions/{wc.packing}/.p{wc.pressure}.checkpoint.npz",
    script:
        "../scripts/compaction.py"


rule measurements:
    """Z, rattlers, mean force, Love-Weber stress, packing fraction, deformation, psi6/q6:
    one row per packing x pressure."""
    input:
        lambda wc: compactions_of(wc.scene),
    output:
        csv="results/{scene}/measurements.csv",
        provenance="results/{scene}/measurements.csv.json",
    log:
        "logs/measurements/{scene}.log",
    benchmark:
        "benchmarks/measurements/{scene}.tsv"
    threads: 1
    resources:
        mem_mb=scene_mem_mb,
        runtime=10,
    params:
        code=code_version("measurements.py"),
    script:
        "../scripts/measurements.py"


rule histograms:
    """Force histograms P(f / fbar), dims (pressure, bin), per packing and pooled."""
    input:
        lambda wc: compactions_of(wc.scene),
    output:
        "results/{scene}/histograms.nc",
    log:
        "logs/histograms/{scene}.log",
    benchmark:
        "benchmarks/histograms/{scene}.tsv"
    threads: 1
    resources:
        mem_mb=scene_mem_mb,
        runtime=10,
    params:
        dim=lambda wc: scene(wc.scene)["dim"],
        packings=lambda wc: sorted(scene(wc.scene)["packings"]),  # as compactions_of orders them
        bins=canonical(config["histogram"]),
        code=code_version("histograms.py"),
    script:
        "../scripts/histograms.py"
