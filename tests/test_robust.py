"""Nothing meaningless gets through: results that look fine but mean nothing are refused.

The door (mechtemp.config, through `snakemake -n` in tests/test_bad_input.py) refuses values
and combinations that would make a result meaningless; here, the engine's and the fits' own
checks (the Python API), the deposition's at-rest test, and the checks of input files against
the config that claims them.
"""

import numpy as np
import pytest

from mechtemp.dem import settling
from mechtemp.dem.deposition import PackingParams, make_packing


# ------------------------------------------------------------------ the deposit fell and settled
def test_a_deposit_is_not_at_rest_before_it_can_have_fallen():
    """With a small time step the first 500-step block ends at rest in kinetic energy (the grains
    start at rest) after a few tau: the fall goes on until the minimum fall time, so a max_time
    shorter than that fails, naming the fall time, instead of writing the squeezed gas."""
    prm = PackingParams(n_grains=80, width=(6.0,), seed=5, dt_safety=0.01, strain_free="dynamic")
    vol = 80 * settling.mean_grain_volume(2, prm.polydispersity)
    t_min = settling.min_fall_time(vol, 6.0, 2, phi_start=prm.phi_start, gravity=prm.gravity, drag=prm.drag)
    assert 400 < t_min < 700
    with pytest.raises(RuntimeError, match="minimum fall time"):
        make_packing(PackingParams(**{**prm.__dict__, "max_time": 0.5 * t_min}))


def test_the_fall_bounds():
    # 300 disks in 15 d at phi 0.35: the gas is 44.9 d high, the settled column at most 22.4 d
    vol = 300 * np.pi / 4
    assert settling.settled_height_max(vol, 15.0, 2) == pytest.approx(vol / (0.7 * 15))
    t = settling.min_fall_time(vol, 15.0, 2, phi_start=0.35, gravity=1e-4, drag=1e-3)
    assert t == pytest.approx(np.sqrt(2 * (vol / (0.35 * 15) - vol / (0.7 * 15)) / 1e-4))
    assert settling.min_fall_time(vol, 15.0, 2, phi_start=0.35, gravity=1e-4, drag=10.0) > 1e6  # drag-limited
