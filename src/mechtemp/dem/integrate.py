r"""Velocity-Verlet dynamics with gravity and viscous damping, fixed walls (deposition).

Equation of motion of grain i (mass m_i, reduced units):

.. math::  m_i \ddot x_i = F_i^{\rm contact} + F_i^{\rm dashpot} - m_i g\,\hat e_{D}
           - \gamma\, m_i \dot x_i,

with an optional normal dashpot on every contact, F = -gamma_n m_eff (v_rel . n) n
(:func:`mechtemp.dem.forces.contact_damping`), integrated with velocity Verlet; the damping
term is applied in the usual half-step form (implicit in the second half-kick) so it never
changes sign.  With ``gamma = 0`` and ``g = 0`` the total energy (kinetic + elastic) is
conserved with an error O(dt^2).

The steps run in numba (:func:`_verlet_chunk`), which reads the run's constants as one named
tuple (:class:`Dynamics`), the neighbour list as another
(:class:`mechtemp.dem.forces.VerletList`) and the force kernel's per-grain outputs as a third
(:class:`mechtemp.dem.forces.ContactSums`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from mechtemp.dem.contact import max_stiffness
from mechtemp.dem.forces import (
    Box,
    ForceField,
    compute_forces,
    contact_damping,
    contact_damping_scatter,
    quantise,
    verlet_list,
    walls_box,
)
from mechtemp.dem.neighbours import build_verlet, needs_rebuild


@dataclass
class MDState:
    """The state of a dynamics run.

    Parameters
    ----------
    x : ndarray of float64, shape (N, D)
        Positions [d]; updated in place by :meth:`VelocityVerlet.run`.
    v : ndarray of float64, shape (N, D)
        Velocities [d / tau]; updated in place.
    t : float
        Time [tau], tau the time unit of the reduced units (d, E, density 1).
    steps : int
        Steps taken.
    """

    x: np.ndarray  # (N, D) positions
    v: np.ndarray  # (N, D) velocities
    t: float = 0.0
    steps: int = 0


class Dynamics(NamedTuple):
    """The constants of a run as :func:`_verlet_chunk` reads them.

    Attributes
    ----------
    mass, rad : ndarray of float64, shape (N,)
        Masses and radii [d].
    law : int
    Es : float
    box : mechtemp.dem.forces.Box
        The fixed walls [lo_0, hi_0, ...] [d] (zero displacement).
    gravity, gamma, gamma_n : float
        As in :class:`VelocityVerlet`.
    """

    mass: np.ndarray
    rad: np.ndarray
    law: int
    Es: float
    box: Box
    gravity: float
    gamma: float
    gamma_n: float


class VelocityVerlet:
    """Fixed-wall dynamics of grains with gravity, viscous drag and an optional contact dashpot.

    Parameters
    ----------
    rad : array_like, shape (N,)
        Radii [d].
    walls : array_like, shape (2D,)
        Fixed walls [lo_0, hi_0, lo_1, hi_1, ...] [d] (quantised,
        :func:`mechtemp.dem.forces.quantise`).
    law : int
        Contact-law id (:mod:`mechtemp.dem.contact`).
    Es : float
        Reduced modulus E_* [E].
    gravity : float
        g [d / tau^2], along -e_D (the last axis).
    gamma : float
        Viscous drag rate [1 / tau]: force -gamma m v on every grain.
    gamma_n : float
        Normal contact dashpot rate [1 / tau] (0: none).
    skin : float
        Verlet-list skin [d].
    mass : array_like, shape (N,), optional
        Masses (default density 1: area in 2D, volume in 3D).
    """

    def __init__(
        self,
        rad,
        walls,
        law: int,
        Es: float,
        *,
        gravity: float = 0.0,
        gamma: float = 0.0,
        gamma_n: float = 0.0,
        skin: float = 0.3,
        mass=None,
    ):
        self.rad = np.ascontiguousarray(rad, dtype=np.float64)
        self.walls = quantise(walls)
        self.zero_w = np.zeros_like(self.walls)
        dim = len(self.walls) // 2
        self.mass = mass if mass is not None else (np.pi * self.rad**2 if dim == 2 else 4.0 / 3.0 * np.pi * self.rad**3)
        self.g, self.gamma, self.skin = float(gravity), float(gamma), float(skin)
        self.gamma_n = float(gamma_n)
        self.ff = ForceField(self.rad, law, Es, walls=True)
        self._x_build = None
        self.n_rebuilds = 0

    def forces(self, x, out, v=None):
        """Contact, gravity and (with ``v``) dashpot forces on every grain; rebuilds the list if needed.

        Parameters
        ----------
        x : ndarray of float64, shape (N, D)
            Positions [d].
        out : ndarray of float64, shape (N, D)
            Output: the force on each grain.
        v : ndarray of float64, shape (N, D), optional
            Velocities, for the dashpot (without them it is left out).

        Returns
        -------
        float
            The elastic energy [E d^D].
        """
        if self._x_build is None or needs_rebuild(x, self._x_build, self.skin):
            self.offsets, self.neigh = build_verlet(x, self.rad, self.skin)
            self._x_build = x.copy()
            self.nl = verlet_list(self.offsets, self.neigh, self._x_build, self.skin)
            self.n_rebuilds += 1
        zero = np.zeros_like(x)
        energy, self.wall_load = self.ff.compute(
            x, zero, self.offsets, self.neigh, self.walls, self.zero_w, out, self.nl
        )
        if self.g:
            out[:, -1] -= self.mass * self.g
        if self.gamma_n and v is not None:
            _damping(x, v, self.rad, self.mass, self.nl, self.gamma_n, out)
        return energy

    def energy(self, s: MDState, elastic: float) -> dict:
        """The energies of a state.

        Parameters
        ----------
        s : MDState
        elastic : float
            Its elastic energy [E d^D] (returned by :meth:`run` or :meth:`forces`).

        Returns
        -------
        dict
            ``kinetic``, ``elastic``, ``gravity`` (m g x_D summed) and their ``total`` [E d^D].
        """
        kin = 0.5 * float(np.sum(self.mass[:, None] * s.v**2))
        pot = float(np.sum(self.mass * self.g * s.x[:, -1])) if self.g else 0.0
        return {"kinetic": kin, "elastic": elastic, "gravity": pot, "total": kin + elastic + pot}

    def run(self, s: MDState, dt: float, n_steps: int, f=None):
        """Advance ``n_steps`` steps of velocity Verlet.

        The steps run in numba (:func:`_verlet_chunk`), which returns early only when the
        Verlet list must be rebuilt.

        Parameters
        ----------
        s : MDState
            Updated in place (and returned).
        dt : float
            Time step [tau] (:meth:`stable_dt`).
        n_steps : int
            Steps to take (0: only the forces at ``s``).
        f : ndarray of float64, shape (N, D), optional
            The forces at ``s`` from the previous call (computed when not given); updated in place.

        Returns
        -------
        state : MDState
        f : ndarray of float64, shape (N, D)
            The forces at the new state.
        elastic : float
            Its elastic energy [E d^D].
        """
        if f is None:
            f = np.zeros_like(s.x)
            self.forces(s.x, f, s.v)
        done = 0
        ff = self.ff
        dyn = Dynamics(
            self.mass, self.rad, ff.law, ff.Es, walls_box(self.walls, self.zero_w), self.g, self.gamma, self.gamma_n
        )
        while done < n_steps:
            k = _verlet_chunk(s.x, s.v, f, dyn, self.nl, ff.sums, dt, n_steps - done)
            done += k
            s.steps += k
            s.t += k * dt
            # list expired (or the end): rebuild if needed, and evaluate the energy and
            # stiffness at the current positions into scratch, so that ``f`` (and hence the
            # trajectory) does not depend on where the chunks end
            if done < n_steps:
                self._x_build = None
            self.forces(s.x, self._scratch(f), s.v)
        return s, f, float(ff.energy.sum())

    def _scratch(self, like):
        if getattr(self, "_buf", None) is None or self._buf.shape != like.shape:
            self._buf = np.empty_like(like)
        return self._buf

    def stable_dt(self, safety: float = 0.1) -> float:
        """A stable time step from the current contacts.

        Parameters
        ----------
        safety : float
            Fraction of the time scale sqrt(m_min / k_max).

        Returns
        -------
        float
            safety x sqrt(m_min / k_max) [tau], k_max the largest per-grain stiffness sum of the
            last force evaluation, at least the law's stiffness at an overlap of 1e-4 d.
        """
        k = float(np.max(self.ff.ksum)) if self.ff.ksum.any() else 0.0
        k = max(k, max_stiffness(self.ff.law, float(self.rad.min()) / 2, self.ff.Es, 1e-4))
        return safety * np.sqrt(float(self.mass.min()) / k)


@njit(cache=True)
def _damping(x, v, rad, mass, nl, gamma_n, force):
    """The contact dashpots added to ``force``: the serial scatter (each pair once) for a list
    of one chunk, else the parallel per-grain gather; the same bits either way."""
    if nl.chunks.shape[0] <= 2:
        contact_damping_scatter(x, v, rad, mass, nl.offsets, nl.neigh, nl.half, gamma_n, force)
    else:
        contact_damping(x, v, rad, mass, nl.offsets, nl.neigh, gamma_n, force)


@njit(cache=True)
def _verlet_chunk(x, v, f, dyn, nl, sums, dt, n_steps):
    """Up to ``n_steps`` velocity-Verlet steps of positions ``x`` and velocities ``v`` (N, D),
    with the forces ``f`` (N, D) at ``x`` (all three updated in place); ``dyn``: :class:`Dynamics`,
    ``nl``: the :class:`~mechtemp.dem.forces.VerletList` (``at_build``: positions (N, D)),
    ``sums``: the force kernel's :class:`~mechtemp.dem.forces.ContactSums`.
    Returns the steps done: fewer than ``n_steps`` once the list could expire during the next step."""
    n, dim = x.shape
    mass, rad, g, gamma, gamma_n = dyn.mass, dyn.rad, dyn.gravity, dyn.gamma, dyn.gamma_n
    x_build, skin = nl.at_build, nl.skin
    damp = 1.0 / (1.0 + 0.5 * gamma * dt)
    zero = np.zeros_like(x)
    for step in range(n_steps):
        for i in range(n):
            for k in range(dim):
                v[i, k] += 0.5 * dt * (f[i, k] / mass[i] - gamma * v[i, k])
                x[i, k] += dt * v[i, k]
        # forces only: the energy and stiffness are evaluated once per chunk by run()
        compute_forces(x, zero, rad, nl, dyn.law, dyn.Es, dyn.box, f, sums, 0)
        if g != 0.0:
            for i in range(n):
                f[i, dim - 1] -= mass[i] * g
        if gamma_n != 0.0:
            _damping(x, v, rad, mass, nl, gamma_n, f)
        dmax2 = 0.0
        vmax2 = 0.0
        for i in range(n):
            d2 = 0.0
            w2 = 0.0
            for k in range(dim):
                v[i, k] = (v[i, k] + 0.5 * dt * f[i, k] / mass[i]) * damp
                d = x[i, k] - x_build[i, k]
                d2 += d * d
                w2 += v[i, k] * v[i, k]
            dmax2 = max(dmax2, d2)
            vmax2 = max(vmax2, w2)
        if 2.0 * (np.sqrt(dmax2) + 2.0 * dt * np.sqrt(vmax2)) > skin:
            return step + 1
    return n_steps
