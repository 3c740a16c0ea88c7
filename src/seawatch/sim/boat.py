"""A 3-DOF (surge, sway, yaw) boat model that follows heading and speed commands.

Kinematics in the ENU plane: ``x' = u cos(psi) - v sin(psi)``, ``y' = u sin(psi) + v cos(psi)``,
``psi' = r``. Dynamics are first-order lags, the usual low-order manoeuvring picture of a small
catamaran (Nomoto first-order steering, a surge lag and a sway that is excited by turning and
damped): ``u' = (u_cmd - u) / tau_u`` with ``|u'| <= max_accel``; ``r_cmd = K (psi_cmd - psi)``
clipped to ``+-max_turn_rate``, ``r' = (r_cmd - r) / tau_r``; ``v' = -v / tau_v - c u r`` (the
stern skids outward in a turn). Limits: speed ``[0, max_speed]``, turn rate ``max_turn_rate``.
Defaults are a WAM-V-like 16 ft catamaran (3 m/s, 30 deg/s). Not a hydrodynamic model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from seawatch.geometry.angles import wrap_angle

__all__ = ["BoatParams", "BoatModel"]


@dataclass(frozen=True)
class BoatParams:
    max_speed_mps: float = 3.0
    max_accel_mps2: float = 0.6
    max_turn_rate_deg_s: float = 30.0
    heading_gain_per_s: float = 1.2  # r_cmd = K * heading error
    surge_time_constant_s: float = 1.5
    yaw_time_constant_s: float = 0.5
    sway_time_constant_s: float = 1.0
    sway_coupling: float = 0.05
    step_s: float = 0.02


@dataclass
class BoatModel:
    x: float = 0.0
    y: float = 0.0
    yaw: float = math.pi / 2
    u: float = 0.0
    v: float = 0.0
    r: float = 0.0
    params: BoatParams = field(default_factory=BoatParams)

    @property
    def speed_mps(self) -> float:
        return math.hypot(self.u, self.v)

    @property
    def velocity_enu(self) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([self.u * c - self.v * s, self.u * s + self.v * c])

    def step(self, heading_cmd_rad: float, speed_cmd_mps: float, dt_s: float) -> None:
        """Advance ``dt_s`` under the commands (integrated at ``params.step_s``)."""
        p = self.params
        n = max(1, int(math.ceil(dt_s / p.step_s)))
        h = dt_s / n
        u_cmd = min(max(speed_cmd_mps, 0.0), p.max_speed_mps)
        rmax = math.radians(p.max_turn_rate_deg_s)
        for _ in range(n):
            err = wrap_angle(heading_cmd_rad - self.yaw)
            r_cmd = max(-rmax, min(rmax, p.heading_gain_per_s * err))
            du = max(-p.max_accel_mps2, min(p.max_accel_mps2, (u_cmd - self.u) / p.surge_time_constant_s))
            self.u = min(max(self.u + du * h, 0.0), p.max_speed_mps)
            self.r = max(-rmax, min(rmax, self.r + (r_cmd - self.r) / p.yaw_time_constant_s * h))
            self.v += (-self.v / p.sway_time_constant_s - p.sway_coupling * self.u * self.r) * h
            c, s = math.cos(self.yaw), math.sin(self.yaw)
            self.x += (self.u * c - self.v * s) * h
            self.y += (self.u * s + self.v * c) * h
            self.yaw += self.r * h
