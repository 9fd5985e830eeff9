"""The contact network: contact numbers, rattlers, coordination number Z, mean and normalised
contact forces (data contract: :mod:`mechtemp.measure`)."""

from __future__ import annotations

import numpy as np

from mechtemp.measure.geometry import _dim, _int_array, bulk_mask

# ----------------------------------------------------------------------------- contacts


def contact_numbers(n_grains: int, contact_i, contact_j, *, active=None, wall_grain=None) -> np.ndarray:
    """Number of contacts of each grain: (N,) int.

    Counts the grain-grain contacts in ``active`` ((Nc,) bool, default all); if
    ``wall_grain`` is given, the grain-wall contacts are added (for pictures only: Z never
    counts wall contacts).

    Parameters
    ----------
    n_grains : int
        Number of grains N.
    contact_i, contact_j : array_like of int, shape (Nc,)
        Grains of each grain-grain contact.
    active : array_like of bool, shape (Nc,), optional
        Contacts to count (default all).
    wall_grain : array_like of int, shape (Nw,), optional
        Grain of each grain-wall contact, added to the counts if given.

    Returns
    -------
    ndarray of int, shape (N,)
        Contacts per grain.

    Raises
    ------
    TypeError
        If an index array is not of integer type.
    ValueError
        If a grain index is >= ``n_grains``.
    """
    ci, cj = _int_array(contact_i, "contact_i"), _int_array(contact_j, "contact_j")
    if active is not None:
        active = np.asarray(active, dtype=bool)
        ci, cj = ci[active], cj[active]
    n = np.bincount(ci, minlength=n_grains) + np.bincount(cj, minlength=n_grains)
    if wall_grain is not None:
        n = n + wall_contact_numbers(n_grains, wall_grain)
    if n.size != n_grains:
        raise ValueError(f"contact index out of range for n_grains={n_grains}")
    return n


def wall_contact_numbers(n_grains: int, wall_grain, *, active=None) -> np.ndarray:
    """Number of grain-wall contacts of each grain: (N,) int.

    Parameters
    ----------
    n_grains : int
        Number of grains N.
    wall_grain : array_like of int, shape (Nw,)
        Grain of each grain-wall contact.
    active : array_like of bool, shape (Nw,), optional
        Wall contacts to count (default all).

    Returns
    -------
    ndarray of int, shape (N,)
        Wall contacts per grain.

    Raises
    ------
    TypeError
        If ``wall_grain`` is not of integer type.
    ValueError
        If a grain index is >= ``n_grains``.
    """
    wg = _int_array(wall_grain, "wall_grain")
    if active is not None:
        wg = wg[np.asarray(active, dtype=bool)]
    n = np.bincount(wg, minlength=n_grains)
    if n.size != n_grains:
        raise ValueError(f"wall_grain index out of range for n_grains={n_grains}")
    return n


