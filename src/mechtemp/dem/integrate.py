r"""Velocity-Verlet dynamics with gravity and viscous damping, fixed walls (deposition).

Equation of motion of grain i (mass m_i, reduced units):

.. math::  m_i \ddot x_i = F_i^{\rm contact} + F_i^{\rm dashpot} - m_i g\,\hat e_{D}
           - \gamma\, m_i \dot x_i,

with an optional normal dashpot on every contact, F = -gamma_n m_eff (v_rel . n) n
(:func:`mechtemp.dem.forces.contact_damping`), integrated with velocity Verlet; the damping term is applied in the usual half-step
form (implicit in the second half-kick) so it never changes sign.  With ``gamma = 0`` and
``g = 0`` the total energy (kinetic + elastic) is conserved with an error O(dt^2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from numba import njit

from mechtemp.dem.forces import (SCATTER, ForceField, compute_forces, contact_damping, contact_damping_scatter, kernel_mode,
                     quantise)
from mechtemp.dem.neighbours import build_verlet, half_starts, needs_rebuild


@dataclass
class MDState:
    x: np.ndarray   # (N, D) positions
    v: np.ndarray   # (N, D) velocities
    t: float = 0.0
    steps: int = 0


class VelocityVerlet:
    """Fixed-wall dynamics. ``walls`` (2D,) = [lo_0, hi_0, lo_1, hi_1, ...]."""

    def __init__(self, rad, walls, law: int, Es: float, *, gravity: float = 0.0,
                 gamma: float = 0.0, gamma_n: float = 0.0, skin: float = 0.3, mass=None):
        self.rad = np.ascontiguousarray(rad, dtype=np.float64)
        self.walls = quantise(walls)
        self.zero_w = np.zeros_like(self.walls)
        dim = len(self.walls) // 2
        self.mass = (mass if mass is not None else
                     (np.pi * self.rad**2 if dim == 2 else 4.0 / 3.0 * np.pi * self.rad**3))
        self.g, self.gamma, self.skin = float(gravity), float(gamma), float(skin)
        self.gamma_n = float(gamma_n)
        self.ff = ForceField(self.rad, law, Es, walls=True)
        self._x_build = None
        self.n_rebuilds = 0

    def forces(self, x, out, v=None):
        """Contact + gravity force on every grain into ``out``; returns elastic energy."""
        if self._x_build is None or needs_rebuild(x, self._x_build, self.skin):
            self.offsets, self.neigh = build_verlet(x, self.rad, self.skin)
            self.half = half_starts(self.offsets, self.neigh)
            self._x_build = x.copy()
            self.n_rebuilds += 1
        zero = np.zeros_like(x)
        energy, self.wall_load = self.ff.compute(x, zero, self.offsets, self.neigh,
                                                 self.walls, self.zero_w, out, self.half)
        if self.g:
            out[:, -1] -= self.mass * self.g
        if self.gamma_n and v is not None:
            if kernel_mode(0) & SCATTER:
                contact_damping_scatter(x, v, self.rad, self.mass, self.offsets, self.neigh, self.half,
                                        self.gamma_n, out)
            else:
                contact_damping(x, v, self.rad, self.mass, self.offsets, self.neigh, self.gamma_n, out)
        return energy

    def energy(self, s: MDState, elastic: float) -> dict:
        kin = 0.5 * float(np.sum(self.mass[:, None] * s.v**2))
        pot = float(np.sum(self.mass * self.g * s.x[:, -1])) if self.g else 0.0
        return {"kinetic": kin, "elastic": elastic, "gravity": pot, "total": kin + elastic + pot}

    def run(self, s: MDState, dt: float, n_steps: int, f=None):
        """Advance ``n_steps`` of velocity Verlet; returns (state, force, elastic energy).

        The steps run in numba (:func:`_verlet_chunk`), which returns early only when the
        Verlet list must be rebuilt.
        """
        if f is None:
            f = np.zeros_like(s.x)
            self.forces(s.x, f, s.v)
        done = 0
        ff = self.ff
        while done < n_steps:
            k = _verlet_chunk(s.x, s.v, f, self.mass, self.rad, self.offsets, self.neigh, self.half,
                              ff.law, ff.Es,
                              self.walls, self.zero_w, self.g, self.gamma, self.gamma_n, dt,
                              n_steps - done, self._x_build, self.skin,
                              ff.energy, ff.fsum, ff.nc, ff.ksum, ff.wall_f, kernel_mode(0))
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
        """safety x sqrt(m_min / k_max) with the current contacts' stiffness bound."""
        k = float(np.max(self.ff.ksum)) if self.ff.ksum.any() else 0.0
        from mechtemp.dem.contact import max_stiffness

        k = max(k, max_stiffness(self.ff.law, float(self.rad.min()) / 2, self.ff.Es, 1e-4))
        return safety * np.sqrt(float(self.mass.min()) / k)


@njit(cache=True)
def _verlet_chunk(x, v, f, mass, rad, offsets, neigh, half, law, Es, walls, zero_w, g, gamma, gamma_n,
                  dt, n_steps, x_build, skin, energy, fsum, nc, ksum, wall_f, kmode):
    """Up to n_steps velocity-Verlet steps; stops early (returning the steps done) once
    the Verlet list could expire during the next step."""
    n, dim = x.shape
    damp = 1.0 / (1.0 + 0.5 * gamma * dt)
    zero = np.zeros_like(x)
    for step in range(n_steps):
        for i in range(n):
            for k in range(dim):
                v[i, k] += 0.5 * dt * (f[i, k] / mass[i] - gamma * v[i, k])
                x[i, k] += dt * v[i, k]
        # forces only (kmode: mode 0 +- the scatter bit): the energy and stiffness are
        # evaluated once per chunk by run()
        compute_forces(x, zero, rad, offsets, neigh, half, law, Es, walls, zero_w, True,
                       f, energy, fsum, nc, ksum, wall_f, kmode)
        if g != 0.0:
            for i in range(n):
                f[i, dim - 1] -= mass[i] * g
        if gamma_n != 0.0:
            if kmode & SCATTER:  # one thread: each pair once; the same bits as the gather
                contact_damping_scatter(x, v, rad, mass, offsets, neigh, half, gamma_n, f)
            else:
                contact_damping(x, v, rad, mass, offsets, neigh, gamma_n, f)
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
