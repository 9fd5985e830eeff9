"""Force distributions P(x), x = f / f-bar, from simulated contact forces (Figs. 3 and 7).

Normalisation and overflow
--------------------------
``density = counts / (n_total * bin_width)`` where ``n_total`` is the number of *all* data,
including those below the first edge (underflow) and above the last (overflow).  So the
density is an estimate of the true P(x) on each bin, and ``sum(density * width) = 1 -
(n_underflow + n_overflow) / n_total``, exactly 1 only when nothing falls outside; the
overflow and underflow counts are reported beside the histogram, never dropped silently.
The last bin is closed (``x == edges[-1]`` is counted in it), as in ``numpy.histogram``.

Errors are Poisson: ``density_error = sqrt(counts) / (n_total * width)`` (zero for an empty
bin; n_total is taken as exact).

Pooling packings
----------------
:func:`pool_packings` normalises each packing's forces by its own f-bar by default
(``normalise="each"``): P(f/f-bar) is the paper's variable and f-bar varies a little between
packings at one pressure, so this keeps ``mean(x) = 1`` for every packing and for the pool.
``normalise="pooled"`` divides all forces by the mean of the pooled forces instead.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mechtemp.core.units import force_unit, reduced_attrs

__all__ = ["bin_edges", "ForceHistogram", "force_histogram", "pool_packings", "histogram_dataset"]


def bin_edges(edges=None, *, x_max: float | None = None, n_bins: int | None = None) -> np.ndarray:
    """Bin edges: either ``edges`` ((n_bins + 1,) increasing) or ``n_bins`` equal bins on ``[0, x_max]``.

    Parameters
    ----------
    edges : array_like, shape (n_bins + 1,), optional
        Finite, strictly increasing edges of x = f/f-bar.
    x_max : float, optional
        Upper end of equal bins on [0, x_max], > 0 (with ``n_bins``).
    n_bins : int, optional
        Number of equal bins, >= 1 (with ``x_max``).

    Returns
    -------
    ndarray, shape (n_bins + 1,)
        The edges (dimensionless).

    Raises
    ------
    ValueError
        If both or neither of ``edges`` and (``x_max``, ``n_bins``) are given, or either is
        invalid.
    """
    if edges is not None:
        if x_max is not None or n_bins is not None:
            raise ValueError("give either edges or (x_max, n_bins), not both")
        e = np.asarray(edges, dtype=float).ravel()
        if e.size < 2 or not np.all(np.diff(e) > 0) or not np.all(np.isfinite(e)):
            raise ValueError("edges must be a finite, strictly increasing array of at least 2 values")
        return e
    if x_max is None or n_bins is None:
        raise ValueError("give edges, or both x_max and n_bins")
    if not (x_max > 0) or int(n_bins) != n_bins or n_bins < 1:
        raise ValueError(f"need x_max > 0 and integer n_bins >= 1, got {x_max}, {n_bins}")
    return np.linspace(0.0, float(x_max), int(n_bins) + 1)


@dataclass(frozen=True)
class ForceHistogram:
    """A histogram of x = f / f-bar and everything needed to normalise it.

    Attributes
    ----------
    edges : ndarray, shape (n_bins + 1,)
        Bin edges of x (dimensionless).
    counts : ndarray of int, shape (n_bins,)
        Data in each bin.
    n_total : int
        All data, in range or not.
    n_underflow, n_overflow : int
        Data below edges[0] / above edges[-1].
    mean_x : float
        Mean of all x.
    """

    edges: np.ndarray
    counts: np.ndarray
    n_total: int
    n_underflow: int
    n_overflow: int
    mean_x: float

    @property
    def centres(self) -> np.ndarray:
        """(n_bins,) bin centres."""
        return 0.5 * (self.edges[1:] + self.edges[:-1])

    @property
    def widths(self) -> np.ndarray:
        """(n_bins,) bin widths."""
        return np.diff(self.edges)

    @property
    def density(self) -> np.ndarray:
        """(n_bins,) P(x) estimate, counts / (n_total * width); n_total includes overflow."""
        return self.counts / (self.n_total * self.widths)

    @property
    def density_error(self) -> np.ndarray:
        """(n_bins,) Poisson error sqrt(counts) / (n_total * width)."""
        return np.sqrt(self.counts) / (self.n_total * self.widths)

    @property
    def in_range_fraction(self) -> float:
        """sum(density * width) = 1 - (n_underflow + n_overflow) / n_total."""
        return float(np.sum(self.density * self.widths))


def force_histogram(x, edges=None, *, x_max: float | None = None, n_bins: int | None = None) -> ForceHistogram:
    """Histogram of normalised forces x ((M,) float, x = f / f-bar) on the given bins.

    Bins: ``edges`` or ``(x_max, n_bins)`` (see :func:`bin_edges`).  Same in 2D and 3D.

    Parameters
    ----------
    x : array_like, shape (M,)
        Normalised forces x = f / f-bar.
    edges : array_like, shape (n_bins + 1,), optional
        Bin edges.
    x_max : float, optional
        Upper end of equal bins on [0, x_max].
    n_bins : int, optional
        Number of equal bins.

    Returns
    -------
    ForceHistogram
        Counts, under- and overflow and mean of ``x``.

    Raises
    ------
    ValueError
        If ``x`` is empty or not finite, or the bins are invalid (see :func:`bin_edges`).
    """
    e = bin_edges(edges, x_max=x_max, n_bins=n_bins)
    x = np.asarray(x, dtype=float).ravel()
    if x.size == 0:
        raise ValueError("no forces to histogram")
    if not np.all(np.isfinite(x)):
        raise ValueError("forces contain NaN or inf")
    counts, _ = np.histogram(x, bins=e)
    return ForceHistogram(
        edges=e,
        counts=counts.astype(np.int64),
        n_total=int(x.size),
        n_underflow=int(np.sum(x < e[0])),
        n_overflow=int(np.sum(x > e[-1])),
        mean_x=float(x.mean()),
    )


def pool_packings(forces: Sequence, *, normalise: str = "each"):
    """Pool several packings' contact forces at one pressure into one array of x = f / f-bar.

    Returns ``(x, fbar)``: x (sum Nc_k,) dimensionless, fbar (n_packings,) the per-packing mean
    forces (whatever ``normalise`` is).  Either way ``mean(x) = 1`` over the pool.

    Parameters
    ----------
    forces : sequence of array_like, each shape (Nc_k,)
        Raw force arrays, one per packing [E d^(D-1)].
    normalise : {"each", "pooled"}
        ``"each"`` (default) divides packing k by its own mean f-bar_k;
        ``"pooled"`` divides all by the mean of the concatenated forces.

    Returns
    -------
    x : ndarray, shape (sum Nc_k,)
        Normalised forces, dimensionless.
    fbar : ndarray, shape (n_packings,)
        Mean force of each packing [E d^(D-1)].

    Raises
    ------
    ValueError
        If a packing has no force, a mean force is not positive, or ``normalise`` is unknown.
    """
    arrays = [np.asarray(f, dtype=float).ravel() for f in forces]
    if not arrays or any(a.size == 0 for a in arrays):
        raise ValueError("every packing needs at least one contact force")
    fbar = np.array([a.mean() for a in arrays])
    if np.any(fbar <= 0):
        raise ValueError("mean forces must be > 0")
    if normalise == "each":
        x = np.concatenate([a / m for a, m in zip(arrays, fbar)])
    elif normalise == "pooled":
        allf = np.concatenate(arrays)
        x = allf / allf.mean()
    else:
        raise ValueError(f"normalise must be 'each' or 'pooled', got {normalise!r}")
    return x, fbar


PHYSICAL_PRESSURE_UNITS = ("Pa", "kPa", "MPa", "GPa")  # written as they are; any other is a reduced unit


def histogram_dataset(
    forces: Sequence[Sequence],
    pressures,
    edges=None,
    *,
    x_max: float | None = None,
    n_bins: int | None = None,
    normalise: str = "each",
    per_packing: bool = True,
    dim: int | None = None,
    pressure_units: str = "E",
    pressure_long_name: str = "applied hydrostatic wall pressure",
):
    """Force histograms at every pressure as an ``xarray.Dataset``.

    Bins: ``edges`` or ``(x_max, n_bins)``.  ``dim`` (2 or 3) only sets the force units.

    Variables on dims (pressure, bin), pooled over packings (see :func:`pool_packings` for
    ``normalise``): ``count``, ``density``, ``density_error``; on (pressure): ``n_forces``,
    ``n_overflow``, ``n_underflow``, ``mean_x``, ``mean_force_pooled``, ``n_packings``.
    With ``per_packing=True`` also on (pressure, packing, bin): ``count_packing``,
    ``density_packing``, ``density_error_packing`` (each packing normalised by its own
    f-bar), and on (pressure, packing): ``mean_force``, ``n_forces_packing``,
    ``n_overflow_packing``; a pressure with fewer packings is padded with NaN.
    Coordinates: ``pressure``, ``packing``, and on ``bin``: ``x`` (centre), ``x_lower``, ``x_upper``;
    the variable ``x_bounds`` (bin, nv) holds the edges as the CF ``bounds`` of ``x``.  Every variable and
    coordinate has ``units`` (UDUNITS strings: a reduced quantity has units "1" and its scale in
    ``reduced_unit``, :func:`mechtemp.core.units.reduced_attrs`) and ``long_name``.

    Parameters
    ----------
    forces : sequence of sequence of array_like
        ``forces[p][k]`` = (Nc,) raw contact forces of packing k at pressure p [E d^(D-1)].
    pressures : array_like, shape (n_pressure,)
        Applied pressures, in ``pressure_units`` (default reduced, E).
    edges : array_like, shape (n_bins + 1,), optional
        Bin edges of x.
    x_max : float, optional
        Upper end of equal bins on [0, x_max].
    n_bins : int, optional
        Number of equal bins.
    normalise : {"each", "pooled"}
        Normalisation of the pooled forces (see :func:`pool_packings`).
    per_packing : bool
        Whether to add the per-packing variables.
    dim : int, optional
        Dimension, 2 or 3; only sets the force units.
    pressure_units : str
        The unit of ``pressures``: one of :data:`PHYSICAL_PRESSURE_UNITS` is the coordinate's
        ``units``; any other (E, "unit (0.005 E)") is a reduced unit (units "1", ``reduced_unit``).
    pressure_long_name : str
        ``long_name`` attribute of the ``pressure`` coordinate.

    Returns
    -------
    xarray.Dataset
        The histograms, with the variables and coordinates above.

    Raises
    ------
    ValueError
        If the number of force sets differs from the number of pressures, or as
        :func:`bin_edges` and :func:`pool_packings` do.
    """
    import xarray as xr

    e = bin_edges(edges, x_max=x_max, n_bins=n_bins)
    P = np.asarray(pressures, dtype=float).ravel()
    if len(forces) != P.size:
        raise ValueError(f"{len(forces)} force sets for {P.size} pressures")
    nb = e.size - 1
    npk = max(len(fs) for fs in forces)
    fu = reduced_attrs(force_unit(dim) if dim in (2, 3) else "E d^(D-1)")

    count = np.zeros((P.size, nb), dtype=np.int64)
    dens, derr = np.zeros((P.size, nb)), np.zeros((P.size, nb))
    n_forces, n_over, n_under = (np.zeros(P.size, dtype=np.int64) for _ in range(3))
    mean_x, fbar_pool, n_pk = np.zeros(P.size), np.zeros(P.size), np.zeros(P.size, dtype=np.int64)
    c_k, d_k, e_k = (np.full((P.size, npk, nb), np.nan) for _ in range(3))
    fbar_k, nf_k, no_k = (np.full((P.size, npk), np.nan) for _ in range(3))

    for ip, fs in enumerate(forces):
        x, fb = pool_packings(fs, normalise=normalise)
        h = force_histogram(x, e)
        count[ip], dens[ip], derr[ip] = h.counts, h.density, h.density_error
        n_forces[ip], n_over[ip], n_under[ip], mean_x[ip] = h.n_total, h.n_overflow, h.n_underflow, h.mean_x
        fbar_pool[ip] = np.concatenate([np.asarray(f, dtype=float).ravel() for f in fs]).mean()
        n_pk[ip] = len(fs)
        for k, f in enumerate(fs):
            f = np.asarray(f, dtype=float).ravel()
            hk = force_histogram(f / fb[k], e)
            c_k[ip, k], d_k[ip, k], e_k[ip, k] = hk.counts, hk.density, hk.density_error
            fbar_k[ip, k], nf_k[ip, k], no_k[ip, k] = fb[k], hk.n_total, hk.n_overflow

    def var(dims, data, units, long_name, **extra):
        u = units if isinstance(units, dict) else {"units": units}
        return xr.Variable(dims, data, attrs={**u, "long_name": long_name, **extra})

    norm_text = (
        "each packing's forces divided by its own mean force"
        if normalise == "each"
        else "all packings' forces divided by the mean of the pooled forces"
    )
    dens_note = "counts / (n_forces * bin width); n_forces includes underflow and overflow"
    data_vars = {
        "count": var(("pressure", "bin"), count, "1", "number of contact forces in bin (pooled over packings)"),
        "density": var(
            ("pressure", "bin"), dens, "1", "probability density P(x) of x = f/fbar (pooled)", comment=dens_note
        ),
        "density_error": var(("pressure", "bin"), derr, "1", "Poisson error of P(x): sqrt(count)/(n_forces*width)"),
        "n_forces": var(("pressure",), n_forces, "1", "number of grain-grain contact forces (pooled)"),
        "n_overflow": var(("pressure",), n_over, "1", "contact forces with x above the last bin edge"),
        "n_underflow": var(("pressure",), n_under, "1", "contact forces with x below the first bin edge"),
        "mean_x": var(("pressure",), mean_x, "1", "mean of x = f/fbar over all pooled forces"),
        "mean_force_pooled": var(("pressure",), fbar_pool, fu, "mean grain-grain contact force over all packings"),
        "n_packings": var(("pressure",), n_pk, "1", "number of packings at this pressure"),
    }
    if per_packing:
        data_vars.update(
            {
                "count_packing": var(
                    ("pressure", "packing", "bin"), c_k, "1", "number of contact forces in bin, per packing"
                ),
                "density_packing": var(
                    ("pressure", "packing", "bin"),
                    d_k,
                    "1",
                    "probability density P(x) of x = f/fbar, per packing (own fbar)",
                    comment=dens_note,
                ),
                "density_error_packing": var(
                    ("pressure", "packing", "bin"), e_k, "1", "Poisson error of P(x), per packing"
                ),
                "mean_force": var(
                    ("pressure", "packing"), fbar_k, fu, "mean grain-grain contact force fbar, per packing"
                ),
                "n_forces_packing": var(("pressure", "packing"), nf_k, "1", "number of contact forces, per packing"),
                "n_overflow_packing": var(
                    ("pressure", "packing"), no_k, "1", "contact forces above the last bin edge, per packing"
                ),
            }
        )
    coords = {
        "pressure": var(
            ("pressure",),
            P,
            pressure_units if pressure_units in PHYSICAL_PRESSURE_UNITS else reduced_attrs(pressure_units),
            pressure_long_name,
        ),
        "x": var(
            ("bin",),
            0.5 * (e[1:] + e[:-1]),
            "1",
            "bin centre of normalised contact force x = f/fbar",
            bounds="x_bounds",
        ),
        "x_lower": var(("bin",), e[:-1], "1", "lower bin edge of x = f/fbar"),
        "x_upper": var(("bin",), e[1:], "1", "upper bin edge of x = f/fbar"),
    }
    if per_packing:
        coords["packing"] = var(("packing",), np.arange(npk), "1", "packing index at a given pressure")
    data_vars["x_bounds"] = var(("bin", "nv"), np.column_stack([e[:-1], e[1:]]), "1", "bin edges of x = f/fbar")
    ds = xr.Dataset(data_vars, coords=coords)
    ds.attrs.update(
        {
            "normalisation": norm_text,
            "overflow_handling": "forces outside the bins count in n_forces (so sum(density*width) = "
            "1 - (n_overflow + n_underflow)/n_forces) and are reported in n_overflow/n_underflow",
            "last_bin": "closed on the right (x == x_upper[-1] counted in it)",
        }
    )
    return ds
