"""ROS 2 message definitions and conversions between seawatch messages and ROS messages.

Both directions live here so that the simulator's recorder (``sim/recorder.py``, which imports
this module; nothing here imports the simulator) and the bag reader (``seawatch.io.bag``) share
one definition of every mapping. (De)serialisation uses the
`rosbags` typestore (``Stores.ROS2_HUMBLE``) extended with the two custom types below;
:func:`typestore` returns it.

Mappings (seawatch -> ROS 2 -> seawatch):

=====================  ===========================================  ===========================
seawatch               ROS 2 message                                notes
=====================  ===========================================  ===========================
``CameraFrame``        ``sensor_msgs/msg/CompressedImage``          rgb8/mono8: JPEG (format
                                                                    ``jpeg``), mono16: PNG
                                                                    (``png``); RGB <-> BGR at
                                                                    this edge
camera config          ``sensor_msgs/msg/CameraInfo``               K, D (``plumb_bob`` for 0/4/5
                                                                    coefficients,
                                                                    ``rational_polynomial`` for
                                                                    8), R = I, P = [K | 0]
``PointCloud``         ``sensor_msgs/msg/PointCloud2``              x, y, z float32 + every field
                                                                    (see ``POINTFIELD_TYPES``)
``RadarSweep``         ``seawatch_msgs/msg/RadarSweep`` (custom)    see ``RADAR_SWEEP_MSG``
``ImuSample``          ``sensor_msgs/msg/Imu``                      covariances row-major
``NavState``           ``sensor_msgs/msg/NavSatFix`` +              twist.linear = ENU velocity,
                       ``geometry_msgs/msg/TwistStamped``           twist.angular = body rates;
                                                                    attitude comes from the IMU
``AisSentence``        ``nmea_msgs/msg/Sentence`` (defined here,    header + ``string sentence``
                       as in the ROS ``nmea_msgs`` package)
ground truth           ``std_msgs/msg/String`` (JSON)
truth masks            ``sensor_msgs/msg/CompressedImage`` (PNG)    ``png``; signed 16-bit masks
                                                                    as ``png; int16``
=====================  ===========================================  ===========================

The custom marine-radar message ``seawatch_msgs/msg/RadarSweep`` (text in
:data:`RADAR_SWEEP_MSG`)::

    std_msgs/Header header        # stamp: the sweep's time; frame_id: the radar frame
    float64[] azimuths            # rad, counter-clockwise from the frame's x axis, one per spoke
    int64[] spoke_time_offsets    # ns, each spoke's measurement time minus header.stamp
    float64 range_resolution      # m per range cell
    float64 range_start           # m, near edge of cell 0
    uint32 rows                   # number of spokes
    uint32 cols                   # number of range cells per spoke
    uint8[] intensities           # rows x cols echo strength 0-255, row-major (spoke by spoke)
    float32[] intensities_float   # used instead of intensities for radars with > 8-bit output

Exactly one of ``intensities`` and ``intensities_float`` holds ``rows * cols`` values, the
other is empty. Azimuths are float64 (not float32) so that a sweep survives a round trip
bit-exactly.

Point-field types: PointCloud2 has no 64-bit integers, so ``int64``/``uint64`` fields are
written as ``INT32``/``UINT32`` when their values fit (the usual case: ids, rings) and as
``FLOAT64`` otherwise; ``bool`` becomes ``UINT8`` and ``float16`` ``FLOAT32``. Values survive,
the dtype may narrow.
"""

from __future__ import annotations

import functools
import struct
from typing import Any, Literal

import cv2
import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from seawatch.config import CameraConfig
from seawatch.geometry.transforms import RigidTransform
from seawatch.types import (
    AisSentence,
    CameraFrame,
    ImageEncoding,
    ImuSample,
    NavState,
    PointCloud,
    RadarSweep,
)

__all__ = [
    "RADAR_SWEEP_TYPE",
    "RADAR_SWEEP_MSG",
    "SENTENCE_TYPE",
    "SENTENCE_MSG",
    "POINTFIELD_TYPES",
    "typestore",
    "message_definition",
    "stamp_to_ros",
    "stamp_from_ros",
    "camera_frame_to_ros",
    "camera_info_to_ros",
    "camera_info_from_ros",
    "image_from_ros",
    "pointcloud_to_ros",
    "pointcloud_arrays_from_ros",
    "radar_sweep_to_ros",
    "radar_sweep_from_ros",
    "imu_to_ros",
    "imu_from_ros",
    "navsatfix_to_ros",
    "twist_to_ros",
    "navstate_from_ros",
    "sentence_to_ros",
    "string_to_ros",
    "transform_to_ros",
    "tf_message_to_ros",
    "mask_to_ros",
    "mask_from_ros",
]

