"""mechtemp.analysis.figures on small synthetic data: every figure builds and is labelled; captions name
the region actually drawn (never one larger than the packing, at smoke size); panels fill the
canvas; the same fonts at the printed width in Figs. 1-9."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import re  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from conftest import base_config  # noqa: E402
from test_comparison import P2, fake_fits, fake_measurements  # noqa: E402

from mechtemp import measure as M  # noqa: E402
from mechtemp.analysis import figures as FG  # noqa: E402
from mechtemp.analysis import pictures as PIC  # noqa: E402
from mechtemp.analysis.histogram import histogram_dataset  # noqa: E402
from mechtemp.core import style  # noqa: E402


def test_choose_picture_pressures():
    assert FG.choose_picture_pressures([1e-4, 1e-3, 0.01, 0.1, 1, 10], 1.0, 3) == [1e-4, 1, 10]
    assert FG.choose_picture_pressures([0.01, 1, 10], 1.0, 3) == [0.01, 1, 10]
    assert len(FG.choose_picture_pressures([1e-4, 1e-3, 0.01, 0.1, 1, 10], 1.0, 4)) == 4


def _texts(fig):
    return " ".join(t.get_text() for t in fig.texts)


def test_distribution_and_summary_figures():
    import matplotlib.pyplot as plt

    from mechtemp.analysis.summary import build_summary

    rng = np.random.default_rng(0)
    hist = histogram_dataset(
        [[rng.exponential(size=500)] for _ in P2], P2, x_max=6, n_bins=30, dim=2, pressure_units="unit"
    )
    fits = fake_fits(P2, [0.2, 0.2, 0.2, 0.7], 1.0)
    fig = FG.plot_force_distribution(
        hist, fits, 2, {"a": 0.2, "b": 0.7}, scene="t", n_grains="300", n_packings=2, pressure_unit="unit"
    )
    assert "Scene t" in _texts(fig) and "2 packings of N = 300 grains each" in _texts(fig)
    plt.close(fig)
    s = build_summary(fake_measurements(P2, 2, 5e-3), fits, dim=2, law="paper2d", material={"nu": 0.3})
    for f in (
        FG.plot_mean_force(s, dim=2, scene="t", n_grains="100/200", pooled_max=1.0),
        FG.plot_theta(s, dim=2, scene="t", n_grains="100/200", pooled_max=1.0),
    ):
        assert "N = 100 and 200 grains" in _texts(f)
        plt.close(f)


@pytest.mark.parametrize("dim", [2, 3])
def test_packing_pictures(dim):
    import matplotlib.pyplot as plt

    g = np.stack(np.meshgrid(*[np.arange(6)] * dim, indexing="ij"), -1).reshape(-1, dim) + 0.5
    i, j = np.nonzero(np.triu(np.linalg.norm(g[:, None] - g[None], axis=2) < 1.01, 1))
    comps = [
        {
            "positions": g * (1 - 1e-3 * k),
            "radii": np.full(len(g), 0.5),
            "box_lo": np.zeros(dim),
            "box_hi": np.full(dim, 6.0),
            "contact_i": i,
            "contact_j": j,
            "contact_force": np.full(i.size, 1e-3 * k),
            "contact_branch": g[j] - g[i],
            "wall_grain": np.zeros(0, int),
            "pressure": float(k),
            "pressure_over_E": 1e-3 * k,
        }
        for k in (1, 10)
    ]
    if dim == 2:
        figs = [
            PIC.plot_packings(comps, region_size=4, scene="t", n_packings=1, pressure_unit="unit"),
            PIC.plot_force_networks(comps, region_size=4, scene="t", n_packings=1, pressure_unit="unit"),
        ]
    else:
        figs = [
            PIC.plot_slabs_3d(comps, region_size=4, slab_thickness=1.2, scene="t", n_packings=1, pressure_unit="GPa")
        ]
    for f in figs:
        assert "N = " + str(len(g)) in _texts(f)
        plt.close(f)


# ------------------------------------------------------------------ captions, layout, fonts
def caption_lengths(fig):
    """Every length '<number> d' that the caption and titles of ``fig`` name [d]."""
    text = " ".join(t.get_text() for t in fig.texts) + " " + " ".join(ax.get_title() for ax in fig.axes)
    return [float(m) for m in re.findall(r"(\d+(?:\.\d+)?)\s*d\b", text)]


def _state(dim, box, n, rng, k=1.0):
    """n grains of diameter ~1 at random in ``box`` (edge lengths), contacts between the pairs
    closer than 1.02 d, forces ~ k * 1e-3: the geometry of a scene, not its physics."""
    from scipy.spatial import cKDTree

    x = 0.5 + rng.uniform(0, 1, (n, dim)) * (np.asarray(box) - 1)
    i, j = cKDTree(x).query_pairs(1.02, output_type="ndarray").T
    return {
        "positions": x,
        "radii": rng.uniform(0.45, 0.55, n),
        "box_lo": np.zeros(dim),
        "box_hi": np.asarray(box, float),
        "contact_i": i,
        "contact_j": j,
        "contact_force": k * 1e-3 * rng.uniform(0.1, 2, i.size),
        "contact_branch": x[j] - x[i],
        "wall_grain": np.zeros(0, int),
        "pressure": k,
        "pressure_over_E": 1e-3 * k,
        "packing": "a",
    }


def _scene_box(name):
    """A scene's first packing: its container width(s) from the config and the height its grains
    fill at packing fraction 0.8 (2D) / 0.6 (3D)."""
    sc = base_config()["scenes"][name]
    pk = next(iter(sc["packings"].values()))
    w = np.asarray(pk["width"], float)
    vol = pk["n_grains"] * (np.pi / 4 if sc["dim"] == 2 else np.pi / 6) / (0.8 if sc["dim"] == 2 else 0.6)
    return sc["dim"], np.append(w, vol / np.prod(w)), pk["n_grains"]


def _pictures(dim, box, n, region, rng):
    comps = [_state(dim, box, n, rng, k) for k in (0.01, 1.0, 10.0)]
    for c in comps[1:]:  # one packing: the same grains and contacts at every pressure
        c.update(
            {k: comps[0][k] for k in ("positions", "radii", "contact_i", "contact_j", "contact_branch")},
            contact_force=comps[0]["contact_force"] * c["pressure"] / comps[0]["pressure"],
        )
    if dim == 2:
        return [
            PIC.plot_packings(comps, region_size=region, scene="s", n_packings=1, pressure_unit="unit"),
            PIC.plot_force_networks(comps, region_size=region, scene="s", n_packings=1, pressure_unit="unit"),
        ]
    return [
        PIC.plot_slabs_3d(comps, region_size=region, slab_thickness=1.5, scene="s", n_packings=1, pressure_unit="GPa")
    ]


@pytest.mark.parametrize("scene", ["smoke2d", "smoke3d"])
def test_captions_never_name_a_region_larger_than_the_packing(scene):
    """At smoke size (smoke2d is 15 d wide, smoke3d 6 d) with the configured region (30 d): the
    caption gives the region's real, clipped size and the box's."""
    import matplotlib.pyplot as plt

    dim, box, n = _scene_box(scene)
    region = base_config()["figures"]["region_size_d"]
    assert region > box.min()  # the case of the fault: the region is clipped
    for fig in _pictures(dim, box, n, region, np.random.default_rng(1)):
        lengths = caption_lengths(fig)
        assert lengths and max(lengths) <= box.max() * (1 + 1e-3), (lengths, box)
        assert f"{region:g} d" not in _texts(fig).replace("\u00a0", " ")
        assert "whole" in _texts(fig)
        plt.close(fig)


def test_caption_names_the_central_region_of_a_large_packing():
    import matplotlib.pyplot as plt

    box = np.array([40.0, 36.0])
    fig = _pictures(2, box, 1400, 20.0, np.random.default_rng(2))[0]
    text = _texts(fig).replace("\u00a0", " ")
    assert "the central 20 d × 20 d of the 40 d × 36 d packing" in text, text
    plt.close(fig)
    assert (
        PIC.region_text([0, 0, 0], [16, 16, 16.4], 30.0, (0, 2)).replace("\u00a0", " ")
        == "the whole x-z extent of the 16 d × 16 d × 16.4 d packing"
    )


@pytest.mark.parametrize("box", [(15.0, 19.5), (102.0, 93.0), (15.0, 60.0), (60.0, 12.0)])
def test_picture_panels_fill_the_canvas(box):
    """Whatever the region's shape, the panels take most of the canvas (no empty bands)."""
    import matplotlib.pyplot as plt

    box = np.asarray(box)
    n = int(0.8 * np.prod(box) / (np.pi / 4))
    n = min(n, 1500)
    fig = _pictures(2, box, n, 30.0, np.random.default_rng(3))[1]  # Fig. 5: no colour bar
    W, H = fig.get_size_inches()
    panels = [ax.get_position() for ax in fig.axes]
    area = sum(p.width * p.height for p in panels)
    assert W <= style.PAGE_IN + 1e-9 and H <= 8.0 + 1e-9
    assert area > 0.6, area  # the rest: titles above the panels
    assert max(p.x1 for p in panels) - min(p.x0 for p in panels) > 0.95 or H >= 7.9
    plt.close(fig)


