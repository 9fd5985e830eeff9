"""Tests of mechtemp.analysis.histogram: normalisation with overflow, Poisson errors, pooling, Dataset."""

from __future__ import annotations

import numpy as np
import pytest

from mechtemp.analysis import histogram as H
from mechtemp.measure import normalised_forces


def test_bin_edges():
    np.testing.assert_allclose(H.bin_edges(x_max=5.0, n_bins=10), np.linspace(0, 5, 11))
    e = [0, 0.5, 2, 10]
    np.testing.assert_allclose(H.bin_edges(e), e)
    for bad in ([0, 1, 1], [1], [0, np.inf]):
        with pytest.raises(ValueError):
            H.bin_edges(bad)
    with pytest.raises(ValueError):
        H.bin_edges(e, x_max=3, n_bins=3)
    with pytest.raises(ValueError):
        H.bin_edges(x_max=3)


def test_normalisation_counts_overflow():
    rng = np.random.default_rng(0)
    x = normalised_forces(rng.exponential(2.5, size=5000))
    assert x.mean() == pytest.approx(1.0, abs=1e-12)
    h = H.force_histogram(x, x_max=3.0, n_bins=30)
    n_over = int(np.sum(x > 3.0))
    assert n_over > 100 and h.n_overflow == n_over and h.n_underflow == 0
    assert h.counts.sum() + h.n_overflow == x.size == h.n_total
    assert np.sum(h.density * h.widths) == pytest.approx(1 - n_over / x.size, abs=1e-12)
    assert h.in_range_fraction == pytest.approx(1 - n_over / x.size, abs=1e-12)
    assert h.mean_x == pytest.approx(1.0, abs=1e-12)
    # all data inside: the integral is 1
    h2 = H.force_histogram(x, x_max=x.max(), n_bins=50)
    assert h2.n_overflow == 0
    assert np.sum(h2.density * h2.widths) == pytest.approx(1.0, abs=1e-12)


def test_underflow_and_closed_last_bin():
    x = np.array([0.1, 0.5, 1.0, 1.5, 2.0, 2.5])
    h = H.force_histogram(x, [0.4, 1.2, 2.0])
    assert h.n_underflow == 1 and h.n_overflow == 1  # 2.0 sits in the last, closed bin
    np.testing.assert_array_equal(h.counts, [2, 2])
    np.testing.assert_allclose(h.density, np.array([2, 2]) / (6 * 0.8))
    np.testing.assert_allclose(h.centres, [0.8, 1.6])


def test_poisson_errors():
    x = np.concatenate([np.full(9, 0.25), np.full(4, 0.75), [3.0]])  # one overflow, empty third bin
    h = H.force_histogram(x, x_max=1.5, n_bins=3)
    np.testing.assert_array_equal(h.counts, [9, 4, 0])
    np.testing.assert_allclose(h.density_error, np.array([3, 2, 0]) / (14 * 0.5))
    np.testing.assert_allclose(h.density_error[:2] / h.density[:2], [1 / 3, 1 / 2])


def test_exponential_sample_recovers_exp_density():
    rng = np.random.default_rng(1)
    x = normalised_forces(rng.exponential(1.0, size=200_000))
    h = H.force_histogram(x, x_max=6.0, n_bins=30)
    ok = h.counts > 50
    # exact bin average of e^{-x} (rescaled by the sample mean, close to 1)
    e = h.edges
    exact = (np.exp(-e[:-1]) - np.exp(-e[1:])) / h.widths
    pull = (h.density - exact) / h.density_error
    assert np.all(np.abs(pull[ok]) < 5)
    assert np.mean(pull[ok] ** 2) < 3


def test_pool_packings_each_vs_pooled():
    a = np.array([1.0, 2.0, 3.0])  # fbar 2
    b = np.array([10.0, 30.0])  # fbar 20
    x, fb = H.pool_packings([a, b])
    np.testing.assert_allclose(fb, [2.0, 20.0])
    np.testing.assert_allclose(x, [0.5, 1.0, 1.5, 0.5, 1.5])
    assert x.mean() == pytest.approx(1.0)
    xp, fbp = H.pool_packings([a, b], normalise="pooled")
    np.testing.assert_allclose(fbp, fb)
    np.testing.assert_allclose(xp, np.array([1, 2, 3, 10, 30]) / 9.2)
    assert xp.mean() == pytest.approx(1.0)
    with pytest.raises(ValueError):
        H.pool_packings([a, b], normalise="median")
    with pytest.raises(ValueError):
        H.pool_packings([a, np.array([])])


