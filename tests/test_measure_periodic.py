"""mechtemp.measure on periodic cells: closed-form crystals compacted by the engine (triangular in
2D, FCC in 3D: psi6 = 1 / q6 = the FCC value for every grain, Z = 6 / 12, the Love-Weber stress
of the cell = p), translation by a wrapped vector changes no measurement, the boundary is read
from the dataset attribute or the explicit argument, refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import eval_legendre

from mechtemp import measure as M
from mechtemp.dem import contact as C
from mechtemp.dem.compaction import CompactionParams, compact, compaction_dataset
from mechtemp.dem.contact_lists import contact_list
from mechtemp.dem.states import periodic_crystal

ES = 0.5494505494505495
P = 1e-3
TIGHT = CompactionParams(tol_force=1e-11, tol_stress=1e-11)
STATE = M.packing.STATE_VARIABLES


@pytest.fixture(scope="module", params=[2, 3], ids=["triangular", "fcc"])
def crystal(request):
    """The periodic crystal at p = 1e-3 E as the workflow's dataset (attribute boundary = periodic)."""
    dim = request.param
    law = C.PAPER2D if dim == 2 else C.PAPER3D
    x, hi, _, s = periodic_crystal(dim, 6 if dim == 2 else 2, law, P, ES)
    r = compact(
        x, np.full(len(x), 0.5), np.zeros(dim), hi, pressure=P, law=law, Es=ES, params=TIGHT, boundary="periodic"
    )
    assert r.record["converged"]
    return compaction_dataset(r, pressure_paper=P, pressure_unit="unit"), s


def _arrays(ds):
    return {k: ds[k].values for k in STATE}


def _crossing(st):
    """Contacts whose plain x_j - x_i is not their (minimum-image) branch: across a face."""
    x = st["positions"]
    d = x[st["contact_j"]] - x[st["contact_i"]]
    return np.abs(d - st["contact_branch"]).max(axis=1) > 1e-9


def test_periodic_crystal_measurements(crystal):
    ds, s = crystal
    assert ds.attrs["boundary"] == "periodic"
    st = _arrays(ds)
    dim, N = st["positions"].shape[1], len(st["radii"])
    assert _crossing(st).any()  # the test means something: contacts cross the faces
    m = M.measure_packing(ds)  # the boundary from the attribute
    assert m["boundary"] == "periodic"
    z = 6.0 if dim == 2 else 12.0
    assert m["Z"] == z and m["Z_raw"] == z and m["Z_bulk"] == z and m["n_rattlers"] == 0
    assert m["n_bulk"] == N and m["n_wall_contacts"] == 0
    for key in ["p_love_weber_box", "p_love_weber_bulk"] + [f"sigma_box_{k}{k}" for k in range(dim)]:
        assert m[key] == pytest.approx(P, rel=1e-10), key
    assert math.isnan(m["p_wall"]) and all(math.isnan(m[f"sigma_wall_{k}_lower"]) for k in range(dim))
    # the full tensor: isotropic, no shear
    sigma, _ = M.love_weber_stress(
        st["positions"],
        st["contact_i"],
        st["contact_branch"],
        st["contact_force"],
        st["box_lo"],
        st["box_hi"],
        periodic=True,
    )
    np.testing.assert_allclose(sigma, P * np.eye(dim), rtol=0, atol=1e-10 * P)
    # packing fraction of the cell: the crystal's, at spacing s (grains of diameter 1)
    phi0 = math.pi / (2 * math.sqrt(3)) if dim == 2 else math.pi / (3 * math.sqrt(2))
    assert m["phi"] == pytest.approx(phi0 / s**dim, rel=1e-12) and m["phi_bulk"] == m["phi"]
    assert m["crystalline_fraction"] == 1.0
    cell = dict(box_lo=st["box_lo"], box_hi=st["box_hi"], periodic=True)
    x, R = st["positions"], st["radii"]
    for mode in ("contacts", "cutoff"):
        src, dst = M.neighbour_pairs(x, R, st["contact_i"], st["contact_j"], mode=mode, **cell)
        assert np.all(np.bincount(src, minlength=N) == z), mode
        if dim == 2:
            np.testing.assert_allclose(M.psi6(x, src, dst, **cell), 1.0, rtol=0, atol=1e-10)
            assert m["psi6_local"] == pytest.approx(1.0, abs=1e-12)
            assert m["psi6_global"] == pytest.approx(1.0, abs=1e-12)
        else:
            # the ideal FCC first shell by the addition theorem (no spherical harmonics)
            u = np.array([v for v in np.ndindex(3, 3, 3) if sorted(np.abs(np.array(v) - 1)) == [0, 1, 1]]) - 1.0
            u /= np.linalg.norm(u, axis=1, keepdims=True)
            q6_fcc = math.sqrt(np.mean(eval_legendre(6, np.clip(u @ u.T, -1, 1))))
            assert len(u) == 12 and q6_fcc == pytest.approx(0.5745, abs=5e-5)
            q6 = M.steinhardt_q(M.steinhardt_qlm(x, src, dst, **cell))
            np.testing.assert_allclose(q6, q6_fcc, rtol=0, atol=1e-10)
            assert m["q6_mean"] == pytest.approx(q6_fcc, abs=1e-10)
    # without the minimum image the bonds across the faces are wrong (what the periodic path fixes)
    if dim == 2:
        src, dst = M.neighbour_pairs(x, R, st["contact_i"], st["contact_j"])
        assert np.abs(M.psi6(x, src, dst) - 1).max() > 0.1


