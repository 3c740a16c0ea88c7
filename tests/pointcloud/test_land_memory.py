"""The marine radar's land memory (issue 16): land is a large persistent region that stays put;
a slow ship smeared across the beam is large and persistent too, but its region moves."""

import numpy as np
import pytest

from seawatch.pointcloud.radar_detect import LandMemory

PERIOD_S = 2.5  # one revolution of the simulated radar (24 rpm)


def _patch(rng, x0: float, y0: float, length: float, width: float, n: int = 1500) -> np.ndarray:
    """World points of one revolution's detected cells over a ``length`` x ``width`` rectangle
    (x along its length), each revolution a fresh random draw (speckle)."""
    return np.column_stack([rng.uniform(x0, x0 + length, n), rng.uniform(y0, y0 + width, n)])


def _memory(**kw) -> LandMemory:
    return LandMemory(cell_m=5.0, decay=0.8, min_persistence=0.6, min_revolutions=4, min_area_m2=1500.0, **kw)


def test_ship_at_one_metre_per_second_is_never_land():
    # a ship 300 m off, smeared over 150 m of bearing (a 5 degree beam at 1.7 km), moving along
    # the smear (the worst case: its cells stay lit longest): 3000 m2, larger than min_area_m2
    rng = np.random.default_rng(7)
    memory, old = _memory(), _memory(drift_revolutions=0)
    masked, masked_old = [], []
    for k in range(20):
        cells = _patch(rng, 1.0 * PERIOD_S * k, 300.0, 150.0, 20.0)
        masked.append(memory.update(cells).mean())
        masked_old.append(old.update(cells).mean())
    assert max(masked) == 0.0
    assert min(masked_old[4:]) > 0.5  # without the drift test it is learnt as land


def test_fixed_extended_return_is_land_after_min_revolutions():
    rng = np.random.default_rng(8)
    memory = _memory()
    masked = [memory.update(_patch(rng, 0.0, 300.0, 150.0, 20.0)).mean() for _ in range(8)]
    # nothing before the 4th revolution (10 s at 2.5 s), the whole return from then on
    assert max(masked[:3]) == 0.0
    assert min(masked[3:]) > 0.95


def test_drifting_land_region_is_not_masked_until_it_settles():
    rng = np.random.default_rng(9)
    memory = _memory(max_drift_m=5.0, drift_revolutions=3)
    masked = [memory.update(_patch(rng, 4.0 * PERIOD_S * k, 300.0, 150.0, 20.0)).mean() for k in range(6)]
    masked += [memory.update(_patch(rng, 4.0 * PERIOD_S * 5, 300.0, 150.0, 20.0)).mean() for _ in range(6)]
    assert max(masked[:6]) == 0.0  # 4 m/s: 30 m per 3 revolutions
    assert masked[-1] > 0.95  # stopped for 6 revolutions: now fixed (a grounded wreck)


def test_bad_drift_parameters_are_refused():
    with pytest.raises(ValueError, match="max_drift_m"):
        LandMemory(max_drift_m=-1.0)
    with pytest.raises(ValueError, match="drift_revolutions"):
        LandMemory(drift_revolutions=-1)
