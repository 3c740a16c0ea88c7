"""`seawatch live --replay` with real clients on the loopback: the reports equal `seawatch run`'s,
and what goes out over NMEA UDP, MAVLink and Foxglove's WebSocket protocol decodes."""

from __future__ import annotations

import json
import re
import socket
import struct
import threading
import time
from pathlib import Path

import pynmea2
import pytest

from seawatch.config import load_config, with_overrides
from seawatch.live import LiveOptions, LiveRunner
from seawatch.live.queues import SensorQueues

LEAN = {"reader": "inline", "camera_worker": "inline", "report_html": False, "perception_mcap": False}


class UdpListener:
    """Every datagram received on a free loopback port, in a thread."""

    def __init__(self) -> None:
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 * 1024 * 1024)
        self.socket.bind(("127.0.0.1", 0))
        self.socket.settimeout(0.2)
        self.port = self.socket.getsockname()[1]
        self.datagrams: list[bytes] = []
        self.done = threading.Event()
        self.thread = threading.Thread(target=self._loop, daemon=True)
        self.thread.start()

    def _loop(self) -> None:
        while not self.done.is_set():
            try:
                data, peer = self.socket.recvfrom(65535)
            except TimeoutError:
                continue
            self.on(data, peer)

    def on(self, data: bytes, peer) -> None:
        self.datagrams.append(data)

    def close(self) -> None:
        self.done.set()
        self.thread.join(5)
        self.socket.close()


class Vehicle(UdpListener):
    """A MAVLink peer as an autopilot behaves: it decodes every frame (pymavlink) and takes a
    mission upload: MISSION_REQUEST_INT per item after MISSION_COUNT, MISSION_ACK at the end."""

    def __init__(self) -> None:
        from pymavlink.dialects.v20 import common

        self.m = common
        self.mav = common.MAVLink(None, srcSystem=1, srcComponent=1)
        self.messages: list = []
        self.mission: list = []
        self.expected = 0
        super().__init__()

    def _reply(self, msg, peer) -> None:
        self.socket.sendto(bytes(msg.pack(self.mav)), peer)

    def on(self, data: bytes, peer) -> None:
        m = self.m
        for msg in self.mav.parse_buffer(data) or []:
            self.messages.append(msg)
            if msg.get_type() == "MISSION_COUNT":
                self.expected, self.mission = msg.count, []
                self._reply(m.MAVLink_mission_request_int_message(1, 196, 0, 0), peer)
            elif msg.get_type() == "MISSION_ITEM_INT" and msg.seq == len(self.mission):
                self.mission.append(msg)
                nxt = len(self.mission)
                reply = (m.MAVLink_mission_request_int_message(1, 196, nxt, 0) if nxt < self.expected
                         else m.MAVLink_mission_ack_message(1, 196, m.MAV_MISSION_ACCEPTED, 0))
                self._reply(reply, peer)

    def of(self, kind: str) -> list:
        return [msg for msg in self.messages if msg.get_type() == kind]


class FoxgloveClient:
    """A client of the Foxglove WebSocket protocol (subprotocol foxglove.sdk.v1 in foxglove-sdk 0.30;
    foxglove.websocket.v1 before, same messages): it subscribes to
    every advertised channel and keeps each message by topic."""

    def __init__(self, port: int) -> None:
        from websockets.sync.client import connect

        self._connection = connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], open_timeout=5)
        self.ws = self._connection.__enter__()
        self.topics: dict[int, str] = {}
        self.messages: dict[str, list[dict]] = {}
        self.ops: list[dict] = []
        self.retries = 0
        self.thread = threading.Thread(target=self._loop, daemon=True)
        self.thread.start()

    def _loop(self) -> None:
        from websockets.exceptions import ConnectionClosed

        try:
            for frame in self.ws:
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    self.ops.append(msg)
                    unknown = re.fullmatch(r"Unknown channel ID: (\d+)", msg.get("message", ""))
                    if msg.get("op") == "status" and unknown and self.retries < 50:
                        # the server may take a subscription before it has the channel: ask again
                        self.retries += 1
                        time.sleep(0.02)
                        cid = int(unknown.group(1))
                        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": cid, "channelId": cid}]}))
                    elif msg.get("op") == "advertise":
                        subs = []
                        for ch in msg["channels"]:
                            self.topics[ch["id"]] = ch["topic"]
                            subs.append({"id": ch["id"], "channelId": ch["id"]})
                        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                elif frame[0] == 0x01:  # message data: opcode, subscription id, log time, payload
                    sub, _stamp = struct.unpack_from("<IQ", frame, 1)
                    self.messages.setdefault(self.topics[sub], []).append(json.loads(frame[13:]))
        except ConnectionClosed:
            pass

    def close(self) -> None:
        self._connection.__exit__(None, None, None)
        self.thread.join(5)


