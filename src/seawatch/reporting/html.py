"""``report.html``: one self-contained page that shows what a run saw, did and scored.

Issue 8 (end-to-end), deliverable 2. :func:`write_report` turns a
:class:`~seawatch.reporting.record.RunRecord` into a single HTML file with everything inline:
pictures are base64 ``data:`` URIs (JPEG for camera frames, PNG for plots), the CSS is in a
``<style>`` element, and there is no script and no external URL, so the file can be mailed,
archived or opened offline. All text from the record is escaped with :func:`html.escape`.

Sections, top to bottom:

1. header: title, bag, recording duration, processing wall time and the real-time factor
   (duration / wall time), and key counts;
2. warnings: degraded sensors (``summary["degraded_sensors"]``) and warnings
   (``summary["warnings"]``);
3. side by side, a bird's-eye map (matplotlib, Agg backend: land polygons, the own ship's path,
   ground-truth tracks dashed, fused tracks, in the run's ENU frame) and the per-stage timing
   (a table whose rows carry their bars, drawn with inline CSS: seconds, share of the wall
   time, real-time factor of each stage alone);
   AIS targets (yellow diamonds with the name or MMSI, :attr:`RunRecord.ais`);
   then the last radar PPI picture of each radar (:attr:`RunRecord.ppi`);
4. sample frames (:func:`seawatch.reporting.overlay.draw_sample`): estimated and true horizon,
   detector and truth boxes, lidar points coloured by range;
5. evaluation: every table of ``record.evaluation`` (rows of dicts) rendered as it is;
6. the rest of ``record.summary`` (messages per sensor, reader statistics, ...) as tables.

A section with nothing to show says so ("not available: ..."). matplotlib is a core
dependency; should it be missing, the map is replaced by that note and the rest of the
report is still written.

Number format in tables: integers as they are; floats with 4 significant digits (``0.8125``,
``12.5``, ``3.142``), in fixed notation up to 10^6 (``123457`` for 123456.7).
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from seawatch.reporting.overlay import (
    BOX_RGB,
    HORIZON_RGB,
    TRUTH_BOX_RGB,
    draw_sample,
    range_colorbar,
)
from seawatch.reporting.record import RunRecord, SampleFrame

__all__ = ["format_value", "write_report", "render_report"]

#: summary keys shown in their own sections, not again in the generic tables
#: width of the map (inches at 100 dpi: 700 pixels, about the width it is shown at)
MAP_WIDTH_IN = 7.0

_SHOWN_ELSEWHERE = {"degraded_sensors", "warnings", "stage_seconds", "wall_seconds", "bag"}

_CSS = """
:root { --ink:#1d2733; --muted:#5b6b7c; --line:#d8e0e8; --bg:#f3f6f9; --card:#fff; --accent:#0b6e99; }
* { box-sizing: border-box; }
body { margin:0; font:15px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,"DejaVu Sans",sans-serif;
       color:var(--ink); background:var(--bg); }
header { background:linear-gradient(120deg,#0a3d62,#0b6e99 60%,#1a936f); color:#fff; padding:22px 32px 18px; }
header h1 { margin:0 0 4px; font-size:26px; letter-spacing:.3px; }
header .bag { opacity:.85; font-family:ui-monospace,Menlo,Consolas,monospace; font-size:13px; word-break:break-all; }
.kpis { display:flex; flex-wrap:wrap; gap:12px; margin-top:14px; }
.kpi { background:rgba(255,255,255,.14); border-radius:8px; padding:8px 14px; min-width:120px; }
.kpi .v { font-size:21px; font-weight:650; }
.kpi .k { font-size:12px; opacity:.85; text-transform:uppercase; letter-spacing:.6px; }
main { padding:8px 32px 40px; max-width:1500px; }
section { background:var(--card); border:1px solid var(--line); border-radius:10px; margin:18px 0;
          padding:14px 20px 18px; }
h2 { font-size:19px; margin:2px 0 12px; color:#0a3d62; }
h3 { font-size:15px; margin:14px 0 6px; color:var(--muted); }
.frames { display:flex; flex-direction:column; gap:18px; }
figure { margin:0; }
figure img { max-width:100%; height:auto; border-radius:6px; display:block; }
figcaption { color:var(--muted); font-size:13px; margin-top:4px; }
.plot img { max-width:100%; height:auto; }
.legend { display:flex; flex-wrap:wrap; gap:18px; align-items:center; font-size:13px; color:var(--muted);
          margin:0 0 10px; }
.sw { display:inline-block; width:26px; height:0; vertical-align:middle; margin-right:6px; border-top:3px solid; }
.sw.dash { border-top-style:dashed; }
.bar img { vertical-align:middle; border-radius:3px; margin:0 6px; }
table { border-collapse:collapse; margin:4px 0 10px; font-size:13.5px; }
th, td { border-bottom:1px solid var(--line); padding:4px 10px; text-align:left; vertical-align:top; }
th { background:#eef3f7; font-weight:600; }
td.num { text-align:right; font-variant-numeric:tabular-nums; font-family:ui-monospace,Menlo,Consolas,monospace; }
.na { color:var(--muted); font-style:italic; background:#f6f8fa; border:1px dashed var(--line);
      border-radius:6px; padding:10px 14px; }
.alert { border-left:5px solid #d9822b; background:#fff7ec; padding:8px 14px; border-radius:4px; margin:6px 0; }
.alert.ok { border-color:#1a936f; background:#effaf5; }
.scroll { max-width:100%; overflow-x:auto; }
table.timing { width:100%; }
td.barcell { width:34%; min-width:90px; padding-right:2px; }
table.timing th, table.timing td { padding:4px 7px; }
table.timing th { white-space:nowrap; }
.tbar { display:block; height:13px; background:linear-gradient(90deg,#0b6e99,#1a936f); border-radius:2px;
        min-width:1px; }
.tables > div { max-width:100%; }
.tables { display:flex; flex-wrap:wrap; gap:6px 28px; align-items:flex-start; }
.tables h3 { margin-top:6px; }
details summary { cursor:pointer; color:var(--muted); margin:6px 0; }
.row { display:grid; grid-template-columns:minmax(0,1fr) minmax(0,1fr); gap:0 18px; align-items:start; }
.row > section { margin:18px 0 0; }
@media (max-width:1000px) { .row { grid-template-columns:1fr; } }
code { font-family:ui-monospace,Menlo,Consolas,monospace; font-size:12.5px; }
"""


# --- formatting ------------------------------------------------------------------------------

def format_value(value: Any) -> str:
    """Display text of one table cell (not yet escaped); see the module docstring."""
    if value is None:
        return "\u2013"
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        v = float(value)
        if math.isnan(v):
            return "n/a"
        if math.isinf(v):
            return "\u221e" if v > 0 else "-\u221e"
        if v != 0 and 1e4 <= abs(v) < 1e6:
            return f"{v:.0f}"
        return f"{v:.4g}"
    if isinstance(value, str):
        return value
    if isinstance(value, np.ndarray):
        value = value.tolist()
    try:
        return json.dumps(value, default=str, separators=(", ", ": "))
    except (TypeError, ValueError):
        return str(value)


def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool | np.bool_)


def _cell(value: Any, tag: str = "td") -> str:
    cls = ' class="num"' if _is_number(value) else ""
    return f"<{tag}{cls}>{_e(format_value(value))}</{tag}>"


def _table(rows: Sequence[Mapping[str, Any]], columns: Sequence[str] | None = None) -> str:
    """Rows of dicts as a table; columns in order of first appearance."""
    if columns is None:
        columns = []
        for row in rows:
            for key in row:
                if key not in columns:
                    columns.append(key)
    head = "".join(f"<th>{_e(c)}</th>" for c in columns)
    body = "".join("<tr>" + "".join(_cell(row.get(c)) for c in columns) + "</tr>" for row in rows)
    return f'<div class="scroll"><table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>'


def _mapping_table(mapping: Mapping[str, Any], key_name: str = "") -> str:
    """A dict as a table: scalars as key/value rows, a dict of dicts as one row per key."""
    if mapping and all(isinstance(v, Mapping) for v in mapping.values()):
        return _table([{key_name or "name": k, **v} for k, v in mapping.items()])
    return _table([{key_name or "name": k, "value": v} for k, v in mapping.items()])


def _na(why: str) -> str:
    return f'<p class="na">not available: {_e(why)}</p>'


def _data_uri(rgb: np.ndarray, fmt: str = "jpeg", quality: int = 88) -> str:
    bgr = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR)
    if fmt == "jpeg":
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, quality])
        mime = "image/jpeg"
    else:
        ok, buf = cv2.imencode(".png", bgr)
        mime = "image/png"
    if not ok:
        raise ValueError(f"cannot encode a picture of shape {rgb.shape}")
    return _uri(buf.tobytes(), mime)


def _uri(data: bytes, mime: str = "image/png") -> str:
    return f"data:{mime};base64," + base64.b64encode(data).decode("ascii")


def _png_uri(png: bytes) -> str:
    return _uri(png, "image/png")


# --- plots (matplotlib, Agg) -------------------------------------------------------------------

def _pyplot():
    try:
        import matplotlib
    except ImportError:
        return None
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _figure_png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    fig.clf()
    return buf.getvalue()


def _xy(history: Iterable[tuple[int, float, float]]) -> np.ndarray:
    arr = np.asarray([(e, n) for _, e, n in history], float).reshape(-1, 2)
    return arr[np.all(np.isfinite(arr), axis=1)]


def _map_png(record: RunRecord, plt) -> bytes | None:
    own = _xy(record.ownship)
    tracks = {k: _xy(v) for k, v in record.tracks.items()}
    truth = {k: _xy(v) for k, v in record.truth.items()}
    plan = record.plan or {}
    path = np.asarray(plan.get("path") or [], float).reshape(-1, 2)
    goal = np.asarray(plan.get("goal") or [], float).reshape(-1, 2)
    data = [a for a in [own, *tracks.values(), *truth.values(), path, goal] if len(a)]
    land = [np.asarray(p, float).reshape(-1, 2) for p in record.land if len(p) >= 3]
    if not data and not land:
        return None
    pts = np.vstack(data) if data else np.vstack(land)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = 0.5 * (lo + hi)
    half = 0.56 * np.maximum(hi - lo, 40.0)
    # the figure follows the data's aspect (within limits); the axes keep metres square
    ratio = float(np.clip(half[1] / half[0], 0.55, 1.2))
    fig = plt.figure(figsize=(MAP_WIDTH_IN, round(MAP_WIDTH_IN * ratio * 0.88 + 0.6, 1)))
    ax = fig.add_axes((0.1, 0.55 / fig.get_figheight(), 0.88, 1 - 0.7 / fig.get_figheight()))
    ax.set_facecolor("#dcecf7")
    for poly in land:
        ax.fill(poly[:, 0], poly[:, 1], facecolor="#e8dcb5", edgecolor="#a58f5a", linewidth=1.0, zorder=1)
    if land:
        ax.fill([], [], facecolor="#e8dcb5", edgecolor="#a58f5a", label="land (chart)")
    labelled = False
    for xy in (truth[k] for k in sorted(truth, key=str)):
        if len(xy):
            ax.plot(xy[:, 0], xy[:, 1], "--", color="#4a4a4a", linewidth=1.3, alpha=0.75, zorder=2,
                    label=None if labelled else "ground truth")
            ax.plot(xy[-1, 0], xy[-1, 1], "s", color="#4a4a4a", markersize=4, zorder=2)
            labelled = True
    # tab10 without its red (the own ship) and grey (the truth)
    palette = [plt.get_cmap("tab10")(i) for i in (0, 1, 2, 4, 5, 6, 8, 9)]
    label_tracks = len(tracks) <= 40
    labelled = False
    for i, key in enumerate(sorted(tracks, key=str)):
        xy = tracks[key]
        if not len(xy):
            continue
        color = palette[i % len(palette)]
        ax.plot(xy[:, 0], xy[:, 1], "-", color=color, linewidth=2.2, zorder=3,
                label=None if labelled else "fused tracks")
        labelled = True
        ax.plot(xy[-1, 0], xy[-1, 1], "o", color=color, markersize=5, zorder=3)
        if label_tracks:
            ax.annotate(str(key), xy[-1], xytext=(4, 4), textcoords="offset points", fontsize=8, color=color,
                        zorder=4)
    if len(own):
        ax.plot(own[:, 0], own[:, 1], "-", color="#c0392b", linewidth=2.6, zorder=5, label="own ship")
        ax.plot(own[0, 0], own[0, 1], "o", color="#c0392b", markersize=7, markerfacecolor="white", zorder=5)
        # the end marker points along the last metre-or-more of the path
        moved = np.flatnonzero(np.hypot(*(own[-1] - own).T) >= 1.0)
        step = own[-1] - own[moved[-1]] if len(moved) else np.array([1.0, 0.0])
        heading_deg = math.degrees(math.atan2(step[1], step[0]))
        ax.plot(own[-1, 0], own[-1, 1], marker=(3, 0, heading_deg - 90.0), color="#c0392b", markersize=10,
                zorder=5)
    _draw_plan(ax, plt, plan, path, goal)
    for i, (mmsi, target) in enumerate(sorted(record.ais.items())):  # AIS: a distinct marker, name or MMSI
        xy = _xy(target["track"])
        if len(xy):
            ax.plot(xy[:, 0], xy[:, 1], ":", color="#b8860b", linewidth=1.2, zorder=4)
            ax.plot(xy[-1, 0], xy[-1, 1], "D", color="#f1c40f", markeredgecolor="#7d6608", markersize=7, zorder=6,
                    label=None if i else "AIS targets")
            ax.annotate(target.get("label") or mmsi, xy[-1], xytext=(5, -10), textcoords="offset points",
                        fontsize=8, color="#7d6608", zorder=6)
    box_ratio = (ax.get_position().height * fig.get_figheight()) / (ax.get_position().width * fig.get_figwidth())
    if half[1] / half[0] < box_ratio:  # widen the shorter side of the data to the axes' shape
        half[1] = half[0] * box_ratio
    else:
        half[0] = half[1] / box_ratio
    ax.set_xlim(centre[0] - half[0], centre[0] + half[0])
    ax.set_ylim(centre[1] - half[1], centre[1] + half[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.grid(True, color="white", linewidth=0.8)
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(loc="best", fontsize=9, framealpha=0.9)
    png = _figure_png(fig)
    plt.close(fig)
    return png


def _draw_plan(ax, plt, plan: dict, path: np.ndarray, goal: np.ndarray) -> None:
    """The planner's latest state: the perception map's safety discs, the A* path, the goal."""
    labelled = False
    for east, north, radius, _label in plan.get("entries") or []:
        ax.add_patch(plt.Circle((east, north), radius, facecolor="#e74c3c", edgecolor="#c0392b", alpha=0.18,
                                zorder=2, label=None if labelled else "safety radius (map)"))
        labelled = True
    if len(path):
        ax.plot(path[:, 0], path[:, 1], "-o", color="#1e9e4a", linewidth=2.4, markersize=3.5, zorder=6,
                label=f"planned path ({plan.get('status') or 'plan'})")
    if len(goal):
        ax.plot(goal[0, 0], goal[0, 1], "*", color="#f1c40f", markeredgecolor="black", markersize=16, zorder=7,
                label="goal")


# --- sections ----------------------------------------------------------------------------------

def _duration(seconds: float) -> str:
    seconds = float(seconds)
    if seconds >= 120:
        return f"{int(seconds // 60)} min {seconds % 60:.0f} s"
    return f"{seconds:.1f} s"


def _start_ns(record: RunRecord) -> int:
    """The earliest stamp in the record (sample times are shown relative to it)."""
    stamps = [s.stamp_ns for s in record.samples]
    stamps += [h[0][0] for h in (*record.tracks.values(), *record.truth.values(), record.ownship) if h]
    return int(min(stamps)) if stamps else 0


def _summary_dict(record: RunRecord) -> dict[str, Any]:
    """The record's summary as a mapping: a :class:`~seawatch.pipeline.summary.RunSummary` (read by
    its fields) or the plain dict of an older record."""
    summary = record.summary
    if summary is None:
        return {}
    if hasattr(summary, "model_dump"):
        return summary.model_dump(mode="json")
    return dict(summary)


def _header(record: RunRecord) -> str:
    rtf = record.duration_s / record.wall_s if record.wall_s > 0 and record.duration_s > 0 else None
    summary = _summary_dict(record)
    kpis = [("recording", _duration(record.duration_s) if record.duration_s > 0 else "\u2013"),
            ("wall time", _duration(record.wall_s) if record.wall_s > 0 else "\u2013"),
            ("real-time factor", f"{rtf:.2f}\u00d7" if rtf is not None else "\u2013"),
            ("fused tracks", str(len(record.tracks))),
            ("truth objects", str(len(record.truth)) if record.truth else "\u2013")]
    messages = summary.get("messages")
    if isinstance(messages, Mapping) and messages:
        kpis.append(("messages", str(sum(int(v) for v in messages.values() if _is_number(v)))))
    cards = "".join(f'<div class="kpi"><div class="v">{_e(v)}</div><div class="k">{_e(k)}</div></div>'
                    for k, v in kpis)
    return (f"<header><h1>{_e(record.title)}</h1><div class=\"bag\">{_e(record.bag)}</div>"
            f"<div class=\"kpis\">{cards}</div></header>")


def _warnings(record: RunRecord) -> str:
    summary = _summary_dict(record)
    items = []
    for entry in summary.get("degraded_sensors") or []:
        if isinstance(entry, Mapping):
            sensor = entry.get("sensor", "?")
            rest = ", ".join(f"{k}: {format_value(v)}" for k, v in entry.items() if k != "sensor")
            items.append(f"<b>degraded sensor {_e(sensor)}</b>" + (f" \u2014 {_e(rest)}" if rest else ""))
        else:
            items.append(f"<b>degraded sensor</b> {_e(format_value(entry))}")
    for entry in summary.get("warnings") or []:
        items.append(_e(format_value(entry)))
    if not items and not summary:
        body = _na("the run wrote no summary: sensor health unknown")
    elif not items:
        body = '<div class="alert ok">every sensor delivered; no warnings</div>'
    else:
        body = "".join(f'<div class="alert">{item}</div>' for item in items)
    return f'<section id="warnings"><h2>Sensors and warnings</h2>{body}</section>'


def _frames(record: RunRecord) -> str:
    if not record.samples:
        return ('<section id="frames"><h2>Sample frames</h2>'
                + _na("no camera frames were sampled in this run") + "</section>")
    per_sample = [np.asarray(s.lidar_range_m, float).ravel() for s in record.samples
                  if s.lidar_range_m is not None and len(s.lidar_range_m)]
    ranges = np.concatenate(per_sample) if per_sample else np.zeros(0)
    ranges = ranges[np.isfinite(ranges)]
    range_max = float(np.ceil(np.percentile(ranges, 98) / 10.0) * 10.0) if len(ranges) else 100.0
    range_max = max(range_max, 10.0)
    t0 = _start_ns(record)
    figures = []
    for s in record.samples:
        try:
            picture = draw_sample(s, range_max_m=range_max)
        except (ValueError, TypeError) as exc:  # one bad frame must not cost the whole report
            figures.append(f"<figure>{_na(f'frame of {s.sensor} at {s.stamp_ns} ns: {exc}')}</figure>")
            continue
        horizon = "horizon found" if s.horizon is not None else "no horizon"
        parts = [f"<b>{_e(s.sensor)}</b>", f"t = {(s.stamp_ns - t0) * 1e-9:.1f} s", _e(horizon),
                 f"{len(s.boxes)} detection{'s' if len(s.boxes) != 1 else ''}"]
        if s.truth_boxes:
            parts.append(f"{len(s.truth_boxes)} truth")
        if s.lidar_uv is not None and len(s.lidar_uv):
            parts.append(f"{len(s.lidar_uv)} lidar points")
        if s.note:
            parts.append(_e(s.note))
        alt = _e(f"{s.sensor} frame at {s.stamp_ns} ns")
        caption = " \u00b7 ".join(parts)
        figures.append(f'<figure><img class="frame" alt="{alt}" src="{_data_uri(picture)}">'
                       f"<figcaption>{caption}</figcaption></figure>")
    bar = _data_uri(range_colorbar(160, 12), "png")
    legend = ('<div class="legend">'
              f'<span><span class="sw" style="border-color:rgb{HORIZON_RGB}"></span>estimated horizon</span>'
              f'<span><span class="sw dash" style="border-color:#777"></span>true horizon (white, dashed)</span>'
              f'<span><span class="sw" style="border-color:rgb{BOX_RGB}"></span>detections</span>'
              f'<span><span class="sw dash" style="border-color:rgb{TRUTH_BOX_RGB}"></span>truth boxes</span>'
              f'<span class="bar">lidar range 0 m<img alt="range colours" src="{bar}">{range_max:.0f} m</span>'
              "</div>")
    return f'<section id="frames"><h2>Sample frames</h2>{legend}<div class="frames">{"".join(figures)}</div></section>'


def _map(record: RunRecord, plt) -> str:
    head = '<section id="map"><h2>Bird\u2019s-eye map</h2>'
    if plt is None:
        return head + _na("matplotlib is not installed (pip install matplotlib)") + "</section>"
    png = _map_png(record, plt)
    if png is None:
        return head + _na("no own-ship path, tracks or chart in this run") + "</section>"
    notes = []
    if not record.truth:
        notes.append(_na("no ground truth in the input: only the fused tracks are drawn"))
    if not record.tracks:
        notes.append(_na("no fused tracks"))
    return (head + "".join(notes) + f'<div class="plot"><img alt="bird\'s-eye map" src="{_png_uri(png)}"></div>'
            "<p class=\"legend\">ENU metres from the configured origin; circle: start, triangle: end of the own "
            "ship's path; dots / squares: last position of a track / truth object"
            + ("; green: the latest A* plan to the goal (star), red discs: the perception map's safety radii"
               if record.plan else "") + ".</p></section>")


def _ppi(record: RunRecord) -> str:
    """The last radar PPI picture of each radar (:mod:`seawatch.pipeline.sinks.ppi`)."""
    if not record.ppi:
        return ""
    start = _start_ns(record)
    figures = [f'<figure><img alt="PPI of {_e(name)}" src="{_png_uri(png)}"><figcaption>{_e(name)}, the '
               f'revolution at {(stamp - start) * 1e-9:.1f} s</figcaption></figure>'
               for name, (stamp, png) in sorted(record.ppi.items())]
    return ('<section id="ppi"><h2>Radar PPI</h2><div class="frames">' + "".join(figures) + "</div>"
            '<p class="legend">north-up, centred on the antenna; cyan squares: detections, green diamonds: '
            "confirmed radar tracks, yellow triangles: AIS targets along their heading.</p></section>")


def _timing(record: RunRecord) -> str:
    """Per-stage seconds as a table whose rows carry their bar (inline CSS, widths relative to
    the slowest stage): the bar chart and the table in one, aligned, and no picture to render."""
    head = '<section id="timing"><h2>Per-stage timing</h2>'
    stages = {str(k): float(v) for k, v in (record.stage_seconds or {}).items()
              if _is_number(v) and math.isfinite(float(v)) and float(v) >= 0}
    if not stages:
        return head + _na("no stage timings were recorded") + "</section>"
    longest = max(stages.values()) or 1.0
    rows = []
    for name, seconds in sorted(stages.items(), key=lambda kv: -kv[1]):
        share = 100.0 * seconds / record.wall_s if record.wall_s > 0 else None
        rtf = record.duration_s / seconds if seconds > 0 and record.duration_s > 0 else None
        bar = f'<span class="tbar" style="width:{100.0 * seconds / longest:.1f}%"></span>'
        rows.append(f"<tr><td>{_e(name)}</td><td class=\"barcell\">{bar}</td>{_cell(seconds)}{_cell(share)}"
                    f"{_cell(rtf)}</tr>")
    header = "".join(f"<th>{_e(c)}</th>" for c in ("stage", "", "s", "% wall", "\u00d7 real time"))
    table = (f'<div class="scroll"><table class="timing"><thead><tr>{header}</tr></thead>'
             f"<tbody>{''.join(rows)}</tbody></table></div>")
    total = sum(stages.values())
    note = ""
    if record.wall_s > 0:
        why = ("stages that run in parallel threads overlap, so the sum can exceed the wall time"
               if total > record.wall_s else "the rest is spent outside the timed stages")
        note = (f"<p class=\"legend\">% wall: share of the {record.wall_s:.3g} s wall time; \u00d7 real time: "
                f"the recording's duration over the stage's seconds (the real-time factor of that stage alone). "
                f"Sum of the stages {total:.3g} s ({why}).</p>")
    return head + f"{table}{note}</section>"


def _evaluation(record: RunRecord) -> str:
    head = '<section id="evaluation"><h2>Evaluation</h2>'
    if not record.evaluation:
        return head + _na("the input holds no ground truth, or no stage was evaluated") + "</section>"
    parts = []
    for title, rows in record.evaluation.items():
        parts.append(f"<h3>{_e(title)}</h3>")
        if isinstance(rows, Mapping):
            parts.append(_mapping_table(rows))
        elif not rows:
            parts.append(_na("empty table"))
        elif all(isinstance(r, Mapping) for r in rows):
            parts.append(_table(rows))
        else:
            parts.append(_table([{"value": r} for r in rows]))
    return head + "".join(parts) + "</section>"


def _is_scalar(value: Any) -> bool:
    return not isinstance(value, Mapping | list | tuple | np.ndarray)


def _summary(record: RunRecord) -> str:
    """The rest of the summary, generically: scalars in one table; flat dicts that share keys
    (messages, detections, ... per sensor) merged into one table; other flat dicts and dicts
    of dicts as tables side by side; anything deeper as JSON in a closed ``<details>``."""
    head = '<section id="summary"><h2>Run summary</h2>'
    skip = _SHOWN_ELSEWHERE | ({"evaluation"} if record.evaluation else set())
    summary = {k: v for k, v in _summary_dict(record).items() if k not in skip}
    if not summary:
        return head + _na("the run wrote no summary") + "</section>"
    scalars = {k: ("none" if isinstance(v, Mapping | list | tuple) else v) for k, v in summary.items()
               if _is_scalar(v) or len(v) == 0}
    flat = {k: v for k, v in summary.items() if isinstance(v, Mapping) and v and all(map(_is_scalar, v.values()))}
    # flat dicts over the same keys (sensor names) read best as the columns of one table
    key_count: dict[str, int] = {}
    for v in flat.values():
        for key in v:
            key_count[key] = key_count.get(key, 0) + 1
    merged = {k: v for k, v in flat.items() if sum(key_count[key] > 1 for key in v) >= max(1, len(v) // 2)}
    if len(merged) < 2:
        merged = {}
    tables = []
    if scalars:
        tables.append("<div>" + _mapping_table(scalars, "item") + "</div>")
    if merged:
        rows: dict[str, dict] = {}
        for name, v in merged.items():
            for key, value in v.items():
                rows.setdefault(key, {"name": key})[name] = value
        tables.append(f"<div><h3>{_e(' / '.join(merged))}</h3>" + _table(list(rows.values()),
                      ["name", *merged]) + "</div>")
    deep = []
    for key, value in summary.items():
        if key in scalars or key in merged:
            continue
        if key in flat or (isinstance(value, Mapping) and all(isinstance(v, Mapping) for v in value.values())):
            tables.append(f"<div><h3>{_e(key)}</h3>{_mapping_table(value)}</div>")
        elif isinstance(value, list | tuple) and all(isinstance(v, Mapping) for v in value):
            tables.append(f"<div><h3>{_e(key)}</h3>{_table(list(value))}</div>")
        elif isinstance(value, list | tuple) and all(map(_is_scalar, value)):
            tables.append(f"<div><h3>{_e(key)}</h3><p>{_e(', '.join(format_value(v) for v in value))}</p></div>")
        else:
            deep.append(f"<details><summary>{_e(key)}</summary><pre><code>"
                        f"{_e(json.dumps(value, indent=1, default=str))}</code></pre></details>")
    return head + f'<div class="tables">{"".join(tables)}</div>' + "".join(deep) + "</section>"


def render_report(record: RunRecord) -> str:
    """The report's HTML text (see the module docstring)."""
    if not isinstance(record, RunRecord):
        raise ValueError(f"render_report: expected a RunRecord, got {type(record).__name__}")
    for i, s in enumerate(record.samples):
        if not isinstance(s, SampleFrame):
            raise ValueError(f"RunRecord.samples[{i}]: expected a SampleFrame, got {type(s).__name__}")
    plt = _pyplot()
    overview = f'<div class="row">{_map(record, plt)}{_timing(record)}</div>'
    body = "".join([_header(record), "<main>", _warnings(record), overview, _ppi(record), _frames(record),
                    _evaluation(record), _summary(record), "</main>"])
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{_e(record.title)}</title><style>{_CSS}</style></head><body>{body}</body></html>\n")


def write_report(path, record: RunRecord) -> Path:
    """Write ``report.html`` for ``record`` to ``path`` (parent folders are created); returns the path."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"write_report: {path} is a directory, expected a file name")
    text = render_report(record)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
    return path
