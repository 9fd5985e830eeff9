"""Packings and compactions: determinism, strain-free relaxation, the mechanical check
(Love-Weber stress of all contacts = applied wall stress), checkpoint/resume identity."""

import numpy as np
import pytest

from mechtemp.dem import contact as C
from mechtemp.dem.compaction import CompactionParams, compact, compaction_dataset
from mechtemp.dem.deposition import PackingParams, make_packing, packing_dataset
from mechtemp.measure import love_weber_stress, measure_packing

pytestmark = pytest.mark.slow  # packings and compactions end to end

ES = 0.5494505494505495


@pytest.fixture(scope="module")
def packing2d():
    return make_packing(PackingParams(dim=2, n_grains=120, width=(8.0,), seed=5, law="paper2d", Es=ES))


@pytest.fixture(scope="module")
def packing3d():
    return make_packing(
        PackingParams(
            dim=3, n_grains=120, width=(4.0, 4.0), polydispersity=0.0, phi_start=0.2, seed=6, law="paper3d", Es=ES
        )
    )


def test_packing_is_a_pure_function_of_config_and_seed(packing2d):
    again = make_packing(PackingParams(dim=2, n_grains=120, width=(8.0,), seed=5, law="paper2d", Es=ES))
    assert np.array_equal(again.positions, packing2d.positions)
    assert np.array_equal(again.radii, packing2d.radii)
    assert np.array_equal(again.box_hi, packing2d.box_hi)
    other = make_packing(PackingParams(dim=2, n_grains=120, width=(8.0,), seed=6, law="paper2d", Es=ES))
    assert not np.array_equal(other.positions, packing2d.positions)


@pytest.mark.parametrize("which", ["packing2d", "packing3d"])
def test_packing_is_strain_free_settled_and_inside_the_box(which, request):
    pk = request.getfixturevalue(which)
    d = pk.diagnostics
    assert d["settled"] and d["max_overlap"] <= 1e-9
    assert np.all(pk.positions - pk.radii[:, None] >= pk.box_lo - 1e-9)
    assert np.all(pk.positions + pk.radii[:, None] <= pk.box_hi + 1e-9)
    # mean diameter exactly 1 (reduced units); 2D radii within +-10 %
    assert 2 * pk.radii.mean() == pytest.approx(1.0, abs=1e-12)
    phi = pk.packing_fraction
    assert (0.70 < phi < 0.86) if pk.positions.shape[1] == 2 else (0.45 < phi < 0.66)


@pytest.mark.parametrize("which,law", [("packing2d", C.PAPER2D), ("packing3d", C.PAPER3D)])
def test_compaction_is_in_static_equilibrium_at_the_applied_stress(which, law, request):
    pk = request.getfixturevalue(which)
    p = 5e-3
    r = compact(pk.positions, pk.radii, pk.box_lo, pk.box_hi, pressure=p, law=law, Es=ES)
    assert r.record["converged"]
    assert r.record["max_residual"] < 1e-8 and r.record["stress_error"] < 1e-6
    ds = compaction_dataset(r, pressure_paper=1.0, pressure_unit="unit")
    c = {k: ds[k].values for k in ds.data_vars}
    # Love-Weber stress of every grain-grain and grain-wall contact over the whole box
    sigma, p_lw = love_weber_stress(
        c["positions"],
        c["contact_i"],
        c["contact_branch"],
        c["contact_force"],
        c["box_lo"],
        c["box_hi"],
        wall_grain=c["wall_grain"],
        wall_id=c["wall_id"],
        wall_contact_force=c["wall_contact_force"],
        box_lo=c["box_lo"],
        box_hi=c["box_hi"],
    )
    assert p_lw / p == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(np.diag(sigma), p, rtol=1e-6)
    m = measure_packing({**c, "pressure": p}, bulk_margin=1.0)
    assert m["Z"] >= 3.5 if law == C.PAPER2D else m["Z"] >= 5.0
    assert m["phi"] > pk.packing_fraction  # compaction compacts


