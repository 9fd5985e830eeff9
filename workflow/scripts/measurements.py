"""Rule measurements: one row per packing x pressure of everything measured from a compaction."""

import pandas as pd

from mechtemp.config import check_input_file
from mechtemp.core import io, provenance, runtime
from mechtemp.measure import measure_packing

sm = snakemake  # noqa: F821
log = runtime.snakemake_job(sm)
RECORD = (
    "converged",
    "iterations",
    "max_residual",
    "stress_error",
    "stress_error_signed",
    "wall_time",
    "n_rebuilds",
    "pressure_over_E",
)
rows = []
for path in sm.input:
    ds = io.read_netcdf(path, required_vars=("positions", "contact_force"))
    # results/{scene}/compactions/{packing}/p{label}.nc: made by this config?
    check_input_file(
        path, ds, sm.config, sm.wildcards.scene, path.split("/")[-2], pressure=float(path.split("/")[-1][1:-3])
    )
    data = {k: ds[k].values for k in ds.data_vars}
    data["pressure"] = ds.attrs["pressure_over_E"]
    row = {"packing": path.split("/")[-2], "pressure": ds.attrs["pressure"], "pressure_unit": ds.attrs["pressure_unit"]}
    row.update({k: ds.attrs[k] for k in RECORD})
    m = measure_packing(data, periodic=ds.attrs.get("boundary", "walls") == "periodic")
    m.pop("pressure", None)
    row.update(m)
    row["p_wall_over_p"] = m["p_wall"] / ds.attrs["pressure_over_E"]
    row["p_love_weber_bulk_over_p"] = m["p_love_weber_bulk"] / ds.attrs["pressure_over_E"]
    rows.append(row)
    log.info("%s: Z=%.3f fbar=%.4e p_LW_bulk/p=%.5f", path, m["Z"], m["mean_force"], row["p_love_weber_bulk_over_p"])
frame = pd.DataFrame(rows).sort_values(["packing", "pressure"])
io.write_csv(
    frame,
    sm.output.csv,
    sidecar=provenance.provenance_attrs(
        {"scene": sm.wildcards.scene}, list(sm.input), title=f"measurements {sm.wildcards.scene}"
    ),
)
