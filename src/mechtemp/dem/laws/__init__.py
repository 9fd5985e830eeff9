"""The contact-law registry: one row per normal contact law (name, integer id, dimension and
the module that defines it), the one place a law is declared.

Everything else reads it: the numba dispatch on the id (:mod:`mechtemp.dem.laws.dispatch`,
generated from :data:`REGISTRY` by ``python -m mechtemp.dem.laws.generate``), the name <-> id
<-> dimension tables and :func:`check_law` (re-exported by :mod:`mechtemp.dem.contact`), the
config's check of a law against its scene's dimension (:mod:`mechtemp.config`), and the
force -> overlap inverses of :mod:`mechtemp.dem.states` and :mod:`mechtemp.analysis.summary`.

A law's module defines, in reduced units (lengths in d, E_* in E, forces in E d^(D-1)):

numba functions (``@njit(cache=True)``), called by the dispatch with the radii in order
(``R1 <= R2``), the overlap ``delta = R1 + R2 - r`` (wall: ``R - h``) and
``Rs = R1 R2 / (R1 + R2)`` already computed:

- ``pair_force_energy(r, R1, R2, delta, Rs, Es) -> (f, W)`` and ``pair_force(...) -> f``
  (only called for ``delta > 0``); W is the integral of f over the approach, f = -dW/dr;
- ``pair_stiffness(r, R1, R2, delta, Rs, Es) -> df/d(delta)`` (any delta);
- ``wall_force_energy(h, R, delta, Es) -> (f, W)`` (``delta > 0``) and
  ``wall_stiffness(h, R, delta, Es)`` (any delta), the wall a flat of the grains' material;

Python functions:

- ``max_stiffness(Rs, Es, delta_max)``: an upper bound of the stiffness up to ``delta_max``
  (the time step and FIRE's step bound);
- ``pair_overlap(f, R, Es)`` and ``wall_overlap(f, R, Es)``: the inverse, the overlap of two
  equal grains of radius R (of a grain on a wall) carrying force f (array_like f).

Adding a law: write its module (the functions above), add its row to :data:`REGISTRY`, run
``python -m mechtemp.dem.laws.generate`` (tests/test_laws.py fails while the dispatch is not
regenerated) — docs/workflow.md, "How to add a contact law".
"""

from __future__ import annotations

import importlib
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

#: the numba functions a law's module defines (the dispatch calls them by these names)
NUMBA_FUNCTIONS = ("pair_force_energy", "pair_force", "pair_stiffness", "wall_force_energy", "wall_stiffness")
#: its Python functions
PYTHON_FUNCTIONS = ("max_stiffness", "pair_overlap", "wall_overlap")


@dataclass(frozen=True)
class ContactLaw:
    """One row of the registry: a normal contact law.

    Parameters
    ----------
    name : str
        The name the config and the files use (``law:``), a Python identifier.
    id : int
        The integer the numba kernels branch on (stored in result files: never reuse one).
    dim : int
        The dimension of its grains, 2 or 3.
    module : str
        The module defining its functions (:data:`NUMBA_FUNCTIONS`, :data:`PYTHON_FUNCTIONS`).
    """

    name: str
    id: int
    dim: int
    module: str

    def function(self, name: str):
        """One of the law's functions, from its module.

        Parameters
        ----------
        name : str
            A name of :data:`NUMBA_FUNCTIONS` or :data:`PYTHON_FUNCTIONS`.

        Returns
        -------
        callable
            The function.
        """
        return getattr(importlib.import_module(self.module), name)

    def pair_overlap(self, f, R, Es):
        """Overlap of two equal grains of radius R carrying force f (the law inverted).

        Parameters
        ----------
        f : array_like
            Contact forces [E d^(D-1)], >= 0.
        R : float
            Grain radius [d].
        Es : float
            Reduced modulus E_* [E].

        Returns
        -------
        ndarray or float
            Overlaps delta = 2R - r [d].
        """
        return self.function("pair_overlap")(f, R, Es)

    def wall_overlap(self, f, R, Es):
        """Overlap of a grain of radius R on a wall carrying force f (the law inverted).

        Parameters
        ----------
        f : array_like
            Contact forces [E d^(D-1)], >= 0.
        R : float
            Grain radius [d].
        Es : float
            Reduced modulus E_* [E].

        Returns
        -------
        ndarray or float
            Overlaps delta = R - h [d].
        """
        return self.function("wall_overlap")(f, R, Es)

    def wall_force(self, h, R, Es) -> float:
        """The force of a grain on a wall, evaluated in Python (the numba function's ``py_func``:
        no compilation, the same arithmetic).

        Parameters
        ----------
        h : float
            Distance of the grain's centre from the wall plane [d].
        R : float
            Grain radius [d].
        Es : float
            Reduced modulus E_* [E].

        Returns
        -------
        float
            Force [E d^(D-1)]; 0 without overlap.
        """
        delta = R - h
        if delta <= 0.0:
            return 0.0
        fn = self.function("wall_force_energy")
        return float(getattr(fn, "py_func", fn)(h, R, delta, Es)[0])

    def max_stiffness(self, Rs, Es, delta_max):
        """Upper bound of the contact stiffness over overlaps up to ``delta_max``.

        Parameters
        ----------
        Rs : float
            Effective radius R_* of the contact [d].
        Es : float
            Reduced modulus E_* [E].
        delta_max : float
            Largest overlap considered [d].

        Returns
        -------
        float
            The bound [E (2D), E d (3D)].
        """
        return self.function("max_stiffness")(Rs, Es, delta_max)


