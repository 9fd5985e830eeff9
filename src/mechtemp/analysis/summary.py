r"""Per-scene tables: kappa fits per pressure (and pooled over the invariant load range), and the
scene summary (one row per pressure, pooled over the scene's packings) with the mechanical
temperature theta (Eqs. 12-16).

Units of the summary (reduced: length d = mean diameter, stress E):

- ``mean_force`` f-bar: E d (2D, per unit disk thickness), E d^2 (3D).
- ``theta`` = xi f-bar^2 (2D, Eq. 12-14): E d^2 per unit thickness; = xi f-bar^(5/3) (3D,
  Eqs. 15-16): E d^3.  In the paper's length unit l = d / ``material.d_length_units`` (d = 3 l),
  multiply by ``d_length_units**2`` (2D) or ``**3`` (3D); in joules (3D) by E[Pa] d[m]^3.
- ``xi``: 1/(E d^0) = 1/E (2D: c/(E_* kappa)); 3D (2/(5 R kappa)) (3R/(8E_*))^(2/3): E^(-2/3) d^(-1/3).
- ``pressure`` in the paper's unit (2D: units of ``pressure_unit_2d`` E; 3D: GPa), ``p_over_E``.

Grain-level force balance.  For the Love-Weber stress of the whole box,
:math:`p = \frac{1}{DV}\sum_c f_c \ell_c`; with :math:`\ell_c \approx d`, :math:`N_c = ZN/2`
and the packing fraction :math:`\phi = N v_d / V` this gives

.. math::  Z \bar f = \pi d\, p / \phi \ (\text{2D}), \qquad Z \bar f = \pi d^2 p / \phi \ (\text{3D}),

so the paper's "Z f-bar = pi d p" (Fig. 6) holds only up to the factor 1/phi (~1.2 in 2D).
The summary reports both ``Zf_over_pi_d_p`` (Z without rattlers, as in Z) and
``Zraw_f_phi_over_pi_d_p`` (all contacts over all grains, times phi: 1 up to the spread of
branch lengths and the wall contacts).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from mechtemp.analysis import fit as F
from mechtemp.core.units import reduced_modulus
from mechtemp.theory import work

__all__ = [
    "read_force_sets",
    "kappa_fit_table",
    "overlap_from_force",
    "theta_columns",
    "build_summary",
    "SUMMARY_COLUMNS",
]

SUMMARY_COLUMNS = [
    "pressure",
    "Z",
    "Z_with_rattlers",
    "mean_force",
    "kappa_lsq",
    "kappa_mle",
    "kappa_lo",
    "kappa_hi",
    "theta",
    "packing_fraction",
    "deformation_max",
    "crystallinity",
    "max_residual",
    "stress_error",
    "wall_time_s",
]


def read_force_sets(paths):
    """Contact forces of compaction files: list of dicts (packing, pressure, forces, n_grains).

    ``packing`` is the parent directory name (results/{scene}/compactions/{packing}/p{p}.nc).

    Parameters
    ----------
    paths : iterable of str or Path
        Compaction netCDF files.

    Returns
    -------
    list of dict
        One per file: ``packing`` (str), ``pressure`` (float, the paper's unit),
        ``pressure_unit`` (str), ``forces`` (ndarray, shape (Nc,), E d^(D-1)) and
        ``n_grains`` (int).

    Raises
    ------
    FileNotFoundError, ValueError
        If a file is missing, unreadable or lacks ``contact_force`` or ``radii``.
    """
    from mechtemp.core import io

    out = []
    for p in paths:
        ds = io.read_netcdf(p, required_vars=("contact_force", "radii"))
        out.append(
            {
                "packing": Path(p).parent.name,
                "pressure": float(ds.attrs["pressure"]),
                "pressure_unit": ds.attrs.get("pressure_unit", ""),
                "forces": np.asarray(ds["contact_force"].values, dtype=float),
                "n_grains": int(ds["radii"].size),
            }
        )
    return out


def kappa_fit_table(
    force_sets, dim: int, edges, fit_cfg: dict, pooled_max_pressure: float, *, n_quad: int | None = None
) -> pd.DataFrame:
    """kappa by MLE and LSQ with bootstrap intervals: one row per pressure, plus one row
    ``label = "pooled"`` over all pressures <= ``pooled_max_pressure`` (the paper's invariant
    range), plus per-packing MLE columns ``kappa_mle_<packing>``.

    force_sets : from :func:`read_force_sets`.  fit_cfg : the config's ``fit:`` section.
    Each row's bootstrap is seeded by (fit.seed, row index).

    Parameters
    ----------
    force_sets : list of dict
        From :func:`read_force_sets`.
    dim : int
        Dimension, 2 or 3.
    edges : array_like, shape (n_bins + 1,)
        Histogram bin edges of x = f/f-bar (LSQ).
    fit_cfg : dict
        The config's ``fit:`` section (weighting, n_boot, seed, ci_level, kappa_bounds, n_gl).
    pooled_max_pressure : float
        Highest pressure of the pooled row, in the paper's unit.
    n_quad : int, optional
        Gauss-Legendre nodes of the 3D maxent solver (the config's ``theory.n_quad_3d``).

    Returns
    -------
    pandas.DataFrame
        One row per pressure and the ``pooled`` row: kappa, interval, standard error and
        at_bound flag of each estimator, LSQ chi^2, per-packing MLE, and the fit settings.

    Raises
    ------
    ValueError
        If an estimate of a row lies on an end of ``fit.kappa_bounds`` (the data prefer a kappa
        outside them: such a fit says nothing about kappa), or a fit refuses its data.
    """
    pressures = sorted({s["pressure"] for s in force_sets})
    packings = sorted({s["packing"] for s in force_sets})
    groups = [(f"{p:g}", [p]) for p in pressures]
    low = [p for p in pressures if p <= pooled_max_pressure * (1 + 1e-12)]
    if low:
        groups.append(("pooled", low))
    bounds = tuple(fit_cfg.get("kappa_bounds", F.KAPPA_BOUNDS))
    rows = []
    for i, (label, ps) in enumerate(groups):
        sets = [s for s in force_sets if s["pressure"] in ps]
        r = F.fit_kappa(
            [s["forces"] for s in sets],
            dim,
            edges,
            weighting=fit_cfg.get("weighting", "poisson"),
            n_boot=int(fit_cfg.get("n_boot", 200)),
            seed=[int(fit_cfg.get("seed", 0)), i],
            ci_level=float(fit_cfg.get("ci_level", 0.95)),
            bounds=bounds,
            n_gl=int(fit_cfg.get("n_gl", 8)),
            n_quad=n_quad,
        )
        pinned = [k for k in ("mle", "lsq") if r[k].at_bound]
        if pinned:
            k = pinned[0]
            raise ValueError(
                f"pressure {label}: kappa_{k} = {r[k].kappa:.6g} lies on an end of fit.kappa_bounds "
                f"{list(bounds)}: the data prefer a kappa outside them, so the fit says nothing about "
                f"kappa; widen fit.kappa_bounds"
            )
        row = {
            "label": label,
            "pressure": ps[0] if label != "pooled" else float("nan"),
            "pressure_min": min(ps),
            "pressure_max": max(ps),
            "n_pressures": len(ps),
            "n_sets": len(sets),
            "n_forces": r["n_forces"],
            "mean_T": r["mean_T"],
        }
        for key in ("mle", "lsq"):
            f = r[key]
            row.update(
                {
                    f"kappa_{key}": f.kappa,
                    f"kappa_{key}_lo": f.kappa_lo,
                    f"kappa_{key}_hi": f.kappa_hi,
                    f"kappa_{key}_se": f.kappa_se,
                    f"kappa_{key}_at_bound": f.at_bound,
                }
            )
        n_bins_used = r["lsq"].n
        row["lsq_chi2"] = r["lsq"].objective
        row["lsq_chi2_per_dof"] = r["lsq"].objective / max(n_bins_used - 1, 1)
        row["lsq_n_bins"] = n_bins_used
        for pk in packings:
            own = [s["forces"] for s in sets if s["packing"] == pk]
            row[f"kappa_mle_{pk}"] = (
                F.fit_mle(F.pool_normalised(own), dim, bounds=bounds, n_quad=n_quad).kappa if own else float("nan")
            )
        row.update(
            {
                "weighting": fit_cfg.get("weighting", "poisson"),
                "n_boot": int(fit_cfg.get("n_boot", 200)),
                "ci_level": float(fit_cfg.get("ci_level", 0.95)),
                "seed": int(fit_cfg.get("seed", 0)),
            }
        )
        rows.append(row)
    return pd.DataFrame(rows)


def overlap_from_force(f, law: str, R: float, Estar: float):
    """Total overlap delta of two equal grains of radius R carrying contact force f, inverting
    the engine's contact law (its module's ``pair_overlap``, :mod:`mechtemp.dem.laws`; reduced
    units: f in E d^(D-1), R in d).

    paper2d (Eq. 6): a^2 = 4 R* f / (pi E_*); paper3d (Eq. 9): a^3 = 3 R* f / (4 E_*); both with
    the geometric a of two equal grains, delta = 2R - 2 sqrt(R^2 - a^2), R* = R/2.
    linear2d: delta = 2 f / (pi E_*); hertz3d: delta = (3 f / (4 E_* sqrt(R*)))^(2/3).

    Parameters
    ----------
    f : array_like
        Contact forces [E d^(D-1)].
    law : str
        The engine's contact law, a name of :data:`mechtemp.dem.laws.LAWS`.
    R : float
        Grain radius [d].
    Estar : float
        Reduced modulus E_* [E].

    Returns
    -------
    ndarray, shape of ``f``
        Total overlaps delta [d].

    Raises
    ------
    ValueError
        If ``law`` is unknown.
    """
    from mechtemp.dem.laws import LAWS, law_row

    if law not in LAWS:
        raise ValueError(f"unknown contact law {law!r}")
    return np.asarray(law_row(law).pair_overlap(np.asarray(f, dtype=float), R, Estar), dtype=float)


def theta_columns(
    kappa, mean_force, dim: int, *, E: float = 1.0, nu: float = 0.3, R: float = 0.5, prefactor_2d: str = "paper"
):
    """(theta, xi) of Eqs. (12)-(16) in reduced units (E = 1, R in d).

    Parameters
    ----------
    kappa : array_like
        Fitted kappa values.
    mean_force : array_like
        Mean contact force f-bar [E d (2D), E d^2 (3D)].
    dim : int
        Dimension, 2 or 3.
    E : float
        Young's modulus [E].
    nu : float
        Poisson's ratio.
    R : float
        Grain radius [d] (3D only).
    prefactor_2d : {"paper", "derived"}
        The reading of Eq. (7)'s small-force prefactor (2D only).

    Returns
    -------
    theta : ndarray
        Mechanical temperature [E d^2 per unit thickness (2D), E d^3 (3D)].
    xi : ndarray
        xi of Eq. (14) / (16) [1/E (2D), E^(-2/3) d^(-1/3) (3D)].
    """
    Es = reduced_modulus(E, nu)
    if dim == 2:
        return (work.theta_2d(kappa, mean_force, Es, prefactor_2d), work.xi_2d(kappa, Es, prefactor_2d))
    return work.theta_3d(kappa, mean_force, Es, R), work.xi_3d(kappa, Es, R)


def _wmean(v, w):
    v, w = np.asarray(v, dtype=float), np.asarray(w, dtype=float)
    return float(np.sum(v * w) / np.sum(w))


def build_summary(
    measurements: pd.DataFrame,
    kappa_fits: pd.DataFrame,
    *,
    dim: int,
    law: str,
    material: dict,
    prefactor_2d: str = "paper",
    primary: str = "mle",
) -> pd.DataFrame:
    """One row per pressure, pooled over packings (see module docstring for units).

    Pooling: Z over non-rattler grains, Z_with_rattlers (2 Nc / N) over all grains, Z_bulk over
    bulk grains, mean_force over contacts (the pooled f-bar), packing fraction weighted by grain
    number; max_residual, deformation_max: maxima over packings; stress_error: the signed
    (p_measured - p)/p of largest magnitude; wall_time_s: sum of the compactions' wall times.
    ``kappa_lo/hi`` and ``theta`` use the ``primary`` estimator (MLE or LSQ).

    Parameters
    ----------
    measurements : pandas.DataFrame
        One row per compaction (packing x pressure), the columns of
        :func:`mechtemp.measure.measure_packing` plus the run's bookkeeping (pressure_over_E,
        max_residual, stress_error, wall_time, iterations, converged).
    kappa_fits : pandas.DataFrame
        From :func:`kappa_fit_table`.
    dim : int
        Dimension, 2 or 3.
    law : str
        The contact law (for the deformation from the mean force, :func:`overlap_from_force`).
    material : dict
        The config's material section (uses ``nu``).
    prefactor_2d : {"paper", "derived"}
        The reading of Eq. (7) for theta (2D).
    primary : {"mle", "lsq"}
        The estimator behind ``kappa_lo/hi`` and ``theta``.

    Returns
    -------
    pandas.DataFrame
        One row per pressure, :data:`SUMMARY_COLUMNS` first.

    Raises
    ------
    ValueError
        If ``primary`` is neither "mle" nor "lsq".
    """
    if primary not in ("mle", "lsq"):
        raise ValueError(f"primary must be 'mle' or 'lsq', got {primary!r}")
    m = measurements
    Es = reduced_modulus(1.0, material["nu"])
    rows = []
    kf = kappa_fits[kappa_fits["label"] != "pooled"].set_index("pressure")
    for p, g in m.groupby("pressure", sort=True):
        n = g["n_grains"].to_numpy(float)
        nr = n - g["n_rattlers"].to_numpy(float)
        nc = g["n_grain_contacts"].to_numpy(float)
        fbar = _wmean(g["mean_force"], nc)
        p_E = float(g["pressure_over_E"].iloc[0])
        phi = _wmean(g["phi"], n)
        z = _wmean(g["Z"], nr)
        z_raw = float(2 * nc.sum() / n.sum())
        se = g["stress_error_signed" if "stress_error_signed" in g else "stress_error"].to_numpy(float)
        R_mean = 0.5  # length unit is the mean diameter
        row = {
            "pressure": float(p),
            "pressure_unit": g["pressure_unit"].iloc[0],
            "p_over_E": p_E,
            "Z": z,
            "Z_with_rattlers": z_raw,
            "Z_bulk": _wmean(g["Z_bulk"], g["n_bulk"]),
            "rattler_fraction": float(1 - nr.sum() / n.sum()),
            "mean_force": fbar,
            "n_contacts": int(nc.sum()),
            "n_grains": int(n.sum()),
            "n_packings": len(g),
            "packing_fraction": phi,
            "packing_fraction_bulk": _wmean(g["phi_bulk"], n),
            "deformation_max": float(g["deformation_max"].max()),
            "deformation_mean": _wmean(g["deformation_mean"], nc),
            "deformation_mean_force": float(overlap_from_force(fbar, law, R_mean, Es)),
            "crystallinity": _wmean(g["crystalline_fraction"], n),
            "max_residual": float(g["max_residual"].max()),
            "stress_error": float(se[np.argmax(np.abs(se))]),
            "wall_time_s": float(g["wall_time"].sum()),
            "iterations_max": int(g["iterations"].max()),
            "converged": bool(np.all(g["converged"].astype(bool))),
        }
        if dim == 2:
            row["psi6_local"] = _wmean(g["psi6_local"], n)
            row["psi6_global"] = _wmean(g["psi6_global"], n)
        else:
            row["q6_mean"] = _wmean(g["q6_mean"], n)
        scale = math.pi * p_E  # pi d^(D-1) p with d = 1
        row["Zf_over_pi_d_p"] = z * fbar / scale
        row["Zraw_f_phi_over_pi_d_p"] = z_raw * fbar * phi / scale
        if p in kf.index:
            k = kf.loc[p]
            for key in ("mle", "lsq"):
                row[f"kappa_{key}"] = float(k[f"kappa_{key}"])
                row[f"kappa_{key}_lo"] = float(k[f"kappa_{key}_lo"])
                row[f"kappa_{key}_hi"] = float(k[f"kappa_{key}_hi"])
            row["kappa_lo"], row["kappa_hi"] = row[f"kappa_{primary}_lo"], row[f"kappa_{primary}_hi"]
            kp = row[f"kappa_{primary}"]
            th, xi = theta_columns(kp, fbar, dim, nu=material["nu"], R=R_mean, prefactor_2d=prefactor_2d)
            row["theta"], row["xi"] = float(th), float(xi)
            # theta ~ 1/kappa: the kappa interval's upper end gives theta's lower end
            row["theta_lo"] = float(
                theta_columns(row["kappa_hi"], fbar, dim, nu=material["nu"], R=R_mean, prefactor_2d=prefactor_2d)[0]
            )
            row["theta_hi"] = float(
                theta_columns(row["kappa_lo"], fbar, dim, nu=material["nu"], R=R_mean, prefactor_2d=prefactor_2d)[0]
            )
            row["theta_lsq"] = float(
                theta_columns(row["kappa_lsq"], fbar, dim, nu=material["nu"], R=R_mean, prefactor_2d=prefactor_2d)[0]
            )
            row["lsq_chi2_per_dof"] = float(k["lsq_chi2_per_dof"])
        rows.append(row)
    out = pd.DataFrame(rows)
    out["kappa_primary"] = primary
    out["theta_units"] = "E d^2 (per unit thickness)" if dim == 2 else "E d^3"
    first = [c for c in SUMMARY_COLUMNS if c in out]
    return out[first + [c for c in out.columns if c not in first]]
