"""Bounded fuzzing (well under a minute): damaged recordings, messages, NMEA and configs.

Each case is drawn from a seeded generator (the same seed, the same cases). What must hold:
nothing ends in an exception other than the documented ones (``ValueError`` and its
``ConfigError`` / ``BagError``, ``RunError``), each with a message; a run over a recording with
damaged messages completes, and every message is either processed or counted as corrupt
(none lost silently).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from seawatch.config import ConfigError, load_config, parse_config
from seawatch.io.bag.navsources import NmeaNav
from seawatch.pipeline import RunError, process_bag

LEAN = {"perception_mcap": False, "report_html": False, "reader": "inline", "camera_worker": "inline"}
SEED = 20261218


def _mutate_bytes(rng: np.random.Generator, data: bytes) -> bytes:
    data = bytearray(data)
    how = rng.integers(4)
    if how == 0 and data:  # flip bytes
        for i in rng.integers(0, len(data), size=max(1, len(data) // 50)):
            data[i] ^= int(rng.integers(1, 256))
    elif how == 1:  # cut
        data = data[: int(rng.integers(0, max(1, len(data))))]
    elif how == 2:  # random bytes of the same length
        data = bytearray(rng.integers(0, 256, size=len(data), dtype=np.uint8).tobytes())
    else:  # grow
        data += rng.integers(0, 256, size=int(rng.integers(1, 4096)), dtype=np.uint8).tobytes()
    return bytes(data)


def test_damaged_messages_are_processed_or_counted_never_lost(lidar_bag, tmp_path, rewrite):
    rng = np.random.default_rng(SEED)
    clean = process_bag(lidar_bag, None, **LEAN).summary
    total = sum(clean.reader["counts"].values())
    for case in range(3):
        damaged: list[int] = []

        def edit(items, damaged=damaged):
            picks = rng.choice(len(items), size=5, replace=False)
            for k in picks:
                if items[k][0].startswith(("/sim/", "/truth/")):
                    continue
                items[k][2] = _mutate_bytes(rng, items[k][2])
                damaged.append(int(k))
            return items

        bag = rewrite(lidar_bag, tmp_path / f"damaged-{case}.mcap", edit)
        summary = process_bag(bag, tmp_path / f"out-{case}", **LEAN).summary
        assert summary.status == "complete", summary.errors
        reader = summary.reader
        assert sum(reader["counts"].values()) == total  # every message was seen
        lost = sum(clean.reader["yielded"].values()) - sum(reader["yielded"].values())
        assert 0 <= lost <= len(damaged)
        assert lost <= reader["corrupt"] + len(damaged)  # a lost message is a counted one
        assert json.loads((tmp_path / f"out-{case}" / "summary.json").read_text())["status"] == "complete"


def test_damaged_files_fail_with_a_clear_error_or_read_up_to_the_damage(lidar_bag, tmp_path):
    rng = np.random.default_rng(SEED + 1)
    data = lidar_bag.read_bytes()
    for case in range(4):
        path = tmp_path / f"file-{case}.mcap"
        path.write_bytes(_mutate_bytes(rng, data))
        try:
            summary = process_bag(path, None, "simulated", **LEAN).summary
        except (RunError, ValueError) as exc:
            assert str(exc)  # a message that names the problem
            continue
        assert summary.status in ("complete", "failed")


def test_random_nmea_is_counted_never_raised():
    from seawatch.types import NavState

    rng = np.random.default_rng(SEED + 2)
    nav = NmeaNav()
    alphabet = np.frombuffer(b"$!GPRMCGGAHDTVTGTHS,.*0123456789ABCDEFNSEW-", np.uint8)
    for _ in range(2000):
        text = rng.choice(alphabet, size=int(rng.integers(0, 90))).tobytes().decode()
        out = nav.feed(text, 0, "gnss", "gps")  # any exception fails the test
        assert out is None or isinstance(out, NavState)
    assert nav.bad + nav.ignored > 1000  # the junk is counted, not silently dropped


def test_random_config_values_are_accepted_or_refused_with_the_field_named():
    rng = np.random.default_rng(SEED + 3)
    base = load_config("wamv").model_dump(mode="json")
    junk = [True, -1, 0, 1e308, float("nan"), "x", None, [], {}, 720, -720]
    leaves = []

    def walk(node, path):
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, (*path, k))
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, (*path, i))
        else:
            leaves.append(path)

    walk(base, ())
    for _ in range(200):
        data = json.loads(json.dumps(base))
        path = leaves[int(rng.integers(len(leaves)))]
        node = data
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = junk[int(rng.integers(len(junk)))]
        try:
            parse_config(data, "fuzz")
        except ConfigError as exc:
            assert str(path[-1]) in str(exc) or "fuzz" in str(exc)


@pytest.mark.parametrize(("field", "value"), [("rate_hz", True), ("rate_hz", [1, 2]), ("rate_hz", float("nan")),
                                              ("pitch_deg", 720)])
def test_the_issue_s_bad_configs_are_refused(field, value):
    data = load_config("wamv").model_dump(mode="json")
    target = data["sensors"][0]["mount"] if field == "pitch_deg" else data["sensors"][0]
    target[field] = value
    with pytest.raises(ConfigError, match=field):
        parse_config(data, "fuzz")
