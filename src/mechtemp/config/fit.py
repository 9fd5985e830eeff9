"""The config check of the ``fit:`` block: fits that could not inform kappa are refused at the door."""

from __future__ import annotations

from mechtemp.config import all_scenes


def _fit_errors(config: dict) -> list[str]:
    """Fits that cannot inform kappa: too few histogram bins, a fitted range that cannot see the
    decay kappa sets, bounds too narrow to hold an estimate off their ends, too few bootstrap
    replicates for the interval's level, a pooled range that holds no pressure."""
    from mechtemp.analysis import fit as F

    out = []
    h, f = config["histogram"], config["fit"]
    if h["n_bins"] < F.MIN_LSQ_BINS:
        out.append(
            f"histogram.n_bins: {h['n_bins']!r} bin(s) cannot inform kappa (the least-squares fit has one "
            f"parameter and the normalisation ties one bin); give at least {F.MIN_LSQ_BINS}"
        )
    if h["x_max"] < F.MIN_FIT_RANGE:
        out.append(
            f"histogram.x_max: {h['x_max']!r} holds the peak of P(f / fbar) only; the fit needs the bins up to "
            f"at least x = {F.MIN_FIT_RANGE:g} (twice the mean force) to see the decay kappa sets"
        )
    lo, hi = f["kappa_bounds"]
    if lo < hi < 10.0 * lo:
        out.append(
            f"fit.kappa_bounds: {[lo, hi]!r} spans less than a decade: the estimates would sit on its ends "
            f"(pinned, meaning nothing); give bounds at least a factor 10 apart (default [0.001, 1000])"
        )
    need = F.min_boot(f["ci_level"])
    if 0 < f["n_boot"] < need:
        out.append(
            f"fit.n_boot: {f['n_boot']!r} replicates cannot give a {f['ci_level']:g} percentile interval "
            f"(fit.ci_level): each end needs one replicate beyond it; give n_boot >= {need}, or 0 for no interval"
        )
    cdem = config.get("convergence_dem") or {}
    if cdem.get("n_boot") == 1:
        out.append("convergence_dem.n_boot: 1 replicate has no spread; give 0 (none) or at least 2")
    scenes = all_scenes(config)
    for name, sc in scenes.items():
        key = f"fit.pooled_max_pressure_{sc['dim']}d"
        if min(sc["pressures"]) > f[f"pooled_max_pressure_{sc['dim']}d"] * (1 + 1e-12):
            out.append(
                f"{key}: {f[key.split('.')[1]]!r} is below every pressure of scene {name} "
                f"({sorted(sc['pressures'])}): its pooled kappa would pool nothing; raise it to at least "
                f"{min(sc['pressures'])!r} or add a lower pressure"
            )
    s = config.get("sensitivity") or {}
    width0 = h["x_max"] / h["n_bins"]
    for factor, levels in (s.get("factors") or {}).items():
        if factor not in ("bin_width", "bin_range", "fit_range"):
            continue
        for d, vals in levels.items():
            for i, v in enumerate(vals):
                where = f"sensitivity.factors.{factor}.{d}.{i}"
                x_max, width = (h["x_max"], v) if factor == "bin_width" else (v, width0)
                n_bins = max(1, int(round(x_max / width))) if factor != "fit_range" else int(v / width0 + 1e-9)
                if factor != "bin_width" and v < F.MIN_FIT_RANGE:
                    out.append(
                        f"{where}: {v!r}: a fitted range up to x = {v:g} holds the peak of P(f / fbar) only; "
                        f"give at least {F.MIN_FIT_RANGE:g} (twice the mean force)"
                    )
                elif n_bins < F.MIN_LSQ_BINS:
                    out.append(
                        f"{where}: {v!r} leaves {n_bins} bin(s) of width {width:g} on [0, {x_max:g}]; a "
                        f"least-squares kappa needs at least {F.MIN_LSQ_BINS}"
                    )
    return out