@pytest.fixture(scope="module")
def foreign_bag(lidar_bag, tmp_path_factory, rewrite):
    """The shared 2 s lidar recording without the simulator's scenario (so that `run` and the
    message-by-message pipeline anchor the frame alike, as tests/test_api.py does)."""
    out = tmp_path_factory.mktemp("live") / "foreign.mcap"
    return rewrite(lidar_bag, out, lambda items: [it for it in items if not it[0].startswith(("/sim/", "/truth/"))],
                   keep_metadata=False)


@pytest.fixture(scope="module")
def run_files(foreign_bag, tmp_path_factory) -> list[dict]:
    from seawatch.pipeline import process_bag

    out = tmp_path_factory.mktemp("run")
    process_bag(foreign_bag, out, "simulated", **LEAN)
    return [json.loads(line) for line in (out / "obstacles.jsonl").read_text().splitlines()]


def _goal(config) -> dict:
    return {"latitude_deg": config.origin.latitude_deg + 0.0006, "longitude_deg": config.origin.longitude_deg}


@pytest.fixture(scope="module")
def live_1x(foreign_bag, tmp_path_factory):
    config = load_config("simulated")
    config = with_overrides(config, {"planning.goal": _goal(config)})
    nmea, vehicle = UdpListener(), Vehicle()
    out = tmp_path_factory.mktemp("live-out")
    runner = LiveRunner(config, LiveOptions(replay=foreign_bag, speed=1.0, out_dir=out, keep_reports=True,
                                            nmea_udp=f"127.0.0.1:{nmea.port}",
                                            mavlink=f"udpout:127.0.0.1:{vehicle.port}", foxglove_port=0,
                                            pipeline=LEAN))
    fox = FoxgloveClient(runner.output("foxglove").port)
    summary = runner.run()
    fox.close()
    nmea.close()
    vehicle.close()
    return runner, summary, nmea, vehicle, fox, out


def test_replay_at_1x_gives_the_reports_of_seawatch_run(live_1x, run_files):
    runner, summary, *_ , out = live_1x
    assert summary["stopped_by"] == "end of replay" and summary["status"] == "complete"
    assert summary["dropped"] == 0, summary["queues"]
    assert len(run_files) > 10 and any(r["obstacles"] for r in run_files)
    assert [json.loads(json.dumps(r)) for r in runner.reports] == run_files
    files = [json.loads(line) for line in (out / "obstacles.jsonl").read_text().splitlines()]
    assert files == run_files  # the --out files are those of `seawatch run`
    plans = [json.loads(line) for line in (out / "plans.jsonl").read_text().splitlines()]
    assert plans and plans[-1]["goal"]["latitude_deg"] == pytest.approx(_goal(runner.config)["latitude_deg"])
    assert summary["plan"]["replans"] == len(plans)  # the run's planner is the live one
    assert summary["latency"]["reports"]["p50_ms"] is not None