def test_histogram_dataset(tmp_path):
    rng = np.random.default_rng(2)
    pressures = [1e-4, 1e-2, 1.0]
    forces = [[rng.exponential(p, 400), rng.exponential(1.3 * p, 300)] for p in pressures[:2]]
    forces.append([rng.exponential(1.0, 500)])  # one packing only at the last pressure
    ds = H.histogram_dataset(forces, pressures, x_max=4.0, n_bins=20, dim=2, pressure_units="E")
    assert ds["density"].dims == ("pressure", "bin")
    assert ds["density_packing"].dims == ("pressure", "packing", "bin")
    assert ds.sizes == {"pressure": 3, "bin": 20, "packing": 2, "nv": 2}
    for name in list(ds.data_vars) + list(ds.coords):
        assert "units" in ds[name].attrs and "long_name" in ds[name].attrs, name
    assert ds["mean_force"].attrs["units"] == "1" and ds["mean_force"].attrs["reduced_unit"] == "E d"
    assert ds["pressure"].attrs["units"] == "1" and ds["pressure"].attrs["reduced_unit"] == "E"
    # the bin edges as the CF bounds of the bin centres
    assert ds["x"].attrs["bounds"] == "x_bounds" and ds["x_bounds"].dims == ("bin", "nv")
    np.testing.assert_array_equal(ds["x_bounds"], np.column_stack([ds["x_lower"], ds["x_upper"]]))
    np.testing.assert_array_equal(ds["x_bounds"][:, 0], np.linspace(0, 4, 21)[:-1])
    np.testing.assert_allclose(ds["x"], ds["x_bounds"].mean("nv"), rtol=1e-15)
    np.testing.assert_allclose(ds["mean_x"], 1.0, atol=1e-12)
    width = ds["x_upper"] - ds["x_lower"]
    integral = (ds["density"] * width).sum("bin")
    np.testing.assert_allclose(integral, 1 - (ds["n_overflow"] + ds["n_underflow"]) / ds["n_forces"], atol=1e-12)
    np.testing.assert_array_equal(ds["n_forces"], [700, 700, 500])
    np.testing.assert_array_equal(ds["count"].sum("bin") + ds["n_overflow"], ds["n_forces"])
    # per packing: own fbar; pooled counts are the sum of per-packing counts for "each"
    np.testing.assert_allclose(ds["count_packing"].sum("packing"), ds["count"])
    assert np.isnan(ds["mean_force"].values[2, 1])
    np.testing.assert_allclose(ds["mean_force"].values[0], [f.mean() for f in forces[0]])
    # round trip through netCDF
    from mechtemp.core.io import read_netcdf, write_netcdf

    path = tmp_path / "hist.nc"
    write_netcdf(ds, path)
    back = read_netcdf(path, required_vars=["density", "x"])
    np.testing.assert_allclose(back["density"], ds["density"])
    assert back["density"].attrs["long_name"] == ds["density"].attrs["long_name"]


def test_histogram_dataset_pooled_normalisation_differs():
    f = [[np.array([1.0, 2.0, 3.0]), np.array([10.0, 30.0])]]
    each = H.histogram_dataset(f, [1.0], [0, 1, 2, 4])
    pooled = H.histogram_dataset(f, [1.0], [0, 1, 2, 4], normalise="pooled", per_packing=False)
    np.testing.assert_array_equal(each["count"].values[0], [2, 3, 0])  # 0.5, 0.5 | 1, 1.5, 1.5
    np.testing.assert_array_equal(pooled["count"].values[0], [3, 1, 1])  # 1/9.2..3/9.2 < 1, 10/9.2, 30/9.2
    assert "packing" not in pooled.dims
    assert "normalisation" in pooled.attrs and "pooled" in pooled.attrs["normalisation"]