RADAR_SWEEP_TYPE = "seawatch_msgs/msg/RadarSweep"
RADAR_SWEEP_MSG = """\
# One revolution (or sector) of a rotating marine radar as polar spokes (seawatch).
# header.stamp: the sweep's time; header.frame_id: the radar frame (REP 103).
std_msgs/Header header
# Spoke angles in radians, counter-clockwise from the frame's x axis, one per spoke (row).
float64[] azimuths
# Measurement time of each spoke in nanoseconds, relative to header.stamp.
int64[] spoke_time_offsets
# Size of one range cell (m) and range of the near edge of cell 0 (m).
float64 range_resolution
float64 range_start
# Shape of the intensity matrix: rows = spokes, cols = range cells.
uint32 rows
uint32 cols
# Echo strength 0-255, rows x cols, row-major (spoke after spoke).
uint8[] intensities
# Echo strength for radars reporting more than 8 bits; exactly one of the two arrays is filled.
float32[] intensities_float
"""

SENTENCE_TYPE = "nmea_msgs/msg/Sentence"
SENTENCE_MSG = """\
# A single NMEA 0183 sentence (as the ROS nmea_msgs package defines it).
std_msgs/Header header
string sentence
"""

#: numpy dtype -> sensor_msgs/PointField datatype
POINTFIELD_TYPES: dict[np.dtype, int] = {
    np.dtype(np.int8): 1,
    np.dtype(np.uint8): 2,
    np.dtype(np.int16): 3,
    np.dtype(np.uint16): 4,
    np.dtype(np.int32): 5,
    np.dtype(np.uint32): 6,
    np.dtype(np.float32): 7,
    np.dtype(np.float64): 8,
}
_POINTFIELD_DTYPES = {v: k for k, v in POINTFIELD_TYPES.items()}

_PLUMB_BOB = "plumb_bob"
_RATIONAL = "rational_polynomial"


