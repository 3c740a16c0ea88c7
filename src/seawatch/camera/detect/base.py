"""Detector interface, image boxes, the static self-mask and the sea-sky false-positive filter.

* :class:`BoxDetection`: one image box ``[u_min, v_min, u_max, v_max]`` (pixels, OpenCV
  convention: integer = pixel centre, so a one-pixel blob at column 10 spans 9.5..10.5), a
  label from :data:`DETECTOR_LABELS` (or any string a learned model emits) and a score in [0, 1].
* :class:`Detector`: the protocol every detector follows, ``detector(image) -> list[BoxDetection]``
  (the classical colour/saliency detector here; learned models plug in with the same call).
* :func:`sea_sky_filter`: the WAM-V paper's sea-sky-line false-positive elimination
  (usv-vision-lidar-fusion-wamv, section III.E.d, eq. 32): a surface target must stand on the
  water, so a box is kept only when the horizon at one of its bottom corners' columns lies
  above (or at) that corner.
* :func:`self_mask_image`: the camera config's ``self_mask`` polygons (own hull, pontoons)
  rasterised to a boolean mask that detectors exclude from their search.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from seawatch.geometry.horizon import HorizonLine

__all__ = [
    "BUOY_COLOURS",
    "DETECTOR_LABELS",
    "SIGN_COLOURS",
    "SIGN_SHAPES",
    "BoxDetection",
    "Detector",
    "sea_sky_filter",
    "self_mask_image",
]

BUOY_COLOURS = ("red", "green", "blue", "black", "white", "yellow")
SIGN_SHAPES = ("triangle", "circle", "cross")
SIGN_COLOURS = ("red", "green", "blue")
#: classes of the classical detector: the paper's buoy and sign target types, plus generic ones
DETECTOR_LABELS: tuple[str, ...] = (
    tuple(f"buoy_{c}" for c in BUOY_COLOURS)
    + tuple(f"sign_{s}_{c}" for s in SIGN_SHAPES for c in SIGN_COLOURS)
    + ("vessel", "obstacle")
)


@dataclass(frozen=True)
class BoxDetection:
    """An image box with a class and a score; ``attributes`` holds detector diagnostics."""

    box: tuple[float, float, float, float]
    label: str = "obstacle"
    score: float = 1.0
    attributes: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        box = tuple(float(x) for x in self.box)
        if len(box) != 4 or not all(np.isfinite(box)):
            raise ValueError(f"BoxDetection.box: expected 4 finite numbers, got {self.box!r}")
        if box[2] < box[0] or box[3] < box[1]:
            raise ValueError(f"BoxDetection.box: expected [u_min, v_min, u_max, v_max], got {box}")
        if not self.label:
            raise ValueError("BoxDetection.label: must not be empty")
        score = float(self.score)
        if not 0.0 <= score <= 1.0:
            raise ValueError(f"BoxDetection.score: must be in [0, 1], got {score}")
        object.__setattr__(self, "box", box)
        object.__setattr__(self, "score", score)

    @property
    def base_centre(self) -> tuple[float, float]:
        """``(u, v)`` of the middle of the box's bottom edge: where the object meets the water."""
        return 0.5 * (self.box[0] + self.box[2]), self.box[3]

    @property
    def width(self) -> float:
        return self.box[2] - self.box[0]

    @property
    def height(self) -> float:
        return self.box[3] - self.box[1]


@runtime_checkable
class Detector(Protocol):
    """Anything that turns an RGB image into boxes: ``detector(image) -> list[BoxDetection]``.

    ``image`` is ``H x W x 3`` uint8 RGB; implementations validate it with
    :func:`seawatch.camera.image.as_rgb` and return ``[]`` for a flat (black/white) frame.
    """

    def __call__(self, image: np.ndarray) -> list[BoxDetection]: ...


def sea_sky_filter(
    detections: Sequence[BoxDetection], horizon: HorizonLine | None, margin_px: float = 2.0
) -> list[BoxDetection]:
    """Eq. 32 of the WAM-V paper: keep boxes whose base reaches the water.

    For the two bottom corners ``(u_min, v_max)`` and ``(u_max, v_max)`` the horizon row
    ``v_h(u)`` is looked up; the box is kept when ``v_h(u) <= v_max + margin_px`` at either corner
    (``margin_px`` absorbs the horizon estimate's error). ``horizon=None`` keeps everything.
    """
    if horizon is None:
        return list(detections)
    kept = []
    for det in detections:
        u0, _, u1, v1 = det.box
        vh = np.asarray(horizon.v_at(np.array([u0, u1])))
        if np.any(vh <= v1 + margin_px):
            kept.append(det)
    return kept


def self_mask_image(polygons, shape: tuple[int, int]) -> np.ndarray:
    """Boolean ``H x W`` mask, True inside any of ``polygons`` (lists of ``(u, v)`` pixel vertices)."""
    import cv2

    h, w = int(shape[0]), int(shape[1])
    mask = np.zeros((h, w), np.uint8)
    for i, poly in enumerate(polygons or []):
        pts = np.asarray(poly, np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3 or not np.all(np.isfinite(pts)):
            raise ValueError(f"self_mask polygon {i}: expected >= 3 finite (u, v) vertices")
        cv2.fillPoly(mask, [np.round(pts).astype(np.int32)], 1)
    return mask.astype(bool)
