"""A checkpoint resumes only its own trajectory: the key is read from the parameter dataclasses
(every engine setting but the run control, every FIRE parameter the run uses), so a setting
added later, or FIRE parameters other than the defaults, cannot resume another trajectory's
checkpoint without a word."""

import dataclasses

import numpy as np
import pytest

from mechtemp.dem import contact as C
from mechtemp.dem.compaction import RUN_CONTROL, CompactionParams, compact, trajectory_key
from mechtemp.dem.minimize import FireParams
from mechtemp.dem.states import jammed_gas

ES = 0.5494505494505495
POS, RAD, WALLS = jammed_gas(np.random.default_rng(3), 60, 2)


def key(params=None, fire=None):
    return trajectory_key(
        POS,
        RAD,
        WALLS[0::2],
        WALLS[1::2],
        pressure=1e-3,
        law=C.PAPER2D,
        Es=ES,
        params=params or CompactionParams(),
        fire=fire,
    )


def changed(value):
    """Another valid value of a field: a bool flipped, a number moved by a few per cent."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    return value * 0.97


def test_run_control_names_fields_of_the_dataclass():
    assert set(RUN_CONTROL) <= {f.name for f in dataclasses.fields(CompactionParams)}


@pytest.mark.parametrize("name", [f.name for f in dataclasses.fields(CompactionParams)])
def test_each_engine_setting_but_run_control_is_in_the_key(name):
    base = CompactionParams()
    other = dataclasses.replace(base, **{name: changed(getattr(base, name))})
    assert (key(other) == key(base)) == (name in RUN_CONTROL)


def test_a_field_added_to_the_dataclass_changes_the_key():
    """A setting added after this test was written counts without touching trajectory_key."""
    Extended = dataclasses.make_dataclass("Extended", [("cohesion", float, 0.0)], bases=(CompactionParams,))
    assert key(Extended(cohesion=0.1)) != key(Extended(cohesion=0.0))
    assert key(Extended(cohesion=0.0)) != key(CompactionParams())  # the new field is named in the key


@pytest.mark.parametrize("name", [f.name for f in dataclasses.fields(FireParams)])
def test_fire_parameters_other_than_the_defaults_change_the_key(name):
    base = FireParams()
    other = dataclasses.replace(base, **{name: changed(getattr(base, name))})
    assert key(fire=other) != key(fire=base)
    assert key(fire=base) == key()  # the defaults are what a run without fire= uses


def test_a_checkpoint_of_other_fire_parameters_is_not_resumed(tmp_path, caplog):
    box = dict(box_lo=WALLS[0::2], box_hi=WALLS[1::2], pressure=1e-3, law=C.PAPER2D, Es=ES)
    cut = CompactionParams(max_iter=200, checkpoint_every=100, log_every=0, history_every=50)
    slow = FireParams(f_inc=1.05)
    ck = tmp_path / "ck.npz"
    first = compact(POS, RAD, params=cut, checkpoint=ck, fire=slow, **box)
    assert not first.record["converged"] and ck.exists()
    more = dataclasses.replace(cut, max_iter=300)
    other = tmp_path / "other.npz"  # a copy: the run below writes its own checkpoint there
    other.write_bytes(ck.read_bytes())
    default = compact(POS, RAD, params=more, checkpoint=other, **box)
    assert default.record["resumed_from_iteration"] == 0
    assert "made by another trajectory" in caplog.text
    same = compact(POS, RAD, params=more, checkpoint=ck, fire=slow, **box)
    assert same.record["resumed_from_iteration"] == 200
