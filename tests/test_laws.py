"""The contact-law registry is the one place a law is declared: the numba dispatch is generated
from it, the name/id/dimension tables, the config's law check and the force -> overlap inverses
read it.  A fifth law (a linear spring in 3D, defined only here) goes through the whole chain
with one module and one registry row: its compiled dispatch, f = -dW/d(r) and k = df/d(delta)
by finite differences, its inverse, the config's acceptance of its name."""

import importlib
import textwrap
from pathlib import Path

import pytest
from conftest import merged_config

from mechtemp.analysis.summary import overlap_from_force
from mechtemp.config import config_errors
from mechtemp.dem import contact as C
from mechtemp.dem import laws
from mechtemp.dem.laws import generate
from mechtemp.dem.states import contact_spacing

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "workflow/schemas/config.schema.yaml"
ES = 0.5494505494505495  # E_*/E for nu = 0.3

# A law that exists only in this test: f = 2 E_* R_* delta (a Hookean spring whose constant
# scales as a 3D contact's, E d), W = E_* R_* delta^2; a wall has R_* = R.
LINEAR3D = textwrap.dedent(
    '''
    """Test-only law: a linear spring in 3D."""
    from numba import njit


    @njit(cache=True)
    def pair_force_energy(r, R1, R2, delta, Rs, Es):
        return 2.0 * Es * Rs * delta, Es * Rs * delta * delta


    @njit(cache=True)
    def pair_force(r, R1, R2, delta, Rs, Es):
        return 2.0 * Es * Rs * delta


    @njit(cache=True)
    def pair_stiffness(r, R1, R2, delta, Rs, Es):
        return 2.0 * Es * Rs


    @njit(cache=True)
    def wall_force_energy(h, R, delta, Es):
        return 2.0 * Es * R * delta, Es * R * delta * delta


    @njit(cache=True)
    def wall_stiffness(h, R, delta, Es):
        return 2.0 * Es * R


    def max_stiffness(Rs, Es, delta_max):
        return 2.0 * Es * Rs


    def pair_overlap(f, R, Es):
        return f / (2.0 * Es * (0.5 * R))


    def wall_overlap(f, R, Es):
        return f / (2.0 * Es * R)
    '''
)


@pytest.fixture
def linear3d(tmp_path, monkeypatch):
    """The test law registered (id 4, 3D) for the test, and the dispatch generated for the
    registry with it, imported from ``tmp_path``."""
    (tmp_path / "linear3d_testlaw.py").write_text(LINEAR3D)
    monkeypatch.syspath_prepend(str(tmp_path))
    row = laws.ContactLaw("linear3d", 4, 3, "linear3d_testlaw")
    with laws.registered(row):
        (tmp_path / "dispatch_with_linear3d.py").write_text(generate.dispatch_source())
        yield row, importlib.import_module("dispatch_with_linear3d")


def test_the_dispatch_is_generated_from_the_registry():
    """contact.py's numba functions are the generated file's, and the file is current."""
    text = (Path(laws.__file__).parent / "dispatch.py").read_text()
    assert text == generate.dispatch_source(), "run: python -m mechtemp.dem.laws.generate"
    for name in laws.NUMBA_FUNCTIONS:
        assert getattr(C, name) is getattr(importlib.import_module("mechtemp.dem.laws.dispatch"), name)


def test_the_tables_are_views_of_the_registry():
    assert C.LAWS == {row.name: row.id for row in laws.REGISTRY}
    assert C.LAW_DIM == {row.id: row.dim for row in laws.REGISTRY}
    assert C.LAW_NAMES == {row.id: row.name for row in laws.REGISTRY}
    assert len({row.id for row in laws.REGISTRY}) == len(laws.REGISTRY)
    assert (C.PAPER2D, C.LINEAR2D, C.PAPER3D, C.HERTZ3D) == (0, 1, 2, 3)  # ids in result files: never renumber


@pytest.mark.parametrize("row", laws.REGISTRY, ids=lambda row: row.name)
def test_each_id_reaches_its_own_law(row):
    """Each branch of the chain calls its row's functions (bit for bit, unequal radii)."""
    r, R1, R2, h, R = 0.93, 0.52, 0.47, 0.46, 0.5
    Rs = R1 * R2 / (R1 + R2)
    own = {name: row.function(name) for name in laws.NUMBA_FUNCTIONS}
    assert C.pair_force_energy(row.id, r, R1, R2, ES) == own["pair_force_energy"](r, R2, R1, R1 + R2 - r, Rs, ES)
    assert C.pair_force(row.id, r, R1, R2, ES) == own["pair_force"](r, R2, R1, R1 + R2 - r, Rs, ES)
    assert C.pair_stiffness(row.id, r, R1, R2, ES) == own["pair_stiffness"](r, R2, R1, R1 + R2 - r, Rs, ES)
    assert C.wall_force_energy(row.id, h, R, ES) == own["wall_force_energy"](h, R, R - h, ES)
    assert C.wall_stiffness(row.id, h, R, ES) == own["wall_stiffness"](h, R, R - h, ES)
    assert row.wall_force(h, R, ES) == C.wall_force_energy(row.id, h, R, ES)[0]


