"""report.html: self-contained, escaped, numbers as given; and it renders in headless Chromium."""

from __future__ import annotations

import base64
import math
import re
import shutil
import subprocess
from html.parser import HTMLParser

import cv2
import numpy as np
import pytest

from seawatch.reporting import RunRecord, SampleFrame
from seawatch.reporting.html import format_value, render_report, write_report
from seawatch.reporting.overlay import BOX_RGB, HORIZON_RGB, draw_sample, range_colors

T0 = 1_000_000_000_000
W, H = 320, 200
CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if shutil.os.path.exists("/usr/bin/chromium") else None)


def _picture() -> np.ndarray:
    """Sky over sea (horizon at v = 80) with a dark hull at u 100..160, v 90..110."""
    img = np.zeros((H, W, 3), np.uint8)
    img[:80] = (160, 195, 235)
    img[80:] = (25, 75, 115)
    img[90:110, 100:160] = (35, 35, 35)
    return img


def _record(**overrides) -> RunRecord:
    sample = SampleFrame(
        stamp_ns=T0 + 2_500_000_000, sensor="front", rgb=_picture(), horizon=(0.0, 80.0),
        truth_horizon=(0.01, 81.0), boxes=[(100.0, 90.0, 160.0, 110.0, "boat", 0.91)],
        truth_boxes=[(98.0, 88.0, 162.0, 111.0, "boat")],
        lidar_uv=np.array([[120.0, 100.0], [140.0, 102.0], [500.0, 10.0]]), lidar_range_m=np.array([12.0, 30.0, 5.0]),
        note="a <b>bold</b> & note")
    t = [T0 + k * 1_000_000_000 for k in range(6)]
    record = RunRecord(
        title="Harbor <test> & run", bag="/data/bag <1>.mcap", duration_s=30.0, wall_s=7.5, samples=[sample],
        tracks={"7": [(tk, 10.0 + k, 20.0) for k, tk in enumerate(t)]},
        truth={"boat_1": [(tk, 10.5 + k, 20.2) for k, tk in enumerate(t)]},
        ownship=[(tk, 0.0, 2.0 * k) for k, tk in enumerate(t)],
        land=[np.array([[-50.0, 40.0], [60.0, 40.0], [60.0, 80.0], [-50.0, 80.0]])],
        stage_seconds={"front/detection": 2.25, "lidar/obstacles": 0.8125, "fusion": 0.125},
        evaluation={"Horizon errors": [{"sensor": "front", "rho_px_mean": 1.375, "theta_deg_mean": 0.0625,
                                        "frames": 450}],
                    "Detection AP <IoU 0.5>": [{"class": "boat<script>", "AP": 0.8125, "n": 12}]},
        summary={"messages": {"front": 450, "lidar": 300}, "degraded_sensors": [{"sensor": "radar",
                                                                                 "reason": "silent for 10.0 s"}],
                 "warnings": ["corrupt JPEG <skipped>"], "reader": {"truncated": False, "corrupt": 1}},
    )
    for key, value in overrides.items():
        setattr(record, key, value)
    return record


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.imgs: list[dict] = []
        self.cells: list[str] = []
        self.text: list[str] = []
        self.tags: list[str] = []
        self._in_cell = False

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        if tag == "img":
            self.imgs.append(dict(attrs))
        if tag in ("td", "th"):
            self._in_cell = True
            self.cells.append("")

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self._in_cell = False

    def handle_data(self, data):
        self.text.append(data)
        if self._in_cell:
            self.cells[-1] += data


def _parse(text: str) -> _Page:
    page = _Page()
    page.feed(text)
    return page


def _decode(uri: str) -> np.ndarray:
    head, _, payload = uri.partition(",")
    assert head in ("data:image/jpeg;base64", "data:image/png;base64"), head[:40]
    img = cv2.imdecode(np.frombuffer(base64.b64decode(payload), np.uint8), cv2.IMREAD_COLOR)
    assert img is not None
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def test_report_is_self_contained_and_tables_hold_the_numbers(tmp_path):
    path = write_report(tmp_path / "out" / "report.html", _record())
    text = path.read_text(encoding="utf-8")
    page = _parse(text)
    assert "http://" not in text and "https://" not in text and "<script" not in text and "url(" not in text
    # every picture is inline and decodes: the frame at its size, the map and the timing chart
    assert {img.get('alt') for img in page.imgs} == {f"front frame at {T0 + 2_500_000_000} ns", "bird's-eye map",
                                                    "range colours"}
    decoded = {img.get("alt"): _decode(img["src"]) for img in page.imgs}
    frame = next(v for k, v in decoded.items() if k.startswith("front frame"))
    assert frame.shape == (H, W, 3)
    map_h, map_w, _ = decoded["bird's-eye map"].shape
    assert map_w == 700 and 400 <= map_h <= 850
    # numbers as given, in the tables
    cells = page.cells
    for number in ("1.375", "0.0625", "450", "0.8125", "12", "2.25", "0.125"):
        assert number in cells, number
    # per-stage share of the wall time and real-time factor: 2.25 s of 7.5 s = 30 %, 30 s / 2.25 s = 13.33
    assert "30" in cells and "13.33" in cells
    # timing bars: widths relative to the slowest stage (2.25 s), in the order of the table
    assert re.findall(r'class="tbar" style="width:([0-9.]+)%"', text) == ["100.0", "36.1", "5.6"]
    # header: real-time factor 30 s / 7.5 s
    assert "4.00\u00d7" in "".join(page.text)
    # text from the record is escaped, never markup
    assert "<test>" not in text and "Harbor &lt;test&gt; &amp; run" in text
    assert "boat&lt;script&gt;" in text and "a &lt;b&gt;bold&lt;/b&gt; &amp; note" in text
    # the record's "<script>" stayed text: the page has no script element at all
    assert "script" not in page.tags
    joined = "".join(page.text)
    assert "degraded sensor radar" in joined and "silent for 10.0 s" in joined
    assert "corrupt JPEG <skipped>" in joined  # escaped in the file, plain text once parsed