@functools.cache
def typestore() -> Typestore:
    """The ROS 2 Humble typestore plus ``seawatch_msgs/msg/RadarSweep`` and ``nmea_msgs/msg/Sentence``."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    types.update(get_types_from_msg(RADAR_SWEEP_MSG, RADAR_SWEEP_TYPE))
    types.update(get_types_from_msg(SENTENCE_MSG, SENTENCE_TYPE))
    store.register(types)
    return store


@functools.cache
def message_definition(typename: str) -> str:
    """The ``ros2msg`` schema text of ``typename`` with its dependencies appended, each after a
    line of 80 ``=`` and ``MSG: pkg/Type``, as ``ros2 bag`` writes MCAP schemas."""
    return typestore().generate_msgdef(typename, ros_version=2)[0]


def _t(name: str):
    return typestore().types[name]


# -- fast CDR for the most frequent messages -----------------------------------------------------
# Little-endian CDR written with struct, byte-identical to rosbags' ``serialize_cdr`` (tested):
# the 100 Hz IMU and the truth strings are most of the messages, and rosbags' generic path
# costs ~20 us a message.
_CDR_LE = b"\x00\x01\x00\x00"
_PAD = (b"", b"\x00", b"\x00" * 2, b"\x00" * 3, b"\x00" * 4, b"\x00" * 5, b"\x00" * 6, b"\x00" * 7)
_IMU_DOUBLES = struct.Struct("<4d9d3d9d3d9d")


def _cdr_string_field(text: str) -> bytes:
    raw = text.encode()
    return struct.pack("<I", len(raw) + 1) + raw + b"\x00"


def _cdr_string(msg) -> bytes:
    return _CDR_LE + _cdr_string_field(msg.data)


def _cdr_imu(msg) -> bytes:
    h = msg.header
    head = struct.pack("<iI", h.stamp.sec, h.stamp.nanosec) + _cdr_string_field(h.frame_id)
    q, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    body = _IMU_DOUBLES.pack(q.x, q.y, q.z, q.w, *msg.orientation_covariance.tolist(), w.x, w.y, w.z,
                             *msg.angular_velocity_covariance.tolist(), a.x, a.y, a.z,
                             *msg.linear_acceleration_covariance.tolist())
    return _CDR_LE + head + _PAD[-len(head) % 8] + body


_FAST_CDR = {"std_msgs/msg/String": _cdr_string, "sensor_msgs/msg/Imu": _cdr_imu}


def serialize_cdr(message, typename: str) -> bytes:
    """CDR bytes of ``message`` (a typestore message of ``typename``), as rosbags'
    ``typestore().serialize_cdr`` gives them (a struct fast path for String and Imu)."""
    fast = _FAST_CDR.get(typename)
    if fast is not None and type(message) is _t(typename):
        return fast(message)
    return bytes(typestore().serialize_cdr(message, typename))


# -- time and header ---------------------------------------------------------------------------


def stamp_to_ros(stamp_ns: int):
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return _t("builtin_interfaces/msg/Time")(sec=sec, nanosec=nanosec)


def stamp_from_ros(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _header(stamp_ns: int, frame_id: str):
    return _t("std_msgs/msg/Header")(stamp=stamp_to_ros(stamp_ns), frame_id=frame_id)


def _vec3(values):
    x, y, z = (float(v) for v in values)
    return _t("geometry_msgs/msg/Vector3")(x=x, y=y, z=z)


def _quat(xyzw):
    x, y, z, w = (float(v) for v in xyzw)
    return _t("geometry_msgs/msg/Quaternion")(x=x, y=y, z=z, w=w)


def _cov9(matrix) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(matrix, np.float64).reshape(9))


# -- camera ------------------------------------------------------------------------------------


def _encode(image: np.ndarray, ext: str, params: list[int]) -> np.ndarray:
    ok, buf = cv2.imencode(ext, image, params)
    if not ok:
        raise ValueError(f"OpenCV could not encode a {image.dtype} {image.shape} image as {ext}")
    return np.ascontiguousarray(buf.reshape(-1), np.uint8)


def camera_frame_to_ros(frame: CameraFrame, jpeg_quality: int = 90):
    """``CameraFrame`` -> ``sensor_msgs/msg/CompressedImage`` (JPEG, or PNG for mono16)."""
    if frame.encoding == "rgb8":
        data = _encode(cv2.cvtColor(np.asarray(frame.image), cv2.COLOR_RGB2BGR), ".jpg",
                       [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        fmt = "jpeg"
    elif frame.encoding == "mono8":
        data = _encode(np.asarray(frame.image), ".jpg", [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        fmt = "jpeg"
    else:  # mono16: JPEG has no 16-bit mode
        data = _encode(np.asarray(frame.image), ".png", [cv2.IMWRITE_PNG_COMPRESSION, 3])
        fmt = "png"
    return _t("sensor_msgs/msg/CompressedImage")(
        header=_header(frame.stamp_ns, frame.frame_id), format=fmt, data=data
    )


def image_from_ros(msg, typename: str) -> tuple[np.ndarray, ImageEncoding]:
    """Decode a ``CompressedImage`` or raw ``Image`` into ``(image, encoding)`` with RGB order.

    Raises ``ValueError`` for data that does not decode (a corrupt JPEG) or an unsupported
    raw encoding.
    """
    if typename.endswith("CompressedImage"):
        buf = np.frombuffer(memoryview(msg.data), np.uint8)
        image = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED) if buf.size else None
        if image is None:
            raise ValueError(f"undecodable {msg.format!r} image data ({buf.size} bytes)")
        return _from_cv(image)
    height, width, encoding = int(msg.height), int(msg.width), str(msg.encoding).lower()
    raw = np.frombuffer(memoryview(msg.data), np.uint8)
    big = bool(msg.is_bigendian)
    layouts = {"rgb8": (3, "u1"), "bgr8": (3, "u1"), "rgba8": (4, "u1"), "bgra8": (4, "u1"),
               "mono8": (1, "u1"), "8uc1": (1, "u1"), "mono16": (1, "u2"), "16uc1": (1, "u2")}
    if encoding not in layouts:
        raise ValueError(f"unsupported raw image encoding {msg.encoding!r}")
    channels, kind = layouts[encoding]
    dtype = np.dtype(kind).newbyteorder(">" if big else "<")
    row = int(msg.step)
    need = width * channels * dtype.itemsize
    if row < need or raw.size < row * height:
        raise ValueError(f"raw image data too short for {width}x{height} {encoding}")
    rows = raw[: row * height].reshape(height, row)[:, :need]
    image = np.ascontiguousarray(rows).view(dtype).reshape(height, width, channels).astype(dtype.newbyteorder("="))
    if channels == 1:
        image = image[:, :, 0]
        return image, "mono8" if image.dtype == np.uint8 else "mono16"
    if encoding.startswith("bgr"):
        image = image[:, :, 2::-1] if channels == 4 else image[:, :, ::-1]
    else:
        image = image[:, :, :3]
    return np.ascontiguousarray(image), "rgb8"


def _from_cv(image: np.ndarray) -> tuple[np.ndarray, ImageEncoding]:
    if image.ndim == 2:
        if image.dtype == np.uint8:
            return image, "mono8"
        if image.dtype == np.uint16:
            return image, "mono16"
        raise ValueError(f"unsupported decoded image dtype {image.dtype}")
    if image.dtype != np.uint8:
        image = (image >> 8).astype(np.uint8) if image.dtype == np.uint16 else image.astype(np.uint8)
    code = cv2.COLOR_BGRA2RGB if image.shape[2] == 4 else cv2.COLOR_BGR2RGB
    return cv2.cvtColor(image, code), "rgb8"


def camera_info_to_ros(camera: CameraConfig, stamp_ns: int, frame_id: str):
    """``sensor_msgs/msg/CameraInfo`` of a configured camera (no rectification: R = I)."""
    k = np.array([camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0])
    coeffs = list(camera.distortion)
    if len(coeffs) == 8:
        model = _RATIONAL
    else:
        model = _PLUMB_BOB
        coeffs = (coeffs + [0.0] * 5)[:5]
    p = np.array([camera.fx, 0.0, camera.cx, 0.0, 0.0, camera.fy, camera.cy, 0.0, 0.0, 0.0, 1.0, 0.0])
    return _t("sensor_msgs/msg/CameraInfo")(
        header=_header(stamp_ns, frame_id),
        height=int(camera.height),
        width=int(camera.width),
        distortion_model=model,
        d=np.asarray(coeffs, np.float64),
        k=k,
        r=np.eye(3).reshape(9),
        p=p,
        binning_x=0,
        binning_y=0,
        roi=_t("sensor_msgs/msg/RegionOfInterest")(
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
        ),
    )


def camera_info_from_ros(msg) -> dict[str, Any]:
    """A ``CameraInfo`` as a plain dict: width, height, K (3x3), D, P (3x4), distortion model.
    ROS 1 spells the matrices ``K``, ``D``, ``P``; ROS 2 ``k``, ``d``, ``p``."""

    def matrix(name: str) -> np.ndarray:
        return np.asarray(getattr(msg, name, None) if hasattr(msg, name) else getattr(msg, name.upper()),
                          np.float64)

    return {
        "frame_id": msg.header.frame_id,
        "width": int(msg.width),
        "height": int(msg.height),
        "K": matrix("k").reshape(3, 3),
        "D": matrix("d").copy(),
        "P": matrix("p").reshape(3, 4),
        "distortion_model": str(msg.distortion_model),
    }


# -- point clouds ------------------------------------------------------------------------------


def _field_array(name: str, values: np.ndarray) -> np.ndarray:
    arr = np.asarray(values)
    if arr.dtype == np.bool_:
        return arr.astype(np.uint8)
    if arr.dtype == np.float16:
        return arr.astype(np.float32)
    if arr.dtype in (np.dtype(np.int64), np.dtype(np.uint64)):
        small = np.int32 if arr.dtype == np.int64 else np.uint32
        info = np.iinfo(small)
        if arr.size == 0 or (arr.min() >= info.min and arr.max() <= info.max):
            return arr.astype(small)
        return arr.astype(np.float64)
    if arr.dtype not in POINTFIELD_TYPES:
        raise ValueError(f"PointCloud.fields[{name!r}]: dtype {arr.dtype} has no PointField type")
    return arr


def pointcloud_to_ros(cloud: PointCloud):
    """``PointCloud`` -> ``sensor_msgs/msg/PointCloud2`` (unorganised, little-endian, dense)."""
    columns: list[tuple[str, np.ndarray]] = [
        ("x", cloud.xyz[:, 0]), ("y", cloud.xyz[:, 1]), ("z", cloud.xyz[:, 2])
    ]
    for name, values in cloud.fields.items():
        if name in ("x", "y", "z"):
            raise ValueError(f"PointCloud.fields[{name!r}]: clashes with a coordinate")
        columns.append((name, _field_array(name, values)))
    offsets, offset = [], 0
    for _, arr in columns:
        offsets.append(offset)
        offset += arr.dtype.itemsize
    dtype = np.dtype({
        "names": [n for n, _ in columns],
        "formats": [a.dtype.newbyteorder("<") for _, a in columns],
        "offsets": offsets,
        "itemsize": offset,
    })
    n = len(cloud)
    packed = np.zeros(n, dtype)
    for name, arr in columns:
        packed[name] = arr
    point_field = _t("sensor_msgs/msg/PointField")
    fields = [
        point_field(name=name, offset=off, datatype=POINTFIELD_TYPES[arr.dtype], count=1)
        for (name, arr), off in zip(columns, offsets, strict=True)
    ]
    return _t("sensor_msgs/msg/PointCloud2")(
        header=_header(cloud.stamp_ns, cloud.frame_id),
        height=1,
        width=n,
        fields=fields,
        is_bigendian=False,
        point_step=offset,
        row_step=offset * n,
        data=packed.view(np.uint8).reshape(-1) if n else np.zeros(0, np.uint8),
        is_dense=True,
    )


def pointcloud_arrays_from_ros(msg) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``PointCloud2`` -> ``(xyz float32 (N, 3) possibly with NaN, fields)``.

    Handles organised clouds (height > 1), row padding, big-endian data and fields with
    ``count > 1`` (split into ``name_0``, ``name_1``...). Raises ``ValueError`` when x, y or z
    is missing or the data is shorter than the declared size.
    """
    order: Literal[">", "<"] = ">" if msg.is_bigendian else "<"
    names, formats, offsets = [], [], []
    for f in msg.fields:
        if f.datatype not in _POINTFIELD_DTYPES or not f.name or f.name in names:
            continue
        base = _POINTFIELD_DTYPES[f.datatype].newbyteorder(order)
        count = max(int(f.count), 1)
        if int(f.offset) + count * base.itemsize > int(msg.point_step):  # a damaged field, not 2**32 names
            raise ValueError(f"PointCloud2 field {f.name!r}: offset {f.offset} + count {f.count} x "
                             f"{base.itemsize} bytes runs past point_step {msg.point_step}")
        if count == 1:
            names.append(f.name)
            formats.append(base)
            offsets.append(int(f.offset))
        else:
            for i in range(count):
                names.append(f"{f.name}_{i}")
                formats.append(base)
                offsets.append(int(f.offset) + i * base.itemsize)
    missing = [c for c in ("x", "y", "z") if c not in names]
    if missing:
        raise ValueError(f"PointCloud2 has no {'/'.join(missing)} field")
    step, width, height = int(msg.point_step), int(msg.width), int(msg.height)
    dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": step})
    raw = np.frombuffer(memoryview(msg.data), np.uint8)
    row_step = int(msg.row_step) if height > 1 else step * width
    if row_step < step * width or raw.size < row_step * (height - 1) + step * width:
        raise ValueError(f"PointCloud2 data has {raw.size} bytes, too few for {width}x{height} points")
    if height > 1 and row_step != step * width:
        rows = [raw[r * row_step: r * row_step + step * width] for r in range(height)]
        raw = np.concatenate(rows)
    points = raw[: step * width * height].view(dtype)
    xyz = np.column_stack([points["x"], points["y"], points["z"]]).astype(np.float32)
    fields = {
        n: points[n].astype(points[n].dtype.newbyteorder("="))
        for n in names if n not in ("x", "y", "z")
    }
    return xyz, fields


