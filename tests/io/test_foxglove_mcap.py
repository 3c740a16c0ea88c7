"""perception.mcap: Foxglove-schema messages read back with the mcap reader."""

from __future__ import annotations

import base64
import json
import math

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader

from seawatch.io.foxglove_mcap import FOXGLOVE_SCHEMAS, PerceptionMcap, horizon_segment
from seawatch.mapping import OccupancyGrid, rasterize_circles
from seawatch.types import Obstacle

T0 = 1_700_000_000_123_456_789


def _obstacle(oid: int, position, velocity, size=(4.0, 2.0, 1.5), label="boat") -> Obstacle:
    return Obstacle(stamp_ns=T0, sensor="fusion", frame_id="map", obstacle_id=oid, label=label,
                    label_probability=0.9, position=position, position_covariance=np.eye(3),
                    velocity=velocity, velocity_covariance=np.eye(3) * 0.1, size=size, orientation=0.3,
                    source_tracks={"lidar": 3, "radar": 7})


def _scene_image() -> np.ndarray:
    """A smooth sky/sea picture with a dark hull: JPEG keeps it within a few grey levels."""
    h, w = 120, 160
    v = np.arange(h)[:, None, None]
    img = np.where(v < 50, np.array([150, 190, 230]), np.array([20, 70, 110])) + np.zeros((h, w, 3))
    img[60:80, 40:90] = (40, 40, 40)
    return cv2.GaussianBlur(img.astype(np.uint8), (5, 5), 0)


