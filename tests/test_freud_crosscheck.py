"""Crystallinity (mechtemp.measure: psi6, Steinhardt q6, ten Wolde) against freud, a reference
implementation (freud.order.Hexatic, Steinhardt, SolidLiquid; test-only dependency).

The neighbour definition is matched explicitly: freud gets our own directed pairs
(:func:`mechtemp.measure.neighbour_pairs`: contacts with the cutoff fallback in 2D, the distance
cutoff in 3D) as a ``freud.locality.NeighborList`` built from arrays, with the bond vectors we
use, in a box large enough that nothing wraps (our packings have walls, freud's boxes are
periodic). With that, the definitions coincide: unweighted averages over the neighbours (freud
``weighted=False``), psi6 = <exp(6 i theta)>, q6 = sqrt(4 pi / 13 sum_m |q6m|^2), the ten Wolde
bond d_ij = Re sum_m q6m(i) q6m(j)* over the normalised vectors (freud ``normalize_q=True``), a
bond solid-like above 0.7. The order and phase convention of freud's m components need not be
SciPy's: q6 and d_ij are invariant under them, so only those are compared; the sign of a bond vector does not matter for
even l. freud computes in single precision (its Y_6m to ~2e-4), so the agreement is to 1e-4
(psi6, q6) and 1e-3 (d_ij); ours are also checked in double precision against the addition
theorem (Legendre P6, no spherical harmonics). freud documents the solid criterion loosely, so
the test compares the per-grain counts of solid-like bonds, from which both sides decide
"crystalline" as count >= 7.

Periodic cells (the engine's ``boundary="periodic"``): in a periodic ``freud.box.Box`` of the
cell's sides, freud's own neighbour query (r < r_max) and minimum image against ours
(``neighbour_pairs(..., periodic=True)``: cKDTree with ``boxsize``; bonds by minimum image), on a
noisy crystal and a random gas straddling every face: the same pairs, then psi6, q6 and the
solid-like bond counts as above.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import eval_legendre

freud = pytest.importorskip("freud")

from conftest import jammed_gas  # noqa: E402

from mechtemp import measure as M  # noqa: E402
from mechtemp.dem.contact import PAPER2D  # noqa: E402
from mechtemp.dem.contact_lists import contact_list  # noqa: E402


def _freud_system(x, src, dst):
    """(box, points, NeighborList) for freud from our positions and directed pairs."""
    D = x.shape[1]
    c = x - x.mean(axis=0)
    L = 3.0 * float(np.ptp(c, axis=0).max()) + 10.0
    pts = np.zeros((len(x), 3))
    pts[:, :D] = c
    box = freud.box.Box.square(L) if D == 2 else freud.box.Box.cube(L)
    order = np.lexsort((dst, src))  # freud wants the query-point indices sorted
    qi, pj = src[order], dst[order]
    nlist = freud.locality.NeighborList.from_arrays(len(x), len(x), qi, pj, pts[pj] - pts[qi])
    return box, pts, nlist, order


def _triangular(n, rng, noise):
    g = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 2).astype(float)
    x = np.column_stack([g[:, 0] + 0.5 * (g[:, 1] % 2), g[:, 1] * np.sqrt(3) / 2])
    return x + rng.normal(0, noise, x.shape)


def _fcc(n, rng, noise):
    g = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 3).astype(float)
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    x = (g[:, None, :] + basis[None]).reshape(-1, 3) * np.sqrt(2)  # nearest-neighbour distance 1
    return x + rng.normal(0, noise, x.shape)


def _packings_2d():
    rng = np.random.default_rng(2003)
    out = {}
    for name, noise in (("triangular", 0.02), ("triangular, noisy", 0.08)):
        x = _triangular(12, rng, noise)
        out[name] = (x, np.full(len(x), 0.5 * 1.005))  # every nearest neighbour just in contact
    x, rad, _ = jammed_gas(np.random.default_rng(7), 150, 2)  # the fixtures' compressed disordered gas
    out["jammed gas"] = (x, rad)
    return out


def _packings_3d():
    rng = np.random.default_rng(2003)
    out = {}
    for name, noise in (("fcc", 0.02), ("fcc, noisy", 0.07)):
        x = _fcc(4, rng, noise)
        out[name] = (x, np.full(len(x), 0.5))
    x, rad, _ = jammed_gas(np.random.default_rng(8), 216, 3, jitter=0.08)
    out["jammed gas"] = (x, rad)
    return out


@pytest.mark.parametrize("name", list(_packings_2d()))
def test_psi6_matches_freud_hexatic(name):
    x, rad = _packings_2d()[name]
    ci, cj, _, _, _ = contact_list(x, rad, PAPER2D, 1.0)  # only which grains touch matters here
    src, dst = M.neighbour_pairs(x, rad, ci, cj, mode="contacts")
    ours = M.psi6(x, src, dst)
    box, pts, nlist, _ = _freud_system(x, src, dst)
    hx = freud.order.Hexatic(k=6, weighted=False)
    hx.compute((box, pts), neighbors=nlist)
    ref = np.asarray(hx.particle_order)
    has = np.bincount(src, minlength=len(x)) > 0
    assert has.all(), "every grain of these packings has neighbours"
    # freud works in single precision: bond angles to ~3e-6 rad, times 6 in psi6
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-4)
    # and the summaries the analysis reports
    s_ours, s_ref = M.psi6_summary(ours), M.psi6_summary(ref)
    for k in ("global", "local", "crystalline_fraction"):
        assert s_ours[k] == pytest.approx(s_ref[k], abs=1e-4), k
    if name == "triangular":
        assert s_ours["local"] > 0.95


@pytest.mark.parametrize("name", list(_packings_3d()))
def test_q6_and_ten_wolde_match_freud(name):
    x, rad = _packings_3d()[name]
    src, dst = M.neighbour_pairs(x, rad, mode="cutoff", cutoff=1.2)
    qlm = M.steinhardt_qlm(x, src, dst, l=6)
    q6 = M.steinhardt_q(qlm)
    cryst, conn = M.ten_wolde_crystalline(qlm, src, dst, dot_threshold=0.7, min_connections=7)
    # an independent check without spherical harmonics (addition theorem):
    # q6(i)^2 = (1 / n_i^2) sum_{j, k in N(i)} P6(cos angle(r_ij, r_ik))
    u = x[dst] - x[src]
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    for i in range(0, len(x), 7):
        ui = u[src == i]
        q2 = np.mean(eval_legendre(6, np.clip(ui @ ui.T, -1.0, 1.0)))
        assert q6[i] == pytest.approx(np.sqrt(q2), abs=1e-12)
    box, pts, nlist, order = _freud_system(x, src, dst)

    st = freud.order.Steinhardt(l=6, average=False, wl=False, weighted=False)
    st.compute((box, pts), neighbors=nlist)
    np.testing.assert_allclose(q6, np.asarray(st.particle_order), rtol=0, atol=1e-4)

    sl = freud.order.SolidLiquid(l=6, q_threshold=0.7, solid_threshold=7, normalize_q=True)
    sl.compute((box, pts), neighbors=nlist)
    # the bond values d_ij, bond by bond (freud's bonds are our pairs in freud's sorted order)
    qh = qlm / np.linalg.norm(qlm, axis=1, keepdims=True)
    dij = np.real(np.sum(qh[src] * np.conj(qh[dst]), axis=1))[order]
    # freud's single-precision Y_6m are good to ~2e-4 (ours, SciPy's, obey the addition theorem to
    # 1e-14, checked above); the normalised dot product of two q_6m vectors of norm ~0.4 carries that
    np.testing.assert_allclose(dij, np.asarray(sl.ql_ij), rtol=0, atol=1e-3)
    # counts of solid-like bonds (away from the threshold, where single precision could flip one)
    near = np.bincount(src[np.abs(dij[np.argsort(order)] - 0.7) < 1e-3], minlength=len(x)) > 0
    ref_conn = np.asarray(sl.num_connections)
    assert np.array_equal(conn[~near], ref_conn[~near])
    assert np.array_equal(cryst[~near], (ref_conn >= 7)[~near])
    if name == "fcc":  # the ideal first shell: q6 = 0.5745 in the interior, every interior grain crystalline
        interior = np.bincount(src, minlength=len(x)) == 12
        assert interior.any()
        assert abs(q6[interior].mean() - 0.5745) < 0.02 and cryst[interior].all()


# ------------------------------------------------------------------ periodic cells
# Here freud finds the neighbours itself, in its periodic box (its own minimum image and
# distance search, r < r_max), and we with ours (cKDTree with boxsize, bonds by minimum image):
# the two searches and the two minimum images are compared, not only the order parameters.


def _periodic_cases(dim):
    """(positions, radii, lo, hi): a noisy crystal and a random gas in an orthorhombic periodic
    cell whose lower corner is not the origin, shifted so that grains straddle every face."""
    rng = np.random.default_rng(31 + dim)
    out = {}
    if dim == 2:
        n = 10
        xc = _triangular(n, rng, 0.03)
        L = np.array([n, n * np.sqrt(3) / 2])
    else:
        n = 3
        xc = _fcc(n, rng, 0.03)
        L = np.full(3, n * np.sqrt(2))
    lo = np.array([-2.1, 0.7, 1.3])[:dim]
    out["crystal"] = (lo + np.mod(xc + 0.41 * L, L), np.full(len(xc), 0.5), lo, lo + L)
    Lg = L * np.array([1.0, 1.15, 0.95])[:dim]
    xg = lo + rng.uniform(0, 1, (len(xc), dim)) * Lg
    out["gas"] = (xg, np.full(len(xg), 0.5), lo, lo + Lg)
    return out


def _freud_periodic(x, lo, hi):
    D = x.shape[1]
    L = hi - lo
    pts = np.zeros((len(x), 3))
    pts[:, :D] = M.wrap_positions(x, lo, hi) - 0.5 * L  # freud's box is centred on the origin
    box = freud.box.Box(Lx=L[0], Ly=L[1], is2D=True) if D == 2 else freud.box.Box(Lx=L[0], Ly=L[1], Lz=L[2])
    return box, pts


def _by_query(src, dst):
    order = np.lexsort((dst, src))
    return src[order], dst[order]


@pytest.mark.parametrize("name", ["crystal", "gas"])
def test_periodic_psi6_matches_freud_hexatic(name):
    x, rad, lo, hi = _periodic_cases(2)[name]
    cell = dict(box_lo=lo, box_hi=hi, periodic=True)
    src, dst = M.neighbour_pairs(x, rad, mode="cutoff", cutoff=1.2, **cell)
    box, pts = _freud_periodic(x, lo, hi)
    query = {"r_max": 1.2, "exclude_ii": True}
    nl = freud.locality.AABBQuery(box, pts).query(pts, query).toNeighborList()
    # the same neighbours: freud's query point i has neighbour point j
    assert np.array_equal(
        np.column_stack(_by_query(src, dst)), np.column_stack(_by_query(nl.query_point_indices, nl.point_indices))
    )
    ours = M.psi6(x, src, dst, **cell)
    hx = freud.order.Hexatic(k=6, weighted=False)
    hx.compute((box, pts), neighbors=query)
    np.testing.assert_allclose(ours, np.asarray(hx.particle_order), rtol=0, atol=1e-4)
    # contacts mode (with the cutoff fallback): freud gets our pairs with its own minimum-image bonds
    ci, cj = src[src < dst], dst[src < dst]
    src, dst = M.neighbour_pairs(x, rad, ci, cj, mode="contacts", **cell)
    qi, pj = _by_query(src, dst)
    nlist = freud.locality.NeighborList.from_arrays(len(x), len(x), qi, pj, box.wrap(pts[pj] - pts[qi]))
    hx.compute((box, pts), neighbors=nlist)
    np.testing.assert_allclose(M.psi6(x, src, dst, **cell), np.asarray(hx.particle_order), rtol=0, atol=1e-4)
    if name == "crystal":
        assert M.psi6_summary(ours)["local"] > 0.95


@pytest.mark.parametrize("name", ["crystal", "gas"])
def test_periodic_q6_and_ten_wolde_match_freud(name):
    x, rad, lo, hi = _periodic_cases(3)[name]
    cell = dict(box_lo=lo, box_hi=hi, periodic=True)
    src, dst = M.neighbour_pairs(x, rad, mode="cutoff", cutoff=1.2, **cell)
    box, pts = _freud_periodic(x, lo, hi)
    query = {"r_max": 1.2, "exclude_ii": True}
    nl = freud.locality.AABBQuery(box, pts).query(pts, query).toNeighborList()
    assert np.array_equal(
        np.column_stack(_by_query(src, dst)), np.column_stack(_by_query(nl.query_point_indices, nl.point_indices))
    )
    qlm = M.steinhardt_qlm(x, src, dst, **cell)
    q6 = M.steinhardt_q(qlm)
    st = freud.order.Steinhardt(l=6, average=False, wl=False, weighted=False)
    st.compute((box, pts), neighbors=query)
    np.testing.assert_allclose(q6, np.asarray(st.particle_order), rtol=0, atol=1e-4)
    cryst, conn = M.ten_wolde_crystalline(qlm, src, dst)
    sl = freud.order.SolidLiquid(l=6, q_threshold=0.7, solid_threshold=7, normalize_q=True)
    sl.compute((box, pts), neighbors=query)
    qh = qlm / np.linalg.norm(qlm, axis=1, keepdims=True)
    dij = np.real(np.sum(qh[src] * np.conj(qh[dst]), axis=1))
    near = np.bincount(src[np.abs(dij - 0.7) < 1e-3], minlength=len(x)) > 0
    ref_conn = np.asarray(sl.num_connections)
    assert np.array_equal(conn[~near], ref_conn[~near])
    if name == "crystal":  # every grain of the periodic fcc has its whole first shell
        assert np.all(np.bincount(src, minlength=len(x)) == 12)
        assert abs(q6.mean() - 0.5745) < 0.02 and cryst.all()