@pytest.mark.parametrize("row", laws.REGISTRY, ids=lambda row: row.name)
def test_each_inverse_undoes_its_law(row):
    """pair_overlap / wall_overlap return the overlap at which the engine's law gives f."""
    R = 0.5
    for f in (1e-6, 1e-3, 2e-2):
        d_pair, d_wall = row.pair_overlap(f, R, ES), row.wall_overlap(f, R, ES)
        assert C.pair_force(row.id, 2 * R - d_pair, R, R, ES) == pytest.approx(f, rel=1e-11)
        assert C.wall_force_energy(row.id, R - d_wall, R, ES)[0] == pytest.approx(f, rel=1e-11)
        assert overlap_from_force(f, row.name, R, ES) == d_pair
        assert contact_spacing(row.id, f, ES, R) == pytest.approx((2 * R - d_pair, R - d_wall), rel=1e-15)


def test_a_fifth_law_runs_through_the_compiled_dispatch(linear3d):
    row, dispatch = linear3d
    r, R1, R2, h, R = 0.97, 0.52, 0.49, 0.47, 0.5
    Rs = R1 * R2 / (R1 + R2)
    f, W = dispatch.pair_force_energy(row.id, r, R1, R2, ES)
    assert (
        f == pytest.approx(2 * ES * Rs * (R1 + R2 - r), rel=1e-14) and dispatch.pair_force(row.id, r, R1, R2, ES) == f
    )
    assert dispatch.pair_force_energy(row.id, 1.2, R1, R2, ES) == (0.0, 0.0)  # apart
    # f = -dW/dr and k = df/d(delta) = -df/dr by central differences, pair and wall
    e = 1e-6
    fd_f = -(
        dispatch.pair_force_energy(row.id, r + e, R1, R2, ES)[1]
        - dispatch.pair_force_energy(row.id, r - e, R1, R2, ES)[1]
    ) / (2 * e)
    fd_k = -(dispatch.pair_force(row.id, r + e, R1, R2, ES) - dispatch.pair_force(row.id, r - e, R1, R2, ES)) / (2 * e)
    assert fd_f == pytest.approx(f, rel=1e-8) and fd_k == pytest.approx(
        dispatch.pair_stiffness(row.id, r, R1, R2, ES), rel=1e-8
    )
    fw, _ = dispatch.wall_force_energy(row.id, h, R, ES)
    fd_fw = -(
        dispatch.wall_force_energy(row.id, h + e, R, ES)[1] - dispatch.wall_force_energy(row.id, h - e, R, ES)[1]
    ) / (2 * e)
    assert fd_fw == pytest.approx(fw, rel=1e-8) and dispatch.wall_stiffness(row.id, h, R, ES) == 2 * ES * R
    # the other laws' branches are untouched by the new row
    for old in laws.REGISTRY[:-1]:
        assert dispatch.pair_force_energy(old.id, r, R1, R2, ES) == C.pair_force_energy(old.id, r, R1, R2, ES)
        assert dispatch.wall_stiffness(old.id, h, R, ES) == C.wall_stiffness(old.id, h, R, ES)


def test_a_fifth_law_is_known_to_the_python_side(linear3d):
    """check_law, max_stiffness, the inverses (contact, states, summary) and the config."""
    row, dispatch = linear3d
    assert C.check_law("linear3d", 3) == 4 and C.LAW_NAMES[4] == "linear3d"
    with pytest.raises(ValueError, match="is a 3D law"):
        C.check_law("linear3d", 2)
    assert C.max_stiffness(4, 0.25, ES, 0.1) == 2 * ES * 0.25
    f, R = 3e-3, 0.5
    delta = overlap_from_force(f, "linear3d", R, ES)
    assert dispatch.pair_force(row.id, 2 * R - delta, R, R, ES) == pytest.approx(f, rel=1e-13)
    s, hw = contact_spacing(row.id, f, ES, R)
    assert dispatch.wall_force_energy(row.id, hw, R, ES)[0] == pytest.approx(f, rel=1e-13) and s == 2 * R - delta
    assert config_errors(merged_config({"scenes": {"smoke3d": {"law": "linear3d"}}}), SCHEMA) == []
    errors = config_errors(merged_config({"scenes": {"smoke2d": {"law": "linear3d"}}}), SCHEMA)
    assert errors and "'linear3d' is a 3D contact law; give a 2D one" in errors[0]


def test_an_unknown_law_is_named_by_the_config():
    errors = config_errors(merged_config({"scenes": {"smoke3d": {"law": "linear3d"}}}), SCHEMA)
    assert errors == ["scenes.smoke3d.law: 'linear3d' is not a contact law; choose one of " + str(sorted(C.LAWS))]


def test_a_bad_row_is_refused(linear3d):
    with pytest.raises(ValueError, match="is taken"):
        laws.register(laws.ContactLaw("linear3d", 9, 3, "linear3d_testlaw"))
    with pytest.raises(ValueError, match="lacks"):
        laws.register(laws.ContactLaw("nothing3d", 9, 3, "mechtemp.dem.laws.geometry"))
    assert "nothing3d" not in C.LAWS and "linear3d" in C.LAWS
