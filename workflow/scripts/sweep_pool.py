"""Rule sweep_pool: results/sweeps/{sweep}/pooled.csv, one row per size x pressure."""

import pandas as pd

from mechtemp.core import io, provenance, runtime

sm = snakemake  # noqa: F821
log = runtime.snakemake_job(sm)
sweep = dict(sm.params.sweep)
rows = []
for (size, scene_name), summary, fits in zip(dict(sm.params.scenes).items(), sm.input.summaries, sm.input.fits):
    s = pd.read_csv(summary)
    f = pd.read_csv(fits)
    f = f[f["label"].astype(str) != "pooled"]
    per_seed = f[[c for c in f.columns if c.startswith("kappa_mle_s") and c[len("kappa_mle_s") :].isdigit()]]
    spread = pd.DataFrame(
        {
            "pressure": f["pressure"].to_numpy(),
            "kappa_mle_seed_mean": per_seed.mean(axis=1).to_numpy(),
            "kappa_mle_seed_sd": per_seed.std(axis=1, ddof=1).to_numpy(),
            "n_seeds_fitted": per_seed.notna().sum(axis=1).to_numpy(),
        }
    )
    s = s.merge(spread, on="pressure", how="left", validate="one_to_one")
    s.insert(0, "size", size)
    s.insert(1, "scene", scene_name)
    s.insert(2, "n_grains_per_packing", sweep["sizes"][size]["n_grains"])
    rows.append(s)
out = pd.concat(rows, ignore_index=True)
io.write_csv(
    out,
    sm.output.csv,
    sidecar=provenance.provenance_attrs(
        {"sweep": sm.wildcards.sweep, **sweep},
        list(sm.input),
        title=f"sweep {sm.wildcards.sweep}, pooled",
        extra={"kappa_mle_seed_sd": "sample SD over seeds of the per-packing MLE kappa (ddof 1)"},
    ),
)
log.info("wrote %s (%d sizes, %d rows)", sm.output[0], len(rows), len(out))
