# Analysis (Figs. 3-9): kappa fits, scene summary with theta, figures, comparison with the paper.
# Wiring only; the work is in mechtemp.analysis.fit / .summary / .figures / .comparison.
# Changing any fit.* value reruns kappa_fit and what depends on it, never a compaction.
# Every CSV and figure has its provenance beside it (<file>.json), declared as an output.


rule kappa_fit:
    """kappa by least squares on the histogram and by maximum likelihood on the forces, with
    bootstrap intervals, per pressure and pooled over the invariant load range."""
    input:
        compactions=lambda wc: compactions_of(wc.scene),
        histograms="results/{scene}/histograms.nc",
    output:
        csv=report(
            "results/{scene}/kappa_fits.csv",
            caption="../report/kappa_fits.rst",
            category="{scene}",
            subcategory="tables",
        ),
        provenance="results/{scene}/kappa_fits.csv.json",
    log:
        "logs/kappa_fit/{scene}.log",
    benchmark:
        "benchmarks/kappa_fit/{scene}.tsv"
    threads: 1
    resources:
        mem_mb=scene_mem_mb,
        runtime=10,
    params:
        fit=lambda wc: canonical(config["fit"]),
        dim=lambda wc: scene(wc.scene)["dim"],
        pooled_max=lambda wc: pooled_max_pressure(wc.scene),
        n_quad=lambda wc: config["theory"]["n_quad_3d"] if scene(wc.scene)["dim"] == 3 else None,
        code=code_version("analysis_kappa_fit.py"),
    script:
        "../scripts/analysis_kappa_fit.py"


rule summary:
    """One row per pressure (pooled over packings): Z, fbar, kappa, theta, phi, deformation,
    crystallinity, convergence."""
    input:
        measurements="results/{scene}/measurements.csv",
        fits="results/{scene}/kappa_fits.csv",
    output:
        csv=report(
            "results/{scene}/summary.csv", caption="../report/summary.rst", category="{scene}", subcategory="tables"
        ),
        provenance="results/{scene}/summary.csv.json",
    log:
        "logs/summary/{scene}.log",
    benchmark:
        "benchmarks/summary/{scene}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        dim=lambda wc: scene(wc.scene)["dim"],
        law=lambda wc: scene(wc.scene)["law"],
        material={"nu": config["material"]["nu"]},
        prefactor_2d=config["theory"]["work_prefactor_2d"],
        primary=config["fit"]["primary"],
        code=code_version("analysis_summary.py"),
    script:
        "../scripts/analysis_summary.py"


rule scene_figure:
    """A figure of one scene (a row of mechtemp.analysis.figure_registry.FIGURES; only those the
    scene declares in its outputs)."""
    input:
        unpack(scene_figure_inputs),
    output:
        png=report(
            "results/{scene}/figures/fig{fig}.png",
            caption="../report/scene_figure.rst",
            category="{scene}",
            subcategory="figures",
        ),
        pdf="results/{scene}/figures/fig{fig}.pdf",
        png_provenance="results/{scene}/figures/fig{fig}.png.json",
        pdf_provenance="results/{scene}/figures/fig{fig}.pdf.json",
    log:
        "logs/scene_figure/{scene}-fig{fig}.log",
    benchmark:
        "benchmarks/scene_figure/{scene}-fig{fig}.tsv"
    wildcard_constraints:
        fig=FIGURE_WILDCARD,
    threads: 1
    resources:
        mem_mb=scene_mem_mb,
        runtime=5,
    params:
        meta=lambda wc: canonical(scene_meta(wc.scene)),
        caption=lambda wc: figure_spec(wc.fig).caption,
        figures=canonical(config["figures"]),
        primary=config["fit"]["primary"],
        d_length_units=config["material"]["d_length_units"],
        prefactor_2d=config["theory"]["work_prefactor_2d"],
        code=code_version("analysis_figure.py"),
    script:
        "../scripts/analysis_figure.py"