def test_same_fonts_in_every_figure():
    """Figs. 1-9 at their printed width (one column, or two for the rows of pictures): every
    text between 6.5 and 8 pt."""
    import matplotlib.pyplot as plt

    from mechtemp.analysis.summary import build_summary
    from mechtemp.theory import report as theory_report

    rng = np.random.default_rng(0)
    hist = histogram_dataset(
        [[rng.exponential(size=500)] for _ in P2], P2, x_max=6, n_bins=30, dim=2, pressure_units="unit"
    )
    fits = fake_fits(P2, [0.2, 0.2, 0.2, 0.7], 1.0)
    s = build_summary(fake_measurements(P2, 2, 5e-3), fits, dim=2, law="paper2d", material={"nu": 0.3})
    figs = {
        "1": theory_report.plot_distributions([0.2, 1, 5], 2, 10.0),
        "3": FG.plot_force_distribution(
            hist, fits, 2, {"a": 0.2, "b": 0.7}, scene="t", n_grains="300", n_packings=1, pressure_unit="unit"
        ),
        "6": FG.plot_mean_force(s, dim=2, scene="t", n_grains="300", pooled_max=1.0),
        "9": FG.plot_theta(s, dim=2, scene="t", n_grains="300", pooled_max=1.0),
    }
    figs["4"], figs["5"] = _pictures(2, np.array([15.0, 19.5]), 300, 30.0, rng)
    figs["8"] = _pictures(3, np.array([6.0, 6.0, 7.75]), 300, 30.0, rng)[0]
    for name, fig in figs.items():
        fig.canvas.draw()
        sizes = {round(t.get_fontsize(), 2) for t in fig.findobj(matplotlib.text.Text) if t.get_text().strip()}
        assert sizes and min(sizes) >= 6.5 and max(sizes) <= style.FONT_PT, (name, sizes)
        w = fig.get_figwidth()
        assert np.isclose(w, style.COLUMN_IN) if name in "1369" else w <= style.PAGE_IN + 1e-9, (name, w)
        plt.close(fig)


