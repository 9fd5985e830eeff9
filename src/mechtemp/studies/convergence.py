r"""DEM error against run time: how kappa, Z and f-bar depend on the minimiser's tolerance and
on the system size (``results/convergence/dem_error_vs_runtime.csv``).

Two axes, for one 2D and one 3D system (config ``convergence_dem``):

*Tolerance.*  Each packing is compacted at one pressure for a sequence of FIRE tolerance
pairs (``tol_force``, ``tol_stress``) from loose to tight (:func:`tolerance_pairs`:
``tol_stress = min(tol_stress_factor * tol_force, tol_stress_max)``, plus the engine's own
default pair).  The sweep is one minimisation stopped and resumed at each tolerance
(:func:`tolerance_sweep`): FIRE is deterministic and a resumed run is bit-identical to an
uninterrupted one (the compaction checkpoint guarantee, tested in
``tests/test_convergence.py``), so the state where the sweep stops for a tolerance is the
state a separate run at that tolerance would return, and the cumulative time is its run time.
The error of a quantity q at a tolerance is :math:`|q - q_{\rm ref}| / |q_{\rm ref}|` against
the tightest tolerance on the same packing (zero there by construction).

*Size.*  Square (2D) / cubic (3D) containers of N grains, several seeds per N, each deposited
by the paper's protocol (:func:`mechtemp.dem.deposition.make_packing`); kappa, Z, f-bar at the
default tolerance with their seed-to-seed spread and the bootstrap error of kappa
(``kappa_boot_se``: standard deviation of ``n_boot`` replicates of the MLE over the packing's
contacts, :func:`mechtemp.analysis.fit.bootstrap_kappa`, i.e. ``scipy.stats.bootstrap``, seeded by
``boot_seed`` + the packing's seed).

Measured quantities (:func:`packing_measures`), as in the workflow's analysis:
kappa by maximum likelihood (:func:`mechtemp.analysis.fit.fit_mle`) on x = f / f-bar of all grain-grain
contacts; ``mean_T`` = mean of x^2 (2D) / x^(5/3) (3D), the sufficient statistic the MLE
equates to the model energy U(kappa) (free of the root finder's tolerance, 1e-12 in ln kappa,
which is the floor of the kappa error); Z with rattlers excluded
(:func:`mechtemp.measure.coordination_summary`); f-bar of the grain-grain contacts.  The
``_nr`` columns repeat kappa, mean_T and f-bar over the contacts between non-rattlers only:
a rattler is not held by the pressure, so how many near-zero-force contacts it makes depends on
where the minimiser happens to leave it, at any tolerance, and each such contact moves f-bar
by ~1/N_c.
Run time: CPU seconds of the single-threaded minimisation (``time.process_time``; on a
machine shared with other jobs the wall time is longer and noisier, it is recorded too).
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np
import pandas as pd

from mechtemp import measure
from mechtemp.analysis import fit as F
from mechtemp.core.units import pressure_to_reduced, reduced_modulus
from mechtemp.dem.contact import law_id
from mechtemp.dem.contact_lists import contact_list, wall_contact_list
from mechtemp.dem.deposition import PackingParams, make_packing
from mechtemp.dem.minimize import Problem, relax

log = logging.getLogger(__name__)

__all__ = [
    "tolerance_pairs",
    "container_width",
    "packing_measures",
    "tolerance_sweep",
    "add_relative_errors",
    "size_summary",
    "run_study",
    "plot_study",
    "QUANTITIES",
]

#: quantities whose relative error is reported: column -> label.  ``_nr``: over the contacts
#: between non-rattlers only (the workflow's kappa and f-bar use every grain-grain contact)
QUANTITIES = {
    "kappa_mle": r"$\kappa$ (MLE)",
    "Z": "$Z$ (no rattlers)",
    "mean_force": r"$\bar f$",
    "mean_T": r"$\overline{T(x)}$",
    "kappa_mle_nr": r"$\kappa$ (MLE), rattler contacts out",
    "mean_force_nr": r"$\bar f$, rattler contacts out",
    "mean_T_nr": r"$\overline{T(x)}$, rattler contacts out",
}


def tolerance_pairs(
    tol_force, stress_factor: float = 100.0, stress_max: float = 1e-2, extra=()
) -> list[tuple[float, float]]:
    """(tol_force, tol_stress) pairs, loosest first: tol_stress = min(factor * tol_force, max).

    ``extra`` pairs (e.g. the engine's default) are added if missing.  Sorted by tol_force
    then tol_stress, both descending, so every pair is at least as tight as the one before.

    Parameters
    ----------
    tol_force : iterable of float
        Force tolerances (per-grain imbalance / f-bar).
    stress_factor : float
        tol_stress = stress_factor * tol_force ...
    stress_max : float
        ... at most this (relative wall-stress error).
    extra : iterable of tuple
        Further (tol_force, tol_stress) pairs.

    Returns
    -------
    list of tuple of float
        The pairs, loosest first.

    Raises
    ------
    ValueError
        If the pairs are not nested (a tighter tol_force with a looser tol_stress).
    """
    pairs = {(float(t), float(min(stress_factor * t, stress_max))) for t in tol_force}
    pairs |= {(float(a), float(b)) for a, b in extra}
    out = sorted(pairs, key=lambda p: (-p[0], -p[1]))
    for (a0, b0), (a1, b1) in zip(out, out[1:]):
        if b1 > b0:
            raise ValueError(
                f"tolerance pairs are not nested: ({a0:g}, {b0:g}) then ({a1:g}, {b1:g}); "
                f"a tighter tol_force needs a tol_stress no looser"
            )
    return out


def container_width(n_grains: int, dim: int, polydispersity: float, phi_estimate: float) -> float:
    """Width [d] of a square (2D) / cubic (3D) container for N grains settled at packing
    fraction ``phi_estimate``: W = (N <v> / phi)^(1/D), with <v> the mean grain volume of
    diameters uniform in [1 - w, 1 + w] (<d^2> = 1 + w^2/3, <d^3> = 1 + w^2).

    Parameters
    ----------
    n_grains : int
        Number of grains N.
    dim : int
        Dimension D, 2 or 3.
    polydispersity : float
        Half-width w of the diameter distribution.
    phi_estimate : float
        Expected packing fraction of the settled packing.

    Returns
    -------
    float
        The width W [d].
    """
    w = polydispersity
    v = math.pi / 4.0 * (1.0 + w * w / 3.0) if dim == 2 else math.pi / 6.0 * (1.0 + w * w)
    return (n_grains * v / phi_estimate) ** (1.0 / dim)


def packing_measures(x, rad, box_lo, box_hi, *, law: int, Es: float, kappa_bounds=F.KAPPA_BOUNDS) -> dict:
    """kappa (MLE), mean_T, Z (rattlers out), f-bar, contact counts and phi of one static
    configuration x (N, D) [d] in the box [box_lo, box_hi].

    Parameters
    ----------
    x : ndarray, shape (N, D)
        Grain centres [d].
    rad : ndarray, shape (N,)
        Grain radii [d].
    box_lo, box_hi : ndarray, shape (D,)
        Wall planes [d].
    law : int
        Contact law id.
    Es : float
        Reduced modulus E_* [E].
    kappa_bounds : tuple of float
        Search interval of the MLE.

    Returns
    -------
    dict
        kappa_mle, kappa_at_bound, mean_T, Z, Z_raw, n_rattlers, n_contacts, n_wall_contacts,
        mean_force [E d^(D-1)], forces (ndarray, shape (Nc,)), the ``_nr`` columns, phi and
        aspect (height over mean width).
    """
    dim = x.shape[1]
    ci, cj, cf, _, _ = contact_list(x, rad, law, Es)
    wg, _, _, _ = wall_contact_list(x, rad, box_lo, box_hi, law, Es)
    zs = measure.coordination_summary(x, rad, box_lo, box_hi, ci, cj, wall_grain=wg)
    xf = measure.normalised_forces(cf)
    fit = F.fit_mle(xf, dim, bounds=kappa_bounds)
    # the same over the contacts between non-rattlers: a rattler's contacts carry ~0 force, and how
    # many of them touch depends on where the minimiser leaves the rattlers, not on the tolerance
    r = zs["rattlers"]
    keep = ~(r[ci] | r[cj])
    x_nr = measure.normalised_forces(cf, mask=keep)
    fit_nr = F.fit_mle(x_nr, dim, bounds=kappa_bounds)
    return {
        "kappa_mle": fit.kappa,
        "kappa_at_bound": bool(fit.at_bound),
        "mean_T": float(F.energy_statistic(xf, dim).mean()),
        "Z": zs["Z"],
        "Z_raw": zs["Z_raw"],
        "n_rattlers": zs["n_rattlers"],
        "n_contacts": int(ci.size),
        "n_wall_contacts": int(wg.size),
        "mean_force": measure.mean_force(cf),
        "forces": cf,
        "kappa_mle_nr": fit_nr.kappa,
        "mean_T_nr": float(F.energy_statistic(x_nr, dim).mean()),
        "mean_force_nr": measure.mean_force(cf, mask=keep),
        "n_contacts_nr": int(keep.sum()),
        "phi": measure.packing_fraction(x, rad, box_lo, box_hi),
        "aspect": float((box_hi[-1] - box_lo[-1]) / np.mean(box_hi[:-1] - box_lo[:-1])),
    }


def tolerance_sweep(
    positions,
    radii,
    box_lo,
    box_hi,
    *,
    pressure: float,
    law: int,
    Es: float,
    pairs,
    max_iter: int = 2_000_000,
    skin: float = 0.3,
    kappa_bounds=F.KAPPA_BOUNDS,
    keep_state: bool = False,
) -> list[dict]:
    """Compact one packing at ``pressure`` [E] through the tolerance ``pairs`` (loosest first).

    One FIRE run, stopped at each pair and resumed (module doc).  Returns one dict per pair:
    tol_force, tol_stress, converged, reason, iterations, cpu_time_s, wall_time_s (cumulative:
    the cost of a separate run to that tolerance), residual, stress_error, the
    :func:`packing_measures` (with ``forces``) and, if ``keep_state``, ``positions``.

    Parameters
    ----------
    positions : ndarray, shape (N, D)
        Grain centres of the strain-free packing [d].
    radii : ndarray, shape (N,)
        Grain radii [d].
    box_lo, box_hi : ndarray, shape (D,)
        Wall planes [d].
    pressure : float
        Applied hydrostatic stress [E].
    law : int
        Contact law id.
    Es : float
        Reduced modulus E_* [E].
    pairs : sequence of tuple of float
        (tol_force, tol_stress), loosest first (:func:`tolerance_pairs`).
    max_iter : int
        FIRE iteration cap of each stage.
    skin : float
        Verlet skin [d].
    kappa_bounds : tuple of float
        Search interval of the MLE.
    keep_state : bool
        Whether each row keeps its positions.

    Returns
    -------
    list of dict
        One row per pair reached (the sweep stops at the first pair not reached).
    """
    dim = positions.shape[1]
    walls = np.ravel(np.stack([np.asarray(box_lo, float), np.asarray(box_hi, float)], axis=1))
    prob = Problem(
        ref=np.asarray(positions, float), rad=radii, wall_ref=walls, law=law, Es=Es, pressure=pressure, skin=skin
    )
    state, cpu, wall, rows = None, 0.0, 0.0, []
    for tf, ts in pairs:
        c0, w0 = time.process_time(), time.perf_counter()
        res = relax(
            prob,
            tol_force=tf,
            tol_stress=ts,
            max_iter=max_iter,
            log_every=0,
            history_every=max_iter,
            callback_every=max_iter,
            state=state,
            overlap_warn=None,
            progress=False,
        )
        cpu += time.process_time() - c0
        wall += time.perf_counter() - w0
        state = res.state
        x = prob.ref + state.q[: prob.n * dim].reshape(-1, dim)
        w = prob.wall_ref + state.q[prob.n * dim :]
        lo, hi = w[0::2].copy(), w[1::2].copy()
        row = {
            "tol_force": tf,
            "tol_stress": ts,
            "converged": bool(res.converged),
            "reason": res.reason,
            "iterations": int(res.iterations),
            "cpu_time_s": cpu,
            "wall_time_s": wall,
            "residual": float(res.evaluation.residual),
            "stress_error": float(res.evaluation.stress_error),
            **packing_measures(x, prob.rad, lo, hi, law=law, Es=Es, kappa_bounds=kappa_bounds),
        }
        if keep_state:
            row["positions"] = x.copy()
        rows.append(row)
        if not res.converged:  # nothing tighter can be reached either
            log.warning("tolerance (%g, %g) not reached: %s after %d iterations", tf, ts, res.reason, res.iterations)
            break
    return rows


def add_relative_errors(df: pd.DataFrame, keys=("dim", "n_grains", "seed")) -> pd.DataFrame:
    """``rel_err_<q>`` = |q - q_ref| / |q_ref| for each quantity of :data:`QUANTITIES`, q_ref the
    tightest tolerance (smallest tol_force, then tol_stress) of the same packing (``keys``).

    Parameters
    ----------
    df : pandas.DataFrame
        Rows of :func:`tolerance_sweep` for one or more packings.
    keys : tuple of str
        Columns that name a packing.

    Returns
    -------
    pandas.DataFrame
        A copy with the ``rel_err_<q>`` and ``reference_tol_force`` columns.
    """
    df = df.copy()
    for q in QUANTITIES:
        df[f"rel_err_{q}"] = np.nan
    for _, g in df.groupby(list(keys), sort=False):
        ref = g.sort_values(["tol_force", "tol_stress"]).iloc[0]
        for q in QUANTITIES:
            df.loc[g.index, f"rel_err_{q}"] = (g[q] - ref[q]).abs() / abs(ref[q])
        df.loc[g.index, "reference_tol_force"] = ref["tol_force"]
    return df


def size_summary(runs: pd.DataFrame, default_pair) -> pd.DataFrame:
    """One row per (dim, N) at the default tolerance pair: seed mean and standard deviation of
    kappa, Z, f-bar / (p d^(D-1)); mean bootstrap SE of kappa; mean run time and iterations; the
    largest relative error (against the tightest tolerance) over the seeds.

    Parameters
    ----------
    runs : pandas.DataFrame
        The study's runs, with relative errors (:func:`add_relative_errors`).
    default_pair : tuple of float
        The engine's (tol_force, tol_stress).

    Returns
    -------
    pandas.DataFrame
        One row per (dim, N).
    """
    tf, ts = default_pair
    d = runs[np.isclose(runs.tol_force, tf, rtol=1e-9) & np.isclose(runs.tol_stress, ts, rtol=1e-9)]
    rows = []
    for (dim, n), g in d.groupby(["dim", "n_grains"]):
        sd = lambda c, g=g: float(g[c].std(ddof=1)) if len(g) > 1 else float("nan")
        rows.append(
            {
                "dim": int(dim),
                "n_grains": int(n),
                "n_seeds": len(g),
                "width": float(g.width.iloc[0]),
                "tol_force": tf,
                "tol_stress": ts,
                "kappa_mle": float(g.kappa_mle.mean()),
                "kappa_mle_sd": sd("kappa_mle"),
                "kappa_boot_se": float(g.kappa_boot_se.mean()),
                "kappa_mle_nr": float(g.kappa_mle_nr.mean()),
                "kappa_mle_nr_sd": sd("kappa_mle_nr"),
                "Z": float(g.Z.mean()),
                "Z_sd": sd("Z"),
                "mean_force_over_pd": float(g.mean_force_over_pd.mean()),
                "mean_force_over_pd_sd": sd("mean_force_over_pd"),
                "phi": float(g.phi.mean()),
                "aspect": float(g.aspect.mean()),
                "n_contacts": float(g.n_contacts.mean()),
                "rattler_fraction": float((g.n_rattlers / n).mean()),
                "iterations": float(g.iterations.mean()),
                "cpu_time_s": float(g.cpu_time_s.mean()),
                "wall_time_s": float(g.wall_time_s.mean()),
                "deposition_cpu_s": float(g.deposition_cpu_s.mean()),
                **{f"max_rel_err_{q}": float(g[f"rel_err_{q}"].max()) for q in QUANTITIES},
            }
        )
    return pd.DataFrame(rows)


def _warm_up(law: int, Es: float, dim: int):
    """Load the numba kernels before anything is timed (a tiny compaction)."""
    n = 4 if dim == 2 else 8
    g = np.stack(np.meshgrid(*[np.arange(2)] * dim, indexing="ij"), -1).reshape(-1, dim)[:n]
    x = 0.5 + 0.99 * g
    walls = np.ravel([[0.0, 2.0]] * dim)
    relax(
        Problem(ref=x, rad=np.full(n, 0.5), wall_ref=walls, law=law, Es=Es, pressure=1e-3),
        tol_force=1e-6,
        tol_stress=1e-4,
        max_iter=100_000,
        log_every=0,
        overlap_warn=None,
        progress=False,
    )


def run_study(
    study: dict, *, material: dict, pressure_unit_2d: float, deposition: dict, engine: dict, kappa_bounds=F.KAPPA_BOUNDS
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The whole study of config ``convergence_dem`` (``study``).

    ``deposition``: the config's top-level deposition block (each system may override keys);
    ``engine``: the config's engine block (its tol_force / tol_stress are the default pair, and
    its skin is used).  Returns (runs, sizes): one row per packing x tolerance pair, with the
    relative errors, and :func:`size_summary`.

    Parameters
    ----------
    study : dict
        The config's ``convergence_dem`` block.
    material : dict
        The config's material block (nu, E_GPa).
    pressure_unit_2d : float
        The paper's 2D pressure unit [E].
    deposition : dict
        The config's deposition block.
    engine : dict
        The config's engine block.
    kappa_bounds : tuple of float
        Search interval of the MLE.

    Returns
    -------
    runs : pandas.DataFrame
        One row per packing x tolerance pair.
    sizes : pandas.DataFrame
        :func:`size_summary` of the runs.

    Raises
    ------
    RuntimeError
        If a packing does not reach the tightest tolerance (no reference for the errors).
    """
    default_pair = (float(engine.get("tol_force", 1e-8)), float(engine.get("tol_stress", 1e-6)))
    pairs = tolerance_pairs(
        study["tol_force"],
        study.get("tol_stress_factor", 100.0),
        study.get("tol_stress_max", 1e-2),
        extra=[default_pair],
    )
    Es = reduced_modulus(1.0, material["nu"])
    rows = []
    for key, sysc in study["systems"].items():
        dim = int(key[0])
        law = law_id(sysc["law"], dim)
        p = pressure_to_reduced(sysc["pressure"], dim, E_GPa=material["E_GPa"], pressure_unit_2d=pressure_unit_2d)
        dep = {**deposition, **sysc.get("deposition", {})}
        phi_start = dep.pop(f"phi_start_{dim}d")
        dep.pop(f"phi_start_{5 - dim}d", None)
        _warm_up(law, Es, dim)
        for n in sysc["n_grains"]:
            width = container_width(n, dim, sysc["polydispersity"], sysc["phi_estimate"])
            for seed in sysc["seeds"]:
                prm = PackingParams(
                    dim=dim,
                    n_grains=int(n),
                    width=(width,) * (dim - 1),
                    polydispersity=sysc["polydispersity"],
                    law=sysc["law"],
                    Es=Es,
                    seed=int(seed),
                    phi_start=phi_start,
                    **dep,
                )
                c0 = time.process_time()
                pk = make_packing(prm)
                dep_cpu = time.process_time() - c0
                sweep = tolerance_sweep(
                    pk.positions,
                    pk.radii,
                    pk.box_lo,
                    pk.box_hi,
                    pressure=p,
                    law=law,
                    Es=Es,
                    pairs=pairs,
                    max_iter=int(study.get("max_iter", 2_000_000)),
                    skin=float(engine.get("skin", 0.3)),
                    kappa_bounds=kappa_bounds,
                )
                if not sweep[-1]["converged"] or len(sweep) < len(pairs):
                    last = sweep[-1]
                    raise RuntimeError(
                        f"{key} N={n} seed={seed}: tolerance ({last['tol_force']:g}, {last['tol_stress']:g}) "
                        f"not reached ({last['reason']} after {last['iterations']} iterations, residual "
                        f"{last['residual']:.3e}, stress error {last['stress_error']:.3e}): no reference "
                        f"for the errors; raise convergence_dem.max_iter or drop that tolerance"
                    )
                for r in sweep:
                    forces = r.pop("forces")
                    boot_se = float("nan")
                    if (r["tol_force"], r["tol_stress"]) == default_pair and study.get("n_boot", 0) > 0:
                        b = F.bootstrap_kappa(
                            [forces],
                            lambda xx, dim=dim: F.fit_mle(xx, dim, bounds=kappa_bounds).kappa,
                            n_boot=int(study["n_boot"]),
                            seed=int(study.get("boot_seed", 0)) + int(seed),
                        )
                        boot_se = float(np.std(b, ddof=1))
                    rows.append(
                        {
                            "system": key,
                            "dim": dim,
                            "law": sysc["law"],
                            "pressure": sysc["pressure"],
                            "pressure_over_E": p,
                            "n_grains": int(n),
                            "seed": int(seed),
                            "width": width,
                            "deposition_cpu_s": dep_cpu,
                            "settled": bool(pk.diagnostics.get("settled")),
                            **r,
                            "mean_force_over_pd": r["mean_force"] / p,
                            "kappa_boot_se": boot_se,
                            "is_default": (r["tol_force"], r["tol_stress"]) == default_pair,
                        }
                    )
                d = rows[-1]
                log.info(
                    "%s N=%d seed=%d width=%.2f: deposition %.1f s CPU; to (%g, %g): %d iterations, "
                    "%.2f s CPU; kappa %.5f Z %.4f fbar/p %.5f",
                    key,
                    n,
                    seed,
                    width,
                    dep_cpu,
                    d["tol_force"],
                    d["tol_stress"],
                    d["iterations"],
                    d["cpu_time_s"],
                    d["kappa_mle"],
                    d["Z"],
                    d["mean_force_over_pd"],
                )
    runs = add_relative_errors(pd.DataFrame(rows))
    return runs, size_summary(runs, default_pair)


def plot_study(runs: pd.DataFrame, sizes: pd.DataFrame):
    """Rows 1-2 (2D, 3D): relative error of kappa, Z, f-bar against CPU time as the tolerance
    tightens, one line per N (worst seed; median time), dashed over the contacts between
    non-rattlers, the default tolerance starred; last column the run
    time against tol_force.  Row 3: kappa, Z, f-bar / (p d^(D-1)) and run time against N at the
    default tolerance, seed mean +- standard deviation.

    Parameters
    ----------
    runs : pandas.DataFrame
        From :func:`run_study`.
    sizes : pandas.DataFrame
        From :func:`size_summary`.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    import matplotlib.pyplot as plt

    quantities = ["kappa_mle", "Z", "mean_force"]
    dims = sorted(runs.dim.unique())
    fig, axes = plt.subplots(len(dims) + 1, 4, figsize=(15, 3.4 * (len(dims) + 1)), constrained_layout=True)
    floor = 1e-12  # where an error of exactly 0 is drawn
    cmap = plt.get_cmap("viridis")
    for r, dim in enumerate(dims):
        d = runs[runs.dim == dim]
        ns = sorted(d.n_grains.unique())
        for k, n in enumerate(ns):
            h = d[d.n_grains == n].assign(is_default=lambda z: z.is_default.astype(float))
            g = h.groupby(["tol_force", "tol_stress"], sort=False)
            g = g.max(numeric_only=True).assign(cpu_time_s=g.cpu_time_s.median())  # worst seed, median time
            g = g.sort_values("cpu_time_s")
            colour = cmap(k / max(len(ns) - 1, 1))
            t = g.cpu_time_s.to_numpy()[:-1]  # last = the reference itself (error 0)
            dflt = g.is_default.to_numpy()[:-1] > 0.5
            for c, q in enumerate(quantities):
                ax = axes[r, c]
                err = np.maximum(g[f"rel_err_{q}"].to_numpy()[:-1], floor)
                ax.loglog(t, err, "o-", color=colour, ms=4, label=f"N = {n}")
                ax.loglog(t[dflt], err[dflt], "*", color="red", ms=11, zorder=5)
                if f"rel_err_{q}_nr" in g:  # dashed: over the contacts between non-rattlers
                    err_nr = np.maximum(g[f"rel_err_{q}_nr"].to_numpy()[:-1], floor)
                    ax.loglog(t, err_nr, "s--", color=colour, ms=3, mfc="none", lw=0.9)
                if k == len(ns) - 1:  # label a few tolerances on the largest system
                    for tt, ee, tf in zip(t, err, g.index.get_level_values(0)[:-1]):
                        if any(np.isclose(tf, v) for v in (1e-2, 1e-4, 1e-6)):
                            ax.annotate(f"{tf:.0e}", (tt, ee), fontsize=6, xytext=(3, 3), textcoords="offset points")
            ax = axes[r, 3]
            ax.loglog(g.index.get_level_values(0), g.cpu_time_s, "o-", color=colour, ms=4, label=f"N = {n}")
        law = d.law.iloc[0]
        unit = "units" if dim == 2 else "GPa"
        for c, q in enumerate(quantities):
            ax = axes[r, c]
            ax.axhline(floor, color="0.7", lw=0.8, ls=":")
            ax.text(
                0.98,
                0.02,
                "dotted: error 0" + ("; dashed: rattler contacts out" if c != 1 else ""),
                transform=ax.transAxes,
                fontsize=6,
                ha="right",
            )
            ax.set_xlabel("run time to tolerance [CPU s, 1 thread]")
            ax.set_ylabel(f"relative error of {QUANTITIES[q]}")
            ax.set_title(f"{dim}D {law}, p = {d.pressure.iloc[0]:g} {unit}: {QUANTITIES[q]}", fontsize=9)
        axes[r, 0].legend(fontsize=7, title="red star: default tol", title_fontsize=7)
        ax = axes[r, 3]
        ax.invert_xaxis()
        ax.set_xlabel("tol_force")
        ax.set_ylabel("run time [CPU s]")
        ax.set_title(f"{dim}D: cost of a tighter tolerance", fontsize=9)
        ax.legend(fontsize=7)
    row = axes[len(dims)]
    cols = [
        ("kappa_mle", r"$\kappa$ (MLE)"),
        ("Z", "$Z$ (no rattlers)"),
        ("mean_force_over_pd", r"$\bar f / (p\, d^{D-1})$"),
        ("cpu_time_s", "run time [CPU s]"),
    ]
    for c, (q, label) in enumerate(cols):
        ax = row[c]
        for dim, m in zip(dims, ("o", "s")):
            s = sizes[sizes.dim == dim]
            yerr = s[f"{q}_sd"] if f"{q}_sd" in s else None
            ax.errorbar(s.n_grains, s[q], yerr=yerr, fmt=m + "-", capsize=3, label=f"{dim}D")
            if q == "kappa_mle":
                ax.fill_between(s.n_grains, s[q] - s.kappa_boot_se, s[q] + s.kappa_boot_se, alpha=0.2)
        ax.set_xscale("log")
        if q == "cpu_time_s":
            ax.set_yscale("log")
        ax.set_xlabel("N (grains)")
        ax.set_ylabel(label)
        ax.set_title(f"size axis at the default tolerance: {label}", fontsize=9)
        ax.legend(fontsize=7)
    row[0].text(0.02, 0.02, "bars: seed-to-seed SD; band: bootstrap SE", transform=row[0].transAxes, fontsize=7)
    return fig