# -- marine radar ------------------------------------------------------------------------------


def radar_sweep_to_ros(sweep: RadarSweep):
    rows, cols = sweep.intensities.shape
    inten = np.asarray(sweep.intensities)
    as_bytes = inten.dtype == np.uint8
    return _t(RADAR_SWEEP_TYPE)(
        header=_header(sweep.stamp_ns, sweep.frame_id),
        azimuths=np.ascontiguousarray(sweep.azimuths, np.float64),
        spoke_time_offsets=np.ascontiguousarray(np.asarray(sweep.spoke_stamps_ns, np.int64) - sweep.stamp_ns),
        range_resolution=float(sweep.range_resolution_m),
        range_start=float(sweep.range_start_m),
        rows=int(rows),
        cols=int(cols),
        intensities=np.ascontiguousarray(inten.reshape(-1)) if as_bytes else np.zeros(0, np.uint8),
        intensities_float=np.zeros(0, np.float32) if as_bytes else np.ascontiguousarray(inten.reshape(-1), np.float32),
    )


def radar_sweep_from_ros(msg, sensor: str) -> RadarSweep:
    rows, cols = int(msg.rows), int(msg.cols)
    values = np.asarray(msg.intensities) if len(msg.intensities) else np.asarray(msg.intensities_float)
    if values.size != rows * cols:
        raise ValueError(f"RadarSweep: {values.size} intensities for a {rows}x{cols} sweep")
    stamp = stamp_from_ros(msg.header.stamp)
    return RadarSweep(
        stamp_ns=stamp,
        sensor=sensor,
        frame_id=msg.header.frame_id,
        azimuths=np.asarray(msg.azimuths, np.float64).copy(),
        intensities=values.reshape(rows, cols).copy(),
        range_resolution_m=float(msg.range_resolution),
        spoke_stamps_ns=np.asarray(msg.spoke_time_offsets, np.int64) + stamp,
        range_start_m=float(msg.range_start),
    )


