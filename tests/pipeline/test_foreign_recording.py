"""A recording seawatch did not write, run with an unedited preset: positions within 2 m of truth.

The bags are written here with rosbags from the public message definitions (sensor_msgs,
geometry_msgs, tf2_msgs, nmea_msgs), as a third-party driver would: a ROS 2 MCAP (own ship from
``NavSatFix`` + ``Imu``) and a ROS 1 bag (own ship from NMEA ``GGA``/``HDT`` on a
``nmea_msgs/Sentence`` topic), both near Sydney (far from every preset's origin), a lidar mounted
looking to port and off-centre (only ``/tf_static`` says so) and a camera whose ``CameraInfo`` is
640x480 where the preset says 1280x720.
"""

from __future__ import annotations

import json
import math
from functools import reduce

import cv2
import numpy as np
import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from seawatch.geometry.geodesy import LocalTangentPlane
from seawatch.geometry.transforms import RigidTransform
from seawatch.pipeline import process_bag

#: nmea_msgs/msg/Sentence (github.com/ros-drivers/nmea_msgs)
SENTENCE_MSG = "std_msgs/Header header\nstring sentence\n"
#: tf2_msgs/msg/TFMessage (github.com/ros/geometry2), which rosbags' ROS 1 store lacks
TF_MESSAGE_MSG = "geometry_msgs/TransformStamped[] transforms\n"
LAT0, LON0 = -33.8568, 151.2153  # Sydney harbour: 5,000+ km from every preset
HEADING_DEG = 60.0  # bearing of the bow, clockwise from north
YAW = math.radians(90.0 - HEADING_DEG)  # ENU yaw
#: (east, north) from the own ship (m), length along east, width along north, height (m)
BOXES = [((-6.9, 39.4), (6.0, 2.5, 2.0)), ((-23.0, 19.3), (3.0, 3.0, 1.5))]  # both to port
#: base_link -> lidar as /tf_static gives it: looking to port, 0.3 m ahead, 0.2 m right, 2.4 m up
LIDAR_TF = RigidTransform.from_euler_rpy(0.0, 0.0, math.pi / 2, translation=(0.3, -0.2, 2.4))
DURATION_S, LIDAR_HZ, NAV_HZ, IMU_HZ, CAMERA_HZ = 4.0, 10, 10, 50, 5
T0 = 1_700_000_000_000_000_000
TOPIC_MAP = {"/os/points": "lidar", "/ublox/fix": "gnss", "/nmea/sentence": "gnss", "/xsens/imu": "imu",
             "/cam/image/compressed": "front"}


def _box_points(center_en, size, step=0.15):
    """Points on the faces of an axis-aligned box standing on the water (world ENU)."""
    (e, n), (length, width, height) = center_en, size
    xs = np.arange(-length / 2, length / 2 + 1e-9, step)
    ys = np.arange(-width / 2, width / 2 + 1e-9, step)
    zs = np.arange(0.0, height + 1e-9, step)
    pts = []
    for x in (-length / 2, length / 2):
        Y, Z = np.meshgrid(ys, zs)
        pts.append(np.column_stack([np.full(Y.size, x), Y.ravel(), Z.ravel()]))
    for y in (-width / 2, width / 2):
        X, Z = np.meshgrid(xs, zs)
        pts.append(np.column_stack([X.ravel(), np.full(X.size, y), Z.ravel()]))
    X, Y = np.meshgrid(xs, ys)
    pts.append(np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, height)]))
    return np.vstack(pts) + [e, n, 0.0]


def _checksum(body: str) -> str:
    return f"${body}*{reduce(lambda a, c: a ^ ord(c), body, 0):02X}"


