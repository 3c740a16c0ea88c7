import math

import numpy as np

from seawatch.sim.boat import BoatModel
from seawatch.sim.closed_loop import classify_colour, run_mission
from seawatch.sim.presets import build_preset
from seawatch.sim.world import World


def test_boat_respects_turn_rate_and_speed_limits():
    b = BoatModel(0, 0, 0.0)
    yaws = []
    for _ in range(50):
        b.step(math.pi, 10.0, 0.1)
        yaws.append(b.yaw)
    assert b.u <= b.params.max_speed_mps + 1e-9
    assert np.max(np.abs(np.diff(yaws))) <= math.radians(b.params.max_turn_rate_deg_s) * 0.1 + 1e-9


def test_world_ownship_provider_overrides_path():
    w = World(build_preset("gate", 0))
    w.set_ownship_provider(lambda t: (5.0, 6.0, 0.0, 0.0, 1.0))
    s = w.ownship(1.0)
    assert s.position[0] == 5.0 and s.position[1] == 6.0 and s.speed_mps == 1.0
    w.set_ownship_provider(None)
    assert w.ownship(0.0).position[0] == 0.0


def test_colour_rules():
    assert classify_colour(np.array([[200, 20, 15]] * 5, np.uint8)) == "red"
    assert classify_colour(np.array([[10, 140, 40]] * 5, np.uint8)) == "green"
    assert classify_colour(np.array([[90, 110, 130]] * 5, np.uint8)) is None


def test_truth_missions_close_the_loop_and_summary_is_json():
    import json

    from seawatch.sim.closed_loop import summarise, summary_json

    for mission in ("gate", "obstacle-field", "circling"):
        o = run_mission(mission, 4, "truth")
        assert o.success, (mission, o.reason)
        assert o.collisions == 0
        s = json.loads(json.dumps(summary_json(summarise(mission, "truth", [o]))))
        assert s["runs"] == 1 and s["success_rate"] == 1.0 and s["seeds"] == [4]
        assert abs(s["min_clearance_m"] - o.min_clearance_m) < 1e-9 and s["runs_detail"][0]["seed"] == 4


def test_run_many_rejects_bad_arguments():
    import pytest

    from seawatch.sim.closed_loop import run_many

    with pytest.raises(ValueError, match="unknown mission"):
        run_many("regatta", [0])
    with pytest.raises(ValueError, match="perception"):
        run_many("gate", [0], "radar")
    with pytest.raises(ValueError, match="jobs"):
        run_many("gate", [0], jobs=0)


def test_gnss_error_is_a_bounded_random_walk():
    import numpy as np

    from seawatch.sim.closed_loop import GnssError

    g = GnssError(0.5, 60.0, seed=1)
    e = np.array([g.step(0.1).copy() for _ in range(20000)])
    assert np.all(np.abs(np.diff(e, axis=0)) < 0.2)  # slowly varying (step sd 0.03 m)
    assert 0.1 < float(np.std(e)) < 1.5
    assert np.all(GnssError(0.0).step(0.1) == 0.0)
