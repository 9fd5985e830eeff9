# DEM error against run time: kappa, Z, f-bar against the FIRE tolerance and the system size,
# for one 2D and one 3D pressure (config convergence_dem).  Wiring only; the work is in
# mechtemp.studies.convergence.  Builds its own small packings; never touches a scene's results.


rule convergence_dem:
    """Tolerance sweep (errors against the tightest run on the same packing, with run time)
    and size axis (seed spread at the default tolerance)."""
    output:
        csv="results/convergence/dem_error_vs_runtime.csv",
        sizes="results/convergence/dem_size_summary.csv",
        png="results/convergence/dem_error_vs_runtime.png",
        pdf="results/convergence/dem_error_vs_runtime.pdf",
        csv_provenance="results/convergence/dem_error_vs_runtime.csv.json",
        sizes_provenance="results/convergence/dem_size_summary.csv.json",
        png_provenance="results/convergence/dem_error_vs_runtime.png.json",
        pdf_provenance="results/convergence/dem_error_vs_runtime.pdf.json",
    log:
        "logs/convergence_dem.log",
    benchmark:
        "benchmarks/convergence_dem.tsv"
    # ranked as a compaction is (priority = the runtime request in minutes, workflow/rules/common.smk):
    # ready from the start, it fills a core beside the paper2d packings instead of running last
    priority: 15
    threads: 1
    resources:
        mem_mb=1000,
        runtime=15,
    params:
        study=lambda wc: canonical(config["convergence_dem"]),
        material=canonical({k: config["material"][k] for k in ("nu", "E_GPa")}),
        pressure_unit_2d=config["pressure_unit_2d"],
        deposition=canonical(config["deposition"]),
        engine={k: config["engine"][k] for k in ("tol_force", "tol_stress", "skin")},
        kappa_bounds=config["fit"]["kappa_bounds"],
        code=code_version("convergence_dem.py"),
    script:
        "../scripts/convergence_dem.py"
