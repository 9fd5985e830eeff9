"""Table I or II: our solution, the printed values beside it, CSV + netCDF (rule theory_table)."""

import logging

import yaml

from mechtemp.core import io, provenance
from mechtemp.theory import report as theory_report

sm = snakemake  # noqa: F821  (injected by Snakemake's script directive)
logging.basicConfig(filename=sm.log[0], level=logging.INFO, format="%(asctime)s %(message)s")
dim, theory = sm.params.dim, dict(sm.params.theory)
name = f"table{sm.wildcards.table}"

printed = yaml.safe_load(open(sm.input.paper))[name]["rows"]
frame = theory_report.table_frame(theory["kappas"], dim, theory.get("n_quad_3d"))
frame = theory_report.compare_with_print(frame, printed, dim)
logging.info("%s (dim=%d): %d kappas, max rel_error %.2e", name, dim, len(frame), frame.rel_error.max())

title = f"Ngan (2003) Table {'I' if dim == 2 else 'II'}: maximum-entropy constants, {dim}D"
attrs = provenance.provenance_attrs(
    {"theory": theory}, [sm.input.paper], title=title, extra={"dim": dim, "n_quad_3d": theory.get("n_quad_3d")}
)
io.write_csv(frame, sm.output.csv, sidecar=attrs)
io.write_netcdf(theory_report.table_dataset(frame, dim), sm.output.nc, attrs)
logging.info("wrote %s and %s", sm.output.csv, sm.output.nc)
