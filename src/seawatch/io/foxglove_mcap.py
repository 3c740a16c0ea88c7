"""``perception.mcap``: what a run saw and made of it, as Foxglove-schema messages in one MCAP file.

Issue 8 (end-to-end), deliverable 1: a user opens the file in Foxglove (Studio or the web app)
and sees the camera images with detection boxes and the horizon drawn on them, the point
clouds, the vessel's pose, the fused tracks and the obstacle map in the 3D panel, with no
configuration, because every message uses one of Foxglove's well-known schemas
(https://docs.foxglove.dev/docs/sdk/schemas): ``foxglove.CompressedImage``,
``foxglove.CameraCalibration``, ``foxglove.PointCloud``, ``foxglove.FrameTransform``,
``foxglove.LocationFix``, ``foxglove.ImageAnnotations``, ``foxglove.SceneUpdate`` and
``foxglove.Grid``.

Encoding. Messages are JSON (``message_encoding="json"``) described by JSON Schemas
(``schema encoding="jsonschema"``) written through the ``mcap`` library, which seawatch needs
anyway; the JSON Schemas are generated below from the field lists of the Foxglove schema
reference, so the core package does not depend on ``foxglove-sdk`` (a compiled extension used
for live streaming, kept in the ``viz`` extra). Byte fields (JPEG data, packed points, grid
cells) are base64 strings, as Foxglove's JSON encoding specifies; times are
``{"sec", "nsec"}`` objects made from the integer-nanosecond stamps, which are also the MCAP
``log_time`` and ``publish_time``.

Topics (``<sensor>`` is the config's sensor name):

==================================  ==========================  =====================================
topic                               schema                      what
==================================  ==========================  =====================================
``/seawatch/<sensor>/image``        foxglove.CompressedImage    JPEG frame (PNG for 16-bit thermal)
``/seawatch/<sensor>/calibration``  foxglove.CameraCalibration  pinhole intrinsics (optional)
``/seawatch/<sensor>/detections``   foxglove.ImageAnnotations   boxes (closed polylines) + labels
``/seawatch/<sensor>/horizon``      foxglove.ImageAnnotations   the estimated horizon line
``/seawatch/<sensor>/points``       foxglove.PointCloud         x, y, z (+ intensity) float32
``/seawatch/nav/fix``               foxglove.LocationFix        GNSS position (Map panel)
``/tf``                             foxglove.FrameTransform     ``map`` -> ``base_link`` per pose
``/tf_static``                      foxglove.FrameTransform     sensor mounts
``/seawatch/tracks``                foxglove.SceneUpdate        fused obstacles: cube, velocity
                                                                arrow, id/label text
``/seawatch/map``                   foxglove.SceneUpdate        safety-radius discs of the obstacles
``/seawatch/map/grid``              foxglove.Grid               occupancy grid (0 free, 100 blocked)
==================================  ==========================  =====================================

Every ``SceneUpdate`` first deletes all entities of its topic, then adds the current ones, so
a track that disappears leaves the 3D view at the next update. Static transforms given before
any timestamped message are written at the first stamp seen (a log that started at 0 ns would
stretch Foxglove's timeline over 55 years of epoch time); later ones at the latest stamp.

The bytes are a function of the calls alone (no wall clock, no random names), so the same run
gives the same file. Bad arguments raise ``ValueError`` naming the argument and the problem.
"""

from __future__ import annotations

import base64
import json
import math
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from mcap.writer import CompressionType, Writer

from seawatch._validation import as_array, check_nonempty_str, check_stamp_ns
from seawatch.types import Obstacle

__all__ = ["PerceptionMcap", "FOXGLOVE_SCHEMAS", "foxglove_json_schema", "horizon_segment"]

# --- JSON Schemas of the Foxglove message types used here (field lists of the Foxglove schema
# reference; only the structure Foxglove needs to read the messages, descriptions kept short).


def _num(description: str = "") -> dict:
    return {"type": "number", "description": description} if description else {"type": "number"}


def _int(description: str = "", minimum: int | None = 0) -> dict:
    out: dict[str, Any] = {"type": "integer"}
    if minimum is not None:
        out["minimum"] = minimum
    if description:
        out["description"] = description
    return out


def _obj(title: str, **properties) -> dict:
    return {"title": title, "type": "object", "properties": properties}


def _arr(items: dict) -> dict:
    return {"type": "array", "items": items}


def _enum(title: str, names: Sequence[str]) -> dict:
    return {"title": title, "oneOf": [{"title": n, "const": i} for i, n in enumerate(names)]}