def _read(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        out = [(schema.name, schema.encoding, channel.topic, channel.message_encoding, message.log_time,
                message.publish_time, json.loads(message.data))
               for schema, channel, message in reader.iter_messages()]
    return summary, out


def _write_everything(path):
    rgb = _scene_image()
    grid = OccupancyGrid.empty(-50.0, -30.0, 100.0, 60.0, 2.0)
    rasterize_circles(grid, np.array([[10.0, 5.0]]), np.array([6.0]))
    with PerceptionMcap(path) as log:
        log.static_transform("base_link", "front_optical", (1.0, 0.0, 2.0), (-0.5, 0.5, -0.5, 0.5))
        log.image(T0, "front", rgb, "front_optical")
        log.calibration(T0, "front", [[200, 0, 80], [0, 200, 60], [0, 0, 1]], 160, 120, "front_optical")
        log.detections(T0, "front", [(40, 60, 90, 80, "boat", 0.87), (5.5, 6.5, 20.25, 30.0, "buoy", 0.5)],
                       "front_optical")
        log.horizon(T0, "front", (0.0, 50.0), 160, 120, "front_optical")
        log.cloud(T0 + 10, "lidar", np.array([[1.0, 2.0, 3.0], [4.0, -5.0, 0.5]]), "lidar",
                  intensity=[10.0, 200.0])
        log.pose(T0 + 20, (3.0, 4.0, 0.0), (0.0, 0.0, math.sin(0.25), math.cos(0.25)))
        log.location(T0 + 20, 59.43, 10.47, 1.0)
        obstacles = [_obstacle(1, (10, 5, 0), (2.0, 0.0, 0.0)), _obstacle(2, (-20, 8, 0), (0, 0, 0), size=(0, 0, 0),
                                                                            label="buoy")]
        log.tracks(T0 + 30, obstacles)
        log.obstacle_map(T0 + 30, obstacles, safety_radius_m={"boat": 10.0, "obstacle": 5.0})
        log.occupancy_grid(T0 + 30, grid)
        log.horizon(T0 + 40, "front", None, 160, 120, "front_optical")
    return rgb, grid


def test_topics_schemas_counts_and_fields(tmp_path):
    path = tmp_path / "perception.mcap"
    rgb, grid = _write_everything(path)
    summary, messages = _read(path)
    schema_of = {topic: name for name, _, topic, _, _, _, _ in messages}
    assert schema_of == {
        "/tf_static": "foxglove.FrameTransform", "/seawatch/front/image": "foxglove.CompressedImage",
        "/seawatch/front/calibration": "foxglove.CameraCalibration",
        "/seawatch/front/detections": "foxglove.ImageAnnotations",
        "/seawatch/front/horizon": "foxglove.ImageAnnotations", "/seawatch/lidar/points": "foxglove.PointCloud",
        "/tf": "foxglove.FrameTransform", "/seawatch/nav/fix": "foxglove.LocationFix",
        "/seawatch/tracks": "foxglove.SceneUpdate", "/seawatch/map": "foxglove.SceneUpdate",
        "/seawatch/map/grid": "foxglove.Grid"}
    assert all(enc == "jsonschema" and menc == "json" for _, enc, _, menc, _, _, _ in messages)
    counts = {c.topic: summary.statistics.channel_message_counts[cid] for cid, c in summary.channels.items()}
    assert counts["/seawatch/front/horizon"] == 2 and sum(counts.values()) == 12
    # every schema in the file is the one we declare, and titled with its name
    for schema in summary.schemas.values():
        assert json.loads(schema.data) == FOXGLOVE_SCHEMAS[schema.name]
        assert json.loads(schema.data)["title"] == schema.name
    by_topic: dict[str, list] = {}
    for _, _, topic, _, log_time, publish_time, msg in messages:
        assert log_time == publish_time
        by_topic.setdefault(topic, []).append((log_time, msg))

    # static transform written at the first stamp, not at 0
    (t, tf), = by_topic["/tf_static"]
    assert t == T0 and tf["timestamp"] == {"sec": T0 // 10**9, "nsec": T0 % 10**9}
    assert tf["child_frame_id"] == "front_optical" and tf["translation"] == {"x": 1.0, "y": 0.0, "z": 2.0}

    (t, img), = by_topic["/seawatch/front/image"]
    assert t == T0 and img["format"] == "jpeg" and img["frame_id"] == "front_optical"
    decoded = cv2.cvtColor(cv2.imdecode(np.frombuffer(base64.b64decode(img["data"]), np.uint8), cv2.IMREAD_COLOR),
                           cv2.COLOR_BGR2RGB)
    assert decoded.shape == rgb.shape
    assert np.abs(decoded.astype(int) - rgb).mean() < 2.0  # JPEG q85 on a smooth picture

    (_, cal), = by_topic["/seawatch/front/calibration"]
    assert cal["K"] == [200, 0, 80, 0, 200, 60, 0, 0, 1] and cal["P"][2] == 80 and cal["width"] == 160

    (_, det), = by_topic["/seawatch/front/detections"]
    assert [p["type"] for p in det["points"]] == [2, 2]  # LINE_LOOP
    assert [(q["x"], q["y"]) for q in det["points"][1]["points"]] == [(5.5, 6.5), (20.25, 6.5), (20.25, 30.0),
                                                                       (5.5, 30.0)]
    assert [x["text"] for x in det["texts"]] == ["boat 0.87", "buoy 0.50"]

    (_, hz), (t_none, hz_none) = by_topic["/seawatch/front/horizon"]
    assert [c for q in hz["points"][0]["points"] for c in (q["x"], q["y"])] == pytest.approx([0, 50, 160, 50])
    assert t_none == T0 + 40 and hz_none["points"] == [] and hz_none["texts"][0]["text"] == "no horizon"

    (_, pc), = by_topic["/seawatch/lidar/points"]
    assert pc["point_stride"] == 16 and [f["name"] for f in pc["fields"]] == ["x", "y", "z", "intensity"]
    pts = np.frombuffer(base64.b64decode(pc["data"]), "<f4").reshape(-1, 4)
    np.testing.assert_array_equal(pts, [[1, 2, 3, 10], [4, -5, 0.5, 200]])

    (_, pose), = by_topic["/tf"]
    assert pose["parent_frame_id"] == "map" and pose["child_frame_id"] == "base_link"
    assert pose["rotation"]["z"] == pytest.approx(math.sin(0.25))

    (_, tracks), = by_topic["/seawatch/tracks"]
    assert tracks["deletions"][0]["type"] == 1  # ALL: vanished tracks leave the view
    first, second = tracks["entities"]
    assert first["id"] == "track/1" and first["frame_id"] == "map"
    assert first["cubes"][0]["size"] == {"x": 4.0, "y": 2.0, "z": 1.5}
    assert first["cubes"][0]["pose"]["orientation"]["z"] == pytest.approx(math.sin(0.15))
    arrow = first["arrows"][0]
    assert arrow["pose"]["orientation"]["w"] == pytest.approx(1.0)  # heading east
    assert arrow["shaft_length"] + arrow["head_length"] == pytest.approx(2.0 * 5.0 + 0.5)
    assert first["texts"][0]["text"].startswith("#1 boat 0.90")
    assert second["arrows"] == [] and second["cubes"][0]["size"]["x"] == 0.5  # a point target stays visible

    (_, disc_map), = by_topic["/seawatch/map"]
    assert [e["cylinders"][0]["size"]["x"] for e in disc_map["entities"]] == [20.0, 10.0]  # boat 10 m, buoy fallback 5

    (_, g), = by_topic["/seawatch/map/grid"]
    cells = np.frombuffer(base64.b64decode(g["data"]), np.uint8).reshape(-1, g["column_count"])
    np.testing.assert_array_equal(cells == 100, grid.blocked)
    assert g["pose"]["position"]["x"] == -50.0 and g["cell_size"] == {"x": 2.0, "y": 2.0}

    (_, fix), = by_topic["/seawatch/nav/fix"]
    assert fix["latitude"] == 59.43 and fix["longitude"] == 10.47


def test_same_input_gives_same_bytes(tmp_path):
    _write_everything(tmp_path / "a.mcap")
    _write_everything(tmp_path / "b.mcap")
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()


def test_horizon_segment_clipping():
    # tilted line through the image centre: both ends on the image border, and on the line
    theta, rho = 0.2, -80 * math.sin(0.2) + 60 * math.cos(0.2)
    a, b = horizon_segment(theta, rho, 160, 120)
    for p in (a, b):
        assert -p[0] * math.sin(theta) + p[1] * math.cos(theta) == pytest.approx(rho)
        assert min(p[0], 160 - p[0], p[1], 120 - p[1]) == pytest.approx(0, abs=1e-9)
    assert horizon_segment(0.0, 500.0, 160, 120) is None  # below the image


@pytest.mark.parametrize("call, message", [
    (lambda log: log.image(1.5, "front", np.zeros((4, 4, 3), np.uint8), "f"), "integer number of nanoseconds"),
    (lambda log: log.image(1, "front", np.zeros((4, 4, 3), np.float32), "f"), "expected HxWx3 uint8"),
    (lambda log: log.image(1, "front/x", np.zeros((4, 4, 3), np.uint8), "f"), "sensor"),
    (lambda log: log.detections(1, "front", [(10, 10, 5, 20, "boat", 0.5)], "f"), "u1 >= u0"),
    (lambda log: log.detections(1, "front", [(1, 2, 3, 4)], "f"), r"boxes\[0\]: expected"),
    (lambda log: log.cloud(1, "lidar", np.zeros((3, 2)), "lidar"), "cloud.xyz"),
    (lambda log: log.cloud(1, "lidar", [[0, 0, np.nan]], "lidar"), "NaN"),
    (lambda log: log.pose(1, (0, 0, 0), (0, 0, 0, 2)), "unit norm"),
    (lambda log: log.horizon(1, "front", (0.0, 1.0), 0, 10, "f"), "horizon.width"),
    (lambda log: log.tracks(1, ["not an obstacle"]), r"tracks.obstacles\[0\]"),
    (lambda log: log.obstacle_map(1, [_obstacle(1, (0, 0, 0), (0, 0, 0))], safety_radius_m={"buoy": 3}),
     "no radius for label 'boat'"),
])
def test_bad_input_names_the_problem(tmp_path, call, message):
    with PerceptionMcap(tmp_path / "x.mcap") as log:
        with pytest.raises(ValueError, match=message):
            call(log)
    # the file stays readable after a refused call
    _read(tmp_path / "x.mcap")


def test_mono16_is_lossless_png_and_writing_after_close_fails(tmp_path):
    thermal = (np.arange(48 * 64, dtype=np.uint16).reshape(48, 64) * 17)
    log = PerceptionMcap(tmp_path / "new" / "t.mcap", compression="none")  # parent folders made
    log.image(5, "thermal", thermal, "thermal_optical")
    log.close()
    with pytest.raises(ValueError, match="closed"):
        log.image(6, "thermal", thermal, "thermal_optical")
    _, messages = _read(tmp_path / "new" / "t.mcap")
    msg = messages[0][-1]
    assert msg["format"] == "png"
    back = cv2.imdecode(np.frombuffer(base64.b64decode(msg["data"]), np.uint8), cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(back, thermal)


def _titled_objects(node, out):
    """title -> property names of every ``foxglove.*`` object in a JSON Schema."""
    if isinstance(node, dict):
        if str(node.get("title", "")).startswith("foxglove.") and "properties" in node:
            out.setdefault(node["title"], set()).update(node["properties"])
        for value in node.values():
            _titled_objects(value, out)
    elif isinstance(node, list):
        for value in node:
            _titled_objects(value, out)
    return out


def _sdk_messages():
    """The message classes of foxglove-sdk (``foxglove.messages``; ``foxglove.schemas`` before 0.30)."""
    import importlib
    import warnings

    pytest.importorskip("foxglove", reason="foxglove-sdk (the viz and dev extras) is not installed")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        try:
            return importlib.import_module("foxglove.messages")
        except ImportError:
            return importlib.import_module("foxglove.schemas")


def test_schemas_agree_with_the_foxglove_sdk():
    """Our hand-written JSON Schemas use only field names and enum values of the official SDK."""
    import re

    messages = _sdk_messages()
    objects = {}
    for schema in FOXGLOVE_SCHEMAS.values():
        _titled_objects(schema, objects)
    assert len(objects) >= 25
    for title, fields in objects.items():
        cls = getattr(messages, title.removeprefix("foxglove."))
        official = set(re.findall(r":param (\w+):", cls.__doc__ or ""))
        assert fields <= official, f"{title}: {sorted(fields - official)} not in foxglove-sdk"
    enums = {"foxglove.PointsAnnotationType": messages.PointsAnnotationType,
             "foxglove.LineType": messages.LinePrimitiveLineType,
             "foxglove.SceneEntityDeletionType": messages.SceneEntityDeletionType,
             "foxglove.NumericType": messages.PackedElementFieldNumericType}
    found = {}

    def collect(node):
        if isinstance(node, dict):
            if node.get("title") in enums and "oneOf" in node:
                found[node["title"]] = {o["title"]: o["const"] for o in node["oneOf"]}
            for value in node.values():
                collect(value)

    for schema in FOXGLOVE_SCHEMAS.values():
        collect(schema)
    assert set(found) == set(enums)
    for title, values in found.items():
        for name, const in values.items():
            sdk_name = "".join(part.capitalize() for part in name.split("_"))
            assert int(getattr(enums[title], sdk_name)) == const, (title, name)


_SDK_ENUMS = {"foxglove.PointsAnnotationType": "PointsAnnotationType", "foxglove.LineType": "LinePrimitiveLineType",
              "foxglove.SceneEntityDeletionType": "SceneEntityDeletionType",
              "foxglove.NumericType": "PackedElementFieldNumericType",
              "foxglove.PositionCovarianceType": "LocationFixPositionCovarianceType"}


def _to_sdk(messages, schema: dict, value):
    """Build the foxglove-sdk object of a decoded JSON value, guided by our JSON Schema."""
    title = schema.get("title", "")
    if title in ("time", "duration"):
        return (messages.Timestamp if title == "time" else messages.Duration)(sec=value["sec"], nsec=value["nsec"])
    if "oneOf" in schema:
        enum = getattr(messages, _SDK_ENUMS[title])
        return next(getattr(enum, n) for n in dir(enum) if n[:1].isupper() and int(getattr(enum, n)) == value)
    if schema.get("contentEncoding") == "base64":
        return base64.b64decode(value)
    if schema.get("type") == "array":
        return [_to_sdk(messages, schema["items"], v) for v in value]
    if schema.get("type") == "object":
        cls = getattr(messages, title.removeprefix("foxglove."))
        return cls(**{k: _to_sdk(messages, schema["properties"][k], v) for k, v in value.items()})
    return value


def test_every_message_builds_and_encodes_with_the_foxglove_sdk(tmp_path):
    """Each JSON message of the file converts into the official SDK type (field names, types and
    enum values all accepted) and encodes; decoded values survive the trip."""
    messages = _sdk_messages()
    _write_everything(tmp_path / "p.mcap")
    _, written = _read(tmp_path / "p.mcap")
    assert len(written) == 12
    for name, _, topic, _, _, _, msg in written:
        obj = _to_sdk(messages, FOXGLOVE_SCHEMAS[name], msg)
        assert type(obj).__name__ == name.removeprefix("foxglove.")
        encoded = obj.encode()
        assert len(encoded) > 0, topic
        if topic == "/seawatch/front/detections":
            assert b"boat 0.87" in encoded and b"buoy 0.50" in encoded
        if topic == "/seawatch/front/image":
            assert base64.b64decode(msg["data"]) in encoded  # the JPEG bytes, unchanged
