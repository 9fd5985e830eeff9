"""The scene figures' one table (mechtemp.analysis.figure_registry.FIGURES): the config schema
lists exactly its figures, every row is well formed, and a figure added as one row is accepted
by the config check and the rules' wildcard for its dimensions only, and drawn by the figure
script's path (load its inputs, call its draw function)."""

from __future__ import annotations

import dataclasses
import re

import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402
import yaml  # noqa: E402
from conftest import ROOT, merged_config  # noqa: E402
from test_comparison import P2, fake_fits, fake_measurements  # noqa: E402

from mechtemp import config as C  # noqa: E402
from mechtemp.analysis import figure_registry as FR  # noqa: E402

SCHEMA = ROOT / "workflow/schemas/config.schema.yaml"


def test_the_schema_lists_exactly_the_tables_figures():
    schema = yaml.safe_load(SCHEMA.read_text())
    outputs = schema["properties"]["scenes"]["additionalProperties"]["properties"]["outputs"]
    assert outputs["items"]["enum"] == ["summary", *FR.FIGURES], (
        "workflow/schemas/config.schema.yaml: scenes.<name>.outputs must list summary and the figures of "
        f"mechtemp.analysis.figure_registry.FIGURES, in its order: {['summary', *FR.FIGURES]}"
    )


@pytest.mark.parametrize("name", list(FR.FIGURES))
def test_every_row_is_well_formed(name):
    spec = FR.FIGURES[name]
    assert re.fullmatch(r"fig[0-9]+", name)
    assert spec.dims and set(spec.dims) <= {2, 3}
    assert spec.inputs and set(spec.inputs) <= set(FR.INPUTS) and "summary" in spec.inputs
    assert spec.caption.strip() and callable(spec.draw)
    assert FR.figure_spec(FR.figure_number(name)) is spec
    assert re.fullmatch(FR.figure_wildcard(), FR.figure_number(name))


def test_no_other_number_is_a_figure():
    for number in ("1", "2", "10", "3a", ""):
        assert not re.fullmatch(FR.figure_wildcard(), number), number
    with pytest.raises(ValueError, match="no scene figure fig10"):
        FR.figure_spec("10")


def _draw_mean_force(data):
    """A test-only figure: f̄ against pressure."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.loglog(data.summary["pressure"], data.summary["mean_force"])
    return fig


@pytest.fixture
def fig10(monkeypatch):
    """A tenth figure, 2D only, added to the table as its one row."""
    row = FR.SceneFigure(_draw_mean_force, (2,), ("summary",), "f̄ against pressure (test only).")
    monkeypatch.setitem(FR.FIGURES, "fig10", row)
    return row


def test_an_added_figure_is_one_row(fig10, tmp_path):
    import matplotlib.pyplot as plt

    from mechtemp.analysis.summary import build_summary

    assert re.fullmatch(FR.figure_wildcard(), "10") and FR.figure_spec("10") is fig10
    # the config check accepts it for a 2D scene and names it for a 3D one
    ok = merged_config({"scenes": {"smoke2d": {"outputs": ["summary", "fig10"]}}})
    bad = merged_config({"scenes": {"smoke3d": {"outputs": ["summary", "fig10"]}}})
    assert not [e for e in C._scene_errors(ok) if "fig10" in e]
    assert "scenes.smoke3d.outputs.1: fig10 is a 2D figure but scenes.smoke3d.dim is 3" in " ".join(
        C._scene_errors(bad)
    )
    # the figure script's path: read the row's inputs, draw
    fits = fake_fits(P2, [0.2, 0.2, 0.2, 0.7], 1.0)
    summary = build_summary(fake_measurements(P2, 2, 5e-3), fits, dim=2, law="paper2d", material={"nu": 0.3})
    summary.to_csv(tmp_path / "summary.csv", index=False)
    meta = {"n_grains": "300", "n_packings": 2, "dim": 2, "law": "paper2d", "pooled_max": 1.0}
    data = FR.load_figure_data("10", {"summary": tmp_path / "summary.csv"}, scene="t", meta=meta, settings={})
    assert dataclasses.is_dataclass(data) and data.histograms is None and data.pictures is None
    fig = fig10.draw(data)
    assert fig.axes
    plt.close(fig)
