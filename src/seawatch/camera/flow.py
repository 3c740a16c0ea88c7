"""Optical-flow obstacles: features that survive and move coherently over a window of frames.

Module II of the visual reactive collision-avoidance slides (after Snyder et al. 2004: water
gives sparse, short-lived, non-rigidly moving flow):

1. at the window's first frame, Shi-Tomasi corners (``cv2.goodFeaturesToTrack``) below the
   sea-sky line (and outside the static self-mask);
2. pyramidal Lucas-Kanade (``cv2.calcOpticalFlowPyrLK``) frame to frame for ``window`` frames
   (10-30 in the slides), each step checked forward-backward (``fb_max_px``): glint and froth
   change shape or vanish and are dropped;
3. at the window's end the survivors whose track is steady (net displacement at least
   ``min_steadiness`` of the path length: glint jitters, objects glide) are clustered by region
   growing on proximity (``link_px``) and flow direction (``link_angle_deg``);
4. clusters of at least ``min_features`` features become detections: the box of the features
   at the last frame, centroid in ``attributes``;
5. appearance check (``verify_sigma``): a cluster is kept only when its box holds a pixel whose
   CIE Lab colour stands out from its row's robust water model (the classical detector's
   :func:`~seawatch.camera.detect.classical.row_water_model`). Waves at sea state 2 and more
   carry texture that survives a 1 s window and moves coherently with the wave's phase speed
   (measured: ~1 false cluster per window in a glitter scene, sun ahead); it has no colour
   contrast against the water, so the check removes it.

:meth:`FlowObstacleDetector.update` takes one frame at a time and returns the detections of
the window it completes (``[]`` in between).
"""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from seawatch.camera.detect.base import BoxDetection, self_mask_image
from seawatch.camera.image import as_rgb, is_flat
from seawatch.geometry.angles import wrap_angle
from seawatch.geometry.horizon import HorizonLine

__all__ = ["FlowObstacleDetector", "region_grow"]


def region_grow(points: np.ndarray, flows: np.ndarray, link_px: float, link_angle_deg: float,
                min_flow_px: float = 0.5) -> np.ndarray:
    """Cluster labels (``-1`` unclustered) by region growing on proximity and flow direction.

    Two features are linked when within ``link_px`` of each other and their flow directions
    differ by less than ``link_angle_deg`` (features moving less than ``min_flow_px`` link by
    proximity alone: a static obstacle seen from a still camera).
    """
    n = len(points)
    labels = np.full(n, -1, int)
    if n == 0:
        return labels
    mag = np.hypot(flows[:, 0], flows[:, 1])
    ang = np.arctan2(flows[:, 1], flows[:, 0])
    d = np.hypot(points[:, None, 0] - points[None, :, 0], points[:, None, 1] - points[None, :, 1])
    da = np.abs(wrap_angle(ang[:, None] - ang[None, :]))
    slow = mag < min_flow_px
    same_dir = (da < math.radians(link_angle_deg)) | (slow[:, None] & slow[None, :])
    adj = (d < link_px) & same_dir
    current = 0
    for seed in range(n):
        if labels[seed] >= 0:
            continue
        labels[seed] = current
        stack = [seed]
        while stack:
            i = stack.pop()
            for j in np.nonzero(adj[i] & (labels < 0))[0]:
                labels[j] = current
                stack.append(int(j))
        current += 1
    return labels