rule paper_figure:
    """results/figures/fig<n>: the copy from the reproduce scene that declares the figure."""
    input:
        figure=lambda wc: f"results/{paper_figure_scene(wc.fig)}/figures/fig{wc.fig}.{wc.ext}",
        provenance=lambda wc: f"results/{paper_figure_scene(wc.fig)}/figures/fig{wc.fig}.{wc.ext}.json",
    output:
        figure="results/figures/fig{fig}.{ext}",
        provenance="results/figures/fig{fig}.{ext}.json",
    log:
        "logs/paper_figure/fig{fig}-{ext}.log",
    wildcard_constraints:
        fig=FIGURE_WILDCARD,
        ext="png|pdf",
    threads: 1
    resources:
        mem_mb=100,
        runtime=5,
    shell:
        "(cp {input.figure} {output.figure} && cp {input.provenance} {output.provenance}) > {log} 2>&1"


rule comparison:
    """The paper's numbers against ours for the configured scene pair (comparison.scene_2d/3d)."""
    input:
        **comparison_inputs(config["comparison"]["scene_2d"], config["comparison"]["scene_3d"], with_boundary=True),
    output:
        csv=report("results/comparison.csv", caption="../report/comparison.rst", category="comparison"),
        md=report("results/comparison.md", caption="../report/comparison.rst", category="comparison"),
        csv_provenance="results/comparison.csv.json",
        md_provenance="results/comparison.md.json",
    log:
        "logs/comparison/comparison.log",
    benchmark:
        "benchmarks/comparison/comparison.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        scenes=[config["comparison"]["scene_2d"], config["comparison"]["scene_3d"]],
        meta=[
            (
                scene_meta(config["comparison"]["scene_2d"])
                if config["comparison"]["scene_2d"] in config["scenes"]
                else {}
            ),
            (
                scene_meta(config["comparison"]["scene_3d"])
                if config["comparison"]["scene_3d"] in config["scenes"]
                else {}
            ),
        ],
        n_table_rows=config["comparison"]["n_table_rows"],
        budget=budget_param(config["comparison"]["scene_2d"], config["comparison"]["scene_3d"]),
        code=code_version("analysis_comparison.py"),
    script:
        "../scripts/analysis_comparison.py"


rule boundary_comparison:
    """Walls against a periodic cell, per pressure and dimension, beside the paper (comparison.periodic_2d/3d)."""
    input:
        **boundary_inputs(),
    output:
        csv="results/boundary.csv",
        md="results/boundary.md",
        png="results/figures/boundary.png",
        pdf="results/figures/boundary.pdf",
    log:
        "logs/comparison/boundary.log",
    benchmark:
        "benchmarks/comparison/boundary.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        scenes=lambda wc: {str(k): list(v) for k, v in boundary_scenes().items()},
        units={
            "2": units.pressure_unit_name(2, config["pressure_unit_2d"]),
            "3": units.pressure_unit_name(3, config["pressure_unit_2d"]),
        },
        code=code_version("analysis_boundary.py"),
    script:
        "../scripts/analysis_boundary.py"


rule comparison_pair:
    """The same comparison for any 2D/3D scene pair, e.g. results/comparisons/smoke2d-vs-smoke3d.md."""
    input:
        unpack(lambda wc: comparison_inputs(wc.scene2d, wc.scene3d)),
    output:
        csv="results/comparisons/{scene2d}-vs-{scene3d}.csv",
        md="results/comparisons/{scene2d}-vs-{scene3d}.md",
        csv_provenance="results/comparisons/{scene2d}-vs-{scene3d}.csv.json",
        md_provenance="results/comparisons/{scene2d}-vs-{scene3d}.md.json",
    log:
        "logs/comparison/{scene2d}-vs-{scene3d}.log",
    benchmark:
        "benchmarks/comparison/{scene2d}-vs-{scene3d}.tsv"
    wildcard_constraints:
        scene2d="[A-Za-z][A-Za-z0-9_]*",
        scene3d="[A-Za-z][A-Za-z0-9_]*",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        scenes=lambda wc: [wc.scene2d, wc.scene3d],
        meta=lambda wc: canonical([scene_meta(wc.scene2d), scene_meta(wc.scene3d)]),
        n_table_rows=config["comparison"]["n_table_rows"],
        code=code_version("analysis_comparison.py"),
    script:
        "../scripts/analysis_comparison.py"
