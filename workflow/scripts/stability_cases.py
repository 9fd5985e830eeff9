"""Rule stability: every case of mechtemp.studies.stability -> results/stability/cases.csv (+ .json)."""

from mechtemp.core import io, provenance, runtime
from mechtemp.studies import stability

sm = snakemake  # noqa: F821  (injected by Snakemake's script directive)
log = runtime.snakemake_job(sm)  # logs to the rule's log, numba threads = the rule's threads (1)
# every value the cases read from the config (E_*, pressure units, the engine's tolerances, skin
# and overlap warning, the deposition, the scenes' loads, bins and fit settings, the case sizes)
settings = stability.Settings(**sm.params.settings)
df = stability.run_all(sm.params.scale, settings=settings)
bad = df[~df["ok"].astype(bool)]
log.info("%d cases, %d with an unexpected outcome: %s", len(df), len(bad), list(bad["case"]))
attrs = provenance.provenance_attrs(
    settings.as_dict(),
    [],
    title="numerical stability on stiff and extreme cases",
    extra={"scale": sm.params.scale, "Es": settings.Es},
)
io.write_csv(df, sm.output.csv, sidecar=attrs)
log.info("wrote %s", sm.output.csv)