def test_boundary_argument_wins_and_a_mapping_is_walls(crystal):
    ds, _ = crystal
    st = _arrays(ds)
    a, b = M.measure_packing(ds), M.measure_packing(st, periodic=True)
    _same(a, b, rtol=0)
    walls = M.measure_packing(st, bulk_margin=0.5)  # a plain mapping: walls, the faces read as walls
    assert walls["boundary"] == "walls" and walls["n_bulk"] < len(st["radii"])
    assert M.measure_packing(ds, periodic=False, bulk_margin=0.5)["boundary"] == "walls"


def test_periodic_refusals(crystal):
    ds, _ = crystal
    st = _arrays(ds)
    bad = dict(st, wall_grain=np.array([0]), wall_id=np.array([0]), wall_contact_force=np.array([1e-3]))
    with pytest.raises(ValueError, match="no wall contacts"):
        M.measure_packing(bad, periodic=True)
    ds2 = ds.copy()
    ds2.attrs["boundary"] = "spherical"
    with pytest.raises(ValueError, match="boundary"):
        M.measure_packing(ds2)
    x, R = st["positions"], st["radii"]
    with pytest.raises(ValueError, match="box_lo and box_hi"):
        M.neighbour_pairs(x, R, mode="cutoff", periodic=True)
    with pytest.raises(ValueError, match="half the periodic cell"):
        M.neighbour_pairs(x, R, mode="cutoff", cutoff=10.0, box_lo=st["box_lo"], box_hi=st["box_hi"], periodic=True)


def _same(a, b, rtol):
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], str):
            assert a[k] == b[k], k
        else:
            np.testing.assert_allclose(a[k], b[k], rtol=rtol, atol=0, err_msg=k)
    return True


def random_periodic_state(dim, n, seed):
    """Grains at random in a periodic cell at packing fraction ~0.9 (2D) / 0.7 (3D), overlapping:
    contacts by minimum image (the engine's list), forces at random; the geometry of a state, not
    an equilibrium."""
    rng = np.random.default_rng(seed)
    law = C.PAPER2D if dim == 2 else C.PAPER3D
    R = rng.uniform(0.4, 0.6, n)
    vol = np.sum(np.pi * R**2 if dim == 2 else 4 / 3 * np.pi * R**3) / (0.9 if dim == 2 else 0.7)
    aspect = np.array([1.0, 1.2, 0.9])[:dim]
    L = (vol / np.prod(aspect)) ** (1 / dim) * aspect
    lo = np.array([-1.3, 0.4, 2.0])[:dim]
    x = lo + rng.uniform(0, 1, (n, dim)) * L
    ci, cj, _, ov, br = contact_list(x, R, law, ES, cell=(lo, lo + L))
    f = rng.uniform(0.1, 2.0, ci.size) * 1e-3
    empty = np.zeros(0, dtype=np.int64)
    st = dict(positions=x, radii=R, box_lo=lo, box_hi=lo + L, contact_i=ci, contact_j=cj, contact_force=f)
    st.update(contact_overlap=ov, contact_branch=br, wall_grain=empty, wall_id=empty, wall_contact_force=np.zeros(0))
    return st


def _translated(st, t):
    lo, hi = st["box_lo"], st["box_hi"]
    return dict(st, positions=lo + M.wrap_positions(st["positions"] + t, lo, hi))


@pytest.mark.parametrize("dim", [2, 3])
def test_translation_by_a_wrapped_vector_changes_no_measurement(dim, crystal):
    """Every measurement of a random periodic state and of the crystal is unchanged (to rounding)
    by a rigid translation wrapped into the cell, which moves grains across the faces."""
    states = [random_periodic_state(dim, 300 if dim == 2 else 200, 5)]
    ds, _ = crystal
    if ds["positions"].shape[1] == dim:
        states.append(_arrays(ds))
    for st in states:
        L = st["box_hi"] - st["box_lo"]
        t = np.array([0.37, 0.61, 0.13])[:dim] * L
        moved = _translated(st, t)
        assert (np.abs(moved["positions"] - st["positions"] - t) > 1e-9).any()  # some grains wrapped
        assert _crossing(moved).any() and _crossing(st).any()
        for mode in ("contacts", "cutoff"):
            a = M.measure_packing(st, periodic=True, crystal_neighbours=mode)
            b = M.measure_packing(moved, periodic=True, crystal_neighbours=mode)
            measured = [
                v
                for k, v in a.items()
                if not isinstance(v, str) and not k.startswith(("p_wall", "sigma_wall", "pressure"))
            ]
            assert np.isfinite(measured).all()
            _same(a, b, rtol=1e-10)
