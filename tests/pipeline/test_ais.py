"""AIS in the run (issue 16, item 5): the target table, ``obstacles.jsonl``'s ``ais`` list,
``summary.json``'s counts, ``/seawatch/ais`` and the radar PPI in ``perception.mcap``.

The simulated recording: 8 s of the open-sea preset, seed 31 (six AIS vessels), with the
simulated platform's marine radar, IMU, GNSS and AIS receiver (AIVDM type 1 at 0.5 Hz with 2 m
of GNSS noise per axis, type 5 static data at the start).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pyais import encode_dict

from seawatch.io.report_schema import ObstacleReport
from seawatch.pipeline.ais import AisTable
from seawatch.types import AisSentence

SEED = 31


@pytest.fixture(scope="module")
def ais_bag(tmp_path_factory):
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import build_simulators, record
    from seawatch.sim.world import World

    world = World(build_preset("open-sea", SEED, duration_s=8.0))
    sims = [s for s in build_simulators(world)[0] if s.config.type in ("marine_radar", "imu", "gnss", "ais")]
    path = tmp_path_factory.mktemp("ais-bag") / "open-sea-ais.mcap"
    record(world, path, sensors=sims, progress=False)
    return path, world


@pytest.fixture(scope="module")
def ais_run(ais_bag, tmp_path_factory):
    from seawatch.pipeline import process_bag

    out = tmp_path_factory.mktemp("ais-run")
    result = process_bag(ais_bag[0], out, reader="inline", camera_worker="inline")
    return out, result.summary


def _position_report(mmsi: int, lat: float, lon: float) -> str:
    return encode_dict({"type": 1, "mmsi": mmsi, "lat": lat, "lon": lon, "speed": 3.0, "course": 90.0,
                        "heading": 91}, talker_id="AI", sentence_type="VDM", radio_channel="A")[0]


def test_ais_targets_reach_obstacles_jsonl_at_the_simulated_positions(ais_bag, ais_run):
    _, world = ais_bag
    out, summary = ais_run
    vessels = {o.mmsi: o for o in world.objects if o.ais}
    assert len(vessels) >= 2
    reports = [json.loads(line) for line in (out / "obstacles.jsonl").read_text().splitlines()]
    last = reports[-1]
    ObstacleReport.model_validate(last)  # the additive 'ais' list fits schema version 2
    assert sorted(t["mmsi"] for t in last["ais"]) == sorted(vessels)
    checked = 0
    for report in reports[10:]:
        for target in report["ais"]:
            vessel = vessels[target["mmsi"]]
            assert target["name"] == vessel.name.upper()
            assert target["ship_type"] == {"sailboat": 36, "ship": 70}.get(vessel.type.name, 37)
            t_s = world.time_s(report["stamp_ns"]) - target["age_s"]  # when that position was sent
            truth = world.objects_at(t_s).positions[vessel.object_id - 1][:2]
            # 2 m noise per axis (1 sigma): within 8 m; a report every 2 s (0.5 Hz) plus its slot and a tick
            assert math.dist(target["position"][:2], truth) < 8.0, (target, truth)
            assert target["age_s"] <= 2.3 and target["length_m"] > 0
            checked += 1
    assert checked > 100
    assert summary.ais.targets == len(vessels) and summary.ais.bad_payloads == 0
    assert summary.ais.sentences == summary.messages["ais"]
    # each vessel's type 5 static report is two sentences, joined into one message
    assert summary.ais.messages == summary.ais.sentences - len(vessels) and summary.ais.incomplete_fragments == 0


def test_the_mcap_holds_the_ais_scene_and_the_ppi_pictures(ais_run):
    from mcap.reader import make_reader

    out, summary = ais_run
    topics: dict[str, list] = {}
    with (out / "perception.mcap").open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            topics.setdefault(channel.topic, []).append(json.loads(message.data))
    scene = topics["/seawatch/ais"][-1]
    assert len(scene["entities"]) >= 2 and all(e["id"].startswith("ais/") for e in scene["entities"])
    ppi = topics["/seawatch/radar/ppi"]
    # one picture per full revolution at most once a second: 8 s at 2.5 s a turn gives 2-3
    assert 2 <= len(ppi) <= 3 and all(p["format"] == "png" for p in ppi)
    assert summary.stage_calls["output/ppi"] == len(ppi)
    html = (out / "report.html").read_text()
    assert 'id="ppi"' in html and "PPI of radar" in html


def test_a_malformed_ais_payload_is_counted_and_the_rest_kept():
    table = AisTable(max_age_s=60.0)
    good = _position_report(257000001, 63.44, 10.40)
    other = _position_report(257000002, 63.45, 10.41)
    body = good[1:good.index("*")].split(",")
    body[5] = body[5][:10] + "~" + body[5][11:]  # '~' is outside the 6-bit alphabet
    text = ",".join(body)
    checksum = 0
    for ch in text:
        checksum ^= ord(ch)
    bad = f"!{text}*{checksum:02X}"
    for k, sentence in enumerate([good, bad, other]):
        table.take(AisSentence(1_000_000_000 * (k + 1), "ais", "ais_link", sentence))
    stats = table.stats()
    assert stats.bad_payloads == 1 and stats.messages == 2 and stats.targets == 2
    targets = table.current(3_000_000_000)
    assert [t.mmsi for t in targets] == [257000001, 257000002]
    assert targets[0].latitude_deg == pytest.approx(63.44, abs=1e-5)
    assert targets[0].sog_mps == pytest.approx(3.0 * 1852 / 3600, abs=1e-3)
    assert targets[0].heading_rad == pytest.approx(math.radians(91))


def test_stale_targets_age_out_and_positions_interpolate():
    table = AisTable(max_age_s=10.0, keep_history=True)
    table.feed(_position_report(257000001, 63.0, 10.0), 0)
    table.feed(_position_report(257000001, 63.001, 10.002), 4_000_000_000)
    lat, lon = table.position_at(257000001, 1_000_000_000)
    assert lat == pytest.approx(63.00025) and lon == pytest.approx(10.0005)
    assert table.position_at(257000001, 20_000_000_000) is None  # 16 s after the last report
    assert len(table.current(5_000_000_000)) == 1
    assert table.current(15_000_000_000) == [] and table.aged_out == 1
    assert table.current(16_000_000_000) == [] and table.aged_out == 1  # counted once
    with pytest.raises(ValueError, match="processing.ais.max_age_s"):
        AisTable(max_age_s=0.0)


def test_entries_give_map_positions_range_and_bearing():
    from seawatch.geometry.geodesy import LocalTangentPlane

    plane = LocalTangentPlane(63.0, 10.0, 0.0)
    lat, lon, _ = plane.enu_to_geodetic(300.0, 400.0, 0.0)
    table = AisTable(max_age_s=60.0)
    table.feed(_position_report(257000009, float(lat), float(lon)), 0)
    (entry,) = table.entries(1_000_000_000, plane, np.zeros(3))
    # AIS positions come in 1/10000 minute (0.19 m)
    assert entry["position"][0] == pytest.approx(300.0, abs=0.3) and entry["position"][1] == pytest.approx(400, abs=0.3)
    assert entry["range_m"] == pytest.approx(500.0, abs=0.3)
    assert entry["bearing_true_rad"] == pytest.approx(math.atan2(300, 400), abs=1e-3)
    assert entry["name"] is None and entry["length_m"] is None and entry["age_s"] == 1.0


def test_the_foxglove_cube_is_centred_on_the_hull_not_the_ais_antenna():
    from seawatch.pipeline.sinks.mcap import ais_scene

    target = {"position": [100.0, 50.0, 0.0], "heading_true_rad": math.pi / 2, "course_over_ground_true_rad": None,
              "to_bow_m": 10.0, "to_stern_m": 30.0, "to_port_m": 2.0, "to_starboard_m": 6.0, "length_m": 40.0,
              "width_m": 8.0, "name": "TANKER", "mmsi": 257000001}
    (entity,) = ais_scene(1_000_000_000, [target])["entities"]
    cube = entity["cubes"][0]
    # heading east: the antenna is 10 m from the bow, 30 m from the stern, 6 m from starboard
    # (south) and 2 m from port: the hull's centre is 10 m west and 2 m south of it
    assert cube["pose"]["position"] == pytest.approx({"x": 90.0, "y": 48.0, "z": 0.0})
    assert cube["size"] == {"x": 40.0, "y": 8.0, "z": 2.0}
    assert "TANKER 257000001" in entity["texts"][0]["text"]
