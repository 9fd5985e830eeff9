r"""Plain-NumPy reference of one DEM step (the engine benchmark's baseline and force check).

The same physics as ``mechtemp.dem.integrate.VelocityVerlet`` with gravity 0 and no damping:
frictionless normal contacts between grains and with the axis-aligned fixed walls, and
velocity Verlet

.. math::  v \mathrel{+}= \tfrac{dt}{2} F/m,\quad x \mathrel{+}= dt\,v,\quad F = F(x),\quad
           v \mathrel{+}= \tfrac{dt}{2} F/m,

with the pair forces vectorised over a precomputed *half* pair list (i < j, all pairs closer
than R_i + R_j + skin, from ``mechtemp.dem.neighbours.build_verlet``) and scattered with
``np.bincount``; the list is rebuilt when twice the largest displacement exceeds the skin.

Laws (force magnitude f of overlap delta at centre distance r; walls: R_* = R):
``hooke`` f = k delta (LAMMPS ``gran/hooke`` / ``granular hooke``); ``linear2d``
f = (pi/2) E_* delta; ``hertz3d`` f = 4/3 E_* sqrt(R_* delta) delta; ``paper3d``
f = 4 E_* a^3 / (3 R_*) with a the lens half-width (``mechtemp.dem.contact``).
"""

from __future__ import annotations

import numpy as np

from mechtemp.dem.neighbours import build_verlet


def pair_law(law, delta, r, R1, R2, Es, k):
    if law == "hooke":
        return k * delta
    if law == "linear2d":
        return 0.5 * np.pi * Es * delta
    Rs = R1 * R2 / (R1 + R2)
    if law == "hertz3d":
        return 4.0 / 3.0 * Es * np.sqrt(Rs * delta) * delta
    if law == "paper3d":
        a2 = delta * (r + R2 - R1) * (r + R1 - R2) * (r + R1 + R2) / (4.0 * r * r)
        return 4.0 * Es / (3.0 * Rs) * a2 * np.sqrt(a2)
    raise ValueError(law)


def wall_law(law, delta, R, Es, k):
    if law == "hooke":
        return k * delta
    if law == "linear2d":
        return 0.5 * np.pi * Es * delta
    if law == "hertz3d":
        return 4.0 / 3.0 * Es * np.sqrt(R * delta) * delta
    if law == "paper3d":
        a2 = delta * (2.0 * R - delta)
        return 4.0 * Es / (3.0 * R) * a2 * np.sqrt(a2)
    raise ValueError(law)


class NumpyDEM:
    """Velocity Verlet in plain NumPy.  ``pos`` (N, D), ``rad`` (N,), ``mass`` (N,),
    ``lo``/``hi`` (D,) wall positions; ``law`` a name above, ``Es`` or ``k`` its stiffness."""

    def __init__(self, pos, rad, mass, lo, hi, law, Es=None, k=None, skin=0.3):
        self.x = np.array(pos, dtype=float)
        self.v = np.zeros_like(self.x)
        self.rad = np.asarray(rad, dtype=float)
        self.inv_m = 1.0 / np.asarray(mass, dtype=float)[:, None]
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)
        self.law, self.Es, self.k, self.skin = law, Es, k, skin
        self.n, self.dim = self.x.shape
        self.n_rebuilds = 0
        self.rebuild()
        self.f = self.forces(self.x)

    def rebuild(self):
        offsets, neigh = build_verlet(self.x, self.rad, self.skin)
        i = np.repeat(np.arange(self.n), np.diff(offsets))
        keep = i < neigh  # half list: each pair once
        self.i, self.j = i[keep], neigh[keep]
        self.Ri, self.Rj = self.rad[self.i], self.rad[self.j]
        self.Rsum = self.Ri + self.Rj
        self.x_build = self.x.copy()
        self.n_rebuilds += 1

    def forces(self, x):
        d = x[self.j] - x[self.i]  # (P, D) branch vectors
        r = np.sqrt(np.einsum("pk,pk->p", d, d))
        delta = np.maximum(self.Rsum - r, 0.0)
        f = pair_law(self.law, delta, r, self.Ri, self.Rj, self.Es, self.k)
        s = f / r  # zero where no overlap
        F = np.empty_like(x)
        for k in range(self.dim):  # i pushed away from j, j from i
            c = s * d[:, k]
            F[:, k] = np.bincount(self.j, c, minlength=self.n) - np.bincount(self.i, c, minlength=self.n)
        R = self.rad[:, None]
        d_lo = np.maximum(R - (x - self.lo), 0.0)
        d_hi = np.maximum(R - (self.hi - x), 0.0)
        F += wall_law(self.law, d_lo, R, self.Es, self.k) - wall_law(self.law, d_hi, R, self.Es, self.k)
        return F

    def run(self, dt, n_steps):
        x, v = self.x, self.v
        for _ in range(n_steps):
            v += 0.5 * dt * self.f * self.inv_m
            x += dt * v
            disp = x - self.x_build
            if 2.0 * np.sqrt(np.einsum("ik,ik->i", disp, disp).max()) > self.skin:
                self.rebuild()
            self.f = self.forces(x)
            v += 0.5 * dt * self.f * self.inv_m
        return self