def test_empty_record_says_not_available(tmp_path):
    record = RunRecord(title="empty", bag="none.mcap")
    text = write_report(tmp_path / "r.html", record).read_text(encoding="utf-8")
    page = _parse(text)
    joined = "".join(page.text)
    assert joined.count("not available") == 6  # warnings, frames, map, timing, evaluation, summary
    assert page.imgs == [] and "sensor health unknown" in joined and "every sensor delivered" not in joined
    # a summary without degraded sensors or warnings says that all is well
    ok = _parse(render_report(RunRecord(title="ok", bag="b", summary={"messages": {"lidar": 3}})))
    assert "every sensor delivered; no warnings" in "".join(ok.text)


def test_a_bad_frame_is_noted_and_the_rest_written():
    record = _record()
    record.samples.insert(0, SampleFrame(stamp_ns=T0, sensor="rear", rgb=np.zeros(5, np.uint8)))
    page = _parse(render_report(record))
    joined = "".join(page.text)
    assert f"not available: frame of rear at {T0} ns" in joined and "expected HxWx3 or HxW" in joined
    assert sum(img.get("class") == "frame" for img in page.imgs) == 1


def test_no_truth_is_noted_and_map_still_drawn(tmp_path):
    record = _record(truth={}, evaluation={})
    page = _parse(render_report(record))
    joined = "".join(page.text)
    assert "no ground truth in the input" in joined
    assert any(img.get("alt") == "bird's-eye map" for img in page.imgs)


def test_overlay_draws_where_told():
    sample = _record().samples[0]
    out = draw_sample(sample, range_max_m=40.0)
    assert out.shape == (H, W, 3) and not np.shares_memory(out, sample.rgb)
    # the estimated horizon (v = 80, solid green) far from boxes and the dashed truth line
    np.testing.assert_allclose(out[80, 20], HORIZON_RGB, atol=40)
    # box outline (left edge at u = 100) in the detection colour; its inside untouched
    np.testing.assert_allclose(out[100, 100], BOX_RGB, atol=40)
    assert tuple(out[100, 130]) == (35, 35, 35)
    # the lidar point at (120, 100), 12 m of 40 m, in its range colour; the one outside the image ignored
    np.testing.assert_allclose(out[100, 120], range_colors(np.array([12.0]), 40.0)[0], atol=30)
    # a wide frame is scaled down, overlays with it
    wide = SampleFrame(stamp_ns=1, sensor="front", rgb=np.zeros((400, 1920, 3), np.uint8), horizon=(0.0, 200.0))
    small = draw_sample(wide, max_width=960)
    assert small.shape == (200, 960, 3)
    assert small[100, 480, 1] > 150 and small[50, 480, 1] == 0


def test_format_value():
    assert [format_value(v) for v in (None, True, 3, 0.8125, 12.5, 1 / 3, 123456.7, math.nan, math.inf)] == \
        ["\u2013", "yes", "3", "0.8125", "12.5", "0.3333", "123457", "n/a", "\u221e"]
    assert format_value({"a": [1, 2]}) == '{"a": [1, 2]}'


def test_bad_record_is_refused(tmp_path):
    with pytest.raises(ValueError, match="expected a RunRecord"):
        render_report({"title": "x"})
    with pytest.raises(ValueError, match=r"samples\[0\]"):
        render_report(_record(samples=["frame"]))
    with pytest.raises(ValueError, match="is a directory"):
        write_report(tmp_path, _record())


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (apt-get install chromium); "
                                             "the headless rendering check needs it")
def test_report_renders_in_headless_chromium(tmp_path):
    path = write_report(tmp_path / "report.html", _record())
    shot = tmp_path / "shot.png"
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--disable-dev-shm-usage", f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={shot}",
           "--window-size=1280,2000", "--hide-scrollbars", path.resolve().as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert shot.exists(), f"chromium wrote no screenshot (rc {proc.returncode}): {proc.stderr[-2000:]}"
    img = cv2.imread(str(shot), cv2.IMREAD_COLOR)
    assert img is not None and img.shape[:2] == (2000, 1280)
    packed = (img[..., 0].astype(np.uint32) << 16) | (img[..., 1].astype(np.uint32) << 8) | img[..., 2]
    colours = np.unique(packed)
    assert len(colours) > 500, f"only {len(colours)} distinct colours: blank page?"
    # the header band (dark blue gradient) is drawn at the top, the page background below it
    assert img[10, 10, 0] > img[10, 10, 2] and img[10, 10].mean() < 160  # BGR: blue dominates
    # the sample frame is drawn where the page puts it: find the overlay picture in the screenshot
    frame = cv2.cvtColor(draw_sample(_record().samples[0], range_max_m=30.0), cv2.COLOR_RGB2BGR)
    score = cv2.matchTemplate(img, frame, cv2.TM_CCOEFF_NORMED)
    _, best, _, (x, y) = cv2.minMaxLoc(score)
    assert best > 0.97, f"the sample frame with its overlays is not in the screenshot (best match {best:.2f})"
    region = img[y:y + H, x:x + W].astype(int)
    assert region.std() > 30  # not a uniform block
    # and so is the bird's-eye map (its pale-blue water and the own ship's red path)
    water = np.all(np.abs(img.astype(int) - (247, 236, 220)) < 6, axis=2)  # #dcecf7 in BGR
    assert water.sum() > 50_000
