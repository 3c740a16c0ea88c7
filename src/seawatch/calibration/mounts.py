"""A camera-lidar calibration in the platform config's form: a sensor's ``mount``.

The config places every sensor by its ``mount`` (:class:`seawatch.config.Mount`: ``x_m``,
``y_m``, ``z_m`` and the REP 103 ``roll_deg``, ``pitch_deg``, ``yaw_deg`` of the sensor's
body-style frame in ``base_link``; a camera's optical frame is derived from it), so the
calibrated ``T_optical_lidar`` moves one of the two sensors, the other one being the reference:

* ``solve="lidar"`` (the camera's mount is trusted): ``T_base_lidar = T_base_camera T_body_optical
  T_optical_lidar``;
* ``solve="camera"``: ``T_base_camera = T_base_lidar T_lidar_optical T_optical_body``.

:func:`mount_yaml` is the snippet to paste into a config; :func:`config_with_mount` a copy of
the config file with the sensor's mount replaced (the rest of the file as it was, comments
aside), validated.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

import yaml

from seawatch.config import Mount, SeawatchConfig, parse_config, preset_path, read_yaml
from seawatch.geometry import RigidTransform, camera_optical_from_body

__all__ = ["config_path", "config_with_mount", "mount_of", "mount_transform", "mount_yaml", "solved_mount"]

_DECIMALS = 6  # um and micro-degrees: far below what a calibration resolves


def mount_transform(mount: Mount) -> RigidTransform:
    """``T_base_sensor`` of a config mount."""
    return RigidTransform.from_euler_rpy(*mount.rpy, translation=mount.translation)


def mount_of(base_from_sensor: RigidTransform) -> Mount:
    """The config mount of ``T_base_sensor`` (angles in degrees, rounded to 1e-6)."""
    roll, pitch, yaw = base_from_sensor.rpy()
    x, y, z = (round(float(v), _DECIMALS) for v in base_from_sensor.translation)
    return Mount(x_m=x, y_m=y, z_m=z, roll_deg=round(math.degrees(roll), _DECIMALS),
                 pitch_deg=round(math.degrees(pitch), _DECIMALS), yaw_deg=round(math.degrees(yaw), _DECIMALS))


def solved_mount(config: SeawatchConfig, camera: str, lidar: str, optical_from_lidar: RigidTransform,
                 solve: Literal["lidar", "camera"] = "lidar") -> tuple[str, Mount]:
    """The sensor the calibration moves (``solve``) and its new mount (module docstring)."""
    body_from_optical = camera_optical_from_body().inverse()
    if solve == "lidar":
        base_from_optical = mount_transform(config.sensor(camera).mount) @ body_from_optical
        return lidar, mount_of(base_from_optical @ optical_from_lidar)
    if solve == "camera":
        base_from_optical = mount_transform(config.sensor(lidar).mount) @ optical_from_lidar.inverse()
        return camera, mount_of(base_from_optical @ body_from_optical.inverse())
    raise ValueError(f"solve: expected lidar or camera, got {solve!r}")


def mount_yaml(sensor: str, mount: Mount) -> str:
    """The config snippet of ``sensor``'s mount (its entry of ``sensors``)."""
    return yaml.safe_dump({"sensors": [{"name": sensor, "mount": mount.model_dump()}]}, sort_keys=False)


def config_path(path_or_preset: str | Path) -> Path:
    """The file of a config given as ``load_config`` takes it (a file, or a preset's name)."""
    path = Path(path_or_preset)
    return preset_path(str(path_or_preset)) if not path.suffix and not path.exists() else path


def config_with_mount(path_or_preset: str | Path, sensor: str, mount: Mount) -> str:
    """The YAML text of the config file with ``sensor``'s mount replaced; validated (a
    :class:`~seawatch.config.ConfigError` names what is wrong)."""
    path = config_path(path_or_preset)
    data: Any = read_yaml(path)
    entries = data.get("sensors") if isinstance(data, dict) else None
    entry = next((s for s in entries or [] if isinstance(s, dict) and s.get("name") == sensor), None)
    if entry is None:
        raise ValueError(f"{path}: no sensor named {sensor!r}")
    entry["mount"] = mount.model_dump()
    parse_config(data, f"{path} (calibrated {sensor} mount)")
    return yaml.safe_dump(data, sort_keys=False)