_TIME = {"type": "object", "title": "time",
         "properties": {"sec": _int(), "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}}
_DURATION = {"type": "object", "title": "duration",
             "properties": {"sec": _int(minimum=None),
                            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}}
_VECTOR2 = _obj("foxglove.Vector2", x=_num(), y=_num())
_VECTOR3 = _obj("foxglove.Vector3", x=_num(), y=_num(), z=_num())
_POINT2 = _obj("foxglove.Point2", x=_num("pixels"), y=_num("pixels"))
_POINT3 = _obj("foxglove.Point3", x=_num(), y=_num(), z=_num())
_QUATERNION = _obj("foxglove.Quaternion", x=_num(), y=_num(), z=_num(), w=_num())
_POSE = _obj("foxglove.Pose", position=_VECTOR3, orientation=_QUATERNION)
_COLOR = _obj("foxglove.Color", r=_num("0-1"), g=_num("0-1"), b=_num("0-1"), a=_num("0-1"))
_BYTES = {"type": "string", "contentEncoding": "base64"}
_NUMERIC_TYPE = _enum("foxglove.NumericType",
                      ["UNKNOWN", "UINT8", "INT8", "UINT16", "INT16", "UINT32", "INT32", "FLOAT32", "FLOAT64"])
_PACKED_FIELD = _obj("foxglove.PackedElementField", name={"type": "string"}, offset=_int("bytes"),
                     type=_NUMERIC_TYPE)
_KEY_VALUE = _obj("foxglove.KeyValuePair", key={"type": "string"}, value={"type": "string"})

_SCENE_ENTITY = _obj(
    "foxglove.SceneEntity",
    timestamp=_TIME, frame_id={"type": "string"}, id={"type": "string"}, lifetime=_DURATION,
    frame_locked={"type": "boolean"}, metadata=_arr(_KEY_VALUE),
    arrows=_arr(_obj("foxglove.ArrowPrimitive", pose=_POSE, shaft_length=_num(), shaft_diameter=_num(),
                     head_length=_num(), head_diameter=_num(), color=_COLOR)),
    cubes=_arr(_obj("foxglove.CubePrimitive", pose=_POSE, size=_VECTOR3, color=_COLOR)),
    spheres=_arr(_obj("foxglove.SpherePrimitive", pose=_POSE, size=_VECTOR3, color=_COLOR)),
    cylinders=_arr(_obj("foxglove.CylinderPrimitive", pose=_POSE, size=_VECTOR3, bottom_scale=_num(),
                        top_scale=_num(), color=_COLOR)),
    lines=_arr(_obj("foxglove.LinePrimitive", type=_enum("foxglove.LineType", ["LINE_STRIP", "LINE_LOOP", "LINE_LIST"]),
                    pose=_POSE, thickness=_num(), scale_invariant={"type": "boolean"}, points=_arr(_POINT3),
                    color=_COLOR, colors=_arr(_COLOR), indices=_arr(_int()))),
    triangles=_arr(_obj("foxglove.TriangleListPrimitive", pose=_POSE, points=_arr(_POINT3), color=_COLOR,
                        colors=_arr(_COLOR), indices=_arr(_int()))),
    texts=_arr(_obj("foxglove.TextPrimitive", pose=_POSE, billboard={"type": "boolean"}, font_size=_num(),
                    scale_invariant={"type": "boolean"}, color=_COLOR, text={"type": "string"})),
    models=_arr(_obj("foxglove.ModelPrimitive", pose=_POSE, scale=_VECTOR3, color=_COLOR,
                     override_color={"type": "boolean"}, url={"type": "string"}, media_type={"type": "string"},
                     data=_BYTES)),
)

FOXGLOVE_SCHEMAS: dict[str, dict] = {
    "foxglove.CompressedImage": _obj(
        "foxglove.CompressedImage", timestamp=_TIME, frame_id={"type": "string"}, data=_BYTES,
        format={"type": "string", "description": "jpeg, png, webp or avif"}),
    "foxglove.CameraCalibration": _obj(
        "foxglove.CameraCalibration", timestamp=_TIME, frame_id={"type": "string"}, width=_int("pixels"),
        height=_int("pixels"), distortion_model={"type": "string"}, D=_arr(_num()),
        K={"type": "array", "items": _num(), "minItems": 9, "maxItems": 9},
        R={"type": "array", "items": _num(), "minItems": 9, "maxItems": 9},
        P={"type": "array", "items": _num(), "minItems": 12, "maxItems": 12}),
    "foxglove.PointCloud": _obj(
        "foxglove.PointCloud", timestamp=_TIME, frame_id={"type": "string"}, pose=_POSE,
        point_stride=_int("bytes between points"), fields=_arr(_PACKED_FIELD), data=_BYTES),
    "foxglove.FrameTransform": _obj(
        "foxglove.FrameTransform", timestamp=_TIME, parent_frame_id={"type": "string"},
        child_frame_id={"type": "string"}, translation=_VECTOR3, rotation=_QUATERNION),
    "foxglove.LocationFix": _obj(
        "foxglove.LocationFix", timestamp=_TIME, frame_id={"type": "string"}, latitude=_num("degrees"),
        longitude=_num("degrees"), altitude=_num("metres"),
        position_covariance={"type": "array", "items": _num(), "minItems": 9, "maxItems": 9},
        position_covariance_type=_enum("foxglove.PositionCovarianceType",
                                       ["UNKNOWN", "APPROXIMATED", "DIAGONAL_KNOWN", "KNOWN"])),
    "foxglove.ImageAnnotations": _obj(
        "foxglove.ImageAnnotations",
        circles=_arr(_obj("foxglove.CircleAnnotation", timestamp=_TIME, position=_POINT2, diameter=_num(),
                          thickness=_num(), fill_color=_COLOR, outline_color=_COLOR)),
        points=_arr(_obj("foxglove.PointsAnnotation", timestamp=_TIME,
                         type=_enum("foxglove.PointsAnnotationType",
                                    ["UNKNOWN", "POINTS", "LINE_LOOP", "LINE_STRIP", "LINE_LIST"]),
                         points=_arr(_POINT2), outline_color=_COLOR, outline_colors=_arr(_COLOR),
                         fill_color=_COLOR, thickness=_num())),
        texts=_arr(_obj("foxglove.TextAnnotation", timestamp=_TIME, position=_POINT2, text={"type": "string"},
                        font_size=_num(), text_color=_COLOR, background_color=_COLOR))),
    "foxglove.SceneUpdate": _obj(
        "foxglove.SceneUpdate",
        deletions=_arr(_obj("foxglove.SceneEntityDeletion", timestamp=_TIME,
                            type=_enum("foxglove.SceneEntityDeletionType", ["MATCHING_ID", "ALL"]),
                            id={"type": "string"})),
        entities=_arr(_SCENE_ENTITY)),
    "foxglove.Grid": _obj(
        "foxglove.Grid", timestamp=_TIME, frame_id={"type": "string"}, pose=_POSE, column_count=_int(),
        cell_size=_VECTOR2, row_stride=_int("bytes"), cell_stride=_int("bytes"), fields=_arr(_PACKED_FIELD),
        data=_BYTES),
}


def foxglove_json_schema(name: str) -> bytes:
    """The JSON Schema (UTF-8 bytes) written for the Foxglove message type ``name``."""
    try:
        return json.dumps(FOXGLOVE_SCHEMAS[name], separators=(",", ":")).encode()
    except KeyError:
        raise ValueError(f"foxglove schema {name!r} is not one of {sorted(FOXGLOVE_SCHEMAS)}") from None


# --- helpers -------------------------------------------------------------------------------

_UINT8, _FLOAT32 = 1, 7
#: stands for the base64 ``data`` field while a message is JSON-encoded (see ``_write``)
_PAYLOAD = "@@seawatch-base64-payload@@"
_SENSOR_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}

#: RGBA (0-1) of the drawn things
DETECTION_COLOR = (1.0, 0.85, 0.1, 1.0)
HORIZON_COLOR = (0.1, 1.0, 0.4, 1.0)
TRACK_COLOR = (1.0, 0.35, 0.2, 0.85)
MAP_COLOR = (1.0, 0.1, 0.1, 0.25)


def _time(stamp_ns: int) -> dict:
    return {"sec": stamp_ns // 1_000_000_000, "nsec": stamp_ns % 1_000_000_000}


def _color(rgba: Sequence[float]) -> dict:
    r, g, b, a = (float(c) for c in rgba)
    return {"r": r, "g": g, "b": b, "a": a}


def _vec3(v) -> dict:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def _quat(q) -> dict:
    return {"x": float(q[0]), "y": float(q[1]), "z": float(q[2]), "w": float(q[3])}


def _yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


def _pose(position, yaw: float = 0.0) -> dict:
    return {"position": _vec3(position), "orientation": _quat(_yaw_quaternion(yaw))}


def _unit_quaternion(name: str, q) -> np.ndarray:
    q = as_array(name, q, (4,), np.float64)
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > 1e-6:
        raise ValueError(f"{name}: quaternion (x, y, z, w) must have unit norm, got norm {norm:.6g}")
    return q


def _sensor(name: str) -> str:
    if not isinstance(name, str) or not _SENSOR_NAME.match(name):
        raise ValueError(f"sensor: must be a name of letters, digits, '_', '.' or '-' (it becomes a topic), "
                         f"got {name!r}")
    return name


def horizon_segment(theta: float, rho: float, width: int, height: int) -> tuple[np.ndarray, np.ndarray] | None:
    """End points ``(u, v)`` of the horizon line ``-u sin(theta) + v cos(theta) = rho`` clipped
    to the image ``[0, width] x [0, height]`` (Liang-Barsky clipping), or ``None`` when the line
    misses the image."""
    direction = np.array([math.cos(theta), math.sin(theta)])
    foot = rho * np.array([-math.sin(theta), math.cos(theta)])  # the line's point nearest the origin
    t_lo, t_hi = -math.inf, math.inf
    for axis, size in ((0, width), (1, height)):
        d, p = direction[axis], foot[axis]
        if abs(d) < 1e-12:
            if p < 0 or p > size:
                return None
            continue
        t0, t1 = sorted(((0.0 - p) / d, (size - p) / d))
        t_lo, t_hi = max(t_lo, t0), min(t_hi, t1)
    if not t_lo < t_hi:
        return None
    return foot + t_lo * direction, foot + t_hi * direction


class PerceptionMcap:
    """Writes ``perception.mcap``: use as a context manager (``with PerceptionMcap(path) as log:``).

    ``compression``: ``"zstd"`` (default), ``"lz4"`` or ``"none"``; ``jpeg_quality``: 1-100 for
    :meth:`image`. ``counts`` holds the messages written per topic.
    """

    def __init__(self, path, *, compression: str = "zstd", jpeg_quality: int = 85,
                 chunk_size_bytes: int = 1 << 20):
        if compression not in _COMPRESSION:
            raise ValueError(f"compression: must be one of {sorted(_COMPRESSION)}, got {compression!r}")
        if isinstance(jpeg_quality, bool) or not isinstance(jpeg_quality, int) or not 1 <= jpeg_quality <= 100:
            raise ValueError(f"jpeg_quality: must be an integer in 1..100, got {jpeg_quality!r}")
        self.path = Path(path)
        if self.path.is_dir():
            raise ValueError(f"path: {self.path} is a directory, expected a file name")
        self.jpeg_quality = jpeg_quality
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream = self.path.open("wb")
        self._writer = Writer(self._stream, chunk_size=chunk_size_bytes, compression=_COMPRESSION[compression])
        self._writer.start(profile="", library="seawatch")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self._pending_static: list[dict] = []
        self._latest_stamp: int | None = None
        self.counts: dict[str, int] = {}
        self.closed = False

    # --- context manager -------------------------------------------------------------------

    def __enter__(self) -> PerceptionMcap:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Finish the file (summary and footer); idempotent."""
        if self.closed:
            return
        self._flush_static(self._latest_stamp or 0)
        self.closed = True
        try:
            self._writer.finish()
        finally:
            self._stream.close()

    # --- low level -------------------------------------------------------------------------

    def _write(self, topic: str, schema: str, stamp_ns: int, message: dict, payload: bytes | None = None) -> None:
        """Write ``message`` as JSON; ``payload`` (raw bytes) becomes its base64 ``data`` field,
        spliced into the text after encoding (base64 needs no JSON escaping, and running
        megabytes of it through the JSON encoder would cost more than the compression)."""
        if self.closed:
            raise ValueError(f"PerceptionMcap: {self.path} is closed")
        if schema not in self._schemas:
            self._schemas[schema] = self._writer.register_schema(
                name=schema, encoding="jsonschema", data=foxglove_json_schema(schema))
        if topic not in self._channels:
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding="json", schema_id=self._schemas[schema])
            self._sequence[topic] = 0
        if payload is not None:
            message = {**message, "data": _PAYLOAD}
        try:
            data = json.dumps(message, separators=(",", ":"), allow_nan=False).encode()
        except ValueError:
            raise ValueError(f"{topic}: message holds NaN or infinite numbers") from None
        if payload is not None:
            marker = f'"{_PAYLOAD}"'.encode()
            if data.count(marker) != 1:  # the marker text also in a string field: encode plainly
                message["data"] = base64.b64encode(payload).decode("ascii")
                data = json.dumps(message, separators=(",", ":"), allow_nan=False).encode()
            else:
                data = data.replace(marker, b'"' + base64.b64encode(payload) + b'"')
        self._writer.add_message(self._channels[topic], log_time=stamp_ns, data=data, publish_time=stamp_ns,
                                 sequence=self._sequence[topic])
        self._sequence[topic] += 1
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def _stamped(self, name: str, stamp_ns) -> int:
        stamp = check_stamp_ns(name, stamp_ns)
        self._flush_static(stamp)
        self._latest_stamp = stamp if self._latest_stamp is None else max(self._latest_stamp, stamp)
        return stamp

    def publish(self, topic: str, schema: str, stamp_ns: int, message: dict, payload: bytes | None = None) -> None:
        """A message of one of the schemas above on any topic (outputs without a method here:
        the radar PPI, the AIS targets); ``payload``: raw bytes for its base64 ``data`` field."""
        self._write(topic, schema, self._stamped(f"{topic}.stamp_ns", stamp_ns), message, payload)

    def _flush_static(self, stamp_ns: int) -> None:
        pending, self._pending_static = self._pending_static, []
        for message in pending:
            message["timestamp"] = _time(stamp_ns)
            self._write("/tf_static", "foxglove.FrameTransform", stamp_ns, message)

    # --- sensors ---------------------------------------------------------------------------

    def image(self, stamp_ns: int, sensor: str, rgb, frame_id: str) -> None:
        """A camera frame (``HxWx3 uint8`` RGB or ``HxW`` mono8) as a JPEG ``CompressedImage``;
        ``HxW uint16`` (thermal mono16) is written losslessly as a 16-bit PNG."""
        stamp = self._stamped("image.stamp_ns", stamp_ns)
        sensor = _sensor(sensor)
        check_nonempty_str("image.frame_id", frame_id)
        image = np.asarray(rgb)
        if image.ndim == 3 and image.shape[2] == 3 and image.dtype == np.uint8:
            ok, buf = cv2.imencode(".jpg", cv2.cvtColor(image, cv2.COLOR_RGB2BGR),
                                   [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
            fmt = "jpeg"
        elif image.ndim == 2 and image.dtype == np.uint8:
            ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
            fmt = "jpeg"
        elif image.ndim == 2 and image.dtype == np.uint16:
            ok, buf = cv2.imencode(".png", image)
            fmt = "png"
        else:
            raise ValueError(f"image.rgb: expected HxWx3 uint8 RGB, HxW uint8 or HxW uint16, got shape "
                             f"{image.shape} dtype {image.dtype}")
        if image.shape[0] == 0 or image.shape[1] == 0 or not ok:
            raise ValueError(f"image.rgb: cannot encode an image of shape {image.shape}")
        self._write(f"/seawatch/{sensor}/image", "foxglove.CompressedImage", stamp,
                    {"timestamp": _time(stamp), "frame_id": frame_id, "data": None, "format": fmt},
                    payload=buf.tobytes())

    def calibration(self, stamp_ns: int, sensor: str, camera_matrix, width: int, height: int, frame_id: str,
                    distortion=None) -> None:
        """Pinhole intrinsics (``3x3`` K, OpenCV ``plumb_bob`` distortion ``k1 k2 p1 p2 [k3]``) as
        ``CameraCalibration``: with it Foxglove's Image panel can draw 3D markers over the image."""
        stamp = self._stamped("calibration.stamp_ns", stamp_ns)
        sensor = _sensor(sensor)
        check_nonempty_str("calibration.frame_id", frame_id)
        k = as_array("calibration.camera_matrix", camera_matrix, (3, 3), np.float64)
        d = np.zeros(5) if distortion is None else as_array("calibration.distortion", distortion, (None,), np.float64)
        for name, value in (("width", width), ("height", height)):
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value <= 0:
                raise ValueError(f"calibration.{name}: must be a positive integer, got {value!r}")
        p = np.hstack([k, np.zeros((3, 1))])
        self._write(f"/seawatch/{sensor}/calibration", "foxglove.CameraCalibration", stamp,
                    {"timestamp": _time(stamp), "frame_id": frame_id, "width": int(width), "height": int(height),
                     "distortion_model": "plumb_bob", "D": d.tolist(), "K": k.ravel().tolist(),
                     "R": np.eye(3).ravel().tolist(), "P": p.ravel().tolist()})

    def cloud(self, stamp_ns: int, sensor: str, xyz, frame_id: str, intensity=None) -> None:
        """An ``Nx3`` point cloud (metres, in ``frame_id``) with an optional ``N`` intensity, as a
        ``PointCloud`` of packed little-endian float32 fields."""
        stamp = self._stamped("cloud.stamp_ns", stamp_ns)
        sensor = _sensor(sensor)
        check_nonempty_str("cloud.frame_id", frame_id)
        points = as_array("cloud.xyz", xyz, (None, 3), np.float64).astype("<f4")
        fields = [{"name": n, "offset": 4 * i, "type": _FLOAT32} for i, n in enumerate("xyz")]
        if intensity is not None:
            values = as_array("cloud.intensity", intensity, (len(points),), np.float64).astype("<f4")
            points = np.column_stack([points, values])
            fields.append({"name": "intensity", "offset": 12, "type": _FLOAT32})
        packed = np.ascontiguousarray(points, dtype="<f4")
        self._write(f"/seawatch/{sensor}/points", "foxglove.PointCloud", stamp,
                    {"timestamp": _time(stamp), "frame_id": frame_id, "pose": _pose((0, 0, 0)),
                     "point_stride": 4 * packed.shape[1], "fields": fields, "data": None},
                    payload=packed.tobytes())

    def location(self, stamp_ns: int, latitude_deg: float, longitude_deg: float, altitude_m: float = 0.0,
                 frame_id: str = "gnss", position_covariance=None) -> None:
        """The GNSS fix as ``LocationFix`` on ``/seawatch/nav/fix`` (Foxglove's Map panel)."""
        stamp = self._stamped("location.stamp_ns", stamp_ns)
        check_nonempty_str("location.frame_id", frame_id)
        lat, lon, alt = (float(v) for v in as_array("location", [latitude_deg, longitude_deg, altitude_m], (3,),
                                                     np.float64))
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            raise ValueError(f"location: latitude {lat} / longitude {lon} out of range (degrees)")
        cov = np.zeros(9) if position_covariance is None else as_array(
            "location.position_covariance", position_covariance, (3, 3), np.float64).ravel()
        self._write("/seawatch/nav/fix", "foxglove.LocationFix", stamp,
                    {"timestamp": _time(stamp), "frame_id": frame_id, "latitude": lat, "longitude": lon,
                     "altitude": alt, "position_covariance": cov.tolist(),
                     "position_covariance_type": 0 if position_covariance is None else 3})

    def pose(self, stamp_ns: int, translation, quaternion_xyzw, parent: str = "map",
             child: str = "base_link") -> None:
        """The vessel pose (``p_parent = R p_child + t``) as a ``FrameTransform`` on ``/tf``."""
        stamp = self._stamped("pose.stamp_ns", stamp_ns)
        self._write("/tf", "foxglove.FrameTransform", stamp,
                    self._transform(stamp, parent, child, translation, quaternion_xyzw, "pose"))

    def static_transform(self, parent: str, child: str, translation, quaternion_xyzw,
                         stamp_ns: int | None = None) -> None:
        """A fixed transform (a sensor mount, ``base_link`` -> ``<sensor frame>``) on
        ``/tf_static``; without ``stamp_ns`` it is stamped with the first (or latest) stamp."""
        message = self._transform(0, parent, child, translation, quaternion_xyzw, "static_transform")
        if stamp_ns is not None:
            stamp = self._stamped("static_transform.stamp_ns", stamp_ns)
            message["timestamp"] = _time(stamp)
            self._write("/tf_static", "foxglove.FrameTransform", stamp, message)
        elif self._latest_stamp is None:
            self._pending_static.append(message)
        else:
            message["timestamp"] = _time(self._latest_stamp)
            self._write("/tf_static", "foxglove.FrameTransform", self._latest_stamp, message)

    @staticmethod
    def _transform(stamp: int, parent: str, child: str, translation, quaternion_xyzw, what: str) -> dict:
        check_nonempty_str(f"{what}.parent", parent)
        check_nonempty_str(f"{what}.child", child)
        if parent == child:
            raise ValueError(f"{what}: parent and child frame are both {parent!r}")
        t = as_array(f"{what}.translation", translation, (3,), np.float64)
        q = _unit_quaternion(f"{what}.quaternion_xyzw", quaternion_xyzw)
        return {"timestamp": _time(stamp), "parent_frame_id": parent, "child_frame_id": child,
                "translation": _vec3(t), "rotation": _quat(q)}

    # --- what the camera chain made of a frame --------------------------------------------

    def detections(self, stamp_ns: int, sensor: str, boxes, frame_id: str,
                   color: Sequence[float] = DETECTION_COLOR) -> None:
        """Image boxes ``(u0, v0, u1, v1, label, score)`` (pixels) as ``ImageAnnotations``: each
        a closed polyline (LINE_LOOP) and a ``"label 0.87"`` text at its top-left corner. An
        empty list clears the previous frame's boxes."""
        stamp = self._stamped("detections.stamp_ns", stamp_ns)
        sensor = _sensor(sensor)
        check_nonempty_str("detections.frame_id", frame_id)
        outline, points, texts = _color(color), [], []
        for i, box in enumerate(boxes):
            if len(box) != 6:
                raise ValueError(f"detections.boxes[{i}]: expected (u0, v0, u1, v1, label, score), got {box!r}")
            u0, v0, u1, v1 = (float(x) for x in as_array(f"detections.boxes[{i}]", box[:4], (4,), np.float64))
            label, score = box[4], float(box[5])
            if not (u1 >= u0 and v1 >= v0):
                raise ValueError(f"detections.boxes[{i}]: needs u1 >= u0 and v1 >= v0, got {box[:4]!r}")
            if not math.isfinite(score):
                raise ValueError(f"detections.boxes[{i}]: score must be finite, got {score}")
            check_nonempty_str(f"detections.boxes[{i}] label", label)
            corners = [(u0, v0), (u1, v0), (u1, v1), (u0, v1)]
            points.append({"timestamp": _time(stamp), "type": 2, "thickness": 2.0, "outline_color": outline,
                           "points": [{"x": u, "y": v} for u, v in corners], "outline_colors": [],
                           "fill_color": _color((0, 0, 0, 0))})
            texts.append({"timestamp": _time(stamp), "position": {"x": u0, "y": max(0.0, v0 - 2.0)},
                          "text": f"{label} {score:.2f}", "font_size": 14.0, "text_color": outline,
                          "background_color": _color((0, 0, 0, 0.6))})
        self._write(f"/seawatch/{sensor}/detections", "foxglove.ImageAnnotations", stamp,
                    {"circles": [], "points": points, "texts": texts})

    def horizon(self, stamp_ns: int, sensor: str, theta_rho_or_none, width: int, height: int,
                frame_id: str) -> None:
        """The estimated horizon ``-u sin(theta) + v cos(theta) = rho`` as an ``ImageAnnotations``
        line clipped to the ``width x height`` image; ``None`` (no horizon found) writes an
        empty annotation with a "no horizon" text, so the last line does not linger."""
        stamp = self._stamped("horizon.stamp_ns", stamp_ns)
        sensor = _sensor(sensor)
        check_nonempty_str("horizon.frame_id", frame_id)
        for name, value in (("width", width), ("height", height)):
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value <= 0:
                raise ValueError(f"horizon.{name}: must be a positive integer, got {value!r}")
        points, texts = [], []
        segment = None
        if theta_rho_or_none is not None:
            theta, rho = (float(x) for x in as_array("horizon.theta_rho", theta_rho_or_none, (2,), np.float64))
            segment = horizon_segment(theta, rho, int(width), int(height))
        if segment is not None:
            points.append({"timestamp": _time(stamp), "type": 3, "thickness": 2.0,
                           "outline_color": _color(HORIZON_COLOR), "outline_colors": [],
                           "fill_color": _color((0, 0, 0, 0)),
                           "points": [{"x": float(p[0]), "y": float(p[1])} for p in segment]})
        else:
            why = "no horizon" if theta_rho_or_none is None else "horizon outside the image"
            texts.append({"timestamp": _time(stamp), "position": {"x": 8.0, "y": 20.0}, "text": why,
                          "font_size": 16.0, "text_color": _color(HORIZON_COLOR),
                          "background_color": _color((0, 0, 0, 0.6))})
        self._write(f"/seawatch/{sensor}/horizon", "foxglove.ImageAnnotations", stamp,
                    {"circles": [], "points": points, "texts": texts})

    # --- tracks and map --------------------------------------------------------------------

    def tracks(self, stamp_ns: int, obstacles: Sequence[Obstacle], *, arrow_seconds: float = 5.0,
               min_size_m: float = 0.5) -> None:
        """Fused obstacles as a ``SceneUpdate`` on ``/seawatch/tracks``: per obstacle a cube of
        its ``size`` (each extent at least ``min_size_m`` so that a point target stays visible)
        turned by its orientation, an arrow along its velocity as long as the distance covered
        in ``arrow_seconds``, and a text ``#id label p`` with its speed."""
        stamp = self._stamped("tracks.stamp_ns", stamp_ns)
        entities = []
        for i, ob in enumerate(obstacles):
            if not isinstance(ob, Obstacle):
                raise ValueError(f"tracks.obstacles[{i}]: expected seawatch.types.Obstacle, got {type(ob).__name__}")
            size = np.maximum(ob.size, min_size_m)
            position = ob.position
            speed = float(np.hypot(ob.velocity[0], ob.velocity[1]))
            arrows = []
            if speed > 0.05:
                course = math.atan2(ob.velocity[1], ob.velocity[0])
                length = speed * arrow_seconds
                arrows.append({"pose": _pose(position + (0, 0, 0.5 * size[2]), course), "shaft_length": 0.8 * length,
                               "shaft_diameter": 0.3, "head_length": 0.2 * length + 0.5, "head_diameter": 0.9,
                               "color": _color(TRACK_COLOR)})
            text = f"#{ob.obstacle_id} {ob.label} {ob.label_probability:.2f}\n{speed:.1f} m/s"
            entities.append({
                "timestamp": _time(stamp), "frame_id": ob.frame_id, "id": f"track/{ob.obstacle_id}",
                "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": False,
                "metadata": [{"key": "label", "value": ob.label},
                             {"key": "sources", "value": ",".join(f"{k}:{v}" for k, v in sorted(ob.source_tracks.items()))}],
                "arrows": arrows,
                "cubes": [{"pose": _pose(position, ob.orientation), "size": _vec3(size), "color": _color(TRACK_COLOR)}],
                "spheres": [], "cylinders": [], "lines": [], "triangles": [], "models": [],
                "texts": [{"pose": _pose(position + (0, 0, size[2] + 1.5)), "billboard": True, "font_size": 14.0,
                           "scale_invariant": True, "color": _color((1, 1, 1, 1)), "text": text}],
            })
        self._write("/seawatch/tracks", "foxglove.SceneUpdate", stamp,
                    {"deletions": [{"timestamp": _time(stamp), "type": 1, "id": ""}], "entities": entities})

    def obstacle_map(self, stamp_ns: int, obstacles: Sequence[Obstacle],
                     safety_radius_m: float | Mapping[str, float] | Callable[[Obstacle], float] = 5.0) -> None:
        """The perception map's no-go discs (usv-vision-lidar-fusion-wamv III.F) as a ``SceneUpdate``
        of flat cylinders on ``/seawatch/map``. ``safety_radius_m``: one radius (m) for all, a
        label -> radius mapping (falling back to its ``"obstacle"`` entry), or a function of the
        obstacle (e.g. ``lambda ob: cfg.safety_radius_m[safety_class(ob.label)]``)."""
        stamp = self._stamped("obstacle_map.stamp_ns", stamp_ns)
        entities = []
        for i, ob in enumerate(obstacles):
            if not isinstance(ob, Obstacle):
                raise ValueError(f"obstacle_map.obstacles[{i}]: expected seawatch.types.Obstacle, got "
                                 f"{type(ob).__name__}")
            radius = self._radius(safety_radius_m, ob)
            centre = (ob.position[0], ob.position[1], 0.05)
            entities.append({
                "timestamp": _time(stamp), "frame_id": ob.frame_id, "id": f"map/{ob.obstacle_id}",
                "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": False,
                "metadata": [{"key": "safety_radius_m", "value": f"{radius:.2f}"}],
                "arrows": [], "cubes": [], "spheres": [], "lines": [], "triangles": [], "texts": [], "models": [],
                "cylinders": [{"pose": _pose(centre), "size": _vec3((2 * radius, 2 * radius, 0.1)),
                               "bottom_scale": 1.0, "top_scale": 1.0, "color": _color(MAP_COLOR)}],
            })
        self._write("/seawatch/map", "foxglove.SceneUpdate", stamp,
                    {"deletions": [{"timestamp": _time(stamp), "type": 1, "id": ""}], "entities": entities})

    @staticmethod
    def _radius(spec, ob: Obstacle) -> float:
        if callable(spec):
            radius = spec(ob)
        elif isinstance(spec, Mapping):
            if ob.label in spec:
                radius = spec[ob.label]
            elif "obstacle" in spec:
                radius = spec["obstacle"]
            else:
                raise ValueError(f"obstacle_map.safety_radius_m: no radius for label {ob.label!r} "
                                 f"and no 'obstacle' fallback")
        else:
            radius = spec
        try:
            radius = float(radius)
        except (TypeError, ValueError):
            raise ValueError(f"obstacle_map.safety_radius_m: not a number for {ob.label!r}: {radius!r}") from None
        if not (math.isfinite(radius) and radius > 0):
            raise ValueError(f"obstacle_map.safety_radius_m: must be finite and > 0, got {radius} for {ob.label!r}")
        return radius

    def occupancy_grid(self, stamp_ns: int, grid, frame_id: str = "map") -> None:
        """An occupancy grid (:class:`seawatch.mapping.OccupancyGrid`, or anything with ``x0``,
        ``y0``, ``cell_size_m`` and a ``(rows north, cols east)`` bool ``blocked``) as a
        ``foxglove.Grid`` on ``/seawatch/map/grid``: one uint8 field ``occupancy``, 0 free and
        100 blocked, the grid's corner at ``(x0, y0)``."""
        stamp = self._stamped("occupancy_grid.stamp_ns", stamp_ns)
        check_nonempty_str("occupancy_grid.frame_id", frame_id)
        try:
            x0, y0, cell = float(grid.x0), float(grid.y0), float(grid.cell_size_m)
            blocked = np.asarray(grid.blocked)
        except AttributeError as exc:
            raise ValueError(f"occupancy_grid.grid: needs x0, y0, cell_size_m and blocked ({exc})") from None
        if blocked.ndim != 2 or blocked.size == 0:
            raise ValueError(f"occupancy_grid.grid.blocked: expected a non-empty 2-D array, got shape {blocked.shape}")
        if not (math.isfinite(x0) and math.isfinite(y0) and math.isfinite(cell) and cell > 0):
            raise ValueError(f"occupancy_grid.grid: x0, y0 must be finite and cell_size_m > 0, got {x0}, {y0}, {cell}")
        cells = np.where(blocked.astype(bool), 100, 0).astype(np.uint8)
        self._write("/seawatch/map/grid", "foxglove.Grid", stamp,
                    {"timestamp": _time(stamp), "frame_id": frame_id, "pose": _pose((x0, y0, 0.0)),
                     "column_count": int(cells.shape[1]), "cell_size": {"x": cell, "y": cell},
                     "row_stride": int(cells.shape[1]), "cell_stride": 1,
                     "fields": [{"name": "occupancy", "offset": 0, "type": _UINT8}], "data": None},
                    payload=cells.tobytes())
