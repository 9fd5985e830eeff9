"""Tests of mechtemp.measure: rattlers, Z, Love-Weber stress, packing fraction, deformation,
psi6 / q6 crystallinity.  Small hand-built scenes whose answers are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import null_space
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from mechtemp import measure as M

# ----------------------------------------------------------------------------- scenes


def contacts_of(x, R, tol=1e-9):
    """All pairs with |r_ij| <= R_i + R_j (1 + tol): i, j (i < j), overlap, branch."""
    pairs = cKDTree(x).query_pairs(2 * R.max() * (1 + tol), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    swap = i > j
    i, j = np.where(swap, j, i), np.where(swap, i, j)
    b = x[j] - x[i]
    ov = R[i] + R[j] - np.linalg.norm(b, axis=1)
    keep = ov >= -tol * (R[i] + R[j])
    return i[keep], j[keep], ov[keep], b[keep]


def triangular_lattice(nx, ny, d=1.0):
    """Disks of diameter d on a triangular lattice: rows along x, spacing sqrt(3)/2 d."""
    jj, ii = np.mgrid[0:ny, 0:nx]
    x = (ii + 0.5 * (jj % 2)) * d
    y = jj * (math.sqrt(3) / 2) * d
    return np.column_stack([x.ravel(), y.ravel()]).astype(float)


def square_lattice(nx, ny, d=1.0):
    jj, ii = np.mgrid[0:ny, 0:nx]
    return np.column_stack([ii.ravel() * d, jj.ravel() * d]).astype(float)


def fcc_lattice(n, d=1.0):
    """n^3 conventional cubic cells of an fcc crystal with nearest-neighbour distance d."""
    a = math.sqrt(2) * d
    basis = np.array([[0, 0, 0], [0, 0.5, 0.5], [0.5, 0, 0.5], [0.5, 0.5, 0]])
    cells = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 1, 3)
    return ((cells + basis) * a).reshape(-1, 3)


def lattice_packing(x, d, f):
    R = np.full(len(x), d / 2)
    i, j, ov, b = contacts_of(x, R)
    lo, hi = x.min(0) - d / 2, x.max(0) + d / 2
    return dict(
        positions=x,
        radii=R,
        box_lo=lo,
        box_hi=hi,
        contact_i=i,
        contact_j=j,
        contact_force=np.full(i.size, f),
        contact_overlap=ov,
        contact_branch=b,
    )


def square_block(dim, L, fk):
    """2^D equal grains in a cube of side L (< 2d: compressed), each touching D grains and D walls.

    Contact forces along axis k are fk[k]; every grain is in equilibrium by symmetry.
    """
    a = L / 4
    x = np.array(np.meshgrid(*[[a, 3 * a]] * dim, indexing="ij")).reshape(dim, -1).T
    R = np.full(len(x), 0.5)
    i, j, ov, b = contacts_of(x, R, tol=0.2)
    axis = np.argmax(np.abs(b), axis=1)
    f = np.asarray(fk)[axis]
    wg, wid, wf, wov = [], [], [], []
    for g in range(len(x)):
        for k in range(dim):
            upper = x[g, k] > L / 2
            wg.append(g), wid.append(2 * k + upper), wf.append(fk[k]), wov.append(0.5 - a)
    return dict(
        positions=x,
        radii=R,
        box_lo=np.zeros(dim),
        box_hi=np.full(dim, L),
        contact_i=i,
        contact_j=j,
        contact_force=f,
        contact_overlap=ov,
        contact_branch=b,
        wall_grain=np.array(wg),
        wall_id=np.array(wid),
        wall_contact_force=np.array(wf),
        wall_contact_overlap=np.array(wov),
    )


def triangle_in_box(R1=0.45, R2=0.55, R3=0.5, f_top=1.3, f_left=0.9):
    """Three mutually touching disks of unequal radii in a box: 1 and 2 on the floor against the
    side walls, 3 on top of them under the lid.  Forces solve static equilibrium exactly."""
    x1 = np.array([R1, R1])
    x2 = np.array([R1 + 2 * math.sqrt(R1 * R2), R2])
    # centre of 3: |x3-x1| = R1+R3, |x3-x2| = R2+R3, above the line 1-2
    d12 = np.linalg.norm(x2 - x1)
    a = ((R1 + R3) ** 2 - (R2 + R3) ** 2 + d12**2) / (2 * d12)
    h = math.sqrt((R1 + R3) ** 2 - a**2)
    e = (x2 - x1) / d12
    x3 = x1 + a * e + h * np.array([-e[1], e[0]])
    x = np.array([x1, x2, x3])
    R = np.array([R1, R2, R3])
    lo = np.array([0.0, 0.0])
    hi = np.array([x2[0] + R2, x3[1] + R3])
    ci, cj = np.array([0, 0, 1]), np.array([1, 2, 2])
    b = x[cj] - x[ci]
    n = b / np.linalg.norm(b, axis=1)[:, None]
    wg = np.array([0, 0, 1, 1, 2])
    wid = np.array([0, 2, 1, 2, 3])  # 1: left, bottom; 2: right, bottom; 3: top
    wnorm = np.array([[1, 0], [0, 1], [-1, 0], [0, 1], [0, -1]], float)  # force on grain
    # equilibrium matrix: unknowns (3 contact + 5 wall forces), rows: grain force components
    A = np.zeros((6, 8))
    for c in range(3):
        A[2 * ci[c] : 2 * ci[c] + 2, c] -= n[c]
        A[2 * cj[c] : 2 * cj[c] + 2, c] += n[c]
    for w in range(5):
        A[2 * wg[w] : 2 * wg[w] + 2, 3 + w] += wnorm[w]
    K = null_space(A)
    assert K.shape[1] == 2
    coef = np.linalg.solve(K[[7, 3]], [f_top, f_left])
    forces = K @ coef
    assert np.all(forces > 0)
    assert np.allclose(A @ forces, 0, atol=1e-13)
    return dict(
        positions=x,
        radii=R,
        box_lo=lo,
        box_hi=hi,
        contact_i=ci,
        contact_j=cj,
        contact_force=forces[:3],
        contact_overlap=np.zeros(3),
        contact_branch=b,
        wall_grain=wg,
        wall_id=wid,
        wall_contact_force=forces[3:],
        wall_contact_overlap=np.zeros(5),
    )


# ----------------------------------------------------------------------------- rattlers


def test_triangle_stable_only_with_wall_contacts():
    p = triangle_in_box()
    with_walls = M.find_rattlers(3, p["contact_i"], p["contact_j"], 2, wall_grain=p["wall_grain"])
    assert not with_walls.any()
    without = M.find_rattlers(
        3, p["contact_i"], p["contact_j"], 2, wall_grain=p["wall_grain"], count_wall_contacts=False
    )
    assert without.all()


@pytest.mark.parametrize("dim", [2, 3])
def test_grain_with_D_contacts_plus_wall_is_stable(dim):
    # core: complete graph on D + 2 grains (each has D + 1 contacts); grain g touches D core grains
    core = dim + 2
    ci, cj = np.triu_indices(core, 1)
    g = core
    ci = np.concatenate([ci, np.arange(dim)])
    cj = np.concatenate([cj, np.full(dim, g)])
    r_wall = M.find_rattlers(core + 1, ci, cj, dim, wall_grain=np.array([g]))
    r_nowall = M.find_rattlers(core + 1, ci, cj, dim, wall_grain=np.array([g]), count_wall_contacts=False)
    assert not r_wall.any()
    assert r_nowall.tolist() == [False] * core + [True]


def test_grain_touching_two_others_is_a_rattler():
    # bulk of a triangular lattice patch plus one extra disk resting in a surface notch of only 2
    x = triangular_lattice(8, 8)
    i, j, _, _ = contacts_of(x, np.full(len(x), 0.5))
    N = len(x)
    extra = N
    ci = np.concatenate([i, [0, 1]])
    cj = np.concatenate([j, [extra, extra]])
    r = M.find_rattlers(N + 1, ci, cj, 2)
    assert r[extra]
    n = M.contact_numbers(N + 1, ci, cj)
    assert n[extra] == 2


@pytest.mark.parametrize("dim", [2, 3])
def test_rattler_cascade(dim):
    """A grain with D+1 contacts becomes a rattler once a chain hanging from it is removed."""
    core = dim + 2
    ci, cj = [list(a) for a in np.triu_indices(core, 1)]
    A, B, C = core, core + 1, core + 2
    ci += list(range(dim)) + [A, B]  # A touches D core grains and B (D + 1 contacts)
    cj += [A] * dim + [B, C]  # B touches A and C, C touches B only
    N = core + 3
    ci, cj = np.array(ci), np.array(cj)
    n = M.contact_numbers(N, ci, cj)
    assert n[A] == dim + 1  # A is fine on the first pass ...
    r = M.find_rattlers(N, ci, cj, dim)
    assert r.tolist() == [False] * core + [True, True, True]  # ... and falls in the cascade
    # one pass only would have missed A
    assert M.find_rattlers(N, ci, cj, dim, min_contacts=dim + 1)[A]
    # coordination with rattlers removed: core only, complete graph K_{D+2}
    assert M.coordination_number(N, ci, cj, rattlers=r) == pytest.approx(dim + 1, abs=0)
    assert M.coordination_number(N, ci, cj) == pytest.approx(2 * ci.size / N, abs=0)


def test_zero_force_contacts_can_be_ignored():
    ci, cj = np.triu_indices(4, 1)
    f = np.ones(ci.size)
    assert not M.find_rattlers(4, ci, cj, 2, contact_force=f).any()
    f[0] = 0.0  # contact 0-1 carries no force: grains 0 and 1 fall to 2 contacts
    r = M.find_rattlers(4, ci, cj, 2, contact_force=f, force_tol=1e-12)
    assert r.all()  # the cascade then takes 2 and 3 as well


# ----------------------------------------------------------------------------- lattices: Z, stress, phi


@pytest.mark.parametrize("d", [1.0, 1.3])
def test_triangular_lattice_Z_stress_phi(d):
    f = 0.37
    p = lattice_packing(triangular_lattice(20, 24, d), d, f)
    x, N = p["positions"], len(p["positions"])
    s = M.coordination_summary(
        x, p["radii"], p["box_lo"], p["box_hi"], p["contact_i"], p["contact_j"], bulk_margin=2.0 * d
    )
    assert s["Z_bulk"] == 6.0 and s["Z_bulk_raw"] == 6.0
    assert s["Z_raw"] < 6.0 and s["Z_raw"] == pytest.approx(2 * p["contact_i"].size / N, abs=0)
    # region of whole lattice periods (d by sqrt(3) d), offset at random from the rows
    lo = np.array([4.31 * d, 4.17 * d])
    hi = lo + np.array([8 * d, 4 * math.sqrt(3) * d])
    sigma, pr = M.love_weber_stress(x, p["contact_i"], p["contact_branch"], p["contact_force"], lo, hi)
    # closed form: sigma = (1/A_cell) f d sum_{3 bond directions} n n = sqrt(3) f/d I
    exact = math.sqrt(3) * f / d
    np.testing.assert_allclose(sigma, exact * np.eye(2), rtol=1e-12, atol=1e-12 * exact)
    assert pr == pytest.approx(exact, rel=1e-12)
    # the same as p = Z f d / (2 D A_cell), A_cell = sqrt(3)/2 d^2
    assert pr == pytest.approx(6 * f * d / (2 * 2 * math.sqrt(3) / 2 * d**2), rel=1e-12)
    phi = M.packing_fraction(x, p["radii"], p["box_lo"], p["box_hi"], region_lo=lo, region_hi=hi, method="centre")
    assert phi == pytest.approx(math.pi / (2 * math.sqrt(3)), rel=1e-12)


@pytest.mark.parametrize("d", [1.0, 0.9])
def test_fcc_lattice_Z_stress_phi(d):
    f = 0.21
    p = lattice_packing(fcc_lattice(6, d), d, f)
    x, N = p["positions"], len(p["positions"])
    r = M.find_rattlers(N, p["contact_i"], p["contact_j"], 3)
    bulk = M.bulk_mask(x, p["box_lo"], p["box_hi"], 2.0 * d)
    assert bulk.sum() > 50
    assert M.coordination_number(N, p["contact_i"], p["contact_j"], rattlers=r, grain_mask=bulk) == 12.0
    assert M.coordination_number(N, p["contact_i"], p["contact_j"]) < 12.0
    a = math.sqrt(2) * d
    lo = np.full(3, 1.37 * a) + np.array([0.0, 0.11, 0.23]) * a
    hi = lo + 2 * a
    sigma, pr = M.love_weber_stress(x, p["contact_i"], p["contact_branch"], p["contact_force"], lo, hi)
    exact = 2 * math.sqrt(2) * f / d**2  # 6 bonds of length d per grain volume d^3/sqrt(2), / D
    np.testing.assert_allclose(sigma, exact * np.eye(3), rtol=1e-12, atol=1e-12 * exact)
    assert pr == pytest.approx(12 * f * d / (2 * 3 * d**3 / math.sqrt(2)), rel=1e-12)
    phi = M.packing_fraction(x, p["radii"], p["box_lo"], p["box_hi"], region_lo=lo, region_hi=hi, method="centre")
    assert phi == pytest.approx(math.pi / (3 * math.sqrt(2)), rel=1e-12)


def test_bulk_stress_converges_to_wall_value_with_region_size():
    """A region that is not a whole number of periods has an O(d/L) error that shrinks."""
    f = 1.0
    p = lattice_packing(triangular_lattice(60, 70), 1.0, f)
    centre = p["positions"].mean(0)
    errs = []
    for half in (2.13, 6.13, 18.13):
        s, pr = M.love_weber_stress(
            p["positions"], p["contact_i"], p["contact_branch"], p["contact_force"], centre - half, centre + half
        )
        errs.append(abs(pr / math.sqrt(3) - 1))
    assert errs[2] < errs[0] and errs[2] < 0.02


# ----------------------------------------------------------------------------- whole box = walls


def _lw_box(p, with_walls=True):
    kw = {}
    if with_walls:
        kw = dict(
            wall_grain=p["wall_grain"],
            wall_id=p["wall_id"],
            wall_contact_force=p["wall_contact_force"],
            box_lo=p["box_lo"],
            box_hi=p["box_hi"],
        )
    return M.love_weber_stress(
        p["positions"], p["contact_i"], p["contact_branch"], p["contact_force"], p["box_lo"], p["box_hi"], **kw
    )


@pytest.mark.parametrize("dim,fk", [(2, [0.7, 1.9]), (3, [0.7, 1.9, 1.1])])
@pytest.mark.parametrize("L", [2.0, 1.9])
def test_square_block_box_stress_equals_wall_stress(dim, fk, L):
    p = square_block(dim, L, fk)
    assert p["contact_i"].size == dim * 2 ** (dim - 1)
    sw = M.wall_stress(p["box_lo"], p["box_hi"], p["wall_id"], p["wall_contact_force"])
    A = L ** (dim - 1)
    np.testing.assert_allclose(sw, np.repeat(np.asarray(fk) * 2 ** (dim - 1) / A, 2), rtol=1e-14)
    sigma, pr = _lw_box(p)
    np.testing.assert_allclose(sigma, np.diag(sw[::2]), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(
        sigma,
        M.boundary_stress(
            p["positions"], p["box_lo"], p["box_hi"], p["wall_grain"], p["wall_id"], p["wall_contact_force"]
        ),
        atol=1e-13,
    )
    assert pr == pytest.approx(sw.mean(), rel=1e-13)
    # without the wall arms the box stress misses sum_w f_w (R - delta_w) / V on each axis
    s_gg, _ = _lw_box(p, with_walls=False)
    arms = np.zeros(dim)
    np.add.at(arms, p["wall_id"] // 2, p["wall_contact_force"] * (0.5 - p["wall_contact_overlap"]))
    np.testing.assert_allclose(np.diag(sigma - s_gg), arms / L**dim, rtol=1e-12)


def test_asymmetric_triangle_box_stress_equals_wall_stress():
    p = triangle_in_box()
    sw = M.wall_stress(p["box_lo"], p["box_hi"], p["wall_id"], p["wall_contact_force"])
    # equilibrium: opposite walls carry the same total force
    assert sw[0] == pytest.approx(sw[1], rel=1e-12) and sw[2] == pytest.approx(sw[3], rel=1e-12)
    sigma, pr = _lw_box(p)
    np.testing.assert_allclose(np.diag(sigma), sw[::2], rtol=1e-12)
    sb = M.boundary_stress(
        p["positions"], p["box_lo"], p["box_hi"], p["wall_grain"], p["wall_id"], p["wall_contact_force"]
    )
    np.testing.assert_allclose(sigma, sb, atol=1e-13)  # off-diagonal parts included
    assert abs(sigma[0, 1]) > 1e-3  # and they are not trivially zero
    np.testing.assert_allclose(sb, sb.T, atol=1e-13)  # torque balance of the whole box
    # a region that shrinks misses part of the bars: no longer equal
    s2, _ = M.love_weber_stress(
        p["positions"],
        p["contact_i"],
        p["contact_branch"],
        p["contact_force"],
        p["box_lo"] + 0.2,
        p["box_hi"] - 0.2,
        wall_grain=p["wall_grain"],
        wall_id=p["wall_id"],
        wall_contact_force=p["wall_contact_force"],
        box_lo=p["box_lo"],
        box_hi=p["box_hi"],
    )
    assert not np.allclose(s2, sigma, rtol=1e-3)


def test_box_stress_detects_unbalanced_forces():
    p = triangle_in_box()
    p["contact_force"] = p["contact_force"] * np.array([1.0, 1.1, 1.0])
    sigma, _ = _lw_box(p)
    sw = M.wall_stress(p["box_lo"], p["box_hi"], p["wall_id"], p["wall_contact_force"])
    assert not np.allclose(np.diag(sigma), sw[::2], rtol=1e-3)


def test_wall_areas_and_volume():
    lo, hi = np.array([0.0, -1.0, 2.0]), np.array([2.0, 2.0, 7.0])
    np.testing.assert_allclose(M.wall_areas(lo, hi), [15, 15, 10, 10, 6, 6])
    assert M.box_volume(lo, hi) == 30.0
    np.testing.assert_allclose(M.wall_areas(lo[:2], hi[:2]), [3, 3, 2, 2])
    with pytest.raises(ValueError):
        M.shrink_box(lo, hi, 1.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_region_volume_fraction_single_grain(dim):
    x = np.zeros((1, dim))
    R = np.array([0.5])
    one = lambda lo, hi: M.region_volume_fraction(x, R, np.asarray(lo, float), np.asarray(hi, float))[0]
    assert one([-1] * dim, [1] * dim) == pytest.approx(1.0, abs=1e-15)
    assert one([0] + [-1] * (dim - 1), [1] * dim) == pytest.approx(0.5, abs=1e-15)
    assert one([0] * dim, [1] * dim) == pytest.approx(0.5**dim, abs=1e-15)  # quadrant/octant: exact by symmetry
    assert one([2] * dim, [3] * dim) == 0.0
    # a cap of height h = R/2: disk segment / spherical cap volume
    h, Rr = 0.25, 0.5
    cap = (
        (Rr**2 * math.acos((Rr - h) / Rr) - (Rr - h) * math.sqrt(2 * Rr * h - h * h)) / (math.pi * Rr**2)
        if dim == 2
        else math.pi * h * h * (3 * Rr - h) / 3 / (4 / 3 * math.pi * Rr**3)
    )
    assert one([0.25] + [-1] * (dim - 1), [1] * dim) == pytest.approx(cap, rel=1e-13)


@pytest.mark.parametrize(
    "lattice,dim,phi_exact", [("tri", 2, math.pi / (2 * math.sqrt(3))), ("fcc", 3, math.pi / (3 * math.sqrt(2)))]
)
def test_slab_packing_fraction_beats_centre_rule(lattice, dim, phi_exact):
    x = triangular_lattice(30, 34) if lattice == "tri" else fcc_lattice(8)
    R = np.full(len(x), 0.5)
    lo, hi = x.min(0) - 0.5, x.max(0) + 0.5
    err = {"slab": [], "centre": []}
    for off in np.linspace(0.0, 1.0, 7):
        rlo = np.full(dim, 3.0 + off)
        rhi = rlo + np.full(dim, 5.37 + 0.3 * off)
        for m in err:
            err[m].append(abs(M.packing_fraction(x, R, lo, hi, region_lo=rlo, region_hi=rhi, method=m) / phi_exact - 1))
    assert max(err["slab"]) < 0.2 * max(err["centre"])
    assert max(err["slab"]) < 0.01


def test_packing_fraction_whole_box_and_volumes():
    p = square_block(2, 2.0, [1, 1])
    assert M.packing_fraction(p["positions"], p["radii"], p["box_lo"], p["box_hi"]) == pytest.approx(math.pi / 4)
    p3 = square_block(3, 2.0, [1, 1, 1])
    assert M.packing_fraction(p3["positions"], p3["radii"], p3["box_lo"], p3["box_hi"]) == pytest.approx(math.pi / 6)


# ----------------------------------------------------------------------------- forces, deformation


def test_mean_and_normalised_forces():
    f = np.array([1.0, 2.0, 3.0, 6.0])
    assert M.mean_force(f) == 3.0
    x = M.normalised_forces(f)
    assert x.mean() == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(M.normalised_forces(f, mask=f < 5), [0.5, 1.0, 1.5])


def test_deformation():
    ov = np.array([0.01, 0.03, 0.05])
    radii = np.full(10, 0.6)  # mean diameter 1.2
    d = M.deformation(ov, radii)
    assert d["max"] == pytest.approx(0.05 / 1.2) and d["mean"] == pytest.approx(0.03 / 1.2)
    # 3D Hertz, equal spheres R = 1/2: f = (4/3) E* sqrt(R*) delta^(3/2), R* = R/2
    Es, Rs = 0.55, 0.25
    delta_of_f = lambda f: (3 * f / (4 * Es * math.sqrt(Rs))) ** (2 / 3)
    f = 4 / 3 * Es * math.sqrt(Rs) * 0.088**1.5
    assert M.deformation_from_mean_force(f, delta_of_f) == pytest.approx(0.088, rel=1e-12)


# ----------------------------------------------------------------------------- psi6


def _psi6_lattice(x, mode="contacts"):
    R = np.full(len(x), 0.5)
    i, j, _, _ = contacts_of(x, R)
    src, dst = M.neighbour_pairs(x, R, i, j, mode=mode)
    return M.psi6(x, src, dst)


@pytest.mark.parametrize("mode", ["contacts", "cutoff"])
def test_psi6_triangular_is_one_square_is_zero(mode):
    xt = triangular_lattice(12, 12)
    psi = _psi6_lattice(xt, mode)
    np.testing.assert_allclose(np.abs(psi), 1.0, atol=1e-12)  # every bond at a multiple of 60 deg
    s = M.psi6_summary(psi)
    assert s["global"] == pytest.approx(1.0, abs=1e-12) and s["crystalline_fraction"] == 1.0
    xs = square_lattice(10, 10)
    psi_s = _psi6_lattice(xs, mode)
    inner = M.bulk_mask(xs, xs.min(0) - 0.5, xs.max(0) + 0.5, 1.0)
    np.testing.assert_allclose(np.abs(psi_s[inner]), 0.0, atol=1e-12)
    assert M.psi6_summary(psi_s, mask=inner)["crystalline_fraction"] == 0.0


def test_psi6_rotation_changes_phase_not_magnitude():
    x = triangular_lattice(10, 10)
    th = 0.3
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    psi = _psi6_lattice(x @ rot.T)
    np.testing.assert_allclose(psi, np.exp(6j * th), atol=1e-12)


def test_psi6_rattler_fallback_uses_cutoff():
    x = triangular_lattice(6, 6)
    R = np.full(len(x), 0.5)
    i, j, _, _ = contacts_of(x, R)
    keep = (i != 14) & (j != 14)  # grain 14 lost its contacts (a rattler in its cage)
    src, dst = M.neighbour_pairs(x, R, i[keep], j[keep])
    assert np.sum(src == 14) == 6
    psi = M.psi6(x, src, dst)
    assert abs(psi[14]) == pytest.approx(1.0, abs=1e-12)
    # without a fallback the grain has no neighbours: psi6 undefined
    src2, dst2 = M.neighbour_pairs(x, R, i[keep], j[keep], fallback_min=0)
    assert np.isnan(M.psi6(x, src2, dst2)[14])
    # a grain flagged as rattler uses the cutoff even if it keeps contacts
    src3, dst3 = M.neighbour_pairs(x, R, i, j, fallback_mask=np.arange(len(x)) == 14)
    np.testing.assert_array_equal(np.sort(dst3[src3 == 14]), np.sort(dst[src == 14]))


def test_psi6_random_gas_is_small():
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 30, size=(2000, 2))
    src, dst = M.neighbour_pairs(x, np.full(len(x), 0.5), mode="cutoff", cutoff=1.2)
    s = M.psi6_summary(M.psi6(x, src, dst))
    assert s["global"] < 0.05 and s["crystalline_fraction"] < 0.2


# ----------------------------------------------------------------------------- q6


def shell(kind):
    s3 = math.sqrt(3)
    if kind == "fcc":
        v = np.array([p for p in np.ndindex(3, 3, 3)]) - 1
        return v[np.sum(np.abs(v), 1) == 2].astype(float)
    if kind == "hcp":
        ring = [[math.cos(k * math.pi / 3), math.sin(k * math.pi / 3), 0] for k in range(6)]
        tri = [
            [math.cos(math.pi / 6 + 2 * k * math.pi / 3) / s3, math.sin(math.pi / 6 + 2 * k * math.pi / 3) / s3]
            for k in range(3)
        ]
        h = math.sqrt(2 / 3)
        return np.array(ring + [t + [h] for t in tri] + [t + [-h] for t in tri])  # eclipsed: hcp
    if kind == "bcc8":
        return np.array(list(np.ndindex(2, 2, 2)), float) * 2 - 1
    if kind == "bcc14":
        return np.vstack([shell("bcc8"), 2 * np.vstack([np.eye(3), -np.eye(3)])])
    if kind == "sc":
        return np.vstack([np.eye(3), -np.eye(3)])
    raise KeyError(kind)


def q6_of_shell(vecs):
    x = np.vstack([np.zeros(3), vecs])
    n = len(vecs)
    qlm = M.steinhardt_qlm(x, np.zeros(n, int), np.arange(1, n + 1))
    return M.steinhardt_q(qlm)[0]


@pytest.mark.parametrize(
    "kind,ref", [("fcc", 0.574524), ("hcp", 0.484762), ("bcc8", 0.628539), ("bcc14", 0.510688), ("sc", 0.353553)]
)
def test_q6_reference_values(kind, ref):
    assert q6_of_shell(shell(kind)) == pytest.approx(ref, abs=2e-6)


def test_hcp_shell_is_not_fcc():
    # staggered (not eclipsed) top and bottom triangles are the fcc shell seen along [111]
    v = shell("hcp")
    v[9:, :2] *= -1
    assert q6_of_shell(v) == pytest.approx(0.574524, abs=2e-6)


def test_q6_rotation_invariance():
    v = shell("fcc")
    q0 = q6_of_shell(v)
    for seed in range(5):
        rot = Rotation.random(random_state=seed).as_matrix()
        assert q6_of_shell(v @ rot.T) == pytest.approx(q0, abs=1e-12)
    rng = np.random.default_rng(0)
    u = rng.normal(size=(9, 3))
    rot = Rotation.random(random_state=7).as_matrix()
    assert q6_of_shell(u @ rot.T) == pytest.approx(q6_of_shell(u), abs=1e-12)


def test_fcc_crystal_is_crystalline_gas_is_not():
    x = fcc_lattice(5)
    src, dst = M.neighbour_pairs(x, np.full(len(x), 0.5), mode="cutoff", cutoff=1.2)
    inner = M.bulk_mask(x, x.min(0), x.max(0), 1.0)
    s = M.q6_summary(x, src, dst, mask=inner)
    assert s["q6_mean"] == pytest.approx(0.574524, abs=2e-6)
    assert s["q6_global"] == pytest.approx(0.574524, abs=2e-6)
    assert s["crystalline_fraction"] == 1.0
    rng = np.random.default_rng(1)
    g = rng.uniform(0, 12, size=(3000, 3))  # ideal gas, ~1.7 grains / d^3, ~12 within 1.2 d
    src, dst = M.neighbour_pairs(g, np.full(len(g), 0.5), mode="cutoff", cutoff=1.2)
    sg = M.q6_summary(g, src, dst, mask=M.bulk_mask(g, g.min(0), g.max(0), 1.5))
    n_mean = np.bincount(src, minlength=len(g)).mean()
    assert sg["q6_mean"] < 0.5 and sg["q6_global"] < 0.05
    assert sg["crystalline_fraction"] < 0.01
    assert n_mean > 5


def test_q6_is_3d_psi6_is_2d():
    with pytest.raises(ValueError):
        M.steinhardt_qlm(np.zeros((2, 2)), [0], [1])
    with pytest.raises(ValueError):
        M.psi6(np.zeros((2, 3)), [0], [1])


# ----------------------------------------------------------------------------- whole packing


@pytest.mark.parametrize("dim", [2, 3])
def test_measure_packing_on_block(dim):
    fk = [1.0] * dim
    p = square_block(dim, 1.96, fk)
    p["pressure"] = 0.5
    out = M.measure_packing(p, bulk_margin=0.0)
    assert out["dim"] == dim
    assert out["p_love_weber_box"] == pytest.approx(out["p_wall"], rel=1e-12)
    assert out["Z_raw"] == dim and out["n_rattlers"] == 0
    assert 0 < out["phi"] < 1


def test_love_weber_bar_clipping():
    """Single bars against the region [0, 1]^2: fraction inside, parallel outside, diagonal."""
    x = np.array([[-0.5, 0.5], [0.5, 0.5], [-0.5, 1.5], [0.5, 1.5], [-0.5, -0.5], [1.5, 1.5]])
    ci = np.array([0, 2, 4])
    branch = x[[1, 3, 5]] - x[ci]
    f = np.array([2.0, 5.0, 3.0])
    lo, hi = np.zeros(2), np.ones(2)
    s, _ = M.love_weber_stress(x, ci, branch, f, lo, hi)
    # bar 0: horizontal, half (0.5) inside; bar 1: parallel, outside; bar 2: diagonal, sqrt(2) inside
    expect = 2.0 * 0.5 * np.diag([1.0, 0.0]) + 3.0 * math.sqrt(2) * 0.5 * np.ones((2, 2))
    np.testing.assert_allclose(s, expect, rtol=1e-14)