def test_resume_from_checkpoint_is_bit_identical(packing2d, tmp_path):
    pk = packing2d
    kw = dict(pressure=5e-4, law=C.PAPER2D, Es=ES)
    prm = CompactionParams(checkpoint_every=100, history_every=50, log_every=0)
    full = compact(pk.positions, pk.radii, pk.box_lo, pk.box_hi, params=prm, **kw)
    n_cut = 100 * (full.record["iterations"] // 200)  # a checkpoint about half way
    assert full.record["converged"] and n_cut >= 300
    ck = tmp_path / "ck.npz"
    # "killed" after n_cut iterations: the checkpoint holds the state at iteration n_cut
    cut = CompactionParams(checkpoint_every=100, history_every=50, log_every=0, max_iter=n_cut)
    first = compact(pk.positions, pk.radii, pk.box_lo, pk.box_hi, params=cut, checkpoint=ck, checkpoint_key="k", **kw)
    assert not first.record["converged"] and ck.exists()
    resumed = compact(pk.positions, pk.radii, pk.box_lo, pk.box_hi, params=prm, checkpoint=ck, checkpoint_key="k", **kw)
    assert resumed.record["resumed_from_iteration"] == n_cut
    assert resumed.record["iterations"] == full.record["iterations"]
    assert np.array_equal(resumed.positions, full.positions)
    assert np.array_equal(resumed.box_hi, full.box_hi)
    assert np.array_equal(resumed.contacts["force"], full.contacts["force"])
    for k in full.history:
        assert np.array_equal(resumed.history[k], full.history[k]), k
    # a checkpoint of other inputs is ignored, not used
    other = compact(
        pk.positions, pk.radii, pk.box_lo, pk.box_hi, params=prm, checkpoint=ck, checkpoint_key="other", **kw
    )
    assert other.record["resumed_from_iteration"] == 0


def test_datasets_describe_themselves(packing2d):
    ds = packing_dataset(packing2d, law="paper2d", Es=ES)
    for v in ds.data_vars.values():
        assert "units" in v.attrs and "long_name" in v.attrs
    assert ds.attrs["packing_fraction"] == pytest.approx(packing2d.packing_fraction)


def test_same_seed_gives_identical_files(packing2d, tmp_path):
    """Every data variable bit-identical; attributes identical except the creation time
    (``history``) and the measured wall times (``wall_time``, ``deposition_wall_time``)."""
    import xarray as xr

    from mechtemp.core import io, provenance

    again = make_packing(PackingParams(dim=2, n_grains=120, width=(8.0,), seed=5, law="paper2d", Es=ES))
    files = []
    for k, pk in enumerate((packing2d, again)):
        f = tmp_path / f"p{k}.nc"
        io.write_netcdf(
            packing_dataset(pk, law="paper2d", Es=ES), f, provenance.provenance_attrs({"seed": 5}, [], title="t")
        )
        files.append(xr.load_dataset(f))
    a, b = files
    for v in a.variables:
        assert np.array_equal(a[v].values, b[v].values), v
    skip = {"history"} | {k for k in a.attrs if k.endswith("wall_time")}
    assert set(a.attrs) == set(b.attrs)
    for k in set(a.attrs) - skip:  # some attributes are arrays (e.g. unload_iterations)
        assert np.array_equal(np.asarray(a.attrs[k]), np.asarray(b.attrs[k])), k


def test_cell_sorted_compaction_returns_the_input_numbering(lattice):
    """With the grains renumbered in cell order inside the engine (``sort_above``), the result
    comes back in the input's numbering: a shuffled square lattice under pressure reaches the
    analytic state grain by grain, exactly as the unsorted run does."""
    from mechtemp.dem.neighbours import cell_order

    n, f = 6, 2e-3
    x, L, p = lattice(2, n, C.PAPER2D, f, ES)
    rng = np.random.default_rng(3)
    shuffle = rng.permutation(len(x))
    x, x0 = x[shuffle], (x * 1.01 + rng.normal(0, 0.004, x.shape))[shuffle]
    order = cell_order(x0)
    assert sorted(order) == list(range(len(x))) and not np.array_equal(order, np.arange(len(x)))
    rad = np.full(len(x), 0.5)
    out = {}
    for sort_above in (1, 10**9):
        prm = CompactionParams(tol_force=1e-10, tol_stress=1e-10, log_every=0, sort_above=sort_above)
        r = compact(x0, rad, np.zeros(2), np.full(2, 1.01 * L), pressure=p, law=C.PAPER2D, Es=ES, params=prm)
        assert r.record["converged"]
        np.testing.assert_allclose(r.positions - r.box_lo, x, atol=1e-9 * L)  # grain k is input grain k
        np.testing.assert_allclose(r.contacts["force"], f, rtol=1e-8)
        out[r.record["grain_order"]] = r
    a, b = out["cell-sorted"], out["input"]
    assert np.array_equal(a.contacts["i"], b.contacts["i"]) and np.array_equal(a.contacts["j"], b.contacts["j"])
    assert np.array_equal(a.wall_contacts["grain"], b.wall_contacts["grain"])
