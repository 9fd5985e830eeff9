"""Rule scene_figure: Figs. 3-9 of one scene (results/{scene}/figures/fig{fig}.{png,pdf})."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import pandas as pd  # noqa: E402
import yaml  # noqa: E402

from mechtemp.analysis import figures as FG  # noqa: E402
from mechtemp.analysis import pictures as PIC  # noqa: E402
from mechtemp.core import io, provenance, runtime  # noqa: E402

sm = snakemake  # noqa: F821
log = runtime.snakemake_job(sm)
fig_no, scene = sm.wildcards.fig, sm.wildcards.scene
meta, cfg = dict(sm.params.meta), dict(sm.params.figures)
dim = meta["dim"]
summary = pd.read_csv(sm.input.summary)
unit = "unit" if dim == 2 else "GPa"
z_by_p = dict(zip(summary["pressure"].astype(float), summary["Z"]))


def load_pictures():
    """Compactions of the scene's first packing at the pictured pressures."""
    paths = sorted(sm.input.compactions)
    first = Path(paths[0]).parent.name
    ds = {}
    for p in paths:
        if Path(p).parent.name != first:
            continue
        d = io.read_netcdf(p, required_vars=("positions", "contact_force"))
        ds[float(d.attrs["pressure"])] = d
    chosen = FG.choose_picture_pressures(list(ds), meta["pooled_max"], cfg["n_pictures"])
    out = []
    for p in chosen:
        d = ds[p]
        c = PIC.picture_arrays(d)
        c.update(pressure=p, pressure_over_E=float(d.attrs["pressure_over_E"]), packing=first)
        out.append(c)
    return out


common = {"scene": scene, "n_packings": meta["n_packings"]}
if fig_no in ("3", "7"):
    hist = io.read_netcdf(sm.input.histograms, required_vars=("density",))
    fits = pd.read_csv(sm.input.fits)
    sim = yaml.safe_load(open(sm.input.paper))["simulation"][f"{dim}d"]
    top = "10 units" if dim == 2 else "10 GPa"
    paper_k = {"invariant range": sim["kappa_invariant"], top: sim["kappa_highest"]}
    fig = FG.plot_force_distribution(
        hist,
        fits,
        dim,
        paper_k,
        n_grains=meta["n_grains"],
        pressure_unit=unit,
        z_by_pressure=z_by_p,
        primary=sm.params.primary,
        **common,
    )
elif fig_no == "4":
    fig = PIC.plot_packings(
        load_pictures(), region_size=cfg["region_size_d"], pressure_unit=unit, z_by_pressure=z_by_p, **common
    )
elif fig_no == "5":
    fig = PIC.plot_force_networks(
        load_pictures(),
        region_size=cfg["region_size_d"],
        pressure_unit=unit,
        linewidth=cfg["network_linewidth"],
        z_by_pressure=z_by_p,
        **common,
    )
elif fig_no == "6":
    fig = FG.plot_mean_force(
        summary,
        dim=dim,
        scene=scene,
        n_grains=meta["n_grains"],
        pooled_max=meta["pooled_max"],
        d_length_units=sm.params.d_length_units,
    )
elif fig_no == "8":
    fig = PIC.plot_slabs_3d(
        load_pictures(),
        region_size=cfg["region_size_d"],
        slab_thickness=cfg["slab_thickness_d"],
        pressure_unit=unit,
        linewidth=cfg["network_linewidth"],
        z_by_pressure=z_by_p,
        **common,
    )
elif fig_no == "9":
    fig = FG.plot_theta(
        summary,
        dim=dim,
        scene=scene,
        n_grains=meta["n_grains"],
        pooled_max=meta["pooled_max"],
        prefactor_2d=sm.params.prefactor_2d,
    )
else:
    raise ValueError(f"no figure {fig_no}")
attrs = provenance.provenance_attrs(
    {"scene": scene, "meta": meta, "figures": cfg, "primary": sm.params.primary},
    list(sm.input),
    title=f"Ngan (2003) Fig. {fig_no}, scene {scene}",
)
io.save_figure(fig, [sm.output.png, sm.output.pdf], provenance=attrs)
log.info("wrote %s", sm.output.png)
