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


def _nav_map(objs, stamp=0):
    m = PerceptionMap(LAT, LON)
    m.config = m.config.model_copy(update={"in_view_miss_s": 1e6, "confirmed_miss_s": 1e6})
    m.update(stamp, LAT, LON, math.pi / 2, [MapObservation(i + 1, (y, -x), label=label)
                                            for i, (label, x, y) in enumerate(objs)])
    return m


def test_navigator_escapes_outward_and_slows_when_inside_a_safety_radius():
    from seawatch.planning.missions import Navigator

    m = _nav_map([("buoy_white", 0.0, 20.0)])  # radius 5 + 0.8 margin
    nav = Navigator()
    pos = np.array([0.5, 16.0])  # 4 m from the buoy, heading straight at it
    cmd = nav.steer(0.0, pos, math.pi / 2, (0.0, 40.0), m, 0)
    away = np.array([pos[0] - 0.0, pos[1] - 20.0])
    away /= np.hypot(*away)
    u = np.array([math.cos(cmd.heading_rad), math.sin(cmd.heading_rad)])
    assert float(u @ away) >= nav.escape_min_outward - 1e-9
    assert cmd.speed_mps <= nav.min_speed_mps + 1e-9 and "escape" in cmd.note


def test_navigator_slows_on_a_collision_course_only():
    from seawatch.planning.missions import Navigator

    nav = Navigator(reaction_time_s=2.0, min_speed_mps=0.6)
    xy, radii = np.array([[0.0, 10.0]]), np.array([5.8])
    # heading straight at it, 4.2 m from its disc: speed <= 4.2 m / 2 s
    h, v, note = nav._obstacle_guard(np.zeros(2), math.pi / 2, 3.0, xy, radii)
    assert abs(v - 2.1) < 1e-9 and "slow" in note and h == math.pi / 2
    # 20 deg off: the ray enters the disc at 10 cos20 - sqrt(5.8^2 - (10 sin20)^2)
    a = math.radians(20)
    h, v, _ = nav._obstacle_guard(np.zeros(2), math.pi / 2 - a, 5.0, xy, radii)
    assert abs(v - (10 * math.cos(a) - math.sqrt(5.8**2 - (10 * math.sin(a)) ** 2)) / 2.0) < 1e-9
    # a course that passes it (60 deg off, abeam): not slowed; the current yaw counts too
    for heading in (math.pi / 2 - math.radians(60), 0.0):
        h, v, note = nav._obstacle_guard(np.zeros(2), heading, 3.0, xy, radii)
        assert v == 3.0 and note == ""
    h, v, note = nav._obstacle_guard(np.zeros(2), 0.0, 3.0, xy, radii, yaw=math.pi / 2)
    assert abs(v - 2.1) < 1e-9


def test_navigator_keeps_its_side_until_the_path_is_blocked():
    from seawatch.planning.missions import Navigator

    goal = (0.0, 40.0)
    m = _nav_map([("buoy_white", 0.3, 20.0)])
    nav = Navigator()
    pos = np.array([0.0, 5.0])
    nav.steer(0.0, pos, math.pi / 2, goal, m, 0)
    side = float(np.sign(np.mean(nav.plan.path[:, 0])))
    assert side != 0
    # a buoy on that side leaves a 2.4 m gap: the other side is now cheaper, but the path is
    # still free, so the navigator keeps it
    m.update(int(1e8), LAT, LON, math.pi / 2, [MapObservation(10, (15.0, -side * 14.3), label="buoy_white")])
    nav.steer(0.1, pos, math.pi / 2, goal, m, int(1e8))
    assert nav.plan.status == "kept" and np.sign(np.mean(nav.plan.path[:, 0])) == side
    # the gap closes: the path is blocked and the plan switches sides
    m.update(int(2e8), LAT, LON, math.pi / 2, [MapObservation(11, (15.0, -side * 11.0), label="buoy_white")])
    nav.steer(0.2, pos, math.pi / 2, goal, m, int(2e8))
    assert nav.plan.status != "kept" and np.sign(np.mean(nav.plan.path[:, 0])) == -side


def test_gate_exit_goal_avoids_a_buoy_behind_the_gate():
    # gate posts at x = -4 and +4, y = 25; a buoy 8 m behind the gate, 1 m to port
    m = _nav_map([("post_red", -4, 25), ("post_green", 4, 25), ("buoy_black", -1.0, 33.0)])
    g = GateMission()
    (mid, normal, width), = g.gates(m)
    along = np.array([normal[1], -normal[0]])
    goal, clear = g._exit_goal(m, mid, normal, along, width / 2, 0)
    assert clear and np.hypot(goal[0] + 1.0, goal[1] - 33.0) >= 5.0 + m.config.planning_margin_m - 1e-9
    assert 25.0 < goal[1] < 31.0 + 1e-9  # still behind the gate line, between the posts
    assert abs(goal[0]) < 4.0 - 2.3 + 1e-9
    # a buoy 3 m behind the gate centre: nothing is clear, the exit keeps the largest distance
    m = _nav_map([("post_red", -4, 25), ("post_green", 4, 25), ("buoy_black", -0.5, 28.0)])
    goal, clear = g._exit_goal(m, mid, normal, along, width / 2, 0)
    assert not clear and goal[0] > 1.0 and 25.0 < goal[1] <= 31.0 + 1e-6
    assert np.hypot(goal[0] + 0.5, goal[1] - 28.0) > 3.5  # the candidate farthest from the buoy
    # no other obstacle: the default 6 m behind the midpoint
    m = _nav_map([("post_red", -4, 25), ("post_green", 4, 25)])
    goal, clear = g._exit_goal(m, mid, normal, along, width / 2, 0)
    assert clear and np.allclose(goal, [0.0, 31.0], atol=1e-6)


def test_gate_mission_approaches_uncoloured_posts_before_finishing():
    g = GateMission()
    g.passed, g.direction = [np.array([0.0, 25.0])], np.array([0.0, 1.0])
    pos = np.array([0.0, 40.0])  # 15 m past the last gate: would be done with nothing ahead
    m = _nav_map([("post", -4.0, 62.0), ("post", 4.0, 62.0)])  # colours not read yet
    cmd = g.step(0.0, pos, math.pi / 2, m, 0)
    assert not cmd.done and "approach post" in cmd.note and cmd.speed_mps > 0
    assert cmd.waypoint is not None and cmd.waypoint[1] > pos[1]
    g2 = GateMission()
    g2.passed, g2.direction = [np.array([0.0, 25.0])], np.array([0.0, 1.0])
    assert g2.step(0.0, pos, math.pi / 2, _nav_map([("buoy_white", 30.0, 80.0)]), 0).done
