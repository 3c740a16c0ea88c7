"""Training frames of the water / sky / obstacle segmenter: simulator renders and mask-aware domain randomisation.

NumPy/OpenCV only (no torch). Labels follow MaSTr1325 (:data:`seawatch.camera.segment.CLASSES`:
0 obstacle, 1 water, 2 sky, 255 ignored); the simulator's semantic classes map onto them by
:func:`seawatch.eval.segmentation.sim_label` (land is an obstacle, a reflection on the water is
water: a segmenter that calls a reflection an obstacle stops the boat for nothing).

* :func:`render_sim`: frames of the simulator presets over weathers and seeds with their label
  masks, sea state and time of day varied with the seed, downscaled to ``width`` px, cached as
  one ``.npz`` per scenario (a resumed training does not render again).
* :func:`augment`: one ``(image, label)`` training pair of the network's input size from one
  frame: a random zoom / aspect / roll crop and flip, then the looks the renderer does not vary
  by itself, each on a fraction of the pairs and each **changing the label where it changes
  the scene**: sky replaced by random gradients and clouds, water recoloured and retextured,
  sun glitter, haze, a city skyline or a wooded shore on the water edge (obstacle), the own
  hull along the bottom edge (obstacle), vignetting, barrel (fisheye) distortion with its
  black corners ignored, thermal-looking greyscale (:func:`seawatch.eval.horizon.thermal_look`),
  blur, noise and JPEG.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import cv2
import numpy as np

from seawatch.camera.segment import IGNORE, OBSTACLE, SKY, WATER
from seawatch.eval.segmentation import sim_label

__all__ = ["augment", "render_sim"]


def _conditions(preset: str, weather: str, seed: int) -> tuple[int, str]:
    """Sea state 1..4 and time of day (one scenario in five at dusk) of a training scenario."""
    h = int(hashlib.sha256(f"{preset}/{weather}/{seed}".encode()).hexdigest()[:8], 16)
    return 1 + h % 4, "dusk" if (h >> 8) % 5 == 0 else "day"


def render_sim(presets, weathers, seeds, frames: int, width: int = 512, cache_dir=None, log=None):
    """``[(image RGB uint8, label uint8, group)]``: ``frames`` frames per preset, weather and seed."""
    from seawatch.eval.horizon import simulated_frames

    out = []
    for preset in presets:
        for weather in weathers:
            for seed in seeds:
                sea_state, tod = _conditions(preset, weather, int(seed))
                group = f"sim/{preset}/{weather}/{seed}"
                path = None if cache_dir is None else Path(cache_dir) / f"{preset}-{weather}-{seed}-{frames}-{width}.npz"
                if path is not None and path.is_file():
                    data = np.load(path)
                    out += [(im, lb, group) for im, lb in zip(data["images"], data["labels"], strict=True)]
                    continue
                images, labels = [], []
                for s in simulated_frames(preset, frames, weather, sea_state, tod, int(seed), masks=True):
                    scale = width / s.image.shape[1]
                    size = (width, int(round(s.image.shape[0] * scale)))
                    images.append(cv2.resize(s.image, size, interpolation=cv2.INTER_AREA))
                    labels.append(cv2.resize(sim_label(s.imu["masks"]["semantic"]), size,
                                             interpolation=cv2.INTER_NEAREST))
                if path is not None:
                    path.parent.mkdir(parents=True, exist_ok=True)
                    np.savez_compressed(path, images=np.array(images), labels=np.array(labels))
                out += [(im, lb, group) for im, lb in zip(images, labels, strict=True)]
                if log is not None:
                    log(f"rendered {group}: {len(images)} frames (sea state {sea_state}, {tod})")
    return out


# ------------------------------------------------------------------------------------------------
# augmentation
# ------------------------------------------------------------------------------------------------
def _crop(image, label, rng, out_hw):
    """A random zoom (45-100 % of the width), aspect, position and roll (+-8 deg), resized to ``out_hw``."""
    h, w = label.shape
    oh, ow = out_hw
    cw = w * rng.uniform(0.45, 1.0)
    ch = min(h, cw / (ow / oh) * rng.uniform(0.8, 1.25))
    cx, cy = rng.uniform(cw / 2, w - cw / 2), rng.uniform(ch / 2, h - ch / 2)
    rot = cv2.getRotationMatrix2D((cx, cy), rng.uniform(-8, 8) if rng.random() < 0.5 else 0.0, 1.0)
    # the affine map from the output pixel grid into the rotated crop of the frame
    scale = np.diag([cw / ow, ch / oh])
    a = np.vstack([rot, [0, 0, 1]])
    inv = np.linalg.inv(a)
    m = inv[:2, :2] @ scale
    t = inv[:2, :2] @ np.array([cx - cw / 2, cy - ch / 2]) + inv[:2, 2]
    warp = np.hstack([m, t[:, None]])
    flags = cv2.WARP_INVERSE_MAP
    img = cv2.warpAffine(image, warp, (ow, oh), flags=cv2.INTER_AREA | flags, borderMode=cv2.BORDER_REFLECT)
    lab = cv2.warpAffine(label, warp, (ow, oh), flags=cv2.INTER_NEAREST | flags, borderMode=cv2.BORDER_CONSTANT,
                         borderValue=IGNORE)
    if rng.random() < 0.5:
        img, lab = img[:, ::-1], lab[:, ::-1]
    return np.ascontiguousarray(img), np.ascontiguousarray(lab)


def _water_top(label) -> np.ndarray:
    """Per column, the first water row from the top (the image height where a column has none)."""
    water = label == WATER
    return np.where(water.any(0), water.argmax(0), label.shape[0])


def _noise(rng, shape, cells: int) -> np.ndarray:
    """Smooth noise in -1..1: a ``cells``-wide random grid resized up (cubic)."""
    h, w = shape
    grid = rng.uniform(-1, 1, (max(2, cells * h // w), cells)).astype(np.float32)
    return np.clip(cv2.resize(grid, (w, h), interpolation=cv2.INTER_CUBIC), -1, 1)


def _sky(img, label, rng):
    """Sky pixels replaced by a random vertical gradient with soft clouds."""
    h, w = label.shape
    top, bottom = rng.uniform(40, 250, 3), rng.uniform(120, 255, 3)
    ramp = np.linspace(0, 1, h, dtype=np.float32)[:, None, None]
    sky = top * (1 - ramp) + bottom * ramp
    clouds = np.clip(_noise(rng, (h, w), int(rng.integers(3, 12))), 0, 1)[..., None] * rng.uniform(0, 1.2)
    sky = sky * (1 - clouds) + rng.uniform(150, 255) * clouds
    m = label == SKY
    img[m] = np.clip(sky, 0, 255).astype(np.uint8)[m]


def _water(img, label, rng):
    """Water recoloured towards a random tint, with random-scale texture and optional glitter."""
    m = label == WATER
    if not m.any():
        return
    h, w = label.shape
    out = img.astype(np.float32)
    tint = rng.uniform(10, 200, 3)
    a = rng.uniform(0.2, 0.8)
    tex = _noise(rng, (h, w), int(rng.integers(8, 64)))[..., None] * rng.uniform(5, 40)
    water = out * (1 - a) + tint * a + tex
    if rng.random() < 0.4:  # sun glitter: bright specks, denser towards a random column
        n = int(rng.integers(50, 800))
        u0 = rng.uniform(0, w)
        xs = np.clip(rng.normal(u0, w * rng.uniform(0.05, 0.3), n), 0, w - 1).astype(int)
        ys = rng.integers(0, h, n)
        keep = m[ys, xs]
        water[ys[keep], xs[keep]] = rng.uniform(220, 255)
    out[m] = water[m]
    img[:] = np.clip(out, 0, 255).astype(np.uint8)


def _skyline(img, label, rng):
    """Buildings, cranes or a wooded shore standing on the water edge (labelled obstacle)."""
    h, w = label.shape
    top = _water_top(label)
    shore = rng.random() < 0.5
    base = rng.uniform(30, 180, 3)
    u = 0
    height = rng.uniform(0.03, 0.2) * h
    while u < w:
        bw = int(rng.integers(3, 40 if not shore else 120))
        cols = slice(u, min(u + bw, w))
        v = int(np.min(top[cols]))
        if 4 < v < h and (shore or rng.random() < 0.75):
            bh = int(max(2, height * rng.uniform(0.3, 1.0) if not shore else height * rng.uniform(0.6, 1.0)))
            v0 = max(0, v - bh)
            shade = np.clip(base + rng.uniform(-30, 30, 3), 0, 255)
            block = shade + rng.normal(0, rng.uniform(2, 15), (v - v0, cols.stop - cols.start, 3))
            img[v0:v, cols] = np.clip(block, 0, 255).astype(np.uint8)
            label[v0:v, cols] = np.where(label[v0:v, cols] == IGNORE, IGNORE, OBSTACLE)
        u += bw + (0 if shore else int(rng.integers(0, 15)))


def _own_hull(img, label, rng):
    """A plain polygon along the bottom edge (own hull, bow rail), labelled obstacle."""
    h, w = label.shape
    top = int(h * rng.uniform(0.78, 0.95))
    pts = np.array([[0, h], [0, top + rng.integers(0, h - top)], [int(w * rng.uniform(0.15, 0.45)), top],
                    [int(w * rng.uniform(0.55, 0.85)), top], [w, top + rng.integers(0, h - top)], [w, h]], np.int32)
    colour = [int(c) for c in np.clip(rng.uniform(20, 220) + rng.uniform(-20, 20, 3), 0, 255)]
    cv2.fillPoly(img, [pts], colour)
    cv2.fillPoly(label, [pts], int(OBSTACLE))


def _fisheye(img, label, rng):
    """Barrel distortion ``r' = r (1 + k r^2)``; pixels mapped from outside the frame are black and ignored."""
    h, w = label.shape
    k = rng.uniform(0.1, 0.35)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    nx, ny = (xx - w / 2) / (w / 2), (yy - h / 2) / (w / 2)
    f = 1 + k * (nx * nx + ny * ny)
    mx, my = nx * f * (w / 2) + w / 2, ny * f * (w / 2) + h / 2
    img[:] = cv2.remap(img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0))
    label[:] = cv2.remap(label, mx, my, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=IGNORE)