def find_rattlers(
    n_grains: int,
    contact_i,
    contact_j,
    dim: int,
    *,
    wall_grain=None,
    count_wall_contacts: bool = True,
    contact_force=None,
    wall_contact_force=None,
    force_tol: float = 0.0,
    min_contacts: int | None = None,
) -> np.ndarray:
    """Rattlers, found iteratively: (N,) bool, True for a rattler.

    A grain with fewer than ``min_contacts`` (default ``D + 1``: 3 in 2D, 4 in 3D) contacts
    cannot be in stable frictionless equilibrium; it is marked a rattler and its contacts are
    removed, which can leave a neighbour under-coordinated: repeat until no grain changes.

    Wall contacts: with ``count_wall_contacts=True`` (default) a grain's grain-wall contacts
    count towards its ``D + 1`` (a wall is an immovable, always-stable partner); they are never
    removed by the cascade.  With ``False`` only grain-grain contacts count, so every grain at
    a wall needs ``D + 1`` grain partners.  Either way Z (:func:`coordination_number`) counts
    grain-grain contacts only.

    A contact whose force is ``<= force_tol`` is ignored (only if the forces are passed).
    The test is the contact count only; it does not check that the contacts surround the
    grain (a grain with ``D + 1`` contacts in one hemisphere would pass).

    Parameters
    ----------
    n_grains : int
        Number of grains N.
    contact_i, contact_j : array_like of int, shape (Nc,)
        Grains of each grain-grain contact.
    dim : int
        Dimension D, 2 or 3.
    wall_grain : array_like of int, shape (Nw,), optional
        Grain of each grain-wall contact.
    count_wall_contacts : bool
        Whether wall contacts count towards a grain's ``D + 1``.
    contact_force : array_like of float, shape (Nc,), optional
        Grain-grain contact forces [E d (2D), E d^2 (3D)].
    wall_contact_force : array_like of float, shape (Nw,), optional
        Grain-wall contact forces, same units.
    force_tol : float
        Contacts with a force ``<= force_tol`` are ignored (only where forces are passed).
    min_contacts : int, optional
        Contacts a grain needs to be stable (default ``D + 1``).

    Returns
    -------
    ndarray of bool, shape (N,)
        True for a rattler.

    Raises
    ------
    ValueError
        If ``dim`` is neither 2 nor 3, ``contact_i`` and ``contact_j`` differ in length, or an
        index is out of range.
    """
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, got {dim}")
    need = dim + 1 if min_contacts is None else int(min_contacts)
    ci, cj = _int_array(contact_i, "contact_i"), _int_array(contact_j, "contact_j")
    if ci.shape != cj.shape:
        raise ValueError("contact_i and contact_j must have the same length")
    active = np.ones(ci.size, dtype=bool)
    if contact_force is not None:
        active &= np.asarray(contact_force, dtype=float) > force_tol
    n_wall = np.zeros(n_grains, dtype=np.int64)
    if wall_grain is not None and count_wall_contacts:
        wactive = None
        if wall_contact_force is not None:
            wactive = np.asarray(wall_contact_force, dtype=float) > force_tol
        n_wall = wall_contact_numbers(n_grains, wall_grain, active=wactive)
    rattler = np.zeros(n_grains, dtype=bool)
    while True:
        n = contact_numbers(n_grains, ci, cj, active=active) + n_wall
        new = (~rattler) & (n < need)
        if not new.any():
            return rattler
        rattler |= new
        active &= ~(rattler[ci] | rattler[cj])


def coordination_number(n_grains: int, contact_i, contact_j, *, rattlers=None, grain_mask=None) -> float:
    """Coordination number Z: mean number of grain-grain contacts per grain.

    .. math::  Z = \\frac{1}{|S|} \\sum_{i \\in S} n_i

    where ``n_i`` counts grain i's contacts with partners that are not rattlers, and ``S`` is
    the set of non-rattler grains in ``grain_mask`` ((N,) bool, e.g. :func:`bulk_mask`; the
    partner may lie outside ``S``).  With neither ``rattlers`` nor ``grain_mask`` this is
    the raw ``2 Nc / N``; with ``rattlers`` only it is ``2 Nc' / N'`` over the non-rattlers.
    Wall contacts never count.  Same formula in 2D and 3D.  NaN if ``S`` is empty.

    Parameters
    ----------
    n_grains : int
        Number of grains N.
    contact_i, contact_j : array_like of int, shape (Nc,)
        Grains of each grain-grain contact.
    rattlers : array_like of bool, shape (N,), optional
        Rattlers (e.g. :func:`find_rattlers`), excluded with their contacts.
    grain_mask : array_like of bool, shape (N,), optional
        Grains to average over.

    Returns
    -------
    float
        Z (contacts per grain); NaN if no grain is selected.
    """
    ci, cj = _int_array(contact_i, "contact_i"), _int_array(contact_j, "contact_j")
    keep = np.ones(n_grains, dtype=bool)
    active = None
    if rattlers is not None:
        rattlers = np.asarray(rattlers, dtype=bool)
        keep &= ~rattlers
        active = ~(rattlers[ci] | rattlers[cj])
    if grain_mask is not None:
        keep &= np.asarray(grain_mask, dtype=bool)
    if not keep.any():
        return float("nan")
    n = contact_numbers(n_grains, ci, cj, active=active)
    return float(n[keep].sum() / keep.sum())


