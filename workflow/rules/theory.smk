# Theory (Sec. II): maximum-entropy tables, their comparison with the print, Figs. 1-2, and the
# 3D solver's error-vs-runtime study.  Wiring only; the work is in mechtemp.theory.maxent (solver),
# mechtemp.theory.report (tables, comparison, figures) and mechtemp.theory.work.

TABLE_DIM = {"1": 2, "2": 3}
FIGURE_DIM = {"1": 2, "2": 3}


rule theory_table:
    """Table I (2D, Eq. 8) or II (3D, Eq. 11) with the printed values beside ours."""
    input:
        paper=PAPER_VALUES,
    output:
        csv="results/tables/table{table}.csv",
        nc="results/tables/table{table}.nc",
        provenance="results/tables/table{table}.csv.json",
    log:
        "logs/theory_table_{table}.log",
    benchmark:
        "benchmarks/theory_table_{table}.tsv"
    wildcard_constraints:
        table="1|2",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        dim=lambda wc: TABLE_DIM[wc.table],
        theory=lambda wc: canonical(config["theory"]),
        code=code_version("theory_tables.py"),
    script:
        "../scripts/theory_tables.py"


rule theory_disagreements:
    """Every printed entry that differs from ours beyond the print's precision, explained."""
    input:
        paper=PAPER_VALUES,
    output:
        md="results/tables/table_disagreements.md",
        csv="results/tables/table_disagreements.csv",
        provenance="results/tables/table_disagreements.csv.json",
    log:
        "logs/theory_disagreements.log",
    benchmark:
        "benchmarks/theory_disagreements.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        theory=canonical(config["theory"]),
        code=code_version("theory_disagreements.py"),
    script:
        "../scripts/theory_disagreements.py"


rule theory_figure:
    """Fig. 1 (2D) / Fig. 2 (3D): P(x) on a log axis for the config's figure_kappas."""
    output:
        png="results/figures/fig{fig}.png",
        pdf="results/figures/fig{fig}.pdf",
        png_provenance="results/figures/fig{fig}.png.json",
        pdf_provenance="results/figures/fig{fig}.pdf.json",
    log:
        "logs/theory_figure_{fig}.log",
    benchmark:
        "benchmarks/theory_figure_{fig}.tsv"
    wildcard_constraints:
        fig="1|2",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        dim=lambda wc: FIGURE_DIM[wc.fig],
        theory=canonical(config["theory"]),
        code=code_version("theory_figures.py"),
    script:
        "../scripts/theory_figures.py"


rule theory_convergence:
    """3D solver: error against mpmath vs run time as the quadrature resolution varies."""
    output:
        csv="results/convergence/theory_error_vs_runtime.csv",
        png="results/convergence/theory_error_vs_runtime.png",
        csv_provenance="results/convergence/theory_error_vs_runtime.csv.json",
        png_provenance="results/convergence/theory_error_vs_runtime.png.json",
    log:
        "logs/theory_convergence.log",
    benchmark:
        "benchmarks/theory_convergence.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        theory=canonical(config["theory"]),
        code=code_version("theory_convergence.py"),
    script:
        "../scripts/theory_convergence.py"