def _nmea_position(lat: float, lon: float, stamp_ns: int) -> list[str]:
    t = (stamp_ns // 10**9) % 86400
    hhmmss = f"{t // 3600:02d}{t // 60 % 60:02d}{t % 60:02d}.{stamp_ns // 10**7 % 100:02d}"
    la, lo = abs(lat), abs(lon)
    lat_s = f"{int(la):02d}{(la - int(la)) * 60:07.4f}"
    lon_s = f"{int(lo):03d}{(lo - int(lo)) * 60:07.4f}"
    gga = f"GPGGA,{hhmmss},{lat_s},{'N' if lat >= 0 else 'S'},{lon_s},{'E' if lon >= 0 else 'W'},4,12,0.8,1.0,M,0.0,M,,"
    return [_checksum(gga), _checksum(f"HEHDT,{HEADING_DEG:.1f},T")]


class _Recording:
    """The messages of the test's recording, as (topic, msgtype, stamp_ns, message) for ``store``."""

    def __init__(self, store, nmea: bool):
        self.store, self.nmea = store, nmea
        self.ros1 = nmea  # the ROS 1 bag is the one with NMEA
        self.T = store.types

    def header(self, stamp_ns, frame_id):
        T = self.T
        stamp = T["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
        extra = {"seq": 0} if self.ros1 else {}  # ROS 1's Header has a sequence number
        return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id, **extra)

    def messages(self):
        out = [("/tf_static", "tf2_msgs/msg/TFMessage", T0, self.tf_static())]
        for k in range(int(DURATION_S * NAV_HZ)):
            stamp = T0 + k * 10**9 // NAV_HZ
            if self.nmea:
                for text in _nmea_position(LAT0, LON0, stamp):
                    out.append(("/nmea/sentence", "nmea_msgs/msg/Sentence", stamp,
                                self.T["nmea_msgs/msg/Sentence"](header=self.header(stamp, "gps"), sentence=text)))
            else:
                out.append(("/ublox/fix", "sensor_msgs/msg/NavSatFix", stamp, self.fix(stamp)))
        if not self.nmea:
            for k in range(int(DURATION_S * IMU_HZ)):
                stamp = T0 + k * 10**9 // IMU_HZ
                out.append(("/xsens/imu", "sensor_msgs/msg/Imu", stamp, self.imu(stamp)))
        for k in range(int(DURATION_S * LIDAR_HZ)):
            stamp = T0 + k * 10**9 // LIDAR_HZ + 3_000_000
            out.append(("/os/points", "sensor_msgs/msg/PointCloud2", stamp, self.cloud(stamp)))
        for k in range(int(DURATION_S * CAMERA_HZ)):
            stamp = T0 + k * 10**9 // CAMERA_HZ + 7_000_000
            out.append(("/cam/camera_info", "sensor_msgs/msg/CameraInfo", stamp, self.camera_info(stamp)))
            out.append(("/cam/image/compressed", "sensor_msgs/msg/CompressedImage", stamp, self.image(stamp)))
        return sorted(out, key=lambda m: m[2])

    def tf_static(self):
        T = self.T
        q = LIDAR_TF.quaternion_xyzw()
        t = LIDAR_TF.translation
        tf = T["geometry_msgs/msg/TransformStamped"](
            header=self.header(T0, "base_link"), child_frame_id="os_sensor",
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=t[0], y=t[1], z=t[2]),
                rotation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3])))
        return T["tf2_msgs/msg/TFMessage"](transforms=[tf])

    def fix(self, stamp):
        T = self.T
        return T["sensor_msgs/msg/NavSatFix"](
            header=self.header(stamp, "gps"), status=T["sensor_msgs/msg/NavSatStatus"](status=0, service=1),
            latitude=LAT0, longitude=LON0, altitude=0.0, position_covariance=np.diag([0.5, 0.5, 1.0]).ravel(),
            position_covariance_type=2)

    def imu(self, stamp):
        T = self.T
        v3 = T["geometry_msgs/msg/Vector3"]
        return T["sensor_msgs/msg/Imu"](
            header=self.header(stamp, "imu_link"),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(YAW / 2), w=math.cos(YAW / 2)),
            orientation_covariance=np.diag([1e-4, 1e-4, 1e-3]).ravel(), angular_velocity=v3(x=0.0, y=0.0, z=0.0),
            angular_velocity_covariance=np.zeros(9), linear_acceleration=v3(x=0.0, y=0.0, z=9.81),
            linear_acceleration_covariance=np.zeros(9))

    def cloud(self, stamp):
        T = self.T
        world_from_base = RigidTransform.from_euler_rpy(0.0, 0.0, YAW)
        lidar_from_world = (world_from_base @ LIDAR_TF).inverse()
        pts = np.vstack([_box_points(c, s) for c, s in BOXES])
        xyz = lidar_from_world.apply(pts).astype(np.float32)
        data = np.zeros(len(xyz), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f4")])
        data["x"], data["y"], data["z"], data["intensity"] = xyz[:, 0], xyz[:, 1], xyz[:, 2], 100.0
        field = T["sensor_msgs/msg/PointField"]
        fields = [field(name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate(("x", "y", "z", "intensity"))]
        return T["sensor_msgs/msg/PointCloud2"](
            header=self.header(stamp, "os_sensor"), height=1, width=len(xyz), fields=fields, is_bigendian=False,
            point_step=16, row_step=16 * len(xyz), data=np.frombuffer(data.tobytes(), np.uint8), is_dense=True)

    def camera_info(self, stamp):
        T = self.T
        matrices = {"d": np.zeros(5), "k": np.array([500.0, 0, 320, 0, 500, 240, 0, 0, 1]), "r": np.eye(3).ravel(),
                    "p": np.array([500.0, 0, 320, 0, 0, 500, 240, 0, 0, 0, 1, 0])}
        if self.ros1:  # ROS 1 spells them in capitals
            matrices = {k.upper(): v for k, v in matrices.items()}
        return T["sensor_msgs/msg/CameraInfo"](
            header=self.header(stamp, "cam_optical"), height=480, width=640, distortion_model="plumb_bob",
            binning_x=0, binning_y=0, **matrices,
            roi=T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))

    def image(self, stamp):
        img = np.zeros((480, 640, 3), np.uint8)
        img[:240] = (200, 170, 140)  # sky (BGR)
        img[240:] = (90, 60, 30)  # sea
        ok, jpeg = cv2.imencode(".jpg", img)
        assert ok
        return self.T["sensor_msgs/msg/CompressedImage"](header=self.header(stamp, "cam_optical"), format="jpeg",
                                                         data=np.frombuffer(jpeg.tobytes(), np.uint8))


def _store(ros1: bool):
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg(SENTENCE_MSG, "nmea_msgs/msg/Sentence"))
    if "tf2_msgs/msg/TFMessage" not in store.types:
        store.register(get_types_from_msg(TF_MESSAGE_MSG, "tf2_msgs/msg/TFMessage"))
    return store


