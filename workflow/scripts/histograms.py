"""Rule histograms: P(f / fbar) per pressure, per packing and pooled (results/{scene}/histograms.nc)."""

from mechtemp.analysis.histogram import histogram_dataset
from mechtemp.config import check_input_file
from mechtemp.core import io, provenance, runtime

sm = snakemake  # noqa: F821
log = runtime.snakemake_job(sm)
by_pressure = {}
unit = None
for path in sm.input:
    ds = io.read_netcdf(path, required_vars=("contact_force", "positions", "radii"))
    # results/{scene}/compactions/{packing}/p{label}.nc: made by this config?
    check_input_file(
        path, ds, sm.config, sm.wildcards.scene, path.split("/")[-2], pressure=float(path.split("/")[-1][1:-3])
    )
    by_pressure.setdefault(float(ds.attrs["pressure"]), []).append(ds["contact_force"].values)
    unit = ds.attrs["pressure_unit"]
pressures = sorted(by_pressure)
out = histogram_dataset(
    [by_pressure[p] for p in pressures],
    pressures,
    x_max=sm.params.bins["x_max"],
    n_bins=sm.params.bins["n_bins"],
    dim=sm.params.dim,
    pressure_units=unit,
)
if "packing" in out.dims:
    out = out.assign_coords(packing=("packing", list(sm.params.packings), {"long_name": "packing name (config key)"}))
attrs = provenance.provenance_attrs(
    {
        "scene": sm.wildcards.scene,
        "dim": sm.params.dim,
        "packings": list(sm.params.packings),
        "histogram": sm.params.bins,
    },
    list(sm.input),
    title=f"contact-force histograms {sm.wildcards.scene}",
)
io.write_netcdf(out, sm.output[0], attrs)
log.info("wrote %s: %d pressures", sm.output[0], len(pressures))