def test_nmea_udp_carries_the_reports_and_valid_ttm_tll(live_1x, run_files):
    _, summary, nmea, *_ = live_1x
    reports = [json.loads(d) for d in nmea.datagrams if d.startswith(b"{")]
    assert [r["stamp_ns"] for r in reports] == [r["stamp_ns"] for r in run_files]
    sentences = [line for d in nmea.datagrams if d.startswith(b"$") for line in d.decode().splitlines()]
    parsed = [pynmea2.parse(s, check=True) for s in sentences]  # raises on a bad checksum
    ttm = [p for p in parsed if p.sentence_type == "TTM"]
    tll = [p for p in parsed if p.sentence_type == "TLL"]
    confirmed = sum(len(r["obstacles"]) for r in run_files)
    assert len([p for p in ttm if p.data[11] == "T"]) == confirmed > 0
    assert len(tll) >= confirmed
    first = next(o for r in run_files for o in r["obstacles"])
    assert any(abs(float(p.data[1]) - first["range_m"] / 1852.0) < 1e-3 for p in ttm)  # range in nautical miles


def test_mavlink_peer_decodes_obstacle_distance_and_the_path(live_1x, run_files):
    runner, summary, _, vehicle, *_ = live_1x
    od = vehicle.of("OBSTACLE_DISTANCE")
    assert len(od) == summary["reports"] == len(run_files)
    assert all(len(m.distances) == 72 and m.increment_f == pytest.approx(5.0) for m in od)
    seen = [m for m in od if any(d <= m.max_distance for d in m.distances)]
    assert seen, "no sector ever held an obstacle"
    # the nearest confirmed obstacle's surface distance is in some sector, in cm
    last = next(r for r in reversed(run_files) if r["obstacles"])
    nearest = min(o["range_m"] for o in last["obstacles"])
    msg = od[[r["stamp_ns"] for r in run_files].index(last["stamp_ns"])]
    assert min(msg.distances) <= nearest * 100 + 1
    goal = _goal(runner.config)
    targets = vehicle.of("SET_POSITION_TARGET_GLOBAL_INT")
    assert targets and all(t.coordinate_frame == 6 for t in targets)
    assert vehicle.mission, "no mission was uploaded"
    end = vehicle.mission[-1]
    assert end.x == pytest.approx(goal["latitude_deg"] * 1e7, abs=2) and end.y == pytest.approx(
        goal["longitude_deg"] * 1e7, abs=2)
    assert summary["plan"]["waypoints"] >= 2 and runner.output("mavlink").uploads >= 1


def test_foxglove_client_receives_tracks_health_and_plan(live_1x, run_files):
    *_, fox, _ = live_1x
    tracks = fox.messages.get("/seawatch/tracks", [])
    assert len(tracks) >= 5
    ids = {e["id"] for m in tracks for e in m["entities"]}
    confirmed = {f"track/{o['id']}" for r in run_files for o in r["obstacles"]}
    assert ids and ids <= confirmed
    assert fox.messages.get("/seawatch/health") and "sensors" in fox.messages["/seawatch/health"][-1]
    plan = fox.messages["/seawatch/plan"][-1]["entities"][0]["lines"][0]["points"]
    assert len(plan) >= 2
    assert fox.messages.get("/seawatch/lidar/points") and fox.messages.get("/tf")


def test_replay_at_4x_with_short_queues_counts_every_drop(foreign_bag):
    config = load_config("simulated").model_copy(update={"live": {"queue_s": 0.001, "min_queue": 1}})
    runner = LiveRunner(config, LiveOptions(replay=foreign_bag, speed=4.0, pipeline=LEAN))
    summary = runner.run()
    assert summary["stopped_by"] == "end of replay"
    delivered = runner.sources[0].counts["messages"]
    processed = sum(s["processed"] for s in summary["health"]["sensors"].values())
    assert processed + summary["dropped"] == delivered  # counted, never silent
    assert summary["dropped"] > 0
    assert sum(q["dropped"] for q in summary["queues"].values()) == summary["dropped"]


def test_sensor_queues_drop_the_oldest_and_keep_arrival_order():
    q = SensorQueues({"a": 2, "b": 3})
    for k in range(4):
        q.put("a", f"a{k}", 0)
    q.put("b", "b0", 0)
    q.put("x", "unknown", 0)
    assert q.dropped["a"] == 2 and q.unrouted["x"] == 1
    got = [item.message for item in iter(lambda: q.get(0.0), None)]
    assert got == ["a2", "a3", "b0"]
    with pytest.raises(ValueError, match="queue capacity of 'a'"):
        SensorQueues({"a": 0})