# ------------------------------------------------------------------ periodic cells
def _periodic_state(dim, n, rng, k=1.0):
    """n grains at random in a small periodic cell, contacts by minimum image (cKDTree with
    boxsize), branch vectors the minimum-image x_j - x_i, no wall contacts: many contacts cross
    the faces."""
    from scipy.spatial import cKDTree

    R = rng.uniform(0.45, 0.55, n)
    L = np.full(dim, (n * (np.pi / 4 if dim == 2 else np.pi / 6) / (0.8 if dim == 2 else 0.6)) ** (1 / dim))
    lo = np.full(dim, -0.7)
    x = lo + rng.uniform(0, 1, (n, dim)) * L
    i, j = cKDTree(x - lo, boxsize=L).query_pairs(1.1, output_type="ndarray").T
    b = x[j] - x[i]
    b -= L * np.round(b / L)
    keep = np.linalg.norm(b, axis=1) < R[i] + R[j]
    i, j, b = i[keep], j[keep], b[keep]
    return {
        "positions": x,
        "radii": R,
        "box_lo": lo,
        "box_hi": lo + L,
        "contact_i": i,
        "contact_j": j,
        "contact_force": k * 1e-3 * rng.uniform(0.1, 2, i.size),
        "contact_branch": b,
        "wall_grain": np.zeros(0, int),
        "pressure": k,
        "pressure_over_E": 1e-3 * k,
        "packing": "a",
        "boundary": "periodic",
    }


