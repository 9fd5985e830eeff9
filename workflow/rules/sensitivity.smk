# kappa sensitivity budget: one unstated protocol choice varied at a time around the paper2d /
# paper3d protocols (config sensitivity:).  Wiring only; the work is in mechtemp.studies.sensitivity.
# Not part of `all`:
#     snakemake -j2 results/sensitivity/kappa_budget.csv          # every factor, then the pool
#     snakemake -j2 results/sensitivity/2d/restitution.csv        # one factor alone
# Packings and compactions are cached under results/sensitivity/cache/ (keyed by what they
# depend on, shared by every factor job, never declared: like a compaction's checkpoint the
# cache must outlive a failed job), so a factor rerun alone reuses the base packings.
# Helpers (which jobs, each job's params): workflow/rules/common.smk, "sensitivity".


rule sensitivity_factor:
    """One factor in one dimension: a row per level x load (means over packings, t-intervals,
    paired differences to the base level) and the per-packing values."""
    output:
        csv="results/sensitivity/{dim}/{factor}.csv",
        packings="results/sensitivity/{dim}/packings/{factor}.csv",
        provenance="results/sensitivity/{dim}/{factor}.csv.json",
        packings_provenance="results/sensitivity/{dim}/packings/{factor}.csv.json",
    log:
        "logs/sensitivity/{dim}/{factor}.log",
    benchmark:
        "benchmarks/sensitivity/{dim}/{factor}.tsv"
    wildcard_constraints:
        dim="[23]d",
        factor="[a-z][a-z_]*",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=600,
    params:
        study=sensitivity_study,
        cache=SENSITIVITY_CACHE,
        code=code_version("sensitivity_factor.py"),
    script:
        "../scripts/sensitivity_factor.py"


rule sensitivity_budget:
    """Every factor's rows in one table (+ N -> infinity, + what the engine cannot do) and the
    dot plot of delta kappa per factor, the paper's kappa marked."""
    input:
        factors=[f"results/sensitivity/{d}/{f}.csv" for d, f in sensitivity_budget_jobs()],
        paper=PAPER_VALUES,
    output:
        csv="results/sensitivity/kappa_budget.csv",
        png="results/sensitivity/kappa_budget.png",
        pdf="results/sensitivity/kappa_budget.pdf",
        csv_provenance="results/sensitivity/kappa_budget.csv.json",
        png_provenance="results/sensitivity/kappa_budget.png.json",
        pdf_provenance="results/sensitivity/kappa_budget.pdf.json",
    log:
        "logs/sensitivity/budget.log",
    benchmark:
        "benchmarks/sensitivity/budget.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        code=code_version("sensitivity_budget.py"),
    script:
        "../scripts/sensitivity_budget.py"