def _look(img, rng):
    """Global looks: colour / contrast, haze, vignetting, thermal greyscale, blur, noise, JPEG."""
    h, w = img.shape[:2]
    if rng.random() < 0.2:
        from seawatch.eval.horizon import thermal_look

        img = thermal_look(img, rng)
    out = img.astype(np.float32)
    out = (out - out.mean()) * rng.uniform(0.6, 1.3) + out.mean() + rng.uniform(-30, 30, 3)
    if rng.random() < 0.25:  # haze: a pale veil, thicker towards the horizon band
        veil = rng.uniform(140, 240) + rng.uniform(-10, 10, 3)
        a = rng.uniform(0.15, 0.6) * np.exp(-np.abs(np.linspace(-1, 1, h, dtype=np.float32)
                                                    - rng.uniform(-0.5, 0.2)) * rng.uniform(0.5, 3))
        out = out * (1 - a[:, None, None]) + veil * a[:, None, None]
    if rng.random() < 0.25:
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        r2 = ((xx - w / 2) / (w / 2)) ** 2 + ((yy - h / 2) / (h / 2)) ** 2
        out *= (1 - rng.uniform(0.1, 0.5) * r2 / 2)[..., None]
    if rng.random() < 0.25:
        out = cv2.GaussianBlur(out, (0, 0), rng.uniform(0.4, 1.5))
    if rng.random() < 0.4:
        out += rng.normal(0, rng.uniform(1, 8), out.shape).astype(np.float32)
    out = np.clip(out, 0, 255).astype(np.uint8)
    if rng.random() < 0.3:
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, int(rng.integers(30, 90))])
        out = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    return out


def augment(image: np.ndarray, label: np.ndarray, rng: np.random.Generator, out_hw=(192, 256)):
    """One randomised ``(image RGB uint8, label uint8)`` pair of ``out_hw`` from one frame (module docstring)."""
    img, lab = _crop(image, label, rng, out_hw)
    if rng.random() < 0.3:
        _skyline(img, lab, rng)
    if rng.random() < 0.3:
        _sky(img, lab, rng)
    if rng.random() < 0.4:
        _water(img, lab, rng)
    if rng.random() < 0.15:
        _own_hull(img, lab, rng)
    if rng.random() < 0.15:
        _fisheye(img, lab, rng)
    return _look(img, rng), lab
