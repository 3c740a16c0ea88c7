"""What a recording says about itself, read before a run: camera intrinsics, sensor mounts, own ship.

A recording that seawatch did not make carries facts a preset can only guess:

* ``sensor_msgs/CameraInfo`` next to each camera: image size, intrinsics, distortion;
* ``/tf_static`` (and ``/tf``): ``base_link`` to each sensor frame (REP 105); a camera's image
  ``frame_id`` is its optical frame (z forward, x right), as ``sensor_msgs/Image`` defines it;
* which topic gives the own ship (``NavSatFix``, ``Odometry``, ``PoseStamped`` or NMEA).

:func:`survey_recording` reads the first seconds of the recording (``window_s``) for them;
:func:`apply_survey` returns the platform config with the recording's values in place of the
preset's and one line per value it replaced or could not replace, which the run prints and keeps
in ``summary.json`` (``recording``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from seawatch.config import SeawatchConfig
from seawatch.geometry.transforms import RigidTransform, camera_optical_from_body
from seawatch.io.bag.layout import BagLayout
from seawatch.io.bag.navsources import nav_source_name

__all__ = ["BASE_FRAME", "RecordingSurvey", "apply_survey", "survey_recording"]

BASE_FRAME = "base_link"

#: a recorded mount that differs from the preset's by less than this is the same mount
_SAME_M, _SAME_DEG = 0.01, 0.1

#: distortion models seawatch's pinhole camera (OpenCV k1, k2, p1, p2[, k3[, k4..k6]]) can take
_OPENCV_MODELS = ("plumb_bob", "rational_polynomial", "")


@dataclass
class RecordingSurvey:
    """What :func:`survey_recording` found (see the module docstring)."""

    path: Path
    topics: dict[str, str] = field(default_factory=dict)  # topic -> message type
    frames: dict[str, str] = field(default_factory=dict)  # sensor -> frame_id of its messages
    camera_info: dict[str, dict[str, Any]] = field(default_factory=dict)  # sensor -> CameraInfo dict
    transforms: dict[str, tuple[str, RigidTransform]] = field(default_factory=dict)  # child -> (parent, tf)
    own_ship: list[dict[str, str]] = field(default_factory=list)  # [{"topic", "type", "sensor"}]
    window_s: float = 0.0

    def base_from(self, frame: str) -> RigidTransform | None:
        """``base_link`` from ``frame`` through the recorded transforms; ``None`` without a path."""
        out = RigidTransform.identity()
        seen = set()
        while frame != BASE_FRAME:
            if frame in seen or frame not in self.transforms:
                return None
            seen.add(frame)
            parent, tf = self.transforms[frame]
            out = tf @ out
            frame = parent
        return out


def survey_recording(path, config: SeawatchConfig, topic_map: dict[str, str] | None = None,
                     window_s: float = 5.0) -> RecordingSurvey:
    """Read the first ``window_s`` seconds of ``path`` for its camera intrinsics, transforms,
    sensor frames and own-ship topics (stops earlier once every sensor of ``config`` has been
    seen, with its ``CameraInfo`` for a camera, and a second has passed)."""
    from contextlib import closing

    from seawatch.io.bag.reader import BagReader

    reader = BagReader(path, config, topic_map, truth=False, decode_images=False)
    survey = RecordingSurvey(Path(path), window_s=float(window_s))
    wanted = {s.name for s in config.sensors if s.enabled}
    cameras = {s.name for s in config.sensors if s.enabled and s.type == "camera"}
    first = None
    messages = iter(reader)
    with closing(messages):  # type: ignore[type-var]  # the reader's iterator is a generator
        for message in messages:
            stamp = message.stamp_ns
            first = stamp if first is None else min(first, stamp)
            survey.frames.setdefault(message.sensor, message.frame_id)
            if stamp - first > window_s * 1e9:
                break
            if stamp - first > 1e9 and wanted <= set(survey.frames) and cameras <= set(reader.camera_info):
                break
    survey.topics = dict(reader.topics)
    survey.camera_info = dict(reader.camera_info)
    survey.transforms = dict(reader.static_transforms)
    layout = BagLayout(config, topic_map)
    for topic, msgtype in sorted(survey.topics.items()):
        name = nav_source_name(msgtype)
        found = layout.lookup(topic)
        sensor = found[0] if found else (topic_map or {}).get(topic)
        if name is None or sensor is None or layout.sensor_type(sensor) != "gnss":
            continue
        survey.own_ship.append({"topic": topic, "type": name, "sensor": sensor})
    return survey


def apply_survey(config: SeawatchConfig, survey: RecordingSurvey) -> tuple[SeawatchConfig, list[str]]:
    """The config with the recording's intrinsics, image sizes, frames and mounts; and the
    lines that say what was taken from the recording and what stays the preset's."""
    notes: list[str] = []
    sensors = []
    for sensor in config.sensors:
        updates: dict[str, Any] = {}
        frame = survey.frames.get(sensor.name)
        if frame and frame != sensor.frame_id:
            updates["frame_id"] = frame
        if sensor.type == "camera" and sensor.name in survey.camera_info:
            updates.update(_intrinsics(sensor, survey.camera_info[sensor.name], notes))
        mount = _mount(sensor, frame or sensor.frame_id, survey, notes)
        if mount is not None:
            updates["mount"] = mount
        sensors.append(sensor.model_copy(update=updates) if updates else sensor)
    if survey.own_ship:
        notes.extend(f"own ship: {o['type']} on {o['topic']} (sensor {o['sensor']})" for o in survey.own_ship)
    else:
        offered = sorted(t for t, ty in survey.topics.items() if nav_source_name(ty))
        hint = f"; the recording has {', '.join(f'{survey.topics[t]} on {t}' for t in offered)}: " \
               f"--remap TOPIC:=GNSS_SENSOR" if offered else ""
        notes.append(f"own ship: no topic of the recording feeds a gnss sensor of the config{hint}")
    new = config.model_copy(update={"sensors": sensors})
    return type(config).model_validate(new.model_dump()), notes


