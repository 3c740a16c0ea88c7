"""Named scenario presets, each reproducing a task from the papers, laid out at random per seed.

``gate``            RobotX gates: pairs of red and green posts to pass through (WAM-V paper Fig. 23a)
``obstacle-field``  buoys and spheres to thread (Fig. 23b)
``circling``        a goal post of a given colour to circle
``harbor``          shore and land, a pier with pillars, moored and moving boats, buoys
``crossing``        two vessels crossing ahead, one hidden behind the other for a while
``open-sea``        vessels out to 1 km, for radar and long-range camera
``floating-waste``  bottles, cans and foam boxes within 30 m (the RISFNet setting)

``build_preset(name, seed)`` returns a :class:`~seawatch.config.scenario.Scenario`; the same name
and seed always give the same scenario. The own ship starts at the origin heading north
(ENU yaw 90 degrees) unless stated otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from seawatch.config.scenario import Scenario, parse_scenario
from seawatch.sim.world import stream_rng

__all__ = ["PRESETS", "PRESET_DESCRIPTIONS", "build_preset", "preset_names"]


def _obj(type_, x, y, yaw_deg=0.0, **motion):
    spec = {"type": type_, "x_m": round(float(x), 3), "y_m": round(float(y), 3), "yaw_deg": round(float(yaw_deg), 2)}
    if motion:
        spec["motion"] = motion
    return spec


def _gate(rng: np.random.Generator) -> dict:
    objects, waypoints = [], []
    y = 0.0
    x = 0.0
    for _ in range(int(rng.integers(2, 4))):
        y += rng.uniform(22.0, 32.0)
        x += rng.uniform(-5.0, 5.0)
        width = rng.uniform(6.0, 10.0)
        # heading north: port (left) is west; red to port, green to starboard ("red right returning"
        # is reversed when leaving harbour, as in the RobotX course)
        objects.append(_obj("post_red", x - width / 2, y))
        objects.append(_obj("post_green", x + width / 2, y))
        waypoints.append([round(x, 3), round(y, 3)])
    waypoints.append([round(x, 3), round(y + 15.0, 3)])
    for _ in range(int(rng.integers(1, 4))):  # distractor buoys outside the gates
        objects.append(_obj(str(rng.choice(["buoy_white", "buoy_yellow", "buoy_black"])),
                            rng.uniform(-25, 25) + (15 if rng.random() < 0.5 else -15), rng.uniform(15, 80)))
    return {"platform": "wamv", "duration_s": 30.0,
            "ownship": {"speed_mps": 2.5, "waypoints": waypoints},
            "conditions": {"sea_state": 1}, "objects": objects}


def _obstacle_field(rng: np.random.Generator) -> dict:
    objects: list[dict] = []
    placed: list[tuple[float, float]] = []
    kinds = ["sphere_black", "buoy_white", "buoy_yellow", "buoy_red", "buoy_green", "buoy_blue"]
    while len(objects) < int(rng.integers(8, 13)):
        x, y = rng.uniform(-18, 18), rng.uniform(15, 55)
        if all(math.hypot(x - px, y - py) > 7.0 for px, py in placed):
            placed.append((x, y))
            objects.append(_obj(str(rng.choice(kinds)), x, y))
    return {"platform": "wamv", "duration_s": 30.0,
            "ownship": {"speed_mps": 2.0, "waypoints": [[0.0, 70.0]]},
            "conditions": {"sea_state": 1}, "objects": objects}


def _circling(rng: np.random.Generator) -> dict:
    colour = str(rng.choice(["red", "green", "white"]))
    cx, cy = rng.uniform(-5, 5), rng.uniform(20, 28)
    radius = 7.0
    waypoints = [[round(cx - radius, 3), round(cy - radius, 3)]]
    for k in range(13):
        a = -math.pi / 2 - math.pi / 4 - 2 * math.pi * k / 12  # clockwise around the post
        waypoints.append([round(cx + radius * math.cos(a), 3), round(cy + radius * math.sin(a), 3)])
    objects = [_obj(f"post_{colour}", cx, cy)]
    for _ in range(2):
        objects.append(_obj("buoy_white", cx + rng.uniform(-20, 20), cy + rng.uniform(10, 25)))
    return {"platform": "wamv", "duration_s": 40.0,
            "ownship": {"speed_mps": 2.0, "waypoints": waypoints, "max_turn_rate_deg_s": 25.0},
            "conditions": {"sea_state": 1}, "objects": objects}


def _harbor(rng: np.random.Generator) -> dict:
    shore_x = rng.uniform(55, 75)  # shore to starboard (east), running north
    land = [
        {"name": "east shore", "kind": "land", "height_m": float(round(rng.uniform(8, 15), 2)),
         "polygon": [[shore_x, -200], [shore_x + 400, -200], [shore_x + 400, 700], [shore_x + 10, 700],
                     [shore_x - 5, 300], [shore_x, 150]]},
        {"name": "west headland", "kind": "land", "height_m": float(round(rng.uniform(15, 30), 2)),
         "polygon": [[-700, 500], [-120, 520], [-60, 650], [-80, 900], [-700, 900]]},
    ]
    pier_y = rng.uniform(60, 90)
    land.append({"name": "pier", "kind": "pier", "height_m": 1.5,
                 "polygon": [[shore_x - 30, pier_y], [shore_x + 1, pier_y], [shore_x + 1, pier_y + 4],
                             [shore_x - 30, pier_y + 4]]})
    objects = []
    for k in range(5):  # pillars of a second, open pier (deck missing: pillars only)
        objects.append(_obj("pillar", shore_x - 8 - 5 * k, pier_y + 40))
    for k in range(int(rng.integers(2, 4))):  # moored boats along the pier
        objects.append(_obj("boat", shore_x - 6 - 8 * k, pier_y - 2.5, 180.0))
    objects.append(_obj("sailboat", shore_x - 20, pier_y + 8, 0.0))
    for k in range(3):  # channel buoys: red to port, green to starboard
        y = 30 + 45 * k + rng.uniform(-5, 5)
        objects.append(_obj("buoy_red", -12 + rng.uniform(-2, 2), y))
        objects.append(_obj("buoy_green", 18 + rng.uniform(-2, 2), y))
    # moving traffic: a boat coming down the channel, a kayak crossing, a boat leaving the pier
    objects.append(_obj("boat", rng.uniform(-8, 2), rng.uniform(150, 190), -90.0,
                        model="constant_velocity", speed_mps=float(round(rng.uniform(3, 5), 2))))
    objects.append(_obj("kayak", rng.uniform(-40, -30), rng.uniform(50, 70), 0.0,
                        model="constant_velocity", speed_mps=1.2))
    objects.append(_obj("boat", shore_x - 40, pier_y + 20, 150.0, model="turning", speed_mps=3.0,
                        turn_rate_deg_s=4.0))
    objects.append(_obj("swimmer", rng.uniform(-25, -15), rng.uniform(90, 110)))
    return {"platform": "simulated", "duration_s": 30.0,
            "ownship": {"speed_mps": 3.0, "waypoints": [[2.0, 60.0], [0.0, 160.0]]},
            "conditions": {"sea_state": 2, "weather": "cloudy"},
            "objects": objects, "land": land}


def _crossing(rng: np.random.Generator) -> dict:
    # A (near) crosses left to right at range ~80 m, B (far) right to left at ~150 m; their
    # bearings coincide at t_meet, when A hides B.
    t_meet = rng.uniform(10, 16)
    ya, yb = rng.uniform(70, 90), rng.uniform(140, 170)
    va, vb = rng.uniform(3.5, 5.0), rng.uniform(3.0, 4.5)
    own_speed = 1.5
    bearing_x = rng.uniform(-5, 5)  # where both are in line with the own ship at t_meet
    own_y = own_speed * t_meet
    xa = bearing_x * (ya - own_y) / max(yb - own_y, 1.0)
    objects = [
        _obj("boat", xa - va * t_meet, ya, 0.0, model="constant_velocity", speed_mps=float(round(va, 3))),
        _obj("ship", bearing_x + vb * t_meet, yb, 180.0, model="constant_velocity", speed_mps=float(round(vb, 3))),
    ]
    return {"platform": "simulated", "duration_s": 30.0,
            "ownship": {"speed_mps": own_speed, "waypoints": [[0.0, 200.0]]},
            "conditions": {"sea_state": 2}, "objects": objects}


def _open_sea(rng: np.random.Generator) -> dict:
    objects = []
    for _ in range(int(rng.integers(4, 8))):
        r, b = rng.uniform(200, 1000), rng.uniform(-math.pi, math.pi)
        kind = str(rng.choice(["ship", "sailboat", "boat"], p=[0.4, 0.3, 0.3]))
        objects.append(_obj(kind, r * math.sin(b), r * math.cos(b), rng.uniform(0, 360),
                            model="constant_velocity"))
    return {"platform": "simulated", "duration_s": 60.0,
            "ownship": {"speed_mps": 4.0, "waypoints": [[0.0, 1000.0]]},
            "conditions": {"sea_state": 3, "weather": "sunny"}, "objects": objects}


def _floating_waste(rng: np.random.Generator) -> dict:
    objects = []
    # RISFNet's targets are bottles; cans and foam boxes are the other common floating waste
    kinds = rng.choice(["bottle", "bottle", "can", "foam_box"], int(rng.integers(6, 14)))
    for kind in kinds:
        r, b = rng.uniform(4, 30), rng.uniform(-0.9, 0.9)
        objects.append(_obj(str(kind), r * math.sin(b), r * math.cos(b) + 5, rng.uniform(0, 360)))
    objects.append(_obj("buoy_yellow", rng.uniform(-10, 10), rng.uniform(25, 35)))
    return {"platform": "floatwaste", "duration_s": 30.0,
            "ownship": {"speed_mps": 0.8, "waypoints": [[0.0, 40.0]]},
            "conditions": {"sea_state": 1, "weather": "cloudy"}, "objects": objects}


PRESETS: dict[str, Callable[[np.random.Generator], dict]] = {
    "gate": _gate,
    "obstacle-field": _obstacle_field,
    "circling": _circling,
    "harbor": _harbor,
    "crossing": _crossing,
    "open-sea": _open_sea,
    "floating-waste": _floating_waste,
}

PRESET_DESCRIPTIONS: dict[str, str] = {
    "gate": "RobotX gates: red and green post pairs to pass through (WAM-V Fig. 23a)",
    "obstacle-field": "buoys and spheres to thread (WAM-V Fig. 23b)",
    "circling": "a coloured goal post to circle",
    "harbor": "shore, pier with pillars, moored and moving boats, channel buoys (all sensors)",
    "crossing": "two vessels crossing ahead, the far one hidden behind the near one for a while",
    "open-sea": "vessels out to 1 km for radar and long-range camera",
    "floating-waste": "bottles, cans and foam boxes within 30 m (RISFNet setting)",
}


def preset_names() -> list[str]:
    return list(PRESETS)


def build_preset(name: str, seed: int = 0, **overrides) -> Scenario:
    """The preset ``name`` laid out for ``seed``; ``overrides`` replace top-level fields."""
    try:
        maker = PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown scenario preset {name!r}; available: {', '.join(PRESETS)}") from None
    data = maker(stream_rng(seed, f"layout/{name}"))
    data.update({"name": name, "seed": int(seed), "description": PRESET_DESCRIPTIONS[name]})
    data.update(overrides)
    return parse_scenario(data, f"preset {name}")
