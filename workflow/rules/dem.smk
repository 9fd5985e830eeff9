# DEM (Sec. III): seed -> packing -> compaction at each pressure -> measurements, histograms.
# Wiring only; the work is in mechtemp.dem.deposition / .compaction / .measure / .histogram.


rule packing:
    """Gravity deposition and strain-free relaxation of one packing (a pure function of its
    config and seed)."""
    output:
        "results/{scene}/packings/{packing}.nc",
    params:
        packing=packing_params,
        code=code_version("packing.py"),
    threads: 1
    priority: PACKING_PRIORITY
    resources:
        mem_mb=dem_mem_mb,
        runtime=packing_runtime,
    log:
        "logs/packing/{scene}_{packing}.log",
    benchmark:
        "benchmarks/packing/{scene}_{packing}.tsv"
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
    params:
        compaction=compaction_params,
        code=code_version("compaction.py"),
        checkpoint=lambda wc: f"results/{wc.scene}/compactions/{wc.packing}/.p{wc.pressure}.checkpoint.npz",
    threads: 1
    priority: compaction_runtime
    resources:
        mem_mb=dem_mem_mb,
        runtime=compaction_runtime,
    log:
        "logs/compaction/{scene}_{packing}_p{pressure}.log",
    benchmark:
        "benchmarks/compaction/{scene}_{packing}_p{pressure}.tsv"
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
    params:
        code=code_version("measurements.py"),
    threads: 1
    resources:
        mem_mb=scene_mem_mb,
        runtime=10,
    log:
        "logs/measurements/{scene}.log",
    benchmark:
        "benchmarks/measurements/{scene}.tsv"
    script:
        "../scripts/measurements.py"


rule histograms:
    """Force histograms P(f / fbar), dims (pressure, bin), per packing and pooled."""
    input:
        lambda wc: compactions_of(wc.scene),
    output:
        "results/{scene}/histograms.nc",
    params:
        dim=lambda wc: scene(wc.scene)["dim"],
        packings=lambda wc: list(scene(wc.scene)["packings"]),
        bins=config["histogram"],
        code=code_version("histograms.py"),
    threads: 1
    resources:
        mem_mb=scene_mem_mb,
        runtime=10,
    log:
        "logs/histograms/{scene}.log",
    benchmark:
        "benchmarks/histograms/{scene}.tsv"
    script:
        "../scripts/histograms.py"
