# Export (not part of the default target): any packing or compaction as extended XYZ (OVITO)
# plus its contact network as VTK PolyData (ParaView), or as GSD (OVITO, HOOMD-blue: the
# contacts as bonds), each with a JSON provenance sidecar.
#     snakemake -j1 results/smoke2d/export/a/p1.xyz            (a compaction; the .vtp with it)
#     snakemake -j1 results/smoke2d/export/a/strain_free.xyz   (the strain-free packing)
#     snakemake -j1 results/smoke2d/export/a/p1.gsd results/smoke2d/export/a/strain_free.gsd
# Wiring only; the work is in mechtemp.analysis.export.


rule export_compaction:
    """A compaction (positions, radii, contacts, forces) as .xyz + .vtp."""
    input:
        state="results/{scene}/compactions/{packing}/p{pressure}.nc",
    output:
        xyz="results/{scene}/export/{packing}/p{pressure}.xyz",
        vtp="results/{scene}/export/{packing}/p{pressure}.vtp",
        xyz_provenance="results/{scene}/export/{packing}/p{pressure}.xyz.json",
        vtp_provenance="results/{scene}/export/{packing}/p{pressure}.vtp.json",
    log:
        "logs/export/{scene}-{packing}-p{pressure}.log",
    benchmark:
        "benchmarks/export/{scene}-{packing}-p{pressure}.tsv"
    threads: 1
    resources:
        mem_mb=dem_mem_mb,
        runtime=5,
    params:
        what="compaction",
        code=code_version("export.py"),
    script:
        "../scripts/export.py"


rule export_packing:
    """The strain-free packing (before any compaction) as .xyz + .vtp; its contacts are those
    its dilation opened (mechtemp.analysis.export.packing_contact_gaps)."""
    input:
        state=lambda wc: packing_file(wc.scene, wc.packing),
    output:
        xyz="results/{scene}/export/{packing}/strain_free.xyz",
        vtp="results/{scene}/export/{packing}/strain_free.vtp",
        xyz_provenance="results/{scene}/export/{packing}/strain_free.xyz.json",
        vtp_provenance="results/{scene}/export/{packing}/strain_free.vtp.json",
    log:
        "logs/export/{scene}-{packing}-strain_free.log",
    benchmark:
        "benchmarks/export/{scene}-{packing}-strain_free.tsv"
    threads: 1
    resources:
        mem_mb=dem_mem_mb,
        runtime=5,
    params:
        what="strain-free packing",
        code=code_version("export.py"),
    script:
        "../scripts/export.py"


rule export_compaction_gsd:
    """A compaction as GSD: grains as particles, contacts as bonds with their forces."""
    input:
        state="results/{scene}/compactions/{packing}/p{pressure}.nc",
    output:
        gsd="results/{scene}/export/{packing}/p{pressure}.gsd",
        gsd_provenance="results/{scene}/export/{packing}/p{pressure}.gsd.json",
    log:
        "logs/export/{scene}-{packing}-p{pressure}-gsd.log",
    benchmark:
        "benchmarks/export/{scene}-{packing}-p{pressure}-gsd.tsv"
    threads: 1
    resources:
        mem_mb=dem_mem_mb,
        runtime=5,
    params:
        what="compaction",
        code=code_version("export.py"),
    script:
        "../scripts/export.py"


rule export_packing_gsd:
    """The strain-free packing as GSD, with the contacts its dilation opened as bonds."""
    input:
        state=lambda wc: packing_file(wc.scene, wc.packing),
    output:
        gsd="results/{scene}/export/{packing}/strain_free.gsd",
        gsd_provenance="results/{scene}/export/{packing}/strain_free.gsd.json",
    log:
        "logs/export/{scene}-{packing}-strain_free-gsd.log",
    benchmark:
        "benchmarks/export/{scene}-{packing}-strain_free-gsd.tsv"
    threads: 1
    resources:
        mem_mb=dem_mem_mb,
        runtime=5,
    params:
        what="strain-free packing",
        code=code_version("export.py"),
    script:
        "../scripts/export.py"
