"""Input checks shared by the camera stages: one place that turns odd images into clear errors.

Every camera stage calls :func:`as_rgb` / :func:`as_gray` first, so a NaN-filled, tiny, empty or
wrongly shaped array fails here with an :class:`ImageError` (a ``ValueError``) that names the
problem, instead of an assertion deep inside OpenCV. Degenerate but valid images (all black, all
white, constant) pass; :func:`is_flat` lets a stage report zero confidence for them.
"""

from __future__ import annotations

import numpy as np

__all__ = ["MIN_SIDE_PX", "ImageError", "as_gray", "as_rgb", "is_flat"]

MIN_SIDE_PX = 16
"""Smallest image side (px) the camera stages accept."""


class ImageError(ValueError):
    """An image a camera stage cannot process (wrong shape, dtype, size, or non-finite values)."""


def as_rgb(image) -> np.ndarray:
    """``H x W x 3`` uint8 RGB view/copy of ``image``.

    Accepts ``H x W`` (gray), ``H x W x 1``, ``H x W x 3`` and ``H x W x 4`` (alpha dropped), of
    dtype uint8, uint16 (scaled by 1/257) or float (0..1 if its maximum is <= 1, else 0..255).
    Raises :class:`ImageError` for anything else, for sides below :data:`MIN_SIDE_PX` and for
    NaN or infinite values.
    """
    if not isinstance(image, np.ndarray):
        try:
            image = np.asarray(image)
        except Exception as exc:  # noqa: BLE001 - any conversion failure is a bad input
            raise ImageError(f"image: cannot convert {type(image).__name__} to an array") from exc
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[..., 0]
    if image.ndim == 2:
        image = np.repeat(image[..., None], 3, axis=2)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise ImageError(f"image: expected H x W, H x W x 3 or H x W x 4, got shape {image.shape}")
    image = image[..., :3]
    h, w = image.shape[:2]
    if h < MIN_SIDE_PX or w < MIN_SIDE_PX:
        raise ImageError(f"image: {w} x {h} px is too small (each side must be >= {MIN_SIDE_PX})")
    if image.dtype == np.uint8:
        return np.ascontiguousarray(image)
    if image.dtype == np.uint16:
        return np.ascontiguousarray((image // 257).astype(np.uint8))
    if image.dtype == np.bool_:
        return np.ascontiguousarray(image.astype(np.uint8) * 255)
    if not (np.issubdtype(image.dtype, np.floating) or np.issubdtype(image.dtype, np.integer)):
        raise ImageError(f"image: unsupported dtype {image.dtype}")
    values = image.astype(np.float32)
    if not np.all(np.isfinite(values)):
        raise ImageError("image: contains NaN or infinite values")
    if values.size and values.max() <= 1.0:
        values = values * 255.0
    return np.ascontiguousarray(np.clip(np.round(values), 0, 255).astype(np.uint8))


def as_gray(image) -> np.ndarray:
    """``H x W`` uint8 luma (ITU-R BT.601 weights, the paper's eq. 1) of any accepted image."""
    import cv2

    rgb = as_rgb(image)
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)


def is_flat(gray: np.ndarray, min_std: float = 1.0) -> bool:
    """True when the image has (almost) no contrast: standard deviation below ``min_std`` grey levels."""
    step = max(1, min(gray.shape[:2]) // 64)  # a subsample suffices to tell flat from not
    return float(gray[::step, ::step].std()) < min_std
