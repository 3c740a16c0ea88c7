"""Recorder: one ROS 2 MCAP per run, read back by rosbags and the mcap library, byte-reproducible.

The sensor simulators are small deterministic fakes (below; ``tests/io/test_bag.py`` reuses
them) running in the real :class:`World` of a tiny scenario, so these tests do not depend on
the real simulators and stay fast.
"""

from __future__ import annotations

import json
import zlib
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from seawatch.config.scenario import load_scenario, parse_scenario
from seawatch.sim.sensors import AisSentence, ImuSample, SimSample
from seawatch.sim.world import World
from seawatch.types import CameraFrame, NavState, PointCloud, RadarSweep

# -- fake simulators -------------------------------------------------------------------------


class FakeSensor:
    """Deterministic: every sample is a function of (seed, sensor name, t) only."""

    rate_hz = 5.0

    def __init__(self, world: World, name: str, rate_hz: float | None = None):
        self.world = world
        self.name = name
        self.cfg = world.config.sensor(name)
        if rate_hz is not None:
            self.rate_hz = rate_hz

    def sample_times(self):
        return self.world.sample_times(self.rate_hz)

    def rng(self, t: float) -> np.random.Generator:
        return np.random.default_rng([self.world.seed, zlib.crc32(self.name.encode()), int(round(t * 1e3))])

    def stamp(self, t: float) -> int:
        return self.world.stamp_ns(t)


class FakeCamera(FakeSensor):
    def measure(self, t):
        rng = self.rng(t)
        h, w = 48, 64
        yy, xx = np.mgrid[0:h, 0:w]
        base = np.stack([xx * 4, yy * 5, (xx + yy) * 2], axis=-1).astype(np.float64)
        image = np.clip(base + rng.normal(0, 2, (h, w, 3)), 0, 255).astype(np.uint8)
        instance = np.zeros((h, w), np.uint16)
        instance[10:20, 30:40] = 2
        semantic = np.zeros((h, w), np.int32)
        semantic[30:, :] = -1  # land
        frame = CameraFrame(self.stamp(t), self.name, self.cfg.frame_id, image)
        truth = {"objects": [{"id": 2, "box": [30, 10, 40, 20]}], "t": t,
                 "masks": {"instance": instance, "semantic": semantic}}
        return [SimSample(frame, truth)]


class FakeLidar(FakeSensor):
    def measure(self, t):
        rng = self.rng(t)
        n = 40
        xyz = rng.uniform(-20, 20, (n, 3)).astype(np.float32)
        fields = {
            "intensity": rng.uniform(0, 1, n).astype(np.float32),
            "ring": rng.integers(0, 16, n).astype(np.uint16),
            "object_id": rng.integers(-2, 4, n).astype(np.int64),
            "time": rng.uniform(0, 0.1, n),
        }
        cloud = PointCloud(self.stamp(t), self.name, self.cfg.frame_id, xyz, fields)
        return [SimSample(cloud, {"n_points": n, "object_ids": np.unique(fields["object_id"])})]


class FakeRadar(FakeSensor):
    rate_hz = 1.0

    def measure(self, t):
        rng = self.rng(t)
        spokes, cells = 16, 32
        stamp = self.stamp(t)
        sweep = RadarSweep(
            stamp, self.name, self.cfg.frame_id,
            azimuths=np.linspace(0, 2 * np.pi, spokes, endpoint=False),
            intensities=rng.integers(0, 256, (spokes, cells)).astype(np.uint8),
            range_resolution_m=2.5,
            spoke_stamps_ns=stamp - 1_000_000_000 + np.arange(spokes, dtype=np.int64) * 62_500_000,
            range_start_m=1.0,
        )
        cloud = PointCloud(stamp, self.name, self.cfg.frame_id, rng.uniform(-100, 100, (5, 3)).astype(np.float32),
                           {"intensity": rng.uniform(40, 255, 5).astype(np.float32)})
        return [SimSample(sweep, {"targets": 1}), SimSample(cloud, {"points_from": "sweep"})]