#: The laws, in id order (the dispatch's if-chain follows it).  One row per law.
REGISTRY: list[ContactLaw] = [
    ContactLaw("paper2d", 0, 2, "mechtemp.dem.laws.paper2d"),
    ContactLaw("linear2d", 1, 2, "mechtemp.dem.laws.linear2d"),
    ContactLaw("paper3d", 2, 3, "mechtemp.dem.laws.paper3d"),
    ContactLaw("hertz3d", 3, 3, "mechtemp.dem.laws.hertz3d"),
]

#: name -> id, id -> dimension, id -> name: views of :data:`REGISTRY` (kept by :func:`register`)
LAWS: dict[str, int] = {}
LAW_DIM: dict[int, int] = {}
LAW_NAMES: dict[int, str] = {}


def _refresh():
    for table in (LAWS, LAW_DIM, LAW_NAMES):
        table.clear()
    for row in REGISTRY:
        LAWS[row.name] = row.id
        LAW_DIM[row.id] = row.dim
        LAW_NAMES[row.id] = row.name


_refresh()


def register(law: ContactLaw) -> None:
    """Add a law to the registry at run time (Python side: the config's checks, the inverses).

    The compiled dispatch knows only the laws it was generated from; a law meant for the engine
    is a row of :data:`REGISTRY` and a regenerated :mod:`mechtemp.dem.laws.dispatch`.

    Parameters
    ----------
    law : ContactLaw
        The new row.

    Raises
    ------
    ValueError
        If its name or id is taken, its name is no identifier, its dimension is not 2 or 3, or
        its module lacks one of the functions.
    """
    problems = []
    if not law.name.isidentifier():
        problems.append(f"name {law.name!r} is no identifier")
    if law.name in LAWS or law.id in LAW_NAMES:
        problems.append(f"name {law.name!r} or id {law.id} is taken ({LAWS})")
    if law.dim not in (2, 3):
        problems.append(f"dim {law.dim!r} is not 2 or 3")
    missing = [n for n in NUMBA_FUNCTIONS + PYTHON_FUNCTIONS if not hasattr(importlib.import_module(law.module), n)]
    if missing:
        problems.append(f"module {law.module} lacks {missing}")
    if problems:
        raise ValueError(f"contact law {law.name!r} not registered: " + "; ".join(problems))
    REGISTRY.append(law)
    _refresh()


def unregister(name: str) -> None:
    """Remove a law added by :func:`register`.

    Parameters
    ----------
    name : str
        The law's name.
    """
    REGISTRY[:] = [row for row in REGISTRY if row.name != name]
    _refresh()


@contextmanager
def registered(law: ContactLaw):
    """:func:`register` ``law`` for the duration of a ``with`` block (tests).

    Parameters
    ----------
    law : ContactLaw
        The row.

    Yields
    ------
    ContactLaw
        The row, registered.
    """
    register(law)
    try:
        yield law
    finally:
        unregister(law.name)


def names_of_dim(dim: int) -> list[str]:
    """The names of the ``dim``-D laws, in registry order.

    Parameters
    ----------
    dim : int
        2 or 3.

    Returns
    -------
    list of str
        Their names.
    """
    return [row.name for row in REGISTRY if row.dim == dim]


def law_row(law) -> ContactLaw:
    """The registry row of a law given by name or id.

    Parameters
    ----------
    law : str or int
        A name or an id of :data:`REGISTRY`.

    Returns
    -------
    ContactLaw
        Its row.

    Raises
    ------
    ValueError
        If no row has that name or id.
    """
    for row in REGISTRY:
        if law == row.name or (not isinstance(law, str) and law == row.id):
            return row
    raise ValueError(f"unknown contact law {law!r}; choose one of {sorted(LAWS)}")


def check_law(law, dim) -> int:
    """The id of a contact law given by name or id, checked against the dimension: the one check
    of a law wherever it enters (the config, a packing file,
    :func:`mechtemp.dem.compaction.compact`).

    Parameters
    ----------
    law : str or int
        A name of :data:`LAWS` or one of its ids.
    dim : int
        The dimension of the grains, 2 or 3.

    Returns
    -------
    int
        The law's id.

    Raises
    ------
    ValueError
        If ``dim`` is not 2 or 3, the law is unknown, or it is not a ``dim``-D law.
    TypeError
        If ``law`` is neither a name nor an integer id.
    """
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or int(dim) not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")
    if isinstance(law, str):
        if law not in LAWS:
            raise ValueError(f"unknown contact law {law!r} (law); choose one of {sorted(LAWS)}")
        lid = LAWS[law]
    elif isinstance(law, (int, np.integer)) and not isinstance(law, (bool, np.bool_)):
        if int(law) not in LAW_DIM:
            raise ValueError(f"unknown contact law id {law!r} (law); the ids are {LAWS}")
        lid = int(law)
    else:
        raise TypeError(f"law must be a contact law name or id, got {law!r}")
    if LAW_DIM[lid] != dim:
        raise ValueError(f"contact law {LAW_NAMES[lid]!r} (law) is a {LAW_DIM[lid]}D law, not {int(dim)}D")
    return lid