def _segments(fig):
    from matplotlib.collections import LineCollection

    segs = [
        np.asarray(s)
        for ax in fig.axes
        for c in ax.collections
        if isinstance(c, LineCollection)
        for s in c.get_segments()
    ]
    return np.array(segs)


@pytest.mark.parametrize("dim", [2, 3])
def test_periodic_network_lines_follow_the_minimum_image(dim):
    """In a periodic cell no drawn contact is longer than 2 max(R) (a contact across a face is
    drawn along its minimum-image branch, not across the picture), a grain that crosses a face
    between two pressures stays where it was in the picture, and the caption says periodic cell."""
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(4)
    c0 = _periodic_state(dim, 160 if dim == 2 else 120, rng)
    lo, L = c0["box_lo"], c0["box_hi"] - c0["box_lo"]
    naive = c0["positions"][c0["contact_j"]] - c0["positions"][c0["contact_i"]]
    assert (np.linalg.norm(naive, axis=1) > 0.5 * L.min()).sum() >= 5  # contacts across the faces
    # a second pressure: the cell 1 % smaller, every grain moved by 0.3 d and jiggled, those at the faces wrapped
    c1 = dict(c0, pressure=10.0, pressure_over_E=1e-2, contact_force=10 * c0["contact_force"], box_hi=lo + 0.99 * L)
    x1 = lo + 0.99 * (c0["positions"] - lo) + 0.3 + rng.normal(0, 0.02, c0["positions"].shape)
    c1["positions"] = lo + M.wrap_positions(x1, lo, c1["box_hi"])
    assert (np.abs(c1["positions"] - x1) > 0.5 * L.min()).any()  # some grains wrapped
    comps = [c0, c1]
    drawn = PIC.drawn_positions(comps, periodic=True)
    assert np.abs(drawn[1] - x1).max() < 1e-9  # where the grains went, not where they were wrapped to
    if dim == 2:
        figs = [
            PIC.plot_packings(comps, region_size=30, scene="p", n_packings=1, pressure_unit="unit"),
            PIC.plot_force_networks(comps, region_size=30, scene="p", n_packings=1, pressure_unit="unit"),
        ]
    else:
        figs = [
            PIC.plot_slabs_3d(comps, region_size=30, slab_thickness=2.0, scene="p", n_packings=1, pressure_unit="GPa")
        ]
    rmax = max(c0["radii"].max(), c1["radii"].max())
    n_lines = 0
    for fig in figs:
        text = _texts(fig).replace("\u00a0", " ")
        assert "periodic cell" in text and "N = " in text, text
        segs = _segments(fig)
        if len(segs):
            n_lines += len(segs)
            assert np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1).max() <= 2 * rmax * (1 + 1e-12)
        plt.close(fig)
    assert n_lines >= (2 * len(c0["contact_i"]) if dim == 2 else 10)
    # the walls reading of the same arrays, explicitly: the stored positions, as before
    assert all(np.array_equal(a, c["positions"]) for a, c in zip(PIC.drawn_positions(comps), comps))
