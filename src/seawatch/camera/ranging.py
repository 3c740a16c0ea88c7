"""Monocular range and bearing of image boxes on a flat sea, as tracking-ready detections.

For every box the point where the object meets the water is the middle of its bottom edge
(:attr:`~seawatch.camera.detect.base.BoxDetection.base_centre`). Two rangings:

* ``"horizon"`` (the visual reactive collision-avoidance slides, monocular triangulation): the
  perpendicular pixel distance ``d`` of the base below the detected sea-sky line gives the
  depression ``dip + atan(d / fy)`` and the range
  (:func:`~seawatch.geometry.horizon.range_from_horizon_offset`, curved Earth). Needs only the
  horizon line, ``fy`` and the camera height; immune to IMU pitch errors.
* ``"water"``: the pixel ray rotated by the camera attitude meets the flat sea
  (:func:`~seawatch.geometry.horizon.range_bearing_on_water`); needs ``world_from_optical``.

Bearing: the base pixel's ray in the local-level frame of ``world_from_optical`` (x = bow when
yaw = 0), or, without attitude, of the camera mount alone. For buoys (round objects) half the
box's metric width is added to reach the centre from the near waterline.

Uncertainty: ``range_sigma_m`` from a ``base_sigma_px`` pixel error of the base
(:func:`~seawatch.geometry.horizon.range_sigma_from_pixel_sigma`: it grows ~ r^2 / (fy h), as
the pixel footprint does) plus ``relative_sigma`` of the range (object extent, waves);
``bearing_sigma`` from ``bearing_sigma_px`` over fx plus a quarter of the box width. The
position covariance in ``base_link`` is the polar covariance rotated to x/y (z: the sea level,
0.1 m).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.transform import Rotation

from seawatch.camera.detect.base import BoxDetection
from seawatch.geometry.camera import PinholeCamera
from seawatch.geometry.horizon import (
    HorizonLine,
    camera_world_from_optical,
    range_bearing_on_water,
    range_from_horizon_offset,
    range_sigma_from_pixel_sigma,
)
from seawatch.types import Detection

if TYPE_CHECKING:
    from seawatch.config import CameraConfig

__all__ = ["MonocularRanger", "RangeBearing"]

_ROUND_LABELS = ("buoy_",)


class RangeBearing(dict):
    """``range_m``, ``range_sigma_m``, ``bearing``, ``bearing_sigma`` of one box (a dict)."""


class MonocularRanger:
    """Range and bearing of boxes from one camera; see the module docstring.

    Parameters
    ----------
    camera: intrinsics.
    height_m: optical centre above the sea (m).
    mount_rotation: ``T_base_link_camera_link`` rotation (scipy ``Rotation``) or ``None`` for a
        forward camera; the mount translation ``mount_translation_m`` (base_link, m) shifts the
        position from the camera to ``base_link``.
    method: ``"horizon"``, ``"water"`` or ``"auto"`` (horizon when a line is given, else water).
    base_sigma_px, bearing_sigma_px, relative_sigma: the error model (px, px, fraction).
    """

    def __init__(
        self,
        camera: PinholeCamera,
        height_m: float,
        mount_rotation: Rotation | None = None,
        mount_translation_m=(0.0, 0.0, 0.0),
        method: str = "auto",
        base_sigma_px: float = 1.5,
        bearing_sigma_px: float = 1.0,
        relative_sigma: float = 0.03,
        sensor: str = "camera",
    ) -> None:
        if method not in ("auto", "horizon", "water"):
            raise ValueError(f"method: expected auto, horizon or water, got {method!r}")
        if not (math.isfinite(height_m) and height_m > 0):
            raise ValueError(f"height_m: must be > 0, got {height_m}")
        self.camera = camera
        self.height_m = float(height_m)
        self.mount_rotation = mount_rotation
        self.mount_translation_m = np.asarray(mount_translation_m, float)
        self.method = method
        self.base_sigma_px = float(base_sigma_px)
        self.bearing_sigma_px = float(bearing_sigma_px)
        self.relative_sigma = float(relative_sigma)
        self.sensor = sensor

    @classmethod
    def from_config(cls, camera_config: CameraConfig, **kwargs) -> MonocularRanger:
        """From a :class:`~seawatch.config.CameraConfig` (intrinsics, mount height and rotation)."""
        from seawatch.geometry.transforms import RigidTransform

        c = camera_config
        cam = PinholeCamera(c.width, c.height, c.fx, c.fy, c.cx, c.cy,
                            np.asarray(c.distortion if c.distortion else np.zeros(5), float))
        mount = RigidTransform.from_euler_rpy(*c.mount.rpy, translation=c.mount.translation)
        kwargs.setdefault("sensor", c.name)
        return cls(cam, float(c.mount.translation[2]), mount.rotation, c.mount.translation, **kwargs)

    def _attitude(self, world_from_optical):
        if world_from_optical is not None:
            return world_from_optical
        from seawatch.geometry.transforms import RigidTransform

        mount = None if self.mount_rotation is None else RigidTransform(self.mount_rotation, np.zeros(3))
        return camera_world_from_optical(0.0, 0.0, 0.0, mount)

    def range_bearing(
        self, box: BoxDetection, horizon: HorizonLine | None = None, world_from_optical: Rotation | None = None
    ) -> RangeBearing | None:
        """Range/bearing of one box, or ``None`` when its base does not reach the water."""
        u, v = box.base_centre
        v = min(v, self.camera.height - 0.5)
        rot = self._attitude(world_from_optical)
        method = self.method
        if method == "auto":
            method = "horizon" if horizon is not None else "water"
        # the bearing comes from the ray through the base column at the horizon's row height
        # (a row on the water just below the base keeps the ray downward for the water method)
        r_water, bearing = range_bearing_on_water(self.camera, np.array([u, v]), rot, self.height_m)
        if method == "horizon":
            if horizon is None:
                raise ValueError("method 'horizon' needs a horizon line")
            d = float(horizon.signed_distance(u, v))
            if d <= 0:
                return None
            r = float(range_from_horizon_offset(d, self.camera.fy, self.height_m))
            if not math.isfinite(bearing):  # ray above the level plane: bearing from the column alone
                ray = rot.apply(self.camera.pixel_ray(np.array([u, self.camera.cy])))
                bearing = math.atan2(ray[1], ray[0])
        else:
            r = float(r_water)
            if not math.isfinite(r):
                return None
        if not math.isfinite(r) or r <= 0:
            return None
        width_m = box.width * r / self.camera.fx
        if box.label.startswith(_ROUND_LABELS):
            r += 0.5 * width_m
        sigma_pix = float(range_sigma_from_pixel_sigma(r, self.height_m, self.camera.fy, self.base_sigma_px))
        if not math.isfinite(sigma_pix):
            sigma_pix = r
        sigma_r = math.hypot(sigma_pix, self.relative_sigma * r)
        sigma_b = math.hypot(self.bearing_sigma_px, 0.25 * box.width) / self.camera.fx
        return RangeBearing(range_m=r, range_sigma_m=sigma_r, bearing=float(bearing), bearing_sigma=sigma_b,
                            width_m=width_m, method=method)

    def to_detections(
        self,
        boxes: Sequence[BoxDetection],
        stamp_ns: int,
        horizon: HorizonLine | None = None,
        world_from_optical: Rotation | None = None,
        frame_id: str = "base_link",
    ) -> list[Detection]:
        """:class:`~seawatch.types.Detection` in ``base_link`` for every box whose base is on the water."""
        out = []
        for box in boxes:
            rb = self.range_bearing(box, horizon, world_from_optical)
            if rb is None:
                continue
            r, b = rb["range_m"], rb["bearing"]
            c, s = math.cos(b), math.sin(b)
            rel = np.array([r * c, r * s, -self.height_m])
            pos = rel + np.array([self.mount_translation_m[0], self.mount_translation_m[1], self.mount_translation_m[2]])
            rot = np.array([[c, -s], [s, c]])
            cov2 = rot @ np.diag([rb["range_sigma_m"] ** 2, (r * rb["bearing_sigma"]) ** 2]) @ rot.T
            cov = np.zeros((3, 3))
            cov[:2, :2] = cov2
            cov[2, 2] = 0.01
            # bearing and range as seen from base_link's origin (the position's polar form)
            rng_base = float(math.hypot(pos[0], pos[1]))
            out.append(Detection(
                stamp_ns=int(stamp_ns), sensor=self.sensor, frame_id=frame_id, label=box.label,
                score=box.score, position=pos, covariance=cov,
                bearing=math.atan2(pos[1], pos[0]), bearing_sigma=rb["bearing_sigma"],
                range_m=rng_base, range_sigma_m=rb["range_sigma_m"],
                box_2d=np.asarray(box.box, float),
                attributes={"camera_range_m": r, "camera_bearing": b, "range_method": rb["method"],
                            "width_m": rb["width_m"]},
            ))
        return out