# -- navigation --------------------------------------------------------------------------------


def imu_to_ros(sample: ImuSample):
    return _t("sensor_msgs/msg/Imu")(
        header=_header(sample.stamp_ns, sample.frame_id),
        orientation=_quat(sample.orientation_xyzw),
        orientation_covariance=_cov9(sample.orientation_covariance),
        angular_velocity=_vec3(sample.angular_velocity),
        angular_velocity_covariance=_cov9(sample.angular_velocity_covariance),
        linear_acceleration=_vec3(sample.linear_acceleration),
        linear_acceleration_covariance=_cov9(sample.linear_acceleration_covariance),
    )


def imu_from_ros(msg, sensor: str) -> ImuSample:
    q = msg.orientation
    quat = np.array([q.x, q.y, q.z, q.w], np.float64)
    norm = float(np.linalg.norm(quat))
    # ROS: a zero quaternion (or covariance[0] = -1) means "no orientation estimate"
    if norm < 1e-9:
        quat = np.array([0.0, 0.0, 0.0, 1.0])
    elif abs(norm - 1.0) > 1e-9:  # renormalise only what needs it: a unit one stays bit-exact
        quat = quat / norm
    w, a = msg.angular_velocity, msg.linear_acceleration
    return ImuSample(
        stamp_ns=stamp_from_ros(msg.header.stamp),
        sensor=sensor,
        frame_id=msg.header.frame_id or sensor,
        orientation_xyzw=quat,
        angular_velocity=np.array([w.x, w.y, w.z]),
        linear_acceleration=np.array([a.x, a.y, a.z]),
        orientation_covariance=np.asarray(msg.orientation_covariance, np.float64).reshape(3, 3).copy(),
        angular_velocity_covariance=np.asarray(msg.angular_velocity_covariance, np.float64).reshape(3, 3).copy(),
        linear_acceleration_covariance=np.asarray(msg.linear_acceleration_covariance, np.float64).reshape(3, 3).copy(),
    )