class FlowObstacleDetector:
    """Windowed Shi-Tomasi + pyramidal LK obstacle detector; see the module docstring.

    Parameters
    ----------
    window: frames per tracking window (10-30).
    max_corners, quality_level, min_distance_px: ``goodFeaturesToTrack`` settings.
    fb_max_px: forward-backward LK error above which a feature is dropped.
    min_steadiness: net displacement over path length a surviving track needs.
    link_px, link_angle_deg: region-growing links.
    min_features: features a cluster needs to be an obstacle.
    margin_px: corners are sought this far below the horizon.
    self_mask: ``CameraConfig.self_mask`` polygons.
    min_net_px: net displacement (px over the window) a steady track needs.
    verify_sigma: appearance check of a cluster at the window's last frame: its box (padded by
        ``verify_pad_px``) must hold a pixel at least this many robust sigmas from its row's
        water colour (:func:`~seawatch.camera.detect.classical.row_water_model`, CIE Lab);
        persistent wave texture and glitter, which the water model spans, fail. ``None``: off.
    """

    def __init__(self, window: int = 15, max_corners: int = 600, quality_level: float = 0.01,
                 min_distance_px: float = 5.0, fb_max_px: float = 1.0, min_steadiness: float = 0.6,
                 link_px: float = 40.0, link_angle_deg: float = 30.0, min_features: int = 6,
                 margin_px: float = 3.0, self_mask=None, min_net_px: float = 0.0,
                 verify_sigma: float | None = 6.0, verify_pad_px: int = 4) -> None:
        if not 2 <= int(window) <= 100:
            raise ValueError(f"window: expected 2..100 frames, got {window}")
        self.window = int(window)
        self.max_corners = int(max_corners)
        self.quality_level = float(quality_level)
        self.min_distance_px = float(min_distance_px)
        self.fb_max_px = float(fb_max_px)
        self.min_steadiness = float(min_steadiness)
        self.link_px = float(link_px)
        self.link_angle_deg = float(link_angle_deg)
        self.min_features = int(min_features)
        self.margin_px = float(margin_px)
        self.min_net_px = float(min_net_px)
        self.verify_sigma = None if verify_sigma is None else float(verify_sigma)
        self.verify_pad_px = int(verify_pad_px)
        self.self_mask = list(self_mask or [])
        self.reset()

    @property
    def at_window_start(self) -> bool:
        """True when the next frame starts a new window (so the last :meth:`update` ended one)."""
        return self._tracks is None

    def reset(self) -> None:
        # window state: all None between windows, all set while one is open
        self._prev: np.ndarray | None = None  # last gray frame
        self._tracks: NDArray[np.float32] | None = None  # K x 2 current positions
        self._start: NDArray[np.float32] | None = None  # K x 2 positions at the window's start
        self._path: NDArray[np.float64] | None = None  # K path lengths (px)
        self._count = 0
        self.stats: dict = {}

    def _corners(self, gray: np.ndarray, horizon: HorizonLine | None) -> np.ndarray:
        h, w = gray.shape
        mask = ~self_mask_image(self.self_mask, (h, w))
        if horizon is not None:
            a, b, c = horizon.as_abc()
            dist = (a * np.arange(w))[None, :] + (b * np.arange(h) + c)[:, None]
            mask &= dist > self.margin_px
        # corners per cell, so that a field of glitter cannot take every corner from an object
        mask8 = mask.astype(np.uint8)
        cell = 96
        cells = [(y, x) for y in range(0, h, cell) for x in range(0, w, cell) if mask8[y:y + cell, x:x + cell].any()]
        per_cell = max(4, self.max_corners // max(len(cells), 1))
        found = []
        for y, x in cells:
            pts = cv2.goodFeaturesToTrack(gray[y:y + cell, x:x + cell], per_cell, self.quality_level,
                                          self.min_distance_px, mask=mask8[y:y + cell, x:x + cell])
            if pts is not None:
                found.append(pts.reshape(-1, 2) + np.array([x, y], np.float32))
        return np.concatenate(found).astype(np.float32) if found else np.zeros((0, 2), np.float32)

    def update(self, image, horizon: HorizonLine | None = None) -> list[BoxDetection]:
        """Feed one frame; at the end of each window return its obstacle boxes."""
        rgb = as_rgb(image)
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        if is_flat(gray):
            self.reset()
            return []
        if self._tracks is None:
            self._tracks = self._corners(gray, horizon)
            self._start = self._tracks.copy()
            self._path = np.zeros(len(self._tracks))
            self._prev = gray
            self._count = 1
            self.stats = {"corners": len(self._tracks)}
            return []
        assert self._prev is not None and self._start is not None and self._path is not None  # window open
        if len(self._tracks):
            lk: dict[str, Any] = dict(winSize=(15, 15), maxLevel=3,
                                      criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.03))
            p0 = self._tracks.reshape(-1, 1, 2)
            p1, st1, _ = cv2.calcOpticalFlowPyrLK(self._prev, gray, p0, None, **lk)
            p0b, st2, _ = cv2.calcOpticalFlowPyrLK(gray, self._prev, p1, None, **lk)
            fb = np.hypot(*(p0b - p0).reshape(-1, 2).T)
            p1 = p1.reshape(-1, 2)
            h, w = gray.shape
            keep = ((st1.ravel() == 1) & (st2.ravel() == 1) & (fb < self.fb_max_px)
                    & (p1[:, 0] >= 0) & (p1[:, 0] < w) & (p1[:, 1] >= 0) & (p1[:, 1] < h))
            self._path = self._path[keep] + np.hypot(*(p1[keep] - self._tracks[keep]).T)
            self._tracks = p1[keep]
            self._start = self._start[keep]
        self._prev = gray
        self._count += 1
        if self._count < self.window:
            return []
        out = self._cluster()
        if out and self.verify_sigma is not None:
            out = self._verify(rgb, out, horizon)
        self._tracks = None  # the next frame starts a new window
        return out

    def _verify(self, rgb: np.ndarray, boxes: list[BoxDetection], horizon: HorizonLine | None) -> list[BoxDetection]:
        """Keep the clusters whose box holds a pixel that stands out from the water's colour."""
        from seawatch.camera.detect.classical import row_water_model

        h, w = rgb.shape[:2]
        r = 4
        hq, wq = h // r, w // r
        lab = cv2.cvtColor(rgb.astype(np.float32) * np.float32(1 / 255.0), cv2.COLOR_RGB2Lab)
        lab_q = cv2.resize(lab[:hq * r, :wq * r], (wq, hq), interpolation=cv2.INTER_AREA)
        region = ~self_mask_image(self.self_mask, (h, w))[r // 2::r, r // 2::r][:hq, :wq]
        if horizon is not None:
            a, b, c = horizon.as_abc()
            uu = r * np.arange(wq) + 0.5 * (r - 1)
            vv = r * np.arange(hq) + 0.5 * (r - 1)
            region &= (a * uu)[None, :] + (b * vv + c)[:, None] > self.margin_px
        med, sig = row_water_model(lab_q, region)
        sigma = self.verify_sigma
        assert sigma is not None  # update() verifies only when it is set
        kept = []
        for det in boxes:
            u0, v0, u1, v1 = det.box
            p = self.verify_pad_px
            r0, r1 = max(int(v0) - p, 0), min(int(math.ceil(v1)) + p + 1, h)
            c0, c1 = max(int(u0) - p, 0), min(int(math.ceil(u1)) + p + 1, w)
            rows = np.clip(np.arange(r0, r1) // r, 0, hq - 1)
            d = ((lab[r0:r1, c0:c1] - med[rows][:, None, :]) / sig[rows][:, None, :])
            peak = float(np.sqrt((d * d).sum(axis=2)).max()) if d.size else 0.0
            if peak >= sigma:
                kept.append(BoxDetection(det.box, det.label, det.score, {**det.attributes, "contrast_sigma": peak}))
        self.stats["verified"] = len(kept)
        return kept

    def _cluster(self) -> list[BoxDetection]:
        pts, start, path = self._tracks, self._start, self._path
        assert pts is not None and start is not None and path is not None  # called at a window's end
        net = np.hypot(*(pts - start).T) if len(pts) else np.zeros(0)
        with np.errstate(invalid="ignore", divide="ignore"):
            steady = np.where(path > 1.0, net / np.maximum(path, 1e-9), 1.0) >= self.min_steadiness
        steady &= net >= self.min_net_px
        self.stats.update(survivors=int(len(pts)), steady=int(steady.sum()))
        pts, flows = pts[steady], (pts - start)[steady]
        labels = region_grow(pts, flows, self.link_px, self.link_angle_deg)
        out = []
        for k in range(labels.max() + 1 if len(labels) else 0):
            sel = labels == k
            if sel.sum() < self.min_features:
                continue
            p = pts[sel]
            box = (float(p[:, 0].min()) - 0.5, float(p[:, 1].min()) - 0.5,
                   float(p[:, 0].max()) + 0.5, float(p[:, 1].max()) + 0.5)
            f = flows[sel].mean(axis=0)
            score = 1.0 - math.exp(-sel.sum() / (2.0 * self.min_features))
            out.append(BoxDetection(box, "obstacle", score, {
                "centroid": [float(p[:, 0].mean()), float(p[:, 1].mean())], "n_features": int(sel.sum()),
                "flow_px": [float(f[0]), float(f[1])], "source": "optical_flow"}))
        self.stats["clusters"] = len(out)
        return out
