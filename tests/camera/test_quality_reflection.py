"""Tests of seawatch.camera.quality (E, PSNR, SSIM, no-reference E, gate, denoisers) and
seawatch.camera.reflection (the four-step removal on a synthetic scene)."""

from __future__ import annotations

import importlib.util

import cv2
import numpy as np
import pytest
from scipy.stats import spearmanr

from seawatch.camera import ImageError
from seawatch.camera.quality import (
    QualityConfig,
    add_salt_pepper,
    assess_quality,
    denoise,
    no_reference_e,
    psnr,
    quality_gate,
    quality_index_e,
    ssim,
)
from seawatch.camera.reflection import mask_scores, remove_reflections, saliency_blobs
from seawatch.geometry.horizon import HorizonLine

LEVELS = [0.02, 0.05, 0.1, 0.15, 0.2]


@pytest.fixture(scope="module")
def clean():
    from seawatch.eval.horizon import simulated_frames

    frame = next(iter(simulated_frames("harbor", 1, "sunny", 2)))
    return cv2.resize(frame.image, (320, 180), interpolation=cv2.INTER_AREA)


def test_e_known_answer():
    a = np.zeros((20, 20, 3), np.uint8)
    b = a.copy()
    b[..., 0] = 30  # one channel off by 30: E = sqrt(30^2 / 3)
    assert quality_index_e(a, b) == pytest.approx(30 / np.sqrt(3))
    assert quality_index_e(a, a) == 0.0
    assert psnr(a, a) == float("inf")


def test_metrics_trend_with_noise(clean):
    e, p, s = [], [], []
    for k, amount in enumerate(LEVELS):
        noisy = add_salt_pepper(clean, amount, seed=k)
        r = assess_quality(noisy, reference=clean)
        e.append(r.e)
        p.append(r.psnr_db)
        s.append(r.ssim)
    assert np.all(np.diff(e) > 0) and np.all(np.diff(p) < 0) and np.all(np.diff(s) < 0)
    assert p[2] == pytest.approx(15.3, abs=1.5)  # the paper's operating point: noise 0.1, PSNR ~15 dB


def test_no_reference_e_ranks_like_full_reference(clean):
    full = [quality_index_e(clean, add_salt_pepper(clean, a, seed=3)) for a in LEVELS]
    noref = [no_reference_e(add_salt_pepper(clean, a, seed=3)) for a in LEVELS]
    assert spearmanr(full, noref).statistic == pytest.approx(1.0)
    assert no_reference_e(clean) < noref[0]


def test_gate_denoises_only_above_threshold(clean):
    out, report = quality_gate(clean)
    assert not report.denoised and out.shape == clean.shape
    noisy = add_salt_pepper(clean, 0.15, seed=1)
    out, report = quality_gate(noisy, QualityConfig(denoiser="median"))
    assert report.denoised
    assert psnr(clean, out) > psnr(clean, noisy) + 10
    assert ssim(clean, out) > ssim(clean, noisy)


def test_nlmeans_improves(clean):
    noisy = add_salt_pepper(clean, 0.05, seed=2)
    assert quality_index_e(clean, denoise(noisy, "nlmeans")) < quality_index_e(clean, noisy)


@pytest.mark.skipif(importlib.util.find_spec("bm3d") is None, reason="bm3d not installed (optional)")
def test_bm3d_improves(clean):
    small = clean[:64, :96]
    noisy = add_salt_pepper(small, 0.1, seed=4)
    assert psnr(small, denoise(noisy, "bm3d")) > psnr(small, noisy)


def test_quality_bad_inputs():
    with pytest.raises(ImageError):
        no_reference_e(np.full((40, 40, 3), np.nan))
    with pytest.raises(ImageError):
        quality_index_e(np.zeros((40, 40, 3)), np.zeros((40, 41, 3)))
    with pytest.raises(ValueError):
        denoise(np.zeros((40, 40, 3), np.uint8), "wavelet")


def scene():
    """A red buoy on a calm sea with a darker red reflection under it."""
    h, w = 200, 300
    img = np.zeros((h, w, 3), np.uint8)
    img[:80] = (190, 205, 225)
    img[80:] = (40, 80, 90)
    truth = np.zeros((h, w), np.uint8)
    img[110:140, 140:160] = (200, 30, 30)  # buoy: straight sides
    img[140:165, 141:159] = (120, 45, 50)  # reflection, darker, same hue
    truth[140:165, 141:159] = 255
    return img, truth, HorizonLine(0.0, 79.5)


def test_reflection_removed_on_synthetic_scene():
    img, truth, horizon = scene()
    result = remove_reflections(img, horizon)
    scores = mask_scores(result.mask, truth)
    assert scores["precision"] > 0.8 and scores["recall"] > 0.8
    assert len(result.objects) >= 1
    # in-painted from the water: the reflection area now looks like water
    assert np.abs(result.image[150, 150].astype(int) - (40, 80, 90)).max() < 40
    assert saliency_blobs(result.image, horizon) <= saliency_blobs(img, horizon)


def test_reflection_without_objects_changes_nothing():
    img = np.zeros((100, 120, 3), np.uint8)
    img[50:] = 60
    result = remove_reflections(img)
    assert not result.mask.any()
