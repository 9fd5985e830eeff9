"""Smoke tests of mechtemp.figures on small synthetic data (every figure builds and is labelled)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from mechtemp import figures as FG  # noqa: E402
from mechtemp.histogram import histogram_dataset  # noqa: E402

from test_comparison import P2, fake_fits, fake_measurements  # noqa: E402


def test_choose_picture_pressures():
    assert FG.choose_picture_pressures([1e-4, 1e-3, 0.01, 0.1, 1, 10], 1.0, 3) == [1e-4, 1, 10]
    assert FG.choose_picture_pressures([0.01, 1, 10], 1.0, 3) == [0.01, 1, 10]
    assert len(FG.choose_picture_pressures([1e-4, 1e-3, 0.01, 0.1, 1, 10], 1.0, 4)) == 4


def _texts(fig):
    return " ".join(t.get_text() for t in fig.texts)


def test_distribution_and_summary_figures():
    import matplotlib.pyplot as plt
    from mechtemp.summary import build_summary

    rng = np.random.default_rng(0)
    hist = histogram_dataset([[rng.exponential(size=500)] for _ in P2], P2, x_max=6, n_bins=30, dim=2,
                             pressure_units="unit")
    fits = fake_fits(P2, [0.2, 0.2, 0.2, 0.7], 1.0)
    fig = FG.plot_force_distribution(hist, fits, 2, {"a": 0.2, "b": 0.7}, scene="t", n_grains="300",
                                     n_packings=2, pressure_unit="unit")
    assert "scene t" in _texts(fig) and "2 packings" in _texts(fig)
    plt.close(fig)
    s = build_summary(fake_measurements(P2, 2, 5e-3), fits, dim=2, law="paper2d", material={"nu": 0.3})
    for f in (FG.plot_mean_force(s, dim=2, scene="t", n_grains="100/200", pooled_max=1.0),
              FG.plot_theta(s, dim=2, scene="t", n_grains="100/200", pooled_max=1.0)):
        assert "N = 100/200" in _texts(f)
        plt.close(f)


@pytest.mark.parametrize("dim", [2, 3])
def test_packing_pictures(dim):
    import matplotlib.pyplot as plt

    g = np.stack(np.meshgrid(*[np.arange(6)] * dim, indexing="ij"), -1).reshape(-1, dim) + 0.5
    i, j = np.nonzero(np.triu(np.linalg.norm(g[:, None] - g[None], axis=2) < 1.01, 1))
    comps = [{"positions": g * (1 - 1e-3 * k), "radii": np.full(len(g), 0.5), "box_lo": np.zeros(dim),
              "box_hi": np.full(dim, 6.0), "contact_i": i, "contact_j": j, "contact_force": np.full(i.size, 1e-3 * k),
              "contact_branch": g[j] - g[i], "wall_grain": np.zeros(0, int), "pressure": float(k),
              "pressure_over_E": 1e-3 * k} for k in (1, 10)]
    if dim == 2:
        figs = [FG.plot_packings(comps, region_size=4, scene="t", n_packings=1, pressure_unit="unit"),
                FG.plot_force_networks(comps, region_size=4, scene="t", n_packings=1, pressure_unit="unit")]
    else:
        figs = [FG.plot_slabs_3d(comps, region_size=4, slab_thickness=1.2, scene="t", n_packings=1,
                                 pressure_unit="GPa")]
    for f in figs:
        assert "N = " + str(len(g)) in _texts(f)
        plt.close(f)
