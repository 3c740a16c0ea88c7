"""The camera chain of ``seawatch run``: one frame in, tracking-ready detections out.

Its settings are ``processing.camera`` of the platform config
(:class:`~seawatch.config.processing.CameraChainConfig`).

Composition (usv-vision-lidar-fusion-wamv sec. III.B-III.E; asv-perception-camera-lidar-radar
sec. III for the attitude-predicted horizon):

1. **quality gate** (WAM-V III.C, as :func:`seawatch.camera.quality.quality_gate` does it): the
   no-reference quality index E (computed on a 2x-subsampled grid, see ``process``); frames
   above the threshold are denoised with the configured denoiser. A frame with
   no contrast (black, white, lens cap) is *skipped* with the reason ``"flat image"``; a frame
   whose size differs from the config's intrinsics is skipped with ``"image size ..."``;
2. **horizon**: with a nav attitude, the line predicted from roll/pitch and the camera mount
   (:func:`seawatch.camera.horizon.predict_imu`) bounds the search of the image method
   (``method="imu"``, ``image_method=...`` of :func:`~seawatch.camera.horizon.detect_horizon`)
   and the two are fused; without attitude the image method alone. A
   :class:`~seawatch.camera.horizon.HorizonFilter` smooths the estimates over time. When the
   predicted horizon lies outside the image (a camera looking at the sky or straight down) the
   frame is *degraded* with ``"horizon out of view"`` and not searched; when the estimate's
   confidence is below ``min_horizon_confidence`` (a camera looking at land, fog) it is
   degraded with ``"no horizon found"``. Degraded frames give no detections (WAM-V eq. 32 needs
   a horizon);
3. **reflection removal** (optional, :func:`seawatch.camera.reflection.remove_reflections`,
   WAM-V III.B) below the horizon;
4. **detection**: :class:`~seawatch.camera.detect.ClassicalDetector` (water search below the
   horizon, the camera's self mask excluded, metric vessel rule from the mount height), optionally
   on an image downscaled by ``detect_scale`` (boxes are mapped back to full resolution), or with
   ``processing.camera.detector: learned`` the ONNX model of :mod:`seawatch.camera.detect.learned`
   on the full frame (self mask applied to its boxes), then
   the sea-sky filter of WAM-V eq. 32 (:func:`~seawatch.camera.detect.sea_sky_filter`, its margin
   ``eq32_margin_px`` plus three sigma of the horizon line: the image method's error at the
   estimate's confidence, at most a third of the IMU prior's band);
5. **monocular range and bearing** (:class:`~seawatch.camera.ranging.MonocularRanger`, range from
   the pixel offset below the horizon) -> :class:`~seawatch.types.Detection` in a level,
   heading-aligned ``base_link`` frame (roll and pitch removed with the nav attitude).

The detector and ranger are built exactly as ``seawatch eval detection`` builds them
(``search="water"``, ``camera_height_m`` = mount height, ``fy_px`` = fy), so the AP that
``seawatch eval detection --bag`` reports is the AP of this chain at ``detect_scale=1``.

:class:`CameraChain` is stateful only through its horizon filter: frames must be processed in
time order (the pipeline runs it in one worker thread).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from seawatch.camera.detect import BoxDetection, ClassicalDetector, sea_sky_filter
from seawatch.camera.horizon import (
    HorizonEstimate,
    HorizonFilter,
    detect_horizon,
    fuse_estimates,
    predict_imu,
)
from seawatch.camera.image import as_rgb, is_flat
from seawatch.camera.quality import denoise, no_reference_e
from seawatch.camera.ranging import MonocularRanger
from seawatch.config.processing import CameraChainConfig
from seawatch.geometry.horizon import HorizonLine, camera_world_from_optical
from seawatch.pipeline.chains import mount_transform
from seawatch.types import CameraFrame, Detection, NavState

__all__ = ["CameraChain", "CameraResult", "scale_horizon"]

#: attitude uncertainty of the horizon prior when the nav state carries no covariance (rad)
DEFAULT_ATTITUDE_SIGMA_RAD = math.radians(0.5)
#: horizon methods that search a band around the attitude prior
_BAND_METHODS = ("gradient", "ettinger", "svm", "segment")


@dataclass
class CameraResult:
    """What the chain made of one frame.

    ``detections``: in a level ``base_link`` frame (x bow, y port, z up, roll/pitch removed);
    ``boxes``: the detector's boxes after eq. 32 (full-resolution pixels); ``horizon``: the
    filtered line (``None`` when degraded); ``skipped``: reason the frame was not used at all
    (quality); ``degraded``: reason it gave no detections (horizon); ``seconds``: wall time per
    step.
    """

    stamp_ns: int
    sensor: str
    detections: list[Detection] = field(default_factory=list)
    boxes: list[BoxDetection] = field(default_factory=list)
    horizon: HorizonLine | None = None
    horizon_confidence: float = 0.0
    quality_e: float | None = None
    denoised: bool = False
    skipped: str | None = None
    degraded: str | None = None
    seconds: dict[str, float] = field(default_factory=dict)
    image: np.ndarray | None = None
    rejected_boxes: int = 0  # boxes the segmenter found on water or sky (processing.camera.segment_refine_boxes)


def scale_horizon(line: HorizonLine, s: float) -> HorizonLine:
    """The line in an image resized by ``s`` (pixel centres: ``u_s = s (u + 0.5) - 0.5``)."""
    t = line.theta
    rho = s * line.rho + (0.5 * s - 0.5) * (math.cos(t) - math.sin(t))
    return HorizonLine(t, rho)


def _line_in_view(line: HorizonLine, width: int, height: int) -> bool:
    v = np.asarray(line.v_at(np.array([-0.5, width - 0.5])), float)
    return bool(np.all(np.isfinite(v)) and not (np.all(v < -0.5) or np.all(v > height - 0.5)))


class CameraChain:
    """Quality gate, horizon, (reflections), detection, ranging for one camera of the config."""

    def __init__(self, camera_config, options: CameraChainConfig | None = None) -> None:
        self.cfg = camera_config
        self.options = options or CameraChainConfig()
        self.ranger = MonocularRanger.from_config(camera_config)
        self.camera = self.ranger.camera
        self.mount = mount_transform(camera_config)
        self.height_m = float(camera_config.mount.translation[2])
        s = float(self.options.detect_scale)
        mask = [[((u + 0.5) * s - 0.5, (v + 0.5) * s - 0.5) for u, v in poly]
                for poly in (camera_config.self_mask or [])]
        self.detector = ClassicalDetector(search="water", self_mask=mask, camera_height_m=self.height_m,
                                          fy_px=float(camera_config.fy) * s,
                                          min_area_px=max(4, round(12 * s * s)))
        self.learned = None  # processing.camera.detector: learned (the classical one still gives the horizon sigma)
        if self.options.detector == "learned":
            from seawatch.camera.detect.learned import LearnedDetector

            o = self.options
            self.learned = LearnedDetector(o.learned_model, o.learned_score_threshold,
                                           self_mask=camera_config.self_mask, input_size=o.learned_input_size,
                                           classes=o.learned_classes)
        self.filter = HorizonFilter(int(camera_config.width))
        self._with_prior = False
        o = self.options
        self.segmenter = None  # one segmentation per frame serves the horizon and the mask uses
        if o.horizon_method == "segment" or o.segment_refine_boxes or o.segment_unclassified:
            from seawatch.camera.segment import shipped_segmenter

            self.segmenter = shipped_segmenter(o.segment_model)

    def world_from_optical(self, nav: NavState | None):
        """Rotation of the optical frame in the level, heading-aligned frame (yaw left out)."""
        if nav is None:
            return None
        return camera_world_from_optical(nav.roll, nav.pitch, 0.0, self.mount)

    def process(self, frame: CameraFrame, nav: NavState | None = None, keep_image: bool = False) -> CameraResult:
        """Run the chain on one frame (see the module docstring); never raises on image content."""
        out = CameraResult(frame.stamp_ns, frame.sensor)
        w, h = int(self.cfg.width), int(self.cfg.height)
        if frame.width != w or frame.height != h:
            out.skipped = f"image size {frame.width}x{frame.height} differs from the config's {w}x{h}"
            return out
        rgb = self._quality(frame, out, keep_image)
        if rgb is None:
            return out
        seg = None
        if self.segmenter is not None:
            t0 = time.perf_counter()
            seg = self.segmenter(rgb)
            out.seconds["segment"] = time.perf_counter() - t0
        found = self._horizon(rgb, nav, out, seg)
        if found is None:
            return out
        line, sigma_px, rot = found
        self._detect(rgb, frame, line, sigma_px, rot, out, seg)
        return out

    def _quality(self, frame: CameraFrame, out: CameraResult, keep_image: bool) -> np.ndarray | None:
        """Step 1: the quality gate (WAM-V III.C); ``None`` when the frame is skipped."""
        t0 = time.perf_counter()
        rgb = as_rgb(frame.image)
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        if is_flat(gray):
            out.skipped = "flat image (no contrast)"
            out.seconds["quality"] = time.perf_counter() - t0
            return None
        # E on every second pixel of every second row: impulse noise is independent per pixel,
        # so the subsampled estimate equals the full one (43.8 vs 43.9 at salt-and-pepper 0.1
        # on a simulated 1280x720 frame) at a quarter of the cost
        qcfg = self.options.quality
        e = float(no_reference_e(np.ascontiguousarray(rgb[::2, ::2])))
        if e > qcfg.threshold_e and qcfg.denoiser != "none":
            rgb = denoise(rgb, qcfg.denoiser, qcfg)
            out.denoised = True
        out.quality_e = e
        if keep_image:
            out.image = rgb
        out.seconds["quality"] = time.perf_counter() - t0
        return rgb

    def _horizon(self, rgb: np.ndarray, nav: NavState | None, out: CameraResult, seg=None):
        """Step 2: the horizon with the attitude prior; ``(line, 1-sigma px, rotation)`` or
        ``None`` when the frame is degraded."""
        t1 = time.perf_counter()
        sec = out.seconds
        w, h = int(self.cfg.width), int(self.cfg.height)
        rot = self.world_from_optical(nav)
        if (rot is not None) != self._with_prior:
            # the first fix (or its loss) changes the estimator: a line found without the prior
            # (e.g. on a shore) must not gate out the better ones for max_misses frames
            self.filter = HorizonFilter(w)
            self._with_prior = rot is not None
        method = self.options.horizon_method
        extra = {"segmentation": seg} if method == "segment" else {}
        prior: HorizonEstimate | None = None
        if rot is not None:
            assert nav is not None  # rot is derived from it
            sigma = DEFAULT_ATTITUDE_SIGMA_RAD
            if nav.attitude_covariance is not None:
                sigma = max(math.sqrt(max(nav.attitude_covariance[0, 0], nav.attitude_covariance[1, 1])),
                            math.radians(0.1))
            kwargs = {"camera": self.camera, "world_from_optical": rot, "height_m": self.height_m,
                      "attitude_sigma_rad": sigma}
            try:
                prior = predict_imu(**kwargs)
            except ValueError:  # no horizon in front of the camera at all (looking up or down)
                prior = None
            if prior is None or not _line_in_view(prior.line, w, h):
                out.degraded = "horizon out of view (camera attitude: no sea/sky boundary in the image)"
                sec["horizon"] = time.perf_counter() - t1
                return None
            if method in _BAND_METHODS:  # what detect_horizon(method="imu") does, with one prior
                measured = detect_horizon(rgb, method=method, band=(prior.line, float(prior.info["band_px"])), **extra)
                estimate = fuse_estimates(prior, measured, w, method=f"imu+{method}")
            else:
                estimate = detect_horizon(rgb, method="imu", image_method=method, **kwargs)
        else:
            estimate = detect_horizon(rgb, method=method, **extra)
        filtered = self.filter.update(estimate)
        sec["horizon"] = time.perf_counter() - t1
        out.horizon_confidence = float(filtered.confidence)
        if filtered.confidence < self.options.min_horizon_confidence or not _line_in_view(filtered.line, w, h):
            out.degraded = f"no horizon found (confidence {filtered.confidence:.2f})"
            return None
        line = filtered.line
        out.horizon = line
        # 1-sigma error of the line for eq. 32's margin: the image method's error at this
        # confidence, never worse than the attitude prior's band when there is one
        sigma_px = self.detector.image_horizon_sigma_px / max(float(filtered.confidence), 1e-3)
        if prior is not None:
            sigma_px = min(sigma_px, float(prior.info["band_px"]) / 3.0)
        return line, sigma_px, rot

    def _detect(self, rgb: np.ndarray, frame: CameraFrame, line: HorizonLine, sigma_px: float, rot,
                out: CameraResult, seg=None) -> None:
        """Steps 3-5: reflections (optional), detection + eq. 32, monocular range."""
        sec = out.seconds
        w, h = int(self.cfg.width), int(self.cfg.height)
        t2 = time.perf_counter()
        if self.options.reflection_removal:
            from seawatch.camera.reflection import remove_reflections

            rgb = remove_reflections(rgb, line).image
            t3 = time.perf_counter()
            sec["reflection"] = t3 - t2
            t2 = t3
        s = float(self.options.detect_scale)
        if self.learned is not None:  # letterboxes the full frame to its own input
            boxes = self.learned(rgb)
        elif s < 1.0:
            small = cv2.resize(rgb, (max(2, round(w * s)), max(2, round(h * s))), interpolation=cv2.INTER_AREA)
            sx, sy = small.shape[1] / w, small.shape[0] / h
            raw = self.detector.detect(small, scale_horizon(line, sx), horizon_sigma_px=sigma_px * sx)
            boxes = [BoxDetection(((b.box[0] + 0.5) / sx - 0.5, (b.box[1] + 0.5) / sy - 0.5,
                                   (b.box[2] + 0.5) / sx - 0.5, (b.box[3] + 0.5) / sy - 0.5),
                                  b.label, b.score, b.attributes) for b in raw]
        else:
            boxes = self.detector.detect(rgb, line, horizon_sigma_px=sigma_px)
        # eq. 32 with a margin that grows with the horizon's uncertainty (margin + 3 sigma)
        boxes = sea_sky_filter(boxes, line, self.options.eq32_margin_px + 3.0 * sigma_px)
        if seg is not None:
            boxes = self._use_mask(boxes, seg, out)
        t3 = time.perf_counter()
        sec["detection"] = t3 - t2
        out.boxes = boxes
        out.detections = self.ranger.to_detections(boxes, frame.stamp_ns, line, world_from_optical=rot)
        sec["ranging"] = time.perf_counter() - t3

    def _use_mask(self, boxes: list[BoxDetection], seg, out: CameraResult) -> list[BoxDetection]:
        """Box refinement and unclassified obstacles from the segmentation (``docs/segmentation.md``)."""
        from seawatch.camera.segment import refine_boxes, unclassified_obstacles

        o = self.options
        if o.segment_refine_boxes:
            boxes, rejected = refine_boxes(boxes, seg, o.segment_min_obstacle_fraction)
            out.rejected_boxes = len(rejected)
        if o.segment_unclassified:
            boxes = boxes + unclassified_obstacles(seg, boxes, o.segment_min_blob_px, self_mask=self.cfg.self_mask)
        return boxes
