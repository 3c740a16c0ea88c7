"""Draw what the camera chain made of a frame onto the frame, for ``report.html``.

Issue 8 (end-to-end), deliverable 2: sample frames "with horizon, boxes and projected lidar
points drawn". :func:`draw_sample` takes a :class:`~seawatch.reporting.record.SampleFrame` and
returns a new ``HxWx3 uint8`` RGB picture (scaled down to at most ``max_width`` pixels) with

* the estimated horizon (``-u sin(theta) + v cos(theta) = rho``, the
  :class:`~seawatch.geometry.horizon.HorizonLine` convention) as a solid green line and the
  true horizon as a dashed white one;
* detector boxes (yellow, ``label score`` on a filled tag) and truth boxes (dashed cyan);
* lidar points projected into the frame as dots coloured by range with OpenCV's *turbo* colour
  map over ``[0, range_max_m]`` (far points drawn first, so near ones stay on top).

Everything is drawn with OpenCV (anti-aliased); nothing here needs matplotlib.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from seawatch.io.foxglove_mcap import horizon_segment
from seawatch.reporting.record import SampleFrame

__all__ = ["BOX_RGB", "HORIZON_RGB", "TRUTH_BOX_RGB", "TRUTH_HORIZON_RGB", "draw_sample", "range_colors",
           "range_colorbar"]

HORIZON_RGB = (40, 230, 90)
TRUTH_HORIZON_RGB = (255, 255, 255)
BOX_RGB = (255, 210, 30)
TRUTH_BOX_RGB = (60, 220, 255)


def range_colors(range_m: np.ndarray, range_max_m: float) -> np.ndarray:
    """``N x 3 uint8`` RGB turbo colours of ranges scaled over ``[0, range_max_m]``."""
    scaled = np.clip(np.asarray(range_m, float) / max(range_max_m, 1e-9), 0.0, 1.0)
    lut = cv2.applyColorMap(np.arange(256, dtype=np.uint8)[:, None], cv2.COLORMAP_TURBO)[:, 0, ::-1]
    return lut[np.round(scaled * 255).astype(int)]


def range_colorbar(width: int = 256, height: int = 14) -> np.ndarray:
    """A horizontal turbo strip (near on the left), for the legend of the range colours."""
    return np.repeat(range_colors(np.linspace(0.0, 1.0, width), 1.0)[None], height, axis=0)


def _dashed_polyline(img, points, color, thickness: int, dash: float, gap: float, closed: bool = False) -> None:
    pts = [np.asarray(p, float) for p in points]
    if closed:
        pts.append(pts[0])
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        length = float(np.linalg.norm(b - a))
        if length < 1e-9:
            continue
        step = (b - a) / length
        s = 0.0
        while s < length:
            e = min(s + dash, length)
            p, q = a + step * s, a + step * e
            cv2.line(img, (round(p[0]), round(p[1])), (round(q[0]), round(q[1])), color, thickness, cv2.LINE_AA)
            s = e + gap


def _tag(img, text: str, box: tuple[int, int, int, int], color, scale: float, taken: list) -> None:
    """``text`` on a filled tag next to ``box`` (u0, v0, u1, v1): above it, else below it, else
    stacked further up, whichever first overlaps no tag in ``taken`` (greedy, in drawing order);
    kept inside the image."""
    font, thick = cv2.FONT_HERSHEY_SIMPLEX, max(1, round(scale * 1.8))
    (tw, th), base = cv2.getTextSize(text, font, scale, thick)
    tag_w, tag_h = tw + 4, th + base + 3
    h, w = img.shape[:2]
    x = int(np.clip(box[0], 0, max(0, w - tag_w)))
    candidates = [box[1] - 1, box[3] + tag_h + 1] + [box[1] - 1 - k * (tag_h + 1) for k in range(1, 6)]
    for y in candidates + [box[1] - 1]:
        y = int(np.clip(y, tag_h, h - 1))
        rect = (x, y - tag_h, x + tag_w, y)
        if all(rect[2] <= r[0] or rect[0] >= r[2] or rect[3] <= r[1] or rect[1] >= r[3] for r in taken):
            break
    taken.append(rect)
    cv2.rectangle(img, rect[:2], rect[2:], color, -1)
    luminance = 0.299 * color[0] + 0.587 * color[1] + 0.114 * color[2]
    cv2.putText(img, text, (x + 2, y - base - 1), font, scale, (0, 0, 0) if luminance > 128 else (255, 255, 255),
                thick, cv2.LINE_AA)


def draw_sample(sample: SampleFrame, range_max_m: float = 100.0, max_width: int = 1280) -> np.ndarray:
    """The sample frame with its overlays (see the module docstring); never modifies ``sample``."""
    rgb = np.asarray(sample.rgb)
    if rgb.ndim == 2:
        rgb = np.repeat(rgb[:, :, None], 3, axis=2)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.shape[0] == 0 or rgb.shape[1] == 0:
        raise ValueError(f"SampleFrame.rgb ({sample.sensor}): expected HxWx3 or HxW, got shape {rgb.shape}")
    if rgb.dtype != np.uint8:  # thermal mono16 and float pictures: stretch to 8 bits for display
        finite = np.nan_to_num(rgb.astype(np.float64))
        lo, hi = float(finite.min()), float(finite.max())
        rgb = ((finite - lo) * (255.0 / max(hi - lo, 1e-12))).astype(np.uint8)
    h, w = rgb.shape[:2]
    scale = min(1.0, max_width / w)
    out = cv2.resize(rgb, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_AREA) if scale < 1 \
        else rgb.copy()
    out = np.ascontiguousarray(out)
    oh, ow = out.shape[:2]
    line = max(1, round(1.5 * max(ow, 640) / 640))
    font_scale = 0.36 * max(ow, 640) / 640

    if sample.lidar_uv is not None and len(sample.lidar_uv):
        uv = np.asarray(sample.lidar_uv, float).reshape(-1, 2) * scale
        rng = (np.full(len(uv), range_max_m) if sample.lidar_range_m is None
               else np.asarray(sample.lidar_range_m, float).reshape(-1))
        if len(rng) != len(uv):
            raise ValueError(f"SampleFrame ({sample.sensor}): {len(uv)} lidar_uv but {len(rng)} lidar_range_m")
        ok = np.all(np.isfinite(uv), axis=1) & np.isfinite(rng) & (uv[:, 0] >= 0) & (uv[:, 0] < ow) \
            & (uv[:, 1] >= 0) & (uv[:, 1] < oh)
        uv, rng = uv[ok], rng[ok]
        colors = range_colors(rng, range_max_m)
        radius = max(2, line + 1)
        for i in np.argsort(-rng, kind="stable"):
            centre = (round(uv[i, 0]), round(uv[i, 1]))
            cv2.circle(out, centre, radius + 1, (0, 0, 0), -1, cv2.LINE_AA)
            cv2.circle(out, centre, radius, tuple(int(c) for c in colors[i]), -1, cv2.LINE_AA)

    for horizon, color, dashed in ((sample.truth_horizon, TRUTH_HORIZON_RGB, True),
                                   (sample.horizon, HORIZON_RGB, False)):
        if horizon is None:
            continue
        theta, rho = float(horizon[0]), float(horizon[1])
        if not (math.isfinite(theta) and math.isfinite(rho)):
            continue
        segment = horizon_segment(theta, rho * scale, ow, oh)
        if segment is None:
            continue
        if dashed:
            _dashed_polyline(out, segment, color, line, dash=14 * line, gap=8 * line)
        else:
            a, b = segment
            cv2.line(out, (round(a[0]), round(a[1])), (round(b[0]), round(b[1])), color, line + 1, cv2.LINE_AA)

    for u0, v0, u1, v1, *_ in sample.truth_boxes:
        corners = np.array([(u0, v0), (u1, v0), (u1, v1), (u0, v1)], float) * scale
        _dashed_polyline(out, corners, TRUTH_BOX_RGB, line, dash=6 * line, gap=4 * line, closed=True)
    taken: list = []
    for u0, v0, u1, v1, _label, _score in sample.boxes:
        cv2.rectangle(out, (round(u0 * scale), round(v0 * scale)), (round(u1 * scale), round(v1 * scale)),
                      BOX_RGB, line, cv2.LINE_AA)
    for u0, v0, u1, v1, label, score in sample.boxes:
        box = (round(u0 * scale), round(v0 * scale) - line, round(u1 * scale), round(v1 * scale) + line)
        _tag(out, f"{label} {float(score):.2f}", box, BOX_RGB, font_scale, taken)
    return out
