"""Evaluation of the water / sky / obstacle segmenter against label masks (``seawatch eval segmentation``).

Label masks follow MaSTr1325: a single-channel PNG (or one whose three channels are equal) with
0 obstacle, 1 water, 2 sky; any other value (MaSTr1325's 4 "unknown") is not scored. A mask
has the same file stem as its image and the same size.

Metrics (pooled over all images, as MaSTr1325 / MODS report them):

* ``water_iou``, ``sky_iou``, ``obstacle_iou``: intersection over union of each class over all
  scored pixels;
* ``water_edge_rmse_px``: the root mean square, over every column of every image where the
  truth has water, of the difference between the predicted and true water edge (the top of
  the water: the boundary row above the first water pixel); a column where the model finds no
  water counts with the edge at the bottom of the image (MODS: a missed water edge is an
  error, not a gap); ``water_edge_rmse_frac``: the same error as a fraction of each image's height;
* ``ms_per_image_median``: wall time of the segmenter (resize, network, nothing else) per image.

Sources: :func:`labelled_pairs` (folders), :func:`simulated_pairs` (the camera renderer with its
truth masks, :func:`sim_label`). Bad input is a ``ValueError`` naming the file: a mask of another
size than its image, a mask that is not a label PNG (colour, unreadable), a missing mask.
"""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np

from seawatch.camera.segment import CLASSES, OBSTACLE, SKY, WATER, Segmenter

__all__ = ["SIM_TO_LABEL", "evaluate_segmentation", "labelled_pairs", "read_label_png", "sim_label",
           "simulated_pairs", "true_water_edge"]

#: simulator semantic class (water, sky, obstacle, land, reflection) -> segmenter label; land is
#: an obstacle and a reflection on the water is water (MaSTr1325's convention: a reflection is
#: not something to avoid)
SIM_TO_LABEL = np.array([WATER, SKY, OBSTACLE, OBSTACLE, WATER], np.uint8)
_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def sim_label(semantic: np.ndarray) -> np.ndarray:
    """The segmenter label mask of a simulator ``semantic`` mask (:data:`SIM_TO_LABEL`)."""
    return SIM_TO_LABEL[np.minimum(semantic, len(SIM_TO_LABEL) - 1)]