def test_bad_live_config_names_the_field(tmp_path):
    from seawatch.config import ConfigError

    config = load_config("simulated")
    bad = config.model_copy(update={"live": {"sources": {"lidar": {"kind": "velodyne_udp", "port": 70000}}}})
    with pytest.raises(ConfigError, match=r"live.*sources.*lidar.*port"):
        LiveRunner(bad, LiveOptions())
    wrong = config.model_copy(update={"live": {"sources": {"imu": {"kind": "nmea_udp"}}}})
    with pytest.raises(ConfigError, match="live.sources.imu: kind nmea_udp feeds a gnss or ais sensor"):
        LiveRunner(wrong, LiveOptions())
    with pytest.raises(ConfigError, match="no source"):
        LiveRunner(config, LiveOptions())
    with pytest.raises(ValueError, match="udpout:HOST:PORT"):
        LiveRunner(config, LiveOptions(replay=Path("x.mcap"), mavlink="tcp:1.2.3.4:5"))
    moved = config.model_copy(update={"live": {"planning": {"goal": _goal(config)}}})
    with pytest.raises(ConfigError, match="live.*planning: the goal and the planner moved to the top-level planning"):
        LiveRunner(moved, LiveOptions(replay=Path("x.mcap")))
    typo = config.model_copy(update={"live": {"deadlines_ms": {"trackin": 50}}})
    with pytest.raises(ConfigError, match=r"live.deadlines_ms.trackin: neither a sensor"):
        LiveRunner(typo, LiveOptions(replay=Path("x.mcap")))


def test_the_foxglove_layout_ships_and_shows_the_live_topics():
    from importlib.resources import files

    layout = json.loads((files("seawatch.live") / "foxglove_layout.json").read_text())
    three_d = next(v for k, v in layout["configById"].items() if k.startswith("3D!"))
    assert {"/seawatch/tracks", "/seawatch/map", "/seawatch/map/grid", "/seawatch/plan"} <= set(three_d["topics"])
    panels = json.dumps(layout["layout"])
    assert all(key in panels for key in layout["configById"])  # every configured panel is placed


def test_stage_deadlines_drop_late_scans_and_count_overruns(foreign_bag, monkeypatch):
    """An artificially slow lidar chain (150 ms a scan at 10 Hz) and tracker (30 ms an update):
    with deadlines lidar 60 ms and tracking 20 ms every processed scan overruns both, the
    backlog's scans are dropped unprocessed, and every scan is either processed or dropped."""
    from seawatch.pipeline.chains.pointcloud import PointCloudChain
    from seawatch.tracking.tracker import Tracker

    handle, update = PointCloudChain.handle, Tracker.update

    def slow_handle(self, message, pose):
        time.sleep(0.15)
        return handle(self, message, pose)

    def slow_update(self, scan):
        time.sleep(0.03)
        return update(self, scan)

    monkeypatch.setattr(PointCloudChain, "handle", slow_handle)
    monkeypatch.setattr(Tracker, "update", slow_update)
    config = load_config("simulated").model_copy(
        update={"live": {"deadlines_ms": {"lidar": 60, "tracking": 20}}})
    runner = LiveRunner(config, LiveOptions(replay=foreign_bag, speed=1.0, pipeline=LEAN))
    summary = runner.run()
    lidar, tracking = summary["deadlines"]["lidar"], summary["deadlines"]["tracking"]
    scans = sum(1 for m in runner.recording.messages() if m.sensor == "lidar")
    processed = summary["health"]["sensors"]["lidar"]["processed"]
    assert lidar["kind"] == "sensor" and tracking["kind"] == "stage"
    assert lidar["checked"] == processed and lidar["overruns"] == processed > 0
    assert lidar["dropped"] > 0 and lidar["worst_ms"] > 150
    assert processed + lidar["dropped"] + summary["queues"]["lidar"]["dropped"] == scans
    assert tracking["checked"] >= processed - 1 and tracking["overruns"] == tracking["checked"] > 0
    assert summary["health"]["deadlines"]["lidar"]["dropped"] == lidar["dropped"]  # in the health view
