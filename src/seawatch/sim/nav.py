"""Simulated navigation sensors: IMU, GNSS (with INS attitude) and an AIS receiver.

Input: the :class:`~seawatch.sim.world.World` and the sensor's config
(:class:`~seawatch.config.ImuConfig`, :class:`~seawatch.config.GnssConfig`,
:class:`~seawatch.config.AisConfig`). Output: :class:`~seawatch.sim.sensors.SimSample` lists
of :class:`~seawatch.types.ImuSample`, :class:`~seawatch.types.NavState` and
:class:`~seawatch.types.AisSentence` with their ground truth.

* **IMU** (strapdown MEMS): orientation of the IMU frame in ENU (the world's roll, pitch, yaw
  composed with the mount) with white attitude noise (``attitude_noise_deg``, an AHRS
  output); body angular velocity (``OwnshipState.angular_velocity`` rotated into the IMU
  frame) plus white noise ``gyro_noise_rad_s`` and a slow bias; specific force
  ``f = R_world_imu^T (a - g)``, ``g = (0, 0, -9.80665)``, with ``a`` the central difference of
  the IMU point's ENU velocity (lever arm included), plus white noise ``accel_noise_m_s2`` and a
  slow bias. At rest and level an accelerometer reads +9.81 on z.
* **GNSS**: the antenna position (``world_from_sensor``) converted to latitude, longitude and
  ellipsoidal height about the world's geodetic origin with
  :class:`~seawatch.geometry.geodesy.LocalTangentPlane`, with the error model typical of
  code-phase GNSS: a first-order Gauss-Markov (random-walk-like, ``correlation_time_s``) part
  plus white noise, together ``horizontal_noise_m`` per horizontal axis and
  ``vertical_noise_m`` up (1 sigma), ``position_covariance`` filled (ENU order, m^2). Velocity
  is the antenna's ENU velocity plus white noise; attitude and body rates are the vessel's with
  INS-grade noise (a dual-antenna GNSS/INS such as the Ellipse-D of the Philos platform).
* **AIS**: for every world object with ``ais`` set, an AIVDM type 1 position report at each
  sample (``rate_hz``) and a type 5 static and voyage report every ``static_interval_s`` (and
  at the first sample), encoded with ``pyais``. Reports of different vessels are spread over
  consecutive SOTDMA slots (26.67 ms) after the sample time, so every sentence has its own
  stamp; the position comes from the vessel's own GNSS (``position_noise_m``).

Slow processes (biases, the GNSS Gauss-Markov part) are drawn once per sensor on a 1 s grid
over the scenario and interpolated, so a sample at ``t`` does not depend on which other times
were sampled; white noise comes from a per-sample generator (:func:`frame_rng`).
"""

from __future__ import annotations

import math
from datetime import UTC, datetime

import numpy as np

from seawatch.config import AisConfig, GnssConfig, ImuConfig
from seawatch.geometry.angles import wrap_angle
from seawatch.geometry.geodesy import LocalTangentPlane, yaw_enu_to_bearing
from seawatch.sim.raycast import frame_rng, sensor_base_key, sensor_velocity
from seawatch.sim.sensors import SimSample
from seawatch.types import AisSentence, ImuSample, NavState

__all__ = ["GRAVITY_M_S2", "ImuSimulator", "GnssSimulator", "AisSimulator", "nmea_checksum"]

#: standard gravity (m/s^2)
GRAVITY_M_S2 = 9.80665
_GRID_S = 1.0
_KNOTS_PER_MPS = 3600.0 / 1852.0


def nmea_checksum(sentence: str) -> str:
    """The two-hex-digit NMEA 0183 checksum (XOR of the characters between ``!``/``$`` and ``*``)."""
    body = sentence[1:sentence.index("*")] if "*" in sentence else sentence[1:]
    value = 0
    for ch in body:
        value ^= ord(ch)
    return f"{value:02X}"


def _gauss_markov(rng: np.random.Generator, n: int, dims: int, sigma, tau_s: float) -> np.ndarray:
    """A stationary first-order Gauss-Markov process on a 1 s grid, ``(n, dims)``."""
    sigma = np.broadcast_to(np.asarray(sigma, float), (dims,))
    a = math.exp(-_GRID_S / tau_s)
    out = np.empty((n, dims))
    out[0] = rng.normal(0.0, 1.0, dims) * sigma
    w = rng.normal(0.0, 1.0, (n, dims)) * sigma * math.sqrt(1 - a * a)
    for k in range(1, n):
        out[k] = a * out[k - 1] + w[k]
    return out