def _intrinsics(sensor, info: dict[str, Any], notes: list[str]) -> dict[str, Any]:
    k = np.asarray(info["K"], float)
    width, height = int(info["width"]), int(info["height"])
    if width <= 0 or height <= 0 or not np.all(np.isfinite(k)) or k[0, 0] <= 0 or k[1, 1] <= 0:
        notes.append(f"camera {sensor.name}: CameraInfo unusable (size {width}x{height}, K {k.tolist()}); "
                     "the preset's intrinsics are used")
        return {}
    d = [float(x) for x in np.asarray(info["D"], float)]
    model = str(info.get("distortion_model", ""))
    if model not in _OPENCV_MODELS or len(d) not in (0, 4, 5, 8) or not all(math.isfinite(x) for x in d):
        notes.append(f"camera {sensor.name}: distortion model {model!r} with {len(d)} coefficients is not an "
                     "OpenCV pinhole model; the intrinsics are used without distortion")
        d = []
    if d and not any(d):
        d = []
    new = {"width": width, "height": height, "fx": float(k[0, 0]), "fy": float(k[1, 1]), "cx": float(k[0, 2]),
           "cy": float(k[1, 2]), "distortion": d}
    old = {key: getattr(sensor, key) for key in new}
    if old == new:
        return {}
    if sensor.self_mask and (width, height) != (sensor.width, sensor.height):
        sx, sy = width / sensor.width, height / sensor.height
        new["self_mask"] = [[(x * sx, y * sy) for x, y in poly] for poly in sensor.self_mask]
        notes.append(f"camera {sensor.name}: self-mask polygons scaled by {sx:.3g} x {sy:.3g} to the new size")
    notes.append(f"camera {sensor.name}: intrinsics from CameraInfo ({width}x{height}, fx {new['fx']:.1f}, "
                 f"fy {new['fy']:.1f}, cx {new['cx']:.1f}, cy {new['cy']:.1f}) replace the preset's "
                 f"({sensor.width}x{sensor.height}, fx {sensor.fx:.1f})")
    return new


def _mount(sensor, frame: str, survey: RecordingSurvey, notes: list[str]):
    if not survey.transforms:
        return None
    base_from = survey.base_from(frame)
    if base_from is None:
        notes.append(f"sensor {sensor.name}: frame {frame!r} has no transform to {BASE_FRAME} in /tf_static "
                     "or /tf; the preset's mount is used")
        return None
    if sensor.type == "camera":  # the image frame is the optical frame: the mount is the body-style link
        base_from = base_from @ camera_optical_from_body()
    x, y, z = (float(v) for v in base_from.translation)
    roll, pitch, yaw = (math.degrees(a) for a in base_from.rpy())
    old = sensor.mount
    same = (math.dist((x, y, z), old.translation) < _SAME_M
            and max(abs(math.remainder(a - b, 360.0)) for a, b in
                    zip((roll, pitch, yaw), (old.roll_deg, old.pitch_deg, old.yaw_deg), strict=True)) < _SAME_DEG)
    if same:
        return None
    notes.append(f"sensor {sensor.name}: mount from /tf ({BASE_FRAME} -> {frame}: xyz {x:.3f} {y:.3f} {z:.3f} m, "
                 f"rpy {roll:.2f} {pitch:.2f} {yaw:.2f} deg) replaces the preset's")
    return old.model_copy(update={"x_m": x, "y_m": y, "z_m": z, "roll_deg": roll, "pitch_deg": pitch,
                                  "yaw_deg": yaw})