def navsatfix_to_ros(nav: NavState):
    status = _t("sensor_msgs/msg/NavSatStatus")(status=0, service=1)  # STATUS_FIX, SERVICE_GPS
    if nav.position_covariance is not None:
        cov, cov_type = _cov9(nav.position_covariance), 3  # COVARIANCE_TYPE_KNOWN
    else:
        cov, cov_type = np.zeros(9), 0
    return _t("sensor_msgs/msg/NavSatFix")(
        header=_header(nav.stamp_ns, nav.frame_id),
        status=status,
        latitude=float(nav.latitude_deg),
        longitude=float(nav.longitude_deg),
        altitude=float(nav.altitude_m),
        position_covariance=cov,
        position_covariance_type=cov_type,
    )


def twist_to_ros(nav: NavState):
    """The velocity part of a ``NavState``: linear = ENU m/s, angular = body rad/s."""
    twist = _t("geometry_msgs/msg/Twist")(linear=_vec3(nav.velocity_enu), angular=_vec3(nav.angular_velocity))
    return _t("geometry_msgs/msg/TwistStamped")(header=_header(nav.stamp_ns, nav.frame_id), twist=twist)


def navstate_from_ros(fix, sensor: str, twist=None, attitude_rpy=None, attitude_covariance=None) -> NavState:
    """``NavSatFix`` (+ the latest ``TwistStamped`` and IMU attitude) -> ``NavState``."""
    cov = None
    if int(fix.position_covariance_type) != 0:
        cov = np.asarray(fix.position_covariance, np.float64).reshape(3, 3).copy()
    roll, pitch, yaw = attitude_rpy if attitude_rpy is not None else (0.0, 0.0, 0.0)
    velocity = np.zeros(3)
    rates = np.zeros(3)
    if twist is not None:
        lin, ang = twist.twist.linear, twist.twist.angular
        velocity = np.array([lin.x, lin.y, lin.z])
        rates = np.array([ang.x, ang.y, ang.z])
    return NavState(
        stamp_ns=stamp_from_ros(fix.header.stamp),
        sensor=sensor,
        frame_id=fix.header.frame_id or "map",
        latitude_deg=float(fix.latitude),
        longitude_deg=float(fix.longitude),
        altitude_m=float(fix.altitude) if np.isfinite(fix.altitude) else 0.0,
        roll=float(roll),
        pitch=float(pitch),
        yaw=float(yaw),
        velocity_enu=velocity,
        angular_velocity=rates,
        position_covariance=cov,
        attitude_covariance=attitude_covariance,
    )


