"""RISFNet-style camera + mmWave radar fusion detector, run with ONNX Runtime (no torch).

RISFNet (risfnet-camera-mmwave-radar-fusion, sec. 3.3): an image branch and an RPDM branch
(:mod:`seawatch.fusion.rpdm`, eq. 2, the past ``N_FRAMES`` radar frames) fused with temporal
position encoding, per-frame self-attention and global channel attention (eqs. 3-5), FPN and
YOLO heads. Training and the exact layers: :mod:`seawatch.train.risfnet` (``seawatch train
risfnet``); weights ``seawatch/models/risfnet.onnx`` (kind ``fusion``) and
``risfnet_image.onnx`` (kind ``image``: the same image branch, neck and heads without radar,
the peer); model card ``docs/models/risfnet.md``.

Input geometry (why): floating waste is tiny (a bottle at 20 m is ~11 x 3 px in the 1280 x
720 frame) and lies between the horizon and a few metres ahead, so the network sees a **band
of the full-resolution image** rather than the whole frame shrunk: all 1280 columns, 256 rows
from :data:`BAND_ABOVE_PX` above the horizon down (a 0.8 m high camera sees the water 3.3 m
ahead 224 rows below the horizon). The band follows the IMU horizon (:func:`horizon_band`:
the pitch-compensated projection of eq. 1 of a water point 1 km ahead), so a pitching boat
keeps the water line at the same input row. The RPDM is made at a quarter of the band's
resolution (:data:`RPDM_HW`, it is smooth: sigma :data:`SIGMA_PX` = the paper's 30 px at 416
rows scaled to 256 rows); the radar branch starts at stride 4.

Pre-processing: image RGB ``/ 255``, then ``(x - mean) / std`` per channel; RPDM
``(x - mean) / std`` per channel (range, Doppler, power), means and stds over the training
set (RISFNet 4.2), from ``metadata_props``. Post-processing: class-agnostic NMS
(:func:`~seawatch.camera.detect.learned.postprocess`), boxes mapped from the band back to
full-image pixels. ``metadata_props``: ``kind``, ``n_frames``, ``input_width``,
``input_height``, ``rpdm_width``, ``rpdm_height``, ``crop_rule``, ``band_above_px``,
``classes``, ``sigma_px``, ``image_mean``, ``image_std``, ``rpdm_mean``, ``rpdm_std``.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from seawatch.camera.detect.base import BoxDetection
from seawatch.camera.detect.learned import postprocess
from seawatch.fusion.rpdm import RpdmWindow
from seawatch.geometry.camera import PinholeCamera
from seawatch.geometry.radar_projection import project_mmwave_points
from seawatch.geometry.transforms import RigidTransform

__all__ = ["BAND_ABOVE_PX", "BAND_HW", "CLASSES", "DEFAULT_MODELS", "RPDM_HW", "SIGMA_PX", "RisfnetDetector",
           "band_image", "horizon_band"]

#: classes of the floating-waste detector (scored class-agnostic)
CLASSES: tuple[str, ...] = ("bottle", "can", "box", "buoy")
#: network image input ``(H, W)``: a full-resolution band of the 1280 x 720 frame
BAND_HW: tuple[int, int] = (256, 1280)
#: rows of the band above the horizon (the horizon itself, spray and a margin for pitch noise)
BAND_ABOVE_PX = 32
#: RPDM input ``(H, W)``: a quarter of the band
RPDM_HW: tuple[int, int] = (64, 320)
#: Gaussian of eq. 2 in full-image px: the paper's 30 px at 416 input rows, at our 256 rows
SIGMA_PX = 30.0 * BAND_HW[0] / 416.0
_MODELS = Path(__file__).resolve().parents[1] / "models"
DEFAULT_MODELS = {"fusion": _MODELS / "risfnet.onnx", "image": _MODELS / "risfnet_image.onnx"}
_HORIZON_M = 1000.0  # a water point this far ahead projects on the horizon (dip < 0.1 px)


def horizon_band(camera: PinholeCamera, optical_from_radar: RigidTransform, pitch_rad: float, height_m: float,
                 band_hw: tuple[int, int] = BAND_HW, above_px: int = BAND_ABOVE_PX) -> tuple[int, int, int, int]:
    """The detector's crop ``(x0, y0, x1, y1)`` (full-image pixel edges): the whole width, the
    band's rows (scaled to the image width) starting ``above_px`` above the IMU horizon, which
    is eq. 1's projection of a water point 1 km ahead at vessel pitch ``pitch_rad``; clamped
    into the image (a horizon outside the image gives the top or bottom band)."""
    scale = camera.width / band_hw[1]
    rows = int(round(band_hw[0] * scale))
    if rows > camera.height:
        raise ValueError(f"horizon_band: a band of {band_hw} needs {rows} rows, the image has {camera.height}")
    uv = project_mmwave_points(np.array([[_HORIZON_M, 0.0, 0.0]]), camera, optical_from_radar, "compensated",
                               height_m, pitch_rad)[0]
    v = float(uv[1]) if np.isfinite(uv[1]) else camera.height / 2.0
    y0 = int(round(v - above_px * scale))
    y0 = min(max(y0, 0), camera.height - rows)
    return 0, y0, camera.width, y0 + rows


def band_image(image_rgb: np.ndarray, crop: tuple[int, int, int, int], band_hw: tuple[int, int] = BAND_HW) -> np.ndarray:
    """The ``crop`` of ``image_rgb`` resized to ``band_hw`` (``uint8``, H x W x 3)."""
    x0, y0, x1, y1 = (int(v) for v in crop)
    part = image_rgb[max(y0, 0):y1, max(x0, 0):x1]
    if part.shape[:2] != (y1 - y0, x1 - x0):
        raise ValueError(f"band_image: crop {crop} is not inside the image {image_rgb.shape[1]} x {image_rgb.shape[0]}")
    if part.shape[:2] == tuple(band_hw):
        return np.ascontiguousarray(part)
    interp = cv2.INTER_AREA if part.shape[1] > band_hw[1] else cv2.INTER_LINEAR
    return cv2.resize(part, (band_hw[1], band_hw[0]), interpolation=interp)


def _props(path: Path, session) -> dict:
    props = session.get_modelmeta().custom_metadata_map
    field = "metadata_props"
    try:
        meta = {"kind": props["kind"], "n_frames": int(props["n_frames"]), "input_width": int(props["input_width"]),
                "input_height": int(props["input_height"]), "rpdm_width": int(props["rpdm_width"]),
                "rpdm_height": int(props["rpdm_height"]), "crop_rule": props["crop_rule"],
                "band_above_px": int(props["band_above_px"]), "classes": tuple(json.loads(props["classes"])),
                "sigma_px": float(props["sigma_px"])}
        for key in ("image_mean", "image_std", "rpdm_mean", "rpdm_std"):
            field = f"metadata_props.{key}"
            meta[key] = np.asarray(json.loads(props[key]), np.float32).reshape(3)
    except (KeyError, ValueError, TypeError) as exc:
        raise ValueError(f"{path}: {field}: missing or unreadable ({exc!r})") from None
    if "nominal_crop" in props:
        try:
            meta["nominal_crop"] = tuple(int(v) for v in json.loads(props["nominal_crop"]))
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{path}: metadata_props.nominal_crop: unreadable ({exc!r})") from None
    if meta["crop_rule"] != "horizon_band":
        raise ValueError(f"{path}: metadata_props.crop_rule: expected 'horizon_band', got {meta['crop_rule']!r}")
    inputs = {i.name: list(i.shape) for i in session.get_inputs()}
    h, w = meta["input_height"], meta["input_width"]
    if inputs.get("image", [None] * 4)[2:] != [h, w]:
        raise ValueError(f"{path}: input 'image' shape {inputs.get('image')} disagrees with metadata_props "
                         f"input_width/input_height {w} x {h}")
    if meta["kind"] == "fusion" and inputs.get("rpdm", [None] * 5)[1:] != [meta["n_frames"], 3, meta["rpdm_height"],
                                                                            meta["rpdm_width"]]:
        raise ValueError(f"{path}: input 'rpdm' shape {inputs.get('rpdm')} disagrees with metadata_props "
                         f"n_frames/rpdm_height/rpdm_width")
    return meta


class RisfnetDetector:
    """``detect(image_rgb, rpdm) -> list[BoxDetection]`` with a RISFNet ONNX model (module doc).

    ``path`` ``None``: the shipped model of ``kind`` (``fusion`` or ``image``). ``input_size``
    ``(W, H)``, ``classes``, ``n_frames``: what the configuration expects (``None``: the file's);
    a missing or corrupt file or a disagreement is a ``ValueError`` naming the file and field.
    The crop of :meth:`detect` (``crop=None``): the last :meth:`follow_horizon` /
    :meth:`rpdm_for` band (they follow the IMU pitch), else the band of the trained camera at a
    level attitude (``metadata_props.nominal_crop``, the floatwaste camera) when the image has
    that camera's size, else the middle rows.
    """

    def __init__(self, path: str | Path | None = None, *, kind: str = "fusion", score_threshold: float = 0.25,
                 nms_iou: float = 0.45, input_size=None, classes=None, n_frames: int | None = None,
                 threads: int = 1) -> None:
        import onnxruntime as ort

        if kind not in DEFAULT_MODELS:
            raise ValueError(f"RisfnetDetector.kind: expected 'fusion' or 'image', got {kind!r}")
        self.path = Path(path) if path is not None else DEFAULT_MODELS[kind]
        if not self.path.is_file():
            raise ValueError(f"{self.path}: RISFNet model not found (kind {kind!r})")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads, opts.inter_op_num_threads = int(threads), 1
        try:
            self.session = ort.InferenceSession(str(self.path), opts, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own types for a corrupt file
            raise ValueError(f"{self.path}: not a readable ONNX model: {exc}") from None
        self.meta = _props(self.path, self.session)
        if self.meta["kind"] != kind:
            raise ValueError(f"{self.path}: metadata_props.kind is {self.meta['kind']!r}, expected {kind!r}")
        self.kind: str = kind
        self.n_frames: int = self.meta["n_frames"]
        self.classes: tuple[str, ...] = self.meta["classes"]
        self.band_hw = (self.meta["input_height"], self.meta["input_width"])
        self.rpdm_hw = (self.meta["rpdm_height"], self.meta["rpdm_width"])
        self.sigma_px: float = self.meta["sigma_px"]
        checks = (("input_size", None if input_size is None else tuple(int(v) for v in input_size),
                   (self.band_hw[1], self.band_hw[0]), "input_width/input_height"),
                  ("classes", None if classes is None else tuple(classes), self.classes, "classes"),
                  ("n_frames", n_frames, self.n_frames, "n_frames"))
        for name, want, have, prop in checks:
            if want is not None and want != have:
                raise ValueError(f"{self.path}: model {name} {have!r} disagrees with the configured {want!r} "
                                 f"(metadata_props.{prop})")
        self.score_threshold, self.nms_iou = float(score_threshold), float(nms_iou)
        self.crop: tuple[int, int, int, int] | None = None

    def follow_horizon(self, camera: PinholeCamera, optical_from_radar: RigidTransform, pitch_rad: float,
                       height_m: float) -> tuple[int, int, int, int]:
        """Set (and return) the crop of the next :meth:`detect` calls from the IMU pitch."""
        self.crop = horizon_band(camera, optical_from_radar, pitch_rad, height_m, self.band_hw,
                                 self.meta["band_above_px"])
        return self.crop

    def rpdm_for(self, window: RpdmWindow, stamp_ns: int, camera: PinholeCamera,
                 optical_from_radar: RigidTransform, height_m: float) -> np.ndarray:
        """The ``(n_frames, 3, H, W)`` RPDM stack at ``stamp_ns`` in this model's geometry; the
        band follows the pitch of the window's newest frame (which :meth:`detect` then uses)."""
        pitch = window.newest_pitch(int(stamp_ns))
        if pitch is not None:
            self.follow_horizon(camera, optical_from_radar, pitch, height_m)
        crop = self.crop if self.crop is not None else self._default_crop(camera.height, camera.width)
        return window.stack(int(stamp_ns), camera, optical_from_radar, self.rpdm_hw, height_m=height_m,
                            sigma_px=self.sigma_px, crop=crop)

    def _default_crop(self, height: int, width: int) -> tuple[int, int, int, int]:
        nominal = self.meta.get("nominal_crop")
        if nominal is not None and nominal[2] == width and nominal[3] <= height:
            return nominal
        rows = int(round(self.band_hw[0] * width / self.band_hw[1]))
        y0 = min(max((height - rows) // 2, 0), max(height - rows, 0))
        return 0, y0, width, y0 + rows

    def detect(self, image_rgb: np.ndarray, rpdm: np.ndarray | None, *,
               crop: tuple[int, int, int, int] | None = None) -> list[BoxDetection]:
        """Boxes (full-image pixel centres) of one RGB frame; ``rpdm`` the stack of
        :meth:`rpdm_for` (``None`` or ignored for kind ``image``; ``None`` for kind ``fusion``
        is a radar dropout: zeros)."""
        image_rgb = np.asarray(image_rgb)
        if image_rgb.ndim != 3 or image_rgb.shape[2] != 3 or image_rgb.dtype != np.uint8:
            raise ValueError(f"RisfnetDetector.detect: image_rgb must be H x W x 3 uint8, got {image_rgb.shape} "
                             f"{image_rgb.dtype}")
        h, w = image_rgb.shape[:2]
        crop = crop if crop is not None else (self.crop if self.crop is not None else self._default_crop(h, w))
        band = band_image(image_rgb, crop, self.band_hw).astype(np.float32) / np.float32(255.0)
        x = ((band - self.meta["image_mean"]) / self.meta["image_std"]).transpose(2, 0, 1)[None]
        feeds = {"image": np.ascontiguousarray(x, np.float32)}
        if self.kind == "fusion":
            shape = (self.n_frames, 3, *self.rpdm_hw)
            r = np.zeros(shape, np.float32) if rpdm is None else np.asarray(rpdm, np.float32)
            if r.shape != shape:
                raise ValueError(f"RisfnetDetector.detect: rpdm must be {shape} (n_frames, 3, H, W), got {r.shape}")
            m, s = self.meta["rpdm_mean"][:, None, None], self.meta["rpdm_std"][:, None, None]
            feeds["rpdm"] = np.ascontiguousarray(((r - m) / s)[None], np.float32)
        raw = self.session.run(None, feeds)[0][0]
        return self._boxes(raw, crop, (h, w))

    def _boxes(self, raw, crop, shape) -> list[BoxDetection]:
        x0, y0, x1, y1 = crop
        sx, sy = (x1 - x0) / self.band_hw[1], (y1 - y0) / self.band_hw[0]
        out = []
        for edge, score, cls, probs in postprocess(raw, 1.0, self.score_threshold, self.nms_iou):
            e = np.clip(np.array([edge[0] * sx + x0, edge[1] * sy + y0, edge[2] * sx + x0, edge[3] * sy + y0]),
                        0, [shape[1], shape[0], shape[1], shape[0]])
            if e[2] - e[0] < 1 or e[3] - e[1] < 1:
                continue
            name = self.classes[cls] if cls < len(self.classes) else "other"
            box = (float(e[0]) - 0.5, float(e[1]) - 0.5, float(e[2]) - 0.5, float(e[3]) - 0.5)
            out.append(BoxDetection(box, "buoy" if name == "buoy" else "obstacle",
                                    min(max(score, 0.0), 1.0),
                                    {"class": name, "class_probs": [round(float(p), 4) for p in probs]}))
        return out
