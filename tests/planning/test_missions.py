import math

import numpy as np

from seawatch.mapping import MapObservation, PerceptionMap
from seawatch.planning.missions import CirclingMission, GateMission, ObstacleFieldMission
from seawatch.sim.boat import BoatModel

LAT, LON = 21.3099, -157.8890


def _map(objs):
    m = PerceptionMap(LAT, LON)
    m.update(0, LAT, LON, math.pi / 2, [MapObservation(i + 1, (y, -x), label=label) for i, (label, x, y) in enumerate(objs)])
    m.config = m.config.model_copy(update={"in_view_miss_s": 1e6})
    return m


def _run(mission, m, steps=600):
    boat = BoatModel(0.0, 0.0, math.pi / 2)
    track = []
    for k in range(steps):
        cmd = mission.step(k * 0.1, np.array([boat.x, boat.y]), boat.yaw, m, int(k * 1e8))
        if cmd.done:
            break
        boat.step(cmd.heading_rad, cmd.speed_mps, 0.1)
        track.append((boat.x, boat.y))
    return np.array(track), cmd


def test_gate_mission_passes_between_posts():
    m = _map([("post_red", -4, 25), ("post_green", 4, 25), ("post_red", -1, 52), ("post_green", 7, 52)])
    track, cmd = _run(GateMission(), m)
    assert cmd.done
    for y, lo, hi in ((25, -4, 4), (52, -1, 7)):
        k = int(np.argmin(np.abs(track[:, 1] - y)))
        assert lo + 1.5 < track[k, 0] < hi - 1.5


def test_obstacle_field_keeps_out_of_safety_radii():
    objs = [("buoy_white", 0, 20), ("sphere_black", -6, 35), ("buoy_red", 5, 45)]
    track, cmd = _run(ObstacleFieldMission(goal=(0, 70)), _map(objs))
    assert cmd.done
    for label, x, y in objs:
        r = 5.0 if label.startswith("buoy") else 3.0
        assert np.min(np.hypot(track[:, 0] - x, track[:, 1] - y)) > r


def test_circling_goes_around_the_post():
    track, cmd = _run(CirclingMission("red", radius_m=7.0), _map([("post_red", 0, 20)]), steps=900)
    assert cmd.done
    d = np.hypot(track[-100:, 0], track[-100:, 1] - 20)
    assert np.all(np.abs(d - 7.0) < 2.5)
