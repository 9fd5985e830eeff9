r"""What the static solver minimises, its parameters, its state and its answers.

The minimiser (:mod:`mechtemp.dem.minimize`) finds a local minimum of the enthalpy

.. math::  H(\{x_i\}, \{w_k\}) = U_{\rm el}(\{x_i\}, \{w_k\}) + p\,V(\{w_k\}),

where U_el is the elastic energy of all grain-grain and grain-wall contacts
(:mod:`mechtemp.dem.contact`) and V the container area (2D) or volume (3D).  Every wall is a
degree of freedom: its generalised force is p x (its current length/area) minus the load
the grains put on it, so at the minimum each wall carries exactly the hydrostatic stress p
and every grain is in force balance.  With ``pressure=None`` the walls are fixed and H = U_el.

With ``boundary="periodic"`` the container is a periodic orthorhombic cell instead: there are
no wall contacts, and the cell's side lengths are the degrees of freedom (scaled coordinates,
:mod:`mechtemp.dem.fire_kernels`), so that at the minimum each normal stress of the packing
(Love-Weber, branch vectors by minimum image) equals p and the cell stays orthorhombic.

Here: the problem (:class:`Problem`, checked at the door), the FIRE 2.0 parameters
(:class:`FireParams`), the minimiser's state (:class:`FireState`, also what a checkpoint
holds), the forces and diagnostics at one configuration (:class:`Evaluation`), the answer of
:func:`mechtemp.dem.minimize.relax` (:class:`RelaxResult`) and the errors it raises.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mechtemp.dem.forces import BOUNDARIES, EXTREMES, NO_IMAGE, WALL_NAMES, Box, overlap_extremes, quantise
from mechtemp.dem.neighbours import build_verlet, build_verlet_periodic


class DivergenceError(RuntimeError):
    """The minimiser blew up (NaN/inf, runaway wall, energy explosion, a contact driven past
    its law's range); nothing was written."""


class UnstableStepError(DivergenceError, ValueError):
    """FIRE parameters whose step exceeds the stability limit: refused before iteration 0.

    A DivergenceError (that step diverges) and a ValueError (a bad parameter), so callers
    catching either see it."""


@dataclass
class FireParams:
    """FIRE 2.0 parameters (Guénolé et al., Comput. Mater. Sci. 175, 109584 (2020), Table 1)
    and the step bound.

    Parameters
    ----------
    dt_safety : float
        dt_max = dt_safety / omega_max, omega_max the Gershgorin bound of the highest
        frequency of the mass-weighted Hessian.  Must lie in (0, 2): the semi-implicit Euler
        step is stable for dt omega < 2.
    dt_start : float
        Initial dt as a fraction of dt_max, in (0, 1].
    dt_min : float
        Smallest dt as a fraction of dt_max, in (0, dt_start].
    n_delay : int
        Downhill steps before dt grows and alpha shrinks (>= 0); with ``initial_delay``, also
        the first iterations during which an uphill step does not shrink dt.
    f_inc : float
        Factor of dt after each downhill step past the delay (>= 1).
    f_dec : float
        Factor of dt after an uphill step, in (0, 1).
    alpha0 : float
        Velocity-mixing coefficient after an uphill step, in (0, 1).
    f_alpha : float
        Factor of alpha after each downhill step past the delay, in (0, 1].
    n_neg_max : int
        Consecutive uphill steps after which the run stops as stalled (>= 1).
    initial_delay : bool
        FIRE 2.0's "initial delay" (see ``n_delay``).

    Raises
    ------
    UnstableStepError
        ``dt_safety`` outside (0, 2).
    ValueError
        Any other parameter outside its range.

    Notes
    -----
    Checked at construction only: a value mutated afterwards is not re-checked (the divergence
    detector of :func:`mechtemp.dem.minimize.relax` is the second line).
    """

    dt_safety: float = 1.8  # dt_max = dt_safety / omega_max (stability limit is 2)
    dt_start: float = 0.1  # initial dt as a fraction of dt_max
    dt_min: float = 0.002  # smallest dt as a fraction of dt_max
    n_delay: int = 20
    f_inc: float = 1.1
    f_dec: float = 0.5
    alpha0: float = 0.25
    f_alpha: float = 0.99
    n_neg_max: int = 2000
    initial_delay: bool = True

    def __post_init__(self):
        # The semi-implicit Euler step is stable for dt omega < 2 and dt_max = dt_safety /
        # omega_bound with omega_bound >= omega_max (Gershgorin), so dt_safety < 2 guarantees
        # stability; above 2 it holds only where the bound is loose, i.e. by luck.
        if not (0.0 < self.dt_safety < 2.0):
            raise UnstableStepError(
                f"FireParams.dt_safety = {self.dt_safety!r} refused: the step dt = dt_safety / omega_max "
                f"is stable only for dt_safety < 2 (stability limit of the semi-implicit Euler step); "
                f"it would diverge from the first iteration.  Use a value in (0, 2), default 1.8"
            )
        checks = {
            "dt_start": 0.0 < self.dt_start <= 1.0,
            "dt_min": 0.0 < self.dt_min <= self.dt_start,
            "f_inc": self.f_inc >= 1.0,
            "f_dec": 0.0 < self.f_dec < 1.0,
            "alpha0": 0.0 < self.alpha0 < 1.0,
            "f_alpha": 0.0 < self.f_alpha <= 1.0,
            "n_delay": self.n_delay >= 0,
            "n_neg_max": self.n_neg_max >= 1,
        }
        bad = [f"{k} = {getattr(self, k)!r}" for k, ok in checks.items() if not ok]
        if bad:
            raise ValueError(
                "invalid FireParams: " + ", ".join(bad) + " (need 0 < dt_min <= dt_start <= 1, "
                "f_inc >= 1, 0 < f_dec < 1, 0 < alpha0 < 1, 0 < f_alpha <= 1, "
                "n_delay >= 0, n_neg_max >= 1)"
            )


@dataclass
class Problem:
    """What is minimised: grains in an axis-aligned container, under a pressure or in fixed walls.

    Lengths are in mean diameters d, stresses in units of E (reduced units).

    Parameters
    ----------
    ref : array_like, shape (N, D)
        Reference positions of the grain centres [d]; quantised to 2^-40 d
        (:func:`mechtemp.dem.forces.quantise`).  The minimiser's coordinates are displacements
        from them.
    rad : array_like, shape (N,)
        Radii [d], > 0.
    wall_ref : array_like, shape (2D,)
        Reference wall positions [lo_0, hi_0, lo_1, hi_1, ...] [d] (quantised); every centre
        must lie strictly inside.
    law : int
        Contact-law id (:mod:`mechtemp.dem.contact`).
    Es : float
        Reduced modulus E_* [E].
    pressure : float or None
        Hydrostatic stress p the walls apply [E], > 0; None: fixed walls (H = U_el).
    mass : array_like, shape (N,), optional
        Grain masses (default density 1: area in 2D, volume in 3D).
    wall_mass : array_like, shape (2D,), optional
        Wall masses (default: one layer of grains per wall, so that a wall's frequency matches
        a grain's; periodic: the faces' masses, default the grains' total mass times
        (d / L_k)^2, which gives the cell's affine mode a grain's frequency).
    skin : float
        Verlet-list skin [d].
    boundary : {"walls", "periodic"}
        Force-controlled walls (the paper's container) or a periodic cell whose faces are
        ``wall_ref`` (centres may lie in any image).

    Raises
    ------
    ValueError
        Wrong shapes, NaN or inf, a radius <= 0, a pressure that is not finite and > 0, a
        wall not above its partner, a grain centre on or beyond a wall plane (named), an
        unknown boundary or a periodic cell too small for its neighbour list.
    """

    ref: np.ndarray
    rad: np.ndarray
    wall_ref: np.ndarray
    law: int
    Es: float
    pressure: float | None = None  # hydrostatic stress in units of E; None: fixed walls
    mass: np.ndarray | None = None
    wall_mass: np.ndarray | None = None
    skin: float = 0.3  # Verlet skin, in d
    boundary: str = "walls"

    def __post_init__(self):
        self.ref = quantise(self.ref)
        self.wall_ref = quantise(self.wall_ref)
        self.rad = np.ascontiguousarray(self.rad, dtype=np.float64)
        n, dim = self.ref.shape
        self._validate()
        if self.mass is None:
            self.mass = (np.pi * self.rad**2) if dim == 2 else (4.0 / 3.0 * np.pi * self.rad**3)
        extent = self.wall_ref[1::2] - self.wall_ref[0::2]
        if self.wall_mass is None and self.periodic:
            # the affine mode: its stiffness ~ N z k (d / L)^2, so this mass gives it a grain's frequency
            dmean = 2.0 * self.rad.mean() if n else 1.0
            self.wall_mass = np.repeat(self.mass.sum() * (dmean / extent) ** 2, 2)
        if self.wall_mass is None:
            # one layer of grains per wall: its frequency then matches a grain's
            dmin = 2.0 * self.rad.min()
            layer = np.array([np.prod(np.delete(extent, k)) for k in range(dim)]) / dmin ** (dim - 1)
            self.wall_mass = np.repeat(np.maximum(layer, 1.0) * self.mass.mean(), 2)

    def _validate(self):
        """Refuse inputs the engine would turn into NaN or a silently wrong answer."""
        n, dim = self.ref.shape
        if self.rad.shape != (n,) or self.wall_ref.shape != (2 * dim,):
            raise ValueError(
                f"shapes: ref {self.ref.shape}, rad {self.rad.shape}, wall_ref "
                f"{self.wall_ref.shape}; need (N, D), (N,), (2D,)"
            )
        for name, a in (("ref", self.ref), ("rad", self.rad), ("wall_ref", self.wall_ref)):
            if not np.all(np.isfinite(a)):
                raise ValueError(
                    f"Problem.{name} contains NaN or inf (first at flat index {int(np.argmin(np.isfinite(a).ravel()))})"
                )
        if n and not np.all(self.rad > 0):
            raise ValueError(
                f"grain {int(np.argmin(self.rad > 0))} has radius "
                f"{self.rad[np.argmin(self.rad > 0)]!r}; radii must be > 0"
            )
        if self.pressure is not None and not (np.isfinite(self.pressure) and self.pressure > 0):
            raise ValueError(f"pressure must be a finite number > 0 (or None: fixed walls), got {self.pressure!r}")
        lo, hi = self.wall_ref[0::2], self.wall_ref[1::2]
        if np.any(hi <= lo):
            k = int(np.argmax(hi <= lo))
            raise ValueError(f"container axis {k}: upper wall {hi[k]!r} is not above the lower wall {lo[k]!r}")
        if self.boundary not in BOUNDARIES:
            raise ValueError(f"boundary must be one of {sorted(BOUNDARIES)}, got {self.boundary!r}")
        if self.periodic:
            reach = 2.0 * float(self.rad.max(initial=0.0)) + self.skin
            if np.any(hi - lo <= 2.0 * reach):
                k = int(np.argmin(hi - lo))
                raise ValueError(
                    f"periodic cell too small: side {hi[k] - lo[k]:.6g} d along axis {k} is not above twice "
                    f"the neighbour list's reach 2 max(R) + skin = {reach:.6g} d"
                )
            return  # a periodic centre may lie in any image
        # A grain centre on or beyond a wall plane: the geometric laws' wall force then shrinks
        # with the overlap and turns attractive past h = -R (the grain is pulled out), Hertz's
        # pushes with the overlap of the far side.  Refused, naming the grain.
        h = np.minimum(self.ref - lo, hi - self.ref)
        if n and not np.all(h > 0):
            i, k = np.unravel_index(int(np.argmin(h)), h.shape)
            side = "lower" if self.ref[i, k] - lo[k] <= hi[k] - self.ref[i, k] else "upper"
            raise ValueError(
                f"grain {i} lies outside the container or across a wall plane: its centre "
                f"x[{k}] = {self.ref[i, k]:.12g} d, {side} wall of axis {k} at "
                f"{(lo if side == 'lower' else hi)[k]:.12g} d (radius {self.rad[i]:.6g} d); "
                f"every centre must lie strictly inside the box"
            )

    @property
    def periodic(self) -> bool:
        """Whether the container is a periodic cell."""
        return self.boundary == "periodic"

    @property
    def kind(self) -> int:
        """The boundary's kernel id (:data:`mechtemp.dem.forces.BOUNDARIES`)."""
        return BOUNDARIES[self.boundary]

    def stretch(self, q):
        """The periodic cell's stretch L / L0 at ``q`` (ones with walls).

        Parameters
        ----------
        q : ndarray of float64, shape (N*D + 2D,)

        Returns
        -------
        ndarray of float64, shape (D,)
        """
        if not self.periodic:
            return np.ones(self.dim)
        w = self.wall_ref + q[self.n * self.dim :]
        return (w[1::2] - w[0::2]) / (self.wall_ref[1::2] - self.wall_ref[0::2])

    def neighbour_list(self, q, skin):
        """The full Verlet list at ``q`` and its image shifts (empty with walls).

        Parameters
        ----------
        q : ndarray of float64, shape (N*D + 2D,)
        skin : float
            [d]

        Returns
        -------
        offsets, neigh : ndarray of int64
        image : ndarray of int8, shape (offsets[-1], D) or (0, D)
        """
        s = self.ref + q[: self.n * self.dim].reshape(self.n, self.dim)
        if self.periodic:
            return build_verlet_periodic(s, self.rad, skin, self.wall_ref, self.stretch(q))
        offsets, neigh = build_verlet(s, self.rad, skin)
        return offsets, neigh, NO_IMAGE[:, : self.dim]

    def positions(self, q):
        """Real grain centres at ``q`` [d], shape (N, D): ref + disp with walls; periodic,
        lo + lam (ref + disp - lo) wrapped into the cell [lo, lo + L).

        Parameters
        ----------
        q : ndarray of float64, shape (N*D + 2D,)

        Returns
        -------
        ndarray of float64, shape (N, D)
        """
        s = self.ref + q[: self.n * self.dim].reshape(self.n, self.dim)
        if not self.periodic:
            return s
        lo = self.wall_ref[0::2]
        lam = self.stretch(q)
        L = (self.wall_ref[1::2] - lo) * lam
        x = np.mod((s - lo) * lam, L)
        return lo + np.where(x >= L, 0.0, x)

    def overlaps(self, q, offsets=None, neigh=None, image=None) -> dict:
        """Largest overlaps at displacement ``q``, and the first contact driven past its law's range.

        A contact is past its range when one centre lies inside the other grain or on or beyond
        a wall plane (:func:`mechtemp.dem.forces.overlap_extremes`).

        Parameters
        ----------
        q : ndarray of float64, shape (N*D + 2D,)
            Grain then wall displacements [d].
        offsets, neigh : ndarray of int64, optional
            A Verlet list valid at ``q`` (default: one is built, with no skin).
        image : ndarray of int8, optional
            Its periodic image shifts in cells (periodic cell only).

        Returns
        -------
        dict
            ``max_overlap`` (largest grain-grain or grain-wall overlap [d]),
            ``max_overlap_over_d`` (the same over the mean diameter 2 <R>),
            ``max_overlap_contact`` (e.g. "grains 3-17", "grain 5 - wall y hi"), ``collapsed``
            (a message naming a contact past its law's range, or "" if none).
        """
        nd = self.n * self.dim
        disp = q[:nd].reshape(self.n, self.dim)
        if offsets is None:
            offsets, neigh, image = self.neighbour_list(q, 0.0)
        lam = self.stretch(q)
        box = Box(
            self.kind,
            self.wall_ref,
            np.ascontiguousarray(q[nd:]),
            lam,
            NO_IMAGE[:, : self.dim] if image is None else image,
        )
        out = np.empty(len(EXTREMES))
        overlap_extremes(self.ref, disp, self.rad, offsets, neigh, self.law, box, out)
        o = dict(zip(EXTREMES, out))
        pair, wall = o["pair_overlap"], o["wall_overlap"]
        if pair >= wall and o["pair_i"] >= 0:
            where = f"grains {int(o['pair_i'])}-{int(o['pair_j'])}"
        elif o["wall_grain"] >= 0:
            where = f"grain {int(o['wall_grain'])} - wall {WALL_NAMES[int(o['wall'])]}"
        else:
            where = ""
        biggest = max(pair, wall)
        collapsed = ""
        rad = self.rad
        if o["collapsed_i"] >= 0:
            i, j = int(o["collapsed_i"]), int(o["collapsed_j"])
            r = float(o["collapsed_r"])
            collapsed = (
                f"grains {i} and {j} (radii {rad[i]:.6g}, {rad[j]:.6g} d) are at centre "
                f"distance {r:.6g} d, overlap {rad[i] + rad[j] - r:.6g} d: one centre lies inside "
                f"the other grain, past the range of the contact law"
            )
        elif o["beyond_grain"] >= 0:
            i, w = int(o["beyond_grain"]), int(o["beyond_wall"])
            collapsed = (
                f"grain {i} (radius {rad[i]:.6g} d) has its centre on or beyond wall "
                f"{WALL_NAMES[w]} (the wall was pushed past the grain)"
            )
        return {
            "max_overlap": float(biggest),
            "max_overlap_over_d": float(biggest / (2.0 * rad.mean())),
            "max_overlap_contact": where,
            "collapsed": collapsed,
        }

    @property
    def n(self):
        """Number of grains N."""
        return self.ref.shape[0]

    @property
    def dim(self):
        """Dimension D (2 or 3)."""
        return self.ref.shape[1]


@dataclass
class FireState:
    """Everything that changes during a minimisation (also what a checkpoint holds).

    Attributes
    ----------
    q : ndarray of float64, shape (N*D + 2D,)
        Grain displacements (grain-major), then wall displacements [lo_0, hi_0, ...] [d].
    v : ndarray of float64, shape (N*D + 2D,)
        Velocities, same layout.
    dt : float
        Current time step.
    alpha : float
        Current velocity-mixing coefficient.
    omega : float
        The stiffness bound omega_max in use (updated every ``STIFFNESS_EVERY`` iterations).
    n_pos, n_neg : int
        Consecutive downhill / uphill steps.
    it : int
        Iterations done.
    """

    q: np.ndarray
    v: np.ndarray
    dt: float
    alpha: float
    omega: float = 0.0
    n_pos: int = 0
    n_neg: int = 0
    it: int = 0


@dataclass
class Evaluation:
    """Forces and diagnostics at one configuration.

    Attributes
    ----------
    force : ndarray of float64, shape (N*D + 2D,)
        Generalised forces -dH/dq (grains, then walls).
    energy, enthalpy : float
        U_el and H = U_el + pV [E d^D].
    wall_load : ndarray of float64, shape (2D,)
        Force of the grains on each wall.
    wall_area : ndarray of float64, shape (2D,)
        Wall length (2D) / area (3D) [d^(D-1)].
    mean_force : float
        f-bar, the mean grain-grain contact force.
    residual : float
        max_i |F_i| / f-bar (over the mean wall-contact force if there is no grain contact).
    stress_error : float
        max_k |sigma_k - p| / p (0 for fixed walls).
    omega_max : float
        Bound of the highest frequency of the mass-weighted Hessian.
    """

    force: np.ndarray
    energy: float
    enthalpy: float
    wall_load: np.ndarray
    wall_area: np.ndarray
    mean_force: float
    residual: float
    stress_error: float
    omega_max: float


@dataclass
class RelaxResult:
    """What :func:`mechtemp.dem.minimize.relax` returns.

    Attributes
    ----------
    state : FireState
        The final state.
    evaluation : Evaluation
        At the final state.
    converged : bool
    reason : str
        Why it stopped: "converged", "max_iter" or "stalled (too many uphill steps)".
    iterations : int
    wall_time : float
        Seconds.
    n_rebuilds : int
        Verlet-list rebuilds.
    history : dict
        Arrays of iteration, residual, stress_error, enthalpy and dt, every ``history_every``
        iterations.
    overlaps : dict
        :meth:`Problem.overlaps` at the end.
    """

    state: FireState
    evaluation: Evaluation
    converged: bool
    reason: str
    iterations: int
    wall_time: float
    n_rebuilds: int
    history: dict = field(default_factory=dict)
    overlaps: dict = field(default_factory=dict)