class FakeMmWave(FakeSensor):
    def measure(self, t):
        rng = self.rng(t)
        n = 6
        cloud = PointCloud(self.stamp(t), self.name, self.cfg.frame_id, rng.uniform(0, 30, (n, 3)).astype(np.float32),
                           {"velocity": rng.normal(0, 1, n).astype(np.float32), "power": rng.uniform(0, 50, n)})
        return [SimSample(cloud, None)]


class FakeImu(FakeSensor):
    rate_hz = 20.0

    def measure(self, t):
        own = self.world.ownship(t)
        q = own.world_from_base.quaternion_xyzw()
        rng = self.rng(t)
        sample = ImuSample(self.stamp(t), self.name, self.cfg.frame_id, q,
                           own.angular_velocity + rng.normal(0, 1e-3, 3), np.array([0.0, 0.0, 9.81]))
        return [SimSample(sample, None)]


class FakeGnss(FakeSensor):
    def measure(self, t):
        rng = self.rng(t)
        own = self.world.ownship(t)
        nav = NavState(self.stamp(t), self.name, self.cfg.frame_id,
                       latitude_deg=63.4389 + own.position[1] * 9e-6 + rng.normal(0, 1e-7),
                       longitude_deg=10.399 + own.position[0] * 2e-5, altitude_m=0.5,
                       velocity_enu=own.velocity, angular_velocity=own.angular_velocity,
                       position_covariance=np.diag([0.25, 0.25, 1.0]))
        return [SimSample(nav, {"position_enu": own.position})]


class FakeAis(FakeSensor):
    rate_hz = 1.0

    def measure(self, t):
        return [SimSample(AisSentence(self.stamp(t), self.name, self.cfg.frame_id,
                                      f"!AIVDM,1,1,,A,13u?etPv2;0n:dDPwUM1U1Cb069D,0*{int(t) % 10}C"), None)]


FAKES = {"front": FakeCamera, "lidar": FakeLidar, "radar": FakeRadar, "mmwave": FakeMmWave,
         "imu": FakeImu, "gnss": FakeGnss, "ais": FakeAis}


def tiny_scenario(seed: int = 1, duration_s: float = 2.0):
    return parse_scenario({
        "name": "tiny", "seed": seed, "duration_s": duration_s, "platform": "simulated",
        "ownship": {"speed_mps": 2.0, "waypoints": [[0, 40]]},
        "objects": [{"type": "buoy_red", "x_m": 5, "y_m": 20},
                    {"type": "boat", "x_m": -10, "y_m": 40, "motion": {"model": "constant_velocity", "speed_mps": 2}}],
    })


def fake_world_and_sensors(seed: int = 1, duration_s: float = 2.0):
    world = World(tiny_scenario(seed, duration_s))
    return world, [cls(world, name) for name, cls in FAKES.items()]


def record_fake(path: Path, seed: int = 1, **kwargs):
    from seawatch.sim.recorder import record

    world, sensors = fake_world_and_sensors(seed)
    return record(world, path, sensors=sensors, progress=False, **kwargs)


# -- tests -----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "tiny.mcap"
    result = record_fake(path, with_masks=True)
    return path, result


def test_counts_topics_and_types(bag):
    path, result = bag
    c = result.counts
    assert c["/camera/front/image_raw/compressed"] == 10 and c["/camera/front/camera_info"] == 10
    assert c["/lidar/points"] == 10 and c["/mmwave/points"] == 10
    assert c["/radar/spokes"] == 2 and c["/radar/spokes/points"] == 2
    assert c["/imu/data"] == 40 and c["/gnss/fix"] == 10 and c["/gnss/vel"] == 10 and c["/ais/nmea"] == 2
    assert c["/tf"] == 40 and c["/truth/world"] == 20 and c["/tf_static"] == 1 and c["/sim/scenario"] == 1
    assert c["/truth/front"] == 10 and c["/truth/radar"] == 2 and c["/truth/radar/points"] == 2
    assert c["/truth/front/mask/instance"] == 10 and c["/truth/front/mask/semantic"] == 10
    assert "/truth/mmwave" not in c  # no truth, no topic
    assert result.types["/radar/spokes"] == "seawatch_msgs/msg/RadarSweep"
    assert result.types["/ais/nmea"] == "nmea_msgs/msg/Sentence"
    assert result.types["/camera/front/image_raw/compressed"] == "sensor_msgs/msg/CompressedImage"
    assert result.duration_s == 2.0 and result.real_time_factor > 0 and not result.interrupted
    assert result.messages == sum(c.values()) and result.size_bytes == path.stat().st_size