def coordination_summary(
    positions,
    radii,
    box_lo,
    box_hi,
    contact_i,
    contact_j,
    *,
    wall_grain=None,
    count_wall_contacts: bool = True,
    bulk_margin: float = 2.0,
    periodic: bool = False,
) -> dict:
    """Z four ways plus rattler statistics, as a dict of scalars and per-grain arrays.

    Keys: ``Z_raw`` (2Nc/N), ``Z`` (rattlers excluded), ``Z_bulk_raw``, ``Z_bulk`` (grains
    farther than ``bulk_margin`` [d] from every wall), ``n_grains``, ``n_rattlers``,
    ``rattler_fraction``, ``n_bulk``; arrays ``rattlers`` (N,) bool and ``n_contacts`` (N,) int
    (grain-grain contacts among non-rattlers; for colouring pictures).  In a periodic cell
    (``periodic=True``) there are no wall contacts and every grain is bulk, so ``Z_bulk = Z``
    and ``Z_bulk_raw = Z_raw``.

    Parameters
    ----------
    positions : array_like, shape (N, D)
        Grain centres [d].
    radii : array_like, shape (N,)
        Grain radii [d] (unused by the counts; part of the data contract).
    box_lo, box_hi : array_like, shape (D,)
        Wall planes [d].
    contact_i, contact_j : array_like of int, shape (Nc,)
        Grains of each grain-grain contact.
    wall_grain : array_like of int, shape (Nw,), optional
        Grain of each grain-wall contact (for the rattler test).
    count_wall_contacts : bool
        Whether wall contacts count towards a grain's stability (see :func:`find_rattlers`).
    bulk_margin : float
        Distance from every wall [d] of the bulk grains.
    periodic : bool
        Whether the box is a periodic cell (no walls, every grain bulk).

    Returns
    -------
    dict
        The keys above: scalars (float or int) and the two (N,) arrays.

    Raises
    ------
    ValueError
        If ``periodic`` and wall contacts are passed (a periodic cell has none).
    """
    x = np.asarray(positions, dtype=float)
    D, N = _dim(x), x.shape[0]
    if periodic and wall_grain is not None and np.size(wall_grain):
        raise ValueError("a periodic cell has no walls, but wall contacts were passed")
    r = find_rattlers(N, contact_i, contact_j, D, wall_grain=wall_grain, count_wall_contacts=count_wall_contacts)
    bulk = bulk_mask(x, box_lo, box_hi, bulk_margin, periodic=periodic)
    ci, cj = _int_array(contact_i, "contact_i"), _int_array(contact_j, "contact_j")
    return {
        "Z_raw": coordination_number(N, ci, cj),
        "Z": coordination_number(N, ci, cj, rattlers=r),
        "Z_bulk_raw": coordination_number(N, ci, cj, grain_mask=bulk),
        "Z_bulk": coordination_number(N, ci, cj, rattlers=r, grain_mask=bulk),
        "n_grains": N,
        "n_rattlers": int(r.sum()),
        "rattler_fraction": float(r.mean()) if N else float("nan"),
        "n_bulk": int(bulk.sum()),
        "rattlers": r,
        "n_contacts": contact_numbers(N, ci, cj, active=~(r[ci] | r[cj])),
    }


# ----------------------------------------------------------------------------- forces


def mean_force(contact_force, *, mask=None) -> float:
    """Mean grain-grain contact force f-bar over the contacts in ``mask`` (default all).

    contact_force : (Nc,) [E d in 2D, E d^2 in 3D].  Grain-wall contacts are not included.
    The default includes contacts touching rattlers (their forces are ~0 in equilibrium);
    pass a mask to exclude them.

    Parameters
    ----------
    contact_force : array_like, shape (Nc,)
        Grain-grain contact forces [E d (2D), E d^2 (3D)].
    mask : array_like of bool, shape (Nc,), optional
        Contacts to average over (default all).

    Returns
    -------
    float
        f-bar, in the units of ``contact_force``.

    Raises
    ------
    ValueError
        If no contact is selected.
    """
    f = np.asarray(contact_force, dtype=float)
    if mask is not None:
        f = f[np.asarray(mask, dtype=bool)]
    if f.size == 0:
        raise ValueError("no contacts: mean force undefined")
    return float(f.mean())


def normalised_forces(contact_force, *, fbar: float | None = None, mask=None) -> np.ndarray:
    """x = f / f-bar, the variable of P(x) (Eqs. 8, 11): (Nc',) dimensionless.

    ``fbar`` defaults to :func:`mean_force` of the same (masked) forces, so ``mean(x) = 1``.

    Parameters
    ----------
    contact_force : array_like, shape (Nc,)
        Grain-grain contact forces [E d (2D), E d^2 (3D)].
    fbar : float, optional
        The mean force to divide by, same units.
    mask : array_like of bool, shape (Nc,), optional
        Contacts to keep (default all).

    Returns
    -------
    ndarray, shape (Nc',)
        x of the selected contacts.

    Raises
    ------
    ValueError
        If no contact is selected or ``fbar`` is not positive.
    """
    f = np.asarray(contact_force, dtype=float)
    if mask is not None:
        f = f[np.asarray(mask, dtype=bool)]
    if fbar is None:
        fbar = mean_force(f)
    if not fbar > 0:
        raise ValueError(f"mean force must be > 0, got {fbar}")
    return f / fbar
