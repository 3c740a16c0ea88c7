"""Image quality gate and denoising: the paper's quality index E beside PSNR and SSIM.

usv-vision-lidar-fusion-wamv sec. III.C ("surface image denoising module"): the quality index

    sigma_c = sqrt( sum_ij (x_ijc - x'_ijc)^2 / (m n) ),   c = R, G, B       (eqs. 9-11)
    E       = sqrt( (sigma_1^2 + sigma_2^2 + sigma_3^2) / 3 )                 (eq. 12)

compares a frame ``x'`` with a reference ``x`` channel by channel (grey levels 0..255). The
paper's eqs. 9-11 print the square root inside the double sum, which would make sigma grow with
the image size; we read it as the per-channel RMS difference (the "standard deviation" the text
describes), which is size independent. Frames with ``E > threshold`` are denoised: BM3D (the
``bm3d`` package, as in the paper; slow, seconds per frame) or, for real time, a median filter
(the right filter for the salt-and-pepper noise of the paper's experiments) or OpenCV's
non-local means; :class:`QualityConfig` chooses.

No reference at run time. :func:`no_reference_e` is E between the frame and its own 3 x 3
median-filtered version: impulse noise is what a median removes, so the estimate grows with the
noise level (tests show it ranks salt-and-pepper levels 0.02-0.2 like the full-reference E).

Threshold. The paper sets 10.5 as the E of salt-and-pepper intensity 0.1 (where PSNR ~ 15 dB).
With our reading of eqs. 9-11 E is an RMS difference in grey levels, and noise 0.1 gives a
no-reference E of about 43 on simulated frames (PSNR 15.3 dB, as in the paper), so the paper's number does not carry over;
the default :attr:`QualityConfig.threshold_e` is calibrated to the paper's operating point
(noise 0.1) on simulated frames (docs/image_quality.md), and is configurable.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from seawatch.camera.image import ImageError, as_rgb
from seawatch.config.processing import QualityConfig

__all__ = [
    "PAPER_THRESHOLD_E",
    "QualityConfig",
    "QualityReport",
    "add_salt_pepper",
    "assess_quality",
    "denoise",
    "no_reference_e",
    "psnr",
    "quality_gate",
    "quality_index_e",
    "ssim",
]

PAPER_THRESHOLD_E = 10.5
"""The paper's threshold on E (for its own, not reproducible, scale of E)."""


@dataclass(frozen=True)
class QualityReport:
    """E (and PSNR/SSIM when a reference was given), whether the gate fired, what it did."""

    e: float
    no_reference: bool
    psnr_db: float | None = None
    ssim: float | None = None
    denoised: bool = False
    denoiser: str | None = None


def _pair(reference, image):
    a = as_rgb(reference)
    b = as_rgb(image)
    if a.shape != b.shape:
        raise ImageError(f"reference and image shapes differ: {a.shape} vs {b.shape}")
    return a, b


def quality_index_e(reference, image) -> float:
    """The paper's quality index E (eqs. 9-12) of ``image`` against ``reference`` (grey levels)."""
    a, b = _pair(reference, image)
    d = a.astype(np.float64) - b.astype(np.float64)
    sigma = np.sqrt(np.mean(d * d, axis=(0, 1)))  # per channel
    return float(np.sqrt(np.mean(sigma * sigma)))


def no_reference_e(image, ksize: int = 3) -> float:
    """E between ``image`` and its ``ksize`` x ``ksize`` median-filtered self (no reference needed)."""
    rgb = as_rgb(image)
    return quality_index_e(cv2.medianBlur(rgb, ksize), rgb)


def psnr(reference, image) -> float:
    """Peak signal-to-noise ratio (dB), ``skimage.metrics.peak_signal_noise_ratio``."""
    from skimage.metrics import peak_signal_noise_ratio

    a, b = _pair(reference, image)
    if np.array_equal(a, b):
        return float("inf")
    return float(peak_signal_noise_ratio(a, b, data_range=255))


def ssim(reference, image) -> float:
    """Structural similarity, ``skimage.metrics.structural_similarity`` over the RGB channels."""
    from skimage.metrics import structural_similarity

    a, b = _pair(reference, image)
    return float(structural_similarity(a, b, channel_axis=2, data_range=255))


def add_salt_pepper(image, amount: float, seed: int = 0) -> np.ndarray:
    """Salt-and-pepper noise as in the paper: ``amount`` of the pixels, all channels, half 0, half 255."""
    rgb = as_rgb(image).copy()
    rng = np.random.default_rng(seed)
    hit = rng.random(rgb.shape[:2]) < amount
    salt = rng.random(rgb.shape[:2]) < 0.5
    rgb[hit & salt] = 255
    rgb[hit & ~salt] = 0
    return rgb


def denoise(image, method: str = "median", config: QualityConfig | None = None) -> np.ndarray:
    """Denoised copy of ``image`` by ``method`` (``median``, ``nlmeans`` or ``bm3d``)."""
    cfg = config or QualityConfig()
    rgb = as_rgb(image)
    if method == "median":
        k = cfg.median_ksize | 1
        return cv2.medianBlur(rgb, k)
    if method == "nlmeans":
        return cv2.fastNlMeansDenoisingColored(rgb, None, cfg.nlmeans_h, cfg.nlmeans_h, 7, 21)
    if method == "bm3d":
        try:
            import bm3d
        except ImportError as exc:  # optional dependency
            raise ImportError("denoiser 'bm3d' needs the bm3d package: pip install bm3d") from exc
        x = rgb.astype(np.float32) / 255.0
        y = bm3d.bm3d_rgb(x, cfg.bm3d_sigma / 255.0)
        return np.clip(np.round(np.asarray(y) * 255.0), 0, 255).astype(np.uint8)
    if method == "none":
        return rgb.copy()
    raise ValueError(f"method: expected median, nlmeans, bm3d or none, got {method!r}")


def assess_quality(image, reference=None) -> QualityReport:
    """E against ``reference`` (with PSNR and SSIM), or the no-reference E without one."""
    if reference is None:
        return QualityReport(no_reference_e(image), True)
    return QualityReport(quality_index_e(reference, image), False, psnr(reference, image), ssim(reference, image))


def quality_gate(image, config: QualityConfig | None = None) -> tuple[np.ndarray, QualityReport]:
    """The run-time gate: no-reference E, and the configured denoiser when E exceeds the threshold.

    Returns ``(image_out, report)``; ``image_out`` is the input (as RGB) when no denoising ran.
    """
    cfg = config or QualityConfig()
    rgb = as_rgb(image)
    e = no_reference_e(rgb)
    if e > cfg.threshold_e and cfg.denoiser != "none":
        return denoise(rgb, cfg.denoiser, cfg), QualityReport(e, True, denoised=True, denoiser=cfg.denoiser)
    return rgb, QualityReport(e, True)