def sentence_to_ros(sentence: AisSentence):
    return _t(SENTENCE_TYPE)(header=_header(sentence.stamp_ns, sentence.frame_id), sentence=sentence.sentence)


def string_to_ros(text: str):
    return _t("std_msgs/msg/String")(data=text)


# -- transforms --------------------------------------------------------------------------------


def transform_to_ros(parent: str, child: str, transform: RigidTransform, stamp_ns: int):
    """``T_parent_child`` as a ``geometry_msgs/msg/TransformStamped`` (tf parent -> child)."""
    tf = _t("geometry_msgs/msg/Transform")(
        translation=_vec3(transform.translation), rotation=_quat(transform.quaternion_xyzw())
    )
    return _t("geometry_msgs/msg/TransformStamped")(
        header=_header(stamp_ns, parent), child_frame_id=child, transform=tf
    )


def tf_message_to_ros(transforms: list):
    return _t("tf2_msgs/msg/TFMessage")(transforms=list(transforms))


# -- ground-truth masks ------------------------------------------------------------------------


def mask_to_ros(mask: np.ndarray, stamp_ns: int, frame_id: str):
    """A label/instance mask as a PNG ``CompressedImage`` (lossless).

    ``bool``/``uint8``/``uint16`` masks are stored as they are (format ``png``); signed
    integer masks whose values fit int16 (negative ids for land) are stored bit-for-bit as
    uint16 with format ``png; int16``; other unsigned ones up to 65535 as uint16.
    """
    arr = np.asarray(mask)
    if arr.ndim not in (2, 3):
        raise ValueError(f"mask: expected an H x W (x C) array, got shape {arr.shape}")
    fmt = "png"
    if arr.dtype == np.bool_:
        arr = arr.astype(np.uint8)
    elif arr.dtype.kind == "i":
        if arr.size and (arr.min() < np.iinfo(np.int16).min or arr.max() > np.iinfo(np.int16).max):
            raise ValueError("mask: signed values outside int16 cannot be stored as PNG")
        arr, fmt = arr.astype(np.int16).view(np.uint16), "png; int16"
    elif arr.dtype.kind == "u" and arr.dtype.itemsize > 2:
        if arr.size and arr.max() > np.iinfo(np.uint16).max:
            raise ValueError("mask: values above 65535 cannot be stored as PNG")
        arr = arr.astype(np.uint16)
    elif arr.dtype not in (np.dtype(np.uint8), np.dtype(np.uint16)):
        raise ValueError(f"mask: dtype {arr.dtype} cannot be stored as PNG")
    data = _encode(np.ascontiguousarray(arr), ".png", [cv2.IMWRITE_PNG_COMPRESSION, 3])
    return _t("sensor_msgs/msg/CompressedImage")(header=_header(stamp_ns, frame_id), format=fmt, data=data)


def mask_from_ros(msg) -> np.ndarray:
    buf = np.frombuffer(memoryview(msg.data), np.uint8)
    mask = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED) if buf.size else None
    if mask is None:
        raise ValueError("undecodable PNG mask")
    if str(msg.format).replace(" ", "").endswith(";int16"):
        mask = mask.view(np.int16)
    return mask