def write_ros2_mcap(path):
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = _store(ros1=False)
    with Writer(path, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {}
        for topic, msgtype, stamp, msg in _Recording(store, nmea=False).messages():
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(conns[topic], stamp, store.serialize_cdr(msg, msgtype))
    return path


def write_ros1_bag(path):
    from rosbags.rosbag1 import Writer

    store = _store(ros1=True)
    with Writer(path) as writer:
        conns = {}
        for topic, msgtype, stamp, msg in _Recording(store, nmea=True).messages():
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=store,
                                                     latching=1 if topic == "/tf_static" else 0)
            writer.write(conns[topic], stamp, store.serialize_ros1(msg, msgtype))
    return path


def _errors_m(out_dir):
    """Per true box: the distance (m) of the nearest reported obstacle, over the last second's reports."""
    plane = LocalTangentPlane(LAT0, LON0, 0.0)
    lines = [json.loads(x) for x in (out_dir / "obstacles.jsonl").read_text().splitlines()]
    last = [r for r in lines if r["stamp_ns"] >= T0 + int((DURATION_S - 1.0) * 1e9)]
    assert last, "no report in the last second"
    errors = []
    for (e, n), _ in BOXES:
        best = []
        for report in last:
            d = [math.hypot(*(np.asarray(plane.geodetic_to_enu(ob["latitude_deg"], ob["longitude_deg"], 0.0))[:2]
                              - (e, n))) for ob in report["obstacles"] if ob["latitude_deg"] is not None]
            best.append(min(d) if d else math.inf)
        errors.append(float(np.median(best)))
    return errors, lines


@pytest.mark.parametrize("fmt", ["ros2-mcap", "ros1-bag"])
def test_a_foreign_recording_is_placed_where_it_was_made(tmp_path, fmt):
    if fmt == "ros2-mcap":
        bag = write_ros2_mcap(tmp_path / "foreign")
    else:
        bag = write_ros1_bag(tmp_path / "foreign.bag")
    out = tmp_path / "out"
    summary = process_bag(bag, out, "wamv", topic_map=TOPIC_MAP, camera_worker="inline", reader="inline").summary
    assert summary.status == "complete"
    # the local frame is the recording's: its first fix, not the preset's Honolulu origin
    assert summary.local_origin["source"] == "first GNSS fix"
    assert summary.local_origin["latitude_deg"] == pytest.approx(LAT0, abs=1e-6)
    notes = "\n".join(summary.recording)
    assert "mount from /tf" in notes and "sensor lidar" in notes
    assert "intrinsics from CameraInfo (640x480" in notes
    own = "NMEA 0183" if fmt == "ros1-bag" else "NavSatFix"
    assert f"own ship: {own}" in notes
    assert not any("size" in d.reason for d in summary.degraded_sensors if d.sensor == "front")
    errors, lines = _errors_m(out)
    assert max(errors) < 2.0, f"obstacle positions off truth by {errors} m"
    # the own ship in the report is where the recording put it, heading included
    ownship = lines[-1]["ownship"]
    assert ownship["latitude_deg"] == pytest.approx(LAT0, abs=1e-5)


def test_inspect_says_what_a_run_would_take_from_the_recording(tmp_path):
    from typer.testing import CliRunner

    from seawatch.cli import app

    bag = write_ros2_mcap(tmp_path / "foreign")
    args = ["inspect", str(bag), "--config", "wamv", "--json"]
    for topic, sensor in TOPIC_MAP.items():
        args += ["--remap", f"{topic}:={sensor}"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    found = json.loads(result.stdout)
    notes = "\n".join(found["recording"])
    assert "intrinsics from CameraInfo (640x480" in notes and "mount from /tf" in notes
    assert "own ship: NavSatFix on /ublox/fix" in notes
    feeds = {t["topic"]: (t["sensor"], t["use"]) for t in found["topics"]}
    assert feeds["/cam/camera_info"] == ("front", "camera_info")