def test_rosbags_reads_every_message(bag):
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader

    path, result = bag
    seen: dict[str, int] = {}
    with AnyReader([path]) as reader:  # types from the embedded schemas only
        for conn, timestamp, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            seen[conn.topic] = seen.get(conn.topic, 0) + 1
            if hasattr(msg, "header"):
                stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                assert stamp == timestamp  # log time = header stamp
    assert seen == result.counts
    with Reader(path) as reader:
        assert reader.message_count == result.messages
        assert {c.topic: c.msgtype for c in reader.connections} == result.types
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        assert qos["/tf_static"][0].durability.name == "TRANSIENT_LOCAL"
        assert qos["/tf"][0].durability.name == "VOLATILE"


def test_mcap_library_reads_it_with_ros2_profile(bag):
    from mcap.reader import make_reader

    path, result = bag
    with path.open("rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        assert summary.statistics.message_count == result.messages
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        sweep = next(s for s in summary.schemas.values() if s.name == "seawatch_msgs/msg/RadarSweep")
        assert b"\n" + b"=" * 80 + b"\nMSG: std_msgs/Header\n" in sweep.data
        times = [m.log_time for _, _, m in reader.iter_messages(log_time_order=False)]
        assert len(times) == result.messages and times == sorted(times)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert yaml.safe_load(meta["seawatch"]["scenario_yaml"])["name"] == "tiny"
    assert json.loads(meta["seawatch"]["platform_config_json"])["platform"]["name"] == "simulated"


def test_same_seed_same_bytes_different_seed_differs(tmp_path, bag):
    path, _ = bag
    again = tmp_path / "again.mcap"
    record_fake(again, with_masks=True)
    assert again.read_bytes() == path.read_bytes()
    other = tmp_path / "other.mcap"
    record_fake(other, seed=2, with_masks=True)
    assert other.read_bytes() != path.read_bytes()


def test_static_tf_has_every_mount_and_the_optical_frame(bag):
    from seawatch.geometry.transforms import camera_optical_from_body
    from seawatch.io import BagReader

    path, _ = bag
    reader = BagReader(path)
    for _ in reader:
        pass
    tf = reader.static_transforms
    world, _ = fake_world_and_sensors()
    assert tf["front_link"][0] == "base_link"
    assert tf["front_link"][1].allclose(world.base_from_sensor("front"), atol_m=1e-9, atol_rad=1e-9)
    assert tf["camera_front_optical"][0] == "front_link"
    assert tf["camera_front_optical"][1].allclose(camera_optical_from_body().inverse(), atol_rad=1e-9)
    for name, frame in (("lidar", "velodyne"), ("radar", "radar"), ("imu", "imu_link"), ("gnss", "gnss_link")):
        assert tf[frame][0] == "base_link"
        assert tf[frame][1].allclose(world.base_from_sensor(name), atol_m=1e-9, atol_rad=1e-9)


def test_scenario_and_config_from_bag_reproduce_the_run(bag, tmp_path):
    from seawatch.io import config_from_bag, scenario_from_bag
    from seawatch.sim.recorder import record

    path, _ = bag
    scenario = scenario_from_bag(path)
    assert scenario == tiny_scenario()
    config = config_from_bag(path)
    world = World(scenario, config)
    assert config == World(tiny_scenario()).config
    again = tmp_path / "replayed.mcap"
    record(world, again, sensors=[cls(world, n) for n, cls in FAKES.items()], progress=False, with_masks=True)
    assert again.read_bytes() == path.read_bytes()


class _Explodes(FakeSensor):
    def __init__(self, world, name, error):
        super().__init__(world, name)
        self.error = error

    def measure(self, t):
        if t >= 1.0:
            raise self.error
        return FakeAis.measure(self, t)


def test_interrupt_and_error_still_finish_the_file(tmp_path):
    from mcap.reader import make_reader
    from rosbags.rosbag2 import Reader

    from seawatch.sim.recorder import record

    world, _ = fake_world_and_sensors()
    path = tmp_path / "ctrl_c.mcap"
    result = record(world, path, sensors=[_Explodes(world, "ais", KeyboardInterrupt())], progress=False)
    assert result.interrupted and result.duration_s <= 1.0 and "interrupted" in result.warnings[0]
    with Reader(path) as reader:  # needs the footer: the file was finished
        assert reader.message_count == result.messages
    path = tmp_path / "error.mcap"
    with pytest.raises(RuntimeError, match="boom"):
        record(world, path, sensors=[_Explodes(world, "ais", RuntimeError("boom"))], progress=False)
    with path.open("rb") as f:
        assert make_reader(f).get_summary().statistics.message_count > 0


def test_progress_callback_and_bad_arguments(tmp_path):
    from seawatch.sim.recorder import record

    world, sensors = fake_world_and_sensors(duration_s=0.5)
    calls = []
    record(world, tmp_path / "p.mcap", sensors=sensors[:1], progress=lambda t, d: calls.append((t, d)))
    assert calls and calls[-1][1] == 0.5 and all(a[0] <= b[0] for a, b in zip(calls, calls[1:], strict=False))
    with pytest.raises(ValueError, match="mcap"):
        record(world, tmp_path / "p.bag", sensors=sensors[:1], progress=False)


def test_build_simulators_skips_missing_modules(monkeypatch):
    from seawatch.sim import recorder

    monkeypatch.setattr(recorder, "SIMULATOR_CLASSES", {
        "camera": ("seawatch.sim.no_such_camera_module", "CameraSimulator"),
        "imu": ("seawatch.sim.sensors", "NoSuchClass"),
    })
    world = World(tiny_scenario())
    sims, skipped = recorder.build_simulators(world)
    assert sims == []
    text = "\n".join(skipped)
    assert "'front' (camera): seawatch.sim.no_such_camera_module does not exist yet" in text
    assert "NoSuchClass does not exist yet" in text
    assert "'lidar': no simulator for type 'lidar'" in text


# -- CLI -------------------------------------------------------------------------------------


def _cli(*args):
    from seawatch.cli import app

    return CliRunner().invoke(app, ["simulate", *args])


def test_cli_list_shows_the_seven_presets():
    from seawatch.sim.presets import preset_names

    result = _cli("--list")
    assert result.exit_code == 0, result.output
    assert len(preset_names()) == 7
    for name in preset_names():
        assert name in result.output


def test_cli_dump_scenario_writes_loadable_yaml(tmp_path):
    out = tmp_path / "gate.yaml"
    result = _cli("--scenario", "gate", "--seed", "3", "--duration", "12", "--dump-scenario", str(out))
    assert result.exit_code == 0, result.output
    scenario = load_scenario(out)
    assert scenario.name == "gate" and scenario.seed == 3 and scenario.duration_s == 12.0


def test_cli_bad_scenario_exits_2_naming_the_field(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nduration_s: 5\nconditions: {sea_stat: 2}\nobjects:\n  - {type: wale, x_m: 1, y_m: 2}\n")
    result = _cli("--scenario", str(bad), "--out", str(tmp_path / "x.mcap"))
    assert result.exit_code == 2
    assert "conditions.sea_stat: unknown field" in result.output
    assert "objects[0].type" in result.output
    assert _cli("--scenario", "no-such-preset").exit_code == 2
    assert _cli("--scenario", "gate", "--duration", "-1", "--dump-scenario", str(tmp_path / "d.yaml")).exit_code == 2


def test_cli_simulate_records_and_prints_a_summary(tmp_path, monkeypatch):
    from seawatch.sim import recorder

    monkeypatch.setattr(recorder, "build_simulators",
                        lambda world, with_masks=False: ([FakeImu(world, "imu"), FakeAis(world, "ais")], ["sensor 'x': skipped"]))
    scenario = tmp_path / "tiny.yaml"
    scenario.write_text(yaml.safe_dump(tiny_scenario().model_dump(mode="json")))
    out = tmp_path / "run.mcap"
    result = _cli("--scenario", str(scenario), "--duration", "1", "--out", str(out), "--no-progress")
    assert result.exit_code == 0, result.output
    assert out.is_file()
    assert "/imu/data" in result.output and "real-time factor" in result.output and "skipped" in result.output
