"""Shared camera-test scenes rendered by the simulator (WAM-V platform, own ship still)."""

from __future__ import annotations

import pytest

from seawatch.geometry.horizon import HorizonLine


def render_scene(objects, sea_state=0, t=1.0, **conditions):
    """``(image, truth, true horizon line, camera config)`` of a still own ship seeing ``objects``."""
    from seawatch.config.scenario import parse_scenario
    from seawatch.sim.camera import CameraSimulator
    from seawatch.sim.world import World

    scenario = parse_scenario({"name": "t", "platform": "wamv", "duration_s": 5.0,
                               "ownship": {"speed_mps": 0.0},
                               "conditions": {"sea_state": sea_state, **conditions}, "objects": objects})
    world = World(scenario)
    cam = world.config.sensors_of_type("camera")[0]
    image, truth = CameraSimulator(world, cam).render(t)
    line = truth["horizon"]["line"]
    return image, truth, HorizonLine(line["theta"], line["rho"]), cam


@pytest.fixture(scope="session")
def red_buoy():
    """A red buoy 20 m ahead and 3 m to port of the own ship (at the origin, heading north)."""
    return render_scene([{"type": "buoy_red", "x_m": -3.0, "y_m": 20.0}])


@pytest.fixture(scope="session")
def scene_renderer():
    """:func:`render_scene`, for tests that need a scene of their own."""
    return render_scene
