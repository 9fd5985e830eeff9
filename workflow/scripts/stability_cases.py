"""Rule stability: every case of mechtemp.studies.stability -> results/stability/cases.csv (+ .json)."""
import dataclasses

from mechtemp.core import io, provenance, runtime
from mechtemp.studies import stability

sm = snakemake  # noqa: F821  (injected by Snakemake's script directive)
log = runtime.snakemake_job(sm)  # logs to the rule's log, numba threads = the rule's threads (1)
cfg = dict(sm.params.config)
# every case's constants (E_*, pressure units, FIRE tolerances, overlap warning, the deposition's
# starting packing fraction) and the table sizes come from the config
settings = stability.Settings.from_config(cfg)
df = stability.run_all(sm.params.scale, settings=settings)
bad = df[~df["ok"].astype(bool)]
log.info("%d cases, %d with an unexpected outcome: %s", len(df), len(bad), list(bad["case"]))
attrs = provenance.provenance_attrs(cfg, [], title="numerical stability on stiff and extreme cases",
                                    extra={"scale": sm.params.scale, "settings": dataclasses.asdict(settings),
                                           "Es": settings.Es})
io.write_csv(df, sm.output.csv, sidecar=attrs)
log.info("wrote %s", sm.output.csv)
