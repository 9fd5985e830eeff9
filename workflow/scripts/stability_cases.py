"""Rule stability: every case of mechtemp.stability -> results/stability/cases.csv (+ .json)."""
from mechtemp import io, provenance, runtime, stability, units

sm = snakemake  # noqa: F821  (injected by Snakemake's script directive)
log = runtime.snakemake_job(sm)  # logs to the rule's log, numba threads = the rule's threads (1)
cfg = dict(sm.params.config)
# the cases are built in the engine's reduced units with the paper's material; say so if the
# config's material differs (the cases do not depend on it beyond E_* and the unit conversion)
used = {"nu": 0.3, "E_GPa": stability.E_GPA, "pressure_unit_2d": stability.PRESSURE_UNIT_2D}
have = {"nu": cfg["material"]["nu"], "E_GPa": cfg["material"]["E_GPa"], "pressure_unit_2d": cfg["pressure_unit_2d"]}
if have != used:
    log.warning("stability cases use %s, the config has %s", used, have)
assert abs(units.reduced_modulus(1.0, used["nu"]) - stability.ES) < 1e-15
df = stability.run_all(sm.params.scale)
bad = df[~df["ok"].astype(bool)]
log.info("%d cases, %d with an unexpected outcome: %s", len(df), len(bad), list(bad["case"]))
attrs = provenance.provenance_attrs(cfg, [], title="numerical stability on stiff and extreme cases",
                                    extra={"scale": sm.params.scale, "constants": used,
                                           "overlap_warn_d": stability.OVERLAP_WARN})
io.write_csv(df, sm.output.csv, sidecar=attrs)
log.info("wrote %s", sm.output.csv)