def read_label_png(path) -> np.ndarray:
    """A MaSTr1325 label mask (H x W uint8); ``ValueError`` naming the file when it is not one."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"mask {path}: file not found")
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ValueError(f"mask {path}: not a readable image")
    if img.dtype != np.uint8:
        raise ValueError(f"mask {path}: not a label PNG (expected 8-bit labels 0 obstacle, 1 water, 2 sky; "
                         f"got {img.dtype})")
    if img.ndim == 3:
        if img.shape[2] not in (3, 4) or not (np.array_equal(img[..., 0], img[..., 1])
                                              and np.array_equal(img[..., 0], img[..., 2])):
            raise ValueError(f"mask {path}: not a label PNG (a colour image; expected one channel of labels "
                             f"0 obstacle, 1 water, 2 sky)")
        img = img[..., 0]
    if not np.isin(img, (OBSTACLE, WATER, SKY)).any():
        raise ValueError(f"mask {path}: not a label PNG (no pixel is 0 obstacle, 1 water or 2 sky)")
    return np.ascontiguousarray(img)


def _read_image(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise ValueError(f"image {path}: not a readable image")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def labelled_pairs(images_dir, masks_dir):
    """Yield ``(image RGB, label mask, name)`` for every image of ``images_dir`` (sorted) and its mask.

    The mask is ``masks_dir/STEM.png`` (or ``STEM_m.png``, MaSTr1325's own naming).
    """
    images_dir, masks_dir = Path(images_dir), Path(masks_dir)
    for d, what in ((images_dir, "--images"), (masks_dir, "--masks")):
        if not d.is_dir():
            raise ValueError(f"{what} {d}: not a folder")
    paths = sorted(p for p in images_dir.iterdir() if p.suffix.lower() in _IMAGE_SUFFIXES)
    if not paths:
        raise ValueError(f"--images {images_dir}: no images ({', '.join(_IMAGE_SUFFIXES)})")
    for p in paths:
        mask_path = next((m for m in (masks_dir / f"{p.stem}.png", masks_dir / f"{p.stem}_m.png") if m.is_file()),
                         masks_dir / f"{p.stem}.png")
        mask = read_label_png(mask_path)
        image = _read_image(p)
        if mask.shape != image.shape[:2]:
            raise ValueError(f"mask {mask_path}: size {mask.shape[1]}x{mask.shape[0]} differs from its image {p} "
                             f"({image.shape[1]}x{image.shape[0]})")
        yield image, mask, p.name


def simulated_pairs(preset: str, frames: int, seed: int, weather: str = "sunny", sea_state: int = 2,
                    time_of_day: str = "day", look: str = "visible"):
    """Yield ``(image, label mask, name)`` rendered by the simulator with its truth masks."""
    from seawatch.eval.horizon import simulated_frames

    for s in simulated_frames(preset, frames, weather, sea_state, time_of_day, seed, masks=True, look=look):
        yield s.image, sim_label(s.imu["masks"]["semantic"]), s.name


def true_water_edge(mask: np.ndarray) -> np.ndarray:
    """Per column, the boundary row above the first water pixel from the top (NaN without water)."""
    water = mask == WATER
    return np.where(water.any(0), water.argmax(0) - 0.5, np.nan)


def _edge_errors(seg, mask: np.ndarray) -> np.ndarray:
    h, w = mask.shape
    truth = true_water_edge(mask)
    u, v, _ = seg.water_edge()
    v = np.where(np.isfinite(v), v, h - 0.5)
    pred = np.interp(np.arange(w), u, v)
    ok = np.isfinite(truth)
    return (pred - truth)[ok]


def evaluate_segmentation(pairs, segmenter: Segmenter | None = None) -> dict:
    """Score ``segmenter`` (default: the packaged model) on ``(image, mask, name)`` pairs (module docstring)."""
    segmenter = segmenter if segmenter is not None else Segmenter()
    k = len(CLASSES)
    inter, union = np.zeros(k), np.zeros(k)
    errors_px, errors_frac, ms, per = [], [], [], []
    for image, mask, name in pairs:
        t0 = time.perf_counter()
        seg = segmenter(image)
        ms.append(1e3 * (time.perf_counter() - t0))
        pred = seg.labels()
        scored = mask <= SKY
        row = {"name": name, "ms": ms[-1]}
        for c, cname in enumerate(CLASSES):
            t, p = (mask == c) & scored, (pred == c) & scored
            i, u = float(np.sum(t & p)), float(np.sum(t | p))
            inter[c] += i
            union[c] += u
            row[f"{cname}_iou"] = i / u if u else None
        err = _edge_errors(seg, mask)
        errors_px.append(err)
        errors_frac.append(err / mask.shape[0])
        row["water_edge_rmse_px"] = float(np.sqrt(np.mean(err ** 2))) if err.size else None
        per.append(row)
    out: dict = {"n": len(per), "model": str(segmenter.path), "input_hw": list(segmenter.input_hw)}
    if not per:
        return out | {f"{c}_iou": None for c in CLASSES} | {"water_edge_rmse_px": None, "water_edge_rmse_frac": None,
                                                           "ms_per_image_median": None, "per_image": []}
    e_px, e_frac = np.concatenate(errors_px), np.concatenate(errors_frac)
    out.update({f"{c}_iou": float(inter[i] / union[i]) if union[i] else None for i, c in enumerate(CLASSES)})
    out.update(water_edge_rmse_px=float(np.sqrt(np.mean(e_px ** 2))) if e_px.size else None,
               water_edge_rmse_frac=float(np.sqrt(np.mean(e_frac ** 2))) if e_frac.size else None,
               water_edge_median_abs_px=float(np.median(np.abs(e_px))) if e_px.size else None,
               ms_per_image_median=float(np.median(ms)), per_image=per)
    return out