class _SlowProcess:
    """Slow random processes of one sensor: drawn once, interpolated at any time."""

    def __init__(self, world, base_key: int, n_extra_s: float = 3.0) -> None:
        self.n = int(math.ceil(world.duration_s + n_extra_s)) + 2
        self.grid = np.arange(self.n) * _GRID_S - _GRID_S
        self._rng = np.random.default_rng([int(base_key), 0])

    def draw(self, dims: int, sigma, tau_s: float, constant_sigma=0.0) -> np.ndarray:
        values = _gauss_markov(self._rng, self.n, dims, sigma, tau_s)
        return values + self._rng.normal(0.0, 1.0, dims) * np.broadcast_to(np.asarray(constant_sigma, float), (dims,))

    def at(self, values: np.ndarray, t: float) -> np.ndarray:
        return np.array([np.interp(t, self.grid, values[:, i]) for i in range(values.shape[1])])


def _quat_from_matrix(m: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion ``(x, y, z, w)`` of a rotation matrix (scipy's ``from_matrix`` method:
    the largest of the diagonal and the trace picks the stable formula)."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = m.tolist()
    trace = m00 + m11 + m22
    diag = (m00, m11, m22)
    best = max(range(3), key=lambda i: diag[i])
    if trace > diag[best]:  # ties: the diagonal, as argmax([m00, m11, m22, trace])
        q = [m21 - m12, m02 - m20, m10 - m01, 1.0 + trace]
    else:
        i = best
        j, k = (i + 1) % 3, (i + 2) % 3
        rows = ((m00, m01, m02), (m10, m11, m12), (m20, m21, m22))
        q = [0.0, 0.0, 0.0, 0.0]
        q[i] = 1.0 - trace + 2.0 * rows[i][i]
        q[j] = rows[j][i] + rows[i][j]
        q[k] = rows[k][i] + rows[i][k]
        q[3] = rows[k][j] - rows[j][k]
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return q[0] / n, q[1] / n, q[2] / n, q[3] / n


def _quat_from_rotvec(v) -> tuple[float, float, float, float]:
    """Quaternion ``(x, y, z, w)`` of a rotation vector (scipy's ``from_rotvec``)."""
    x, y, z = (float(c) for c in v)
    angle = math.sqrt(x * x + y * y + z * z)
    if angle <= 1e-3:  # Taylor series of sin(angle / 2) / angle
        a2 = angle * angle
        scale = 0.5 - a2 / 48.0 + a2 * a2 / 3840.0
    else:
        scale = math.sin(angle / 2.0) / angle
    return x * scale, y * scale, z * scale, math.cos(angle / 2.0)


def _quat_mul(p, q) -> tuple[float, float, float, float]:
    """Hamilton product ``p q`` of ``(x, y, z, w)`` quaternions (scipy's ``Rotation p * q``)."""
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    return (pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
            pw * qw - px * qx - py * qy - pz * qz)


class ImuSimulator:
    """A strapdown IMU (see the module docstring).

    Parameters
    ----------
    world, config: the world and an :class:`ImuConfig`.
    gyro_bias_rad_s: turn-on gyro bias (1 sigma per axis).
    gyro_bias_instability_rad_s: Gauss-Markov part of the gyro bias (1 sigma, ``bias_correlation_s``).
    accel_bias_m_s2, accel_bias_instability_m_s2: the same for the accelerometers.
    bias_correlation_s: correlation time of the bias drift.

    ``measure(t)`` returns one :class:`SimSample` with an :class:`ImuSample` (``frame_id`` the
    config's) and truth ``{"orientation_xyzw", "angular_velocity", "specific_force",
    "gyro_bias", "accel_bias"}`` (true values in the IMU frame).
    """

    def __init__(self, world, config: ImuConfig, *, gyro_bias_rad_s: float = 2e-4,
                 gyro_bias_instability_rad_s: float = 5e-5, accel_bias_m_s2: float = 5e-3,
                 accel_bias_instability_m_s2: float = 1e-3, bias_correlation_s: float = 300.0) -> None:
        if not isinstance(config, ImuConfig):
            raise ValueError(f"ImuSimulator.config: expected an ImuConfig, got {type(config).__name__}")
        self.world, self.config = world, config
        self.name, self.frame_id, self.rate_hz = config.name, config.frame_id, float(config.rate_hz)
        self._base_key = sensor_base_key(world, self.name)
        slow = _SlowProcess(world, self._base_key)
        self._slow = slow
        self._gyro_bias = slow.draw(3, gyro_bias_instability_rad_s, bias_correlation_s, gyro_bias_rad_s)
        self._accel_bias = slow.draw(3, accel_bias_instability_m_s2, bias_correlation_s, accel_bias_m_s2)
        self._r_base_imu = world.base_from_sensor(self.name).rotation.as_matrix()

    def sample_times(self) -> np.ndarray:
        return self.world.sample_times(self.rate_hz)

    def true_state(self, t: float):
        """True ``(R_world_imu, body rates in the IMU frame, specific force in the IMU frame)``."""
        own = self.world.ownship(t)
        # the closed-form R_world_base (equal to world_from_base.rotation.as_matrix() to
        # rounding, ~1e-16) without building a scipy Rotation per sample
        r_wi = own.rotation_matrix @ self._r_base_imu
        omega = self._r_base_imu.T @ own.angular_velocity
        h = 0.01  # the world's trajectory is tabulated every 20 ms: difference across it
        accel = (sensor_velocity(self.world, self.name, t + h) - sensor_velocity(self.world, self.name, t - h)) / (2 * h)
        force = r_wi.T @ (accel + np.array([0.0, 0.0, GRAVITY_M_S2]))
        return r_wi, omega, force

    def measure(self, t: float) -> list[SimSample]:
        cfg = self.config
        rng = frame_rng(self._base_key, t)
        r_wi, omega, force = self.true_state(t)
        # quaternions in closed form on Python floats instead of scipy Rotations (~0.1 ms
        # each): the same algorithms (from_matrix, from_rotvec, composition), equal to scipy's
        # results to rounding (~1e-16), far below the attitude noise
        q_true = _quat_from_matrix(r_wi)
        gyro_bias = self._slow.at(self._gyro_bias, t)
        accel_bias = self._slow.at(self._accel_bias, t)
        att_sigma = math.radians(cfg.attitude_noise_deg)
        q = np.array(_quat_mul(q_true, _quat_from_rotvec(rng.normal(0.0, att_sigma, 3))))
        q = -q if q[3] < 0 else q
        gyro = omega + gyro_bias + rng.normal(0.0, cfg.gyro_noise_rad_s, 3)
        accel = force + accel_bias + rng.normal(0.0, cfg.accel_noise_m_s2, 3)
        sample = ImuSample(
            self.world.stamp_ns(t), self.name, self.frame_id, q / np.linalg.norm(q), gyro, accel,
            orientation_covariance=np.eye(3) * max(att_sigma, 1e-9) ** 2,
            angular_velocity_covariance=np.eye(3) * max(cfg.gyro_noise_rad_s, 1e-9) ** 2,
            linear_acceleration_covariance=np.eye(3) * max(cfg.accel_noise_m_s2, 1e-9) ** 2,
        )
        q_true_xyzw = [-c for c in q_true] if q_true[3] < 0 else list(q_true)
        truth = {"orientation_xyzw": q_true_xyzw, "angular_velocity": omega.tolist(),
                 "specific_force": force.tolist(), "gyro_bias": gyro_bias.tolist(),
                 "accel_bias": accel_bias.tolist()}
        return [SimSample(sample, truth)]


def _tangent_plane(world) -> LocalTangentPlane:
    return LocalTangentPlane(world.origin_latitude_deg, world.origin_longitude_deg,
                             world.config.origin.altitude_m)


class GnssSimulator:
    """A GNSS receiver with INS attitude (see the module docstring).

    Parameters
    ----------
    world, config: the world and a :class:`GnssConfig`.
    correlation_time_s: correlation time of the slow (multipath/atmosphere) error.
    correlated_fraction: share of the error standard deviation in the slow part.
    velocity_noise_mps: white noise of the Doppler velocity (1 sigma per axis).
    attitude_noise_deg: INS roll, pitch, yaw noise (1 sigma).
    rate_noise_rad_s: INS body-rate noise (1 sigma).

    ``measure(t)`` returns one :class:`SimSample` with a :class:`NavState` (``frame_id``
    ``"map"``, the world ENU frame; the fix is the antenna's position) and truth
    ``{"frame_id", "position_enu", "base_position_enu", "latitude_deg", "longitude_deg",
    "altitude_m", "velocity_enu", "error_enu"}``.
    """

    def __init__(self, world, config: GnssConfig, *, correlation_time_s: float = 60.0,
                 correlated_fraction: float = 0.8, velocity_noise_mps: float = 0.05,
                 attitude_noise_deg: tuple[float, float, float] = (0.1, 0.1, 0.3),
                 rate_noise_rad_s: float = 1e-3) -> None:
        if not isinstance(config, GnssConfig):
            raise ValueError(f"GnssSimulator.config: expected a GnssConfig, got {type(config).__name__}")
        if not 0.0 <= correlated_fraction <= 1.0:
            raise ValueError(f"GnssSimulator.correlated_fraction: must be in [0, 1], got {correlated_fraction}")
        self.world, self.config = world, config
        self.name, self.frame_id, self.rate_hz = config.name, "map", float(config.rate_hz)
        self.sigma = np.array([config.horizontal_noise_m, config.horizontal_noise_m, config.vertical_noise_m])
        self._base_key = sensor_base_key(world, self.name)
        slow = _SlowProcess(world, self._base_key)
        self._slow = slow
        self._slow_error = slow.draw(3, self.sigma * correlated_fraction, correlation_time_s)
        self._white_sigma = self.sigma * math.sqrt(1.0 - correlated_fraction**2)
        self.velocity_noise_mps = float(velocity_noise_mps)
        self.attitude_sigma = np.radians(np.asarray(attitude_noise_deg, float))
        self.rate_noise_rad_s = float(rate_noise_rad_s)
        self.plane = _tangent_plane(world)

    def sample_times(self) -> np.ndarray:
        return self.world.sample_times(self.rate_hz)

    def antenna_position(self, t: float) -> np.ndarray:
        return np.asarray(self.world.world_from_sensor(self.name, t).translation, float)

    def measure(self, t: float) -> list[SimSample]:
        rng = frame_rng(self._base_key, t)
        true = self.antenna_position(t)
        velocity = sensor_velocity(self.world, self.name, t)
        error = self._slow.at(self._slow_error, t) + rng.normal(0.0, 1.0, 3) * self._white_sigma
        measured = true + error
        lat, lon, alt = self.plane.enu_to_geodetic(*measured)
        own = self.world.ownship(t)
        roll, pitch, yaw = np.array([own.roll, own.pitch, own.yaw]) + rng.normal(0.0, 1.0, 3) * self.attitude_sigma
        yaw = wrap_angle(yaw)
        nav = NavState(
            self.world.stamp_ns(t), self.name, self.frame_id, float(lat), float(lon), float(alt),
            roll=float(roll), pitch=float(pitch), yaw=float(yaw),
            velocity_enu=velocity + rng.normal(0.0, self.velocity_noise_mps, 3),
            angular_velocity=own.angular_velocity + rng.normal(0.0, self.rate_noise_rad_s, 3),
            position_covariance=np.diag(np.maximum(self.sigma, 1e-3) ** 2),
            attitude_covariance=np.diag(np.maximum(self.attitude_sigma, 1e-6) ** 2),
        )
        t_lat, t_lon, t_alt = self.plane.enu_to_geodetic(*true)
        truth = {"frame_id": "map", "position_enu": true.tolist(), "base_position_enu": own.position.tolist(),
                 "latitude_deg": float(t_lat), "longitude_deg": float(t_lon), "altitude_m": float(t_alt),
                 "velocity_enu": velocity.tolist(), "error_enu": error.tolist()}
        return [SimSample(nav, truth)]


#: AIS ship type codes (ITU-R M.1371 table 53) of the catalogue's AIS-carrying categories
_AIS_SHIP_TYPE = {"sailboat": 36, "ship": 70, "boat": 37, "kayak": 37}
_SLOT_S = 60.0 / 2250.0


class AisSimulator:
    """An AIS receiver hearing the world's AIS-equipped vessels (see the module docstring).

    Parameters
    ----------
    world, config: the world and an :class:`AisConfig`.
    position_noise_m: noise of each vessel's own GNSS (1 sigma per horizontal axis).
    static_interval_s: interval of the type 5 static and voyage reports.

    ``measure(t)`` returns one :class:`SimSample` per sentence, each with an
    :class:`AisSentence` (``frame_id`` the config's) and, on the first fragment of each
    report, truth ``{"mmsi", "object_id", "message_type", "latitude_deg", "longitude_deg",
    "position_enu", "sog_knots", "cog_deg", "heading_deg"}`` (true values, not the noisy ones).
    """

    def __init__(self, world, config: AisConfig, *, position_noise_m: float = 2.0,
                 static_interval_s: float = 360.0) -> None:
        if not isinstance(config, AisConfig):
            raise ValueError(f"AisSimulator.config: expected an AisConfig, got {type(config).__name__}")
        try:
            import pyais  # noqa: F401
        except ImportError as exc:  # pragma: no cover - pyais is a dependency
            raise ImportError("AisSimulator needs the pyais package (pip install pyais)") from exc
        self.world, self.config = world, config
        self.name, self.frame_id, self.rate_hz = config.name, config.frame_id, float(config.rate_hz)
        self.position_noise_m = float(position_noise_m)
        self.static_interval_s = float(static_interval_s)
        self._base_key = sensor_base_key(world, self.name)
        self.plane = _tangent_plane(world)
        self.vessels = [o for o in world.objects if o.ais]

    def sample_times(self) -> np.ndarray:
        return self.world.sample_times(self.rate_hz)

    def measure(self, t: float) -> list[SimSample]:
        from pyais import encode_dict

        rng = frame_rng(self._base_key, t)
        period = 1.0 / self.rate_hz
        out: list[SimSample] = []
        slot = 0
        epoch_s = self.world.epoch_ns * 1e-9
        for vessel in self.vessels:
            ts = t + slot * _SLOT_S
            slot += 1
            state = self.world.objects_at(ts)
            i = vessel.object_id - 1
            pos, vel, yaw = state.positions[i], state.velocities[i], float(state.yaws[i])
            noisy = pos[:2] + rng.normal(0.0, self.position_noise_m, 2)
            lat, lon, _ = self.plane.enu_to_geodetic(noisy[0], noisy[1], 0.0)
            t_lat, t_lon, _ = self.plane.enu_to_geodetic(pos[0], pos[1], 0.0)
            speed = float(np.hypot(vel[0], vel[1]))
            heading = float(np.degrees(yaw_enu_to_bearing(yaw)))
            course = float(np.degrees(yaw_enu_to_bearing(math.atan2(vel[1], vel[0])))) if speed > 0.05 else heading
            utc_second = int(math.floor(epoch_s + ts)) % 60
            report = {"type": 1, "mmsi": vessel.mmsi, "status": 0 if speed > 0.05 else 5, "turn": 0.0,
                      "speed": round(speed * _KNOTS_PER_MPS, 1), "accuracy": 1, "lon": float(lon), "lat": float(lat),
                      "course": round(course % 360.0, 1), "heading": int(round(heading)) % 360,
                      "second": utc_second, "maneuver": 0}
            truth = {"mmsi": vessel.mmsi, "object_id": vessel.object_id, "message_type": 1,
                     "latitude_deg": float(t_lat), "longitude_deg": float(t_lon), "position_enu": pos.tolist(),
                     "sog_knots": speed * _KNOTS_PER_MPS, "cog_deg": course % 360.0, "heading_deg": heading % 360.0}
            out += self._samples(encode_dict(report, talker_id="AI", sentence_type="VDM", radio_channel="A"),
                                 ts, truth)
            if math.floor(t / self.static_interval_s) != math.floor((t - period) / self.static_interval_s) or t < period:
                ts = t + slot * _SLOT_S
                slot += 1
                otype = vessel.type
                low, high = otype.bounds
                stamp_utc = datetime.fromtimestamp(self.world.stamp_ns(ts) * 1e-9, tz=UTC)
                static = {"type": 5, "mmsi": vessel.mmsi, "ais_version": 0, "imo": 0,
                          "callsign": f"SW{vessel.object_id:04d}", "shipname": vessel.name.upper()[:20],
                          "ship_type": _AIS_SHIP_TYPE.get(otype.name, 37),
                          "to_bow": int(round(max(high[0], 0))), "to_stern": int(round(max(-low[0], 0))),
                          "to_port": int(round(max(high[1], 0))), "to_starboard": int(round(max(-low[1], 0))),
                          "epfd": 1, "month": stamp_utc.month, "day": stamp_utc.day, "hour": stamp_utc.hour,
                          "minute": stamp_utc.minute, "draught": round(float(max(-low[2], 0.0)), 1),
                          "destination": "", "dte": 0}
                truth5 = {"mmsi": vessel.mmsi, "object_id": vessel.object_id, "message_type": 5,
                          "shipname": static["shipname"], "ship_type": static["ship_type"]}
                seq = slot % 10
                out += self._samples(encode_dict(static, talker_id="AI", sentence_type="VDM", radio_channel="A",
                                                 seq_id=seq), ts, truth5)
        return out

    def _samples(self, sentences: list[str], ts: float, truth: dict) -> list[SimSample]:
        stamp = self.world.stamp_ns(ts)
        # fragments of one report follow each other within the slot: 1 microsecond apart
        return [SimSample(AisSentence(stamp + 1000 * k, self.name, self.frame_id, s), truth if k == 0 else None)
                for k, s in enumerate(sentences)]
