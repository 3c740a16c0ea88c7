"""Camera renderer of the simulated maritime world: RGB frames with ground truth.

:class:`CameraSimulator` implements the :class:`~seawatch.sim.sensors.SensorSimulator` protocol
for one ``camera`` sensor of the platform config. For each sample time it renders what the
camera sees of the :class:`~seawatch.sim.world.World` and returns a
:class:`~seawatch.types.CameraFrame` (``H x W x 3`` ``uint8`` RGB) with a JSON-ready ground-truth
dict (horizon, objects with boxes, truncation, occlusion, range and bearing).

Rendering, per frame (all geometry through :class:`~seawatch.geometry.camera.PinholeCamera`, so
lens distortion is exact):

1. **Sky and sea, per pixel.** The optical rays of every pixel are computed once with
   ``camera.pixel_ray`` and rotated into the world each frame. A pixel is sea iff its ray
   elevation is below ``-horizon_dip(h)`` (``h`` the optical centre above the sea, heave
   included), so the sea/sky boundary is exactly the horizon of
   :func:`~seawatch.geometry.horizon.horizon_image_points` (geometric horizon, refraction
   coefficient 0). The smooth parts (sky gradient and haze band, sun glow, clouds on a
   perspective layer 1.5 km up, sea colour with the Fresnel reflection of that sky, capped at
   grazing angles by the roughness, haze ``1 - exp(-3 d / V)`` over the ray length ``d`` to
   the curved sea, the sun's glitter path after Cox & Munk) are evaluated on a grid 8x coarser
   than the image and interpolated; the horizon mask, the waves, the glitter specks and the
   reflections are per pixel. Textures sampled on the coarse grid (clouds, patches of rougher
   water) are mip-filtered to its footprint, so nothing aliases near the horizon.
   Waves: two tileable slope textures (the sea-state dependent wind sea, texels 1/40 of its
   peak wavelength, and short waves/ripples with 5 cm texels; FFT synthesis of a directional
   ``k^-4`` height spectrum) moving down-wind at their phase speeds, sampled at the flat-water
   intersection of every ray (perspective correct, so they shrink with distance) and faded
   where a pixel's footprint exceeds their shortest wavelength (no aliasing). A slope changes
   the brightness as the Fresnel reflectance and the reflected sky do (linearised).
2. **Land and objects**: the primitives of :mod:`seawatch.sim.objects` above the waterline
   (tessellated finer when they are larger in the image) and land masses as wall segments
   (three shaded bands, small houses/rocks, lights at night) plus a top cap when seen from
   above, Lambert-shaded, projected through the camera model and filled in painter's order
   (land first, then objects far to near, land redrawn over an object where the line of
   sight to it crosses that land), with back-face culling and clipping at the near plane
   (``z = 0.05 m`` in the optical frame) and at a frustum a little wider than the image. An
   object-id buffer drawn in the same order gives occlusion.
3. **Reflections**: objects and land mirrored about ``z = 0``, darkened and tinted towards the
   water, drawn at half resolution, displaced by the wave slopes (``cv2.remap``: a vertical
   smear and a sideways wobble that grow with the sea state) and blended on the sea with the
   flat sea's Fresnel reflectance.
4. **Conditions**: dusk (warm low sun), night (dark sky and sea, navigation lights on
   vessels: masthead, the side light facing the camera and the stern light, with their
   reflections), rain (streaks, lower contrast), fog/haze, lens vignetting, motion blur from
   the camera's angular rate over a 10 ms exposure (a line kernel, when it exceeds 0.5 px;
   rotation about the optical axis is not blurred), Gaussian noise (``gaussian_noise_sigma``
   of full scale) and salt-and-pepper noise (``salt_pepper_amount`` of the pixels, all
   channels, half 0 and half 255).

Randomness comes only from ``world.rng(f"sensor/{name}")``: it gives the textures and a base
seed that, combined with each frame's stamp, seeds that frame's generators, so the same seed
and time give byte-identical images whatever the order in which frames are rendered.

Ground truth (``truth`` dict, JSON-ready)::

    stamp_ns, sensor, frame_id, t_s, exposure_s,
    camera: {position_world [x, y, z], height_m, rotation_world_optical (3x3 rows)},
    horizon: {points_uv [[u, v], ...] (every 8th column and the last, where in view; equal
              to horizon_image_points at those columns to ~1e-3 px), line {theta, rho,
              endpoints [[u, v], [u, v]]} (HorizonLine fitted to points_uv; None without a
              horizon), height_m, dip_rad, roll, pitch (of the camera_link frame in the world,
              REP 103, rad), vessel_roll, vessel_pitch},
    objects: [{object_id, type, label, category, box [u_min, v_min, u_max, v_max],
               box_unclipped, truncation, occlusion, visible_pixels, silhouette_pixels,
               range_m, bearing, position_base [x, y, z], position_world [x, y, z]}, ...]

Boxes are in pixels (OpenCV convention, integer = pixel centre): the bounds of the projected
vertices of the object's above-water mesh (``primitive_mesh(p, 16)`` clipped at ``z >= 0`` and
at the near plane), clipped to the image area ``[-0.5, W - 0.5] x [-0.5, H - 0.5]``.
``truncation = 1 - clipped area / unclipped area``; ``occlusion = 1 - visible_pixels /
silhouette_pixels`` (silhouette: the object rendered alone). Objects whose box misses the image
or that are behind the camera are not listed.

Masks (constructor ``masks=True`` or ``render(t, with_masks=True)``): ``truth["masks"]`` holds
``uint8`` / ``uint16`` arrays (not JSON; the recorder PNG-encodes them): ``semantic`` (H x W
uint8, classes :data:`SEMANTIC_CLASSES`: 0 water, 1 sky, 2 obstacle, 3 land, 4 reflection on
the water), ``reflection`` (H x W uint8, 255 where a reflection of an object or land is
visible on the water, else 0) and ``instance`` (H x W uint16: object id, ``65535 - k`` for land
mass ``k``, 0 elsewhere).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import cv2
import numpy as np
import scipy.fft
from scipy.spatial.transform import Rotation

from seawatch.config import CameraConfig
from seawatch.geometry.camera import PinholeCamera
from seawatch.geometry.horizon import EARTH_RADIUS_M, HorizonLine, horizon_dip, horizon_line
from seawatch.geometry.transforms import OPTICAL_FROM_BODY_ROTATION, RigidTransform
from seawatch.sim.objects import Primitive, primitive_mesh
from seawatch.sim.sensors import SimSample
from seawatch.sim.world import SEA_STATES, OwnshipState
from seawatch.types import CameraFrame

__all__ = ["CameraSimulator", "SEMANTIC_CLASSES", "EXPOSURE_S", "NEAR_PLANE_M"]

#: semantic mask classes
SEMANTIC_CLASSES: dict[str, int] = {"water": 0, "sky": 1, "obstacle": 2, "land": 3, "reflection": 4}
#: exposure time used for motion blur (s)
EXPOSURE_S = 0.01
#: near clipping plane in the optical frame (m)
NEAR_PLANE_M = 0.05
#: a camera lower than this above the sea (heave) is rendered from this height (m)
_MIN_HEIGHT_M = 0.05

_LOW = 8  # the smooth fields are evaluated every _LOW pixels
_SHIFT = 4  # sub-pixel bits of the polygon fills
_ONE = 1 << _SHIFT
_TILE = 512  # wave texture tile (texels); repeated so that remap stays inside the array (fast path)
_GRAVITY = 9.81
#: rms slope of the sea surface per sea state (rad; the order of Cox & Munk's wind-speed law)
_SLOPE_RMS = {0: 0.025, 1: 0.06, 2: 0.10, 3: 0.14, 4: 0.18, 5: 0.22}


# ------------------------------------------------------------------------------------------------
# looks: colours and light per condition
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Look:
    zenith: np.ndarray
    horizon: np.ndarray
    haze: np.ndarray
    water: np.ndarray
    cloud_lit: np.ndarray
    cloud_dark: np.ndarray
    cloud_cover: float
    sun_colour: np.ndarray
    sun_strength: float  # direct light on objects
    sun_glow: float  # sky glow around the sun
    sun_disc: bool
    ambient: np.ndarray
    glare: float  # veiling glare: fraction of the haze colour added everywhere
    glitter: float
    night: bool
    rain: bool
    visibility_m: float
    saturation: float


def _c(*rgb) -> np.ndarray:
    return np.array(rgb, np.float32)


def _p(colour) -> np.ndarray:
    """A colour as a (3, 1, 1) array, to broadcast over planar (3, H, W) images.

    Planar layout on purpose: NumPy broadcasting over a trailing axis of length 3 runs its
    inner loop three elements at a time, ~30x slower than over whole planes.
    """
    return np.asarray(colour, np.float32).reshape(3, 1, 1)


def _interleave(planar: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(np.moveaxis(planar, 0, -1))


def _make_look(cond) -> _Look:
    weather, tod = cond.weather, cond.time_of_day
    sun_el = cond.sun_elevation
    look: dict[str, Any]
    if weather == "sunny":
        look = dict(zenith=_c(0.40, 0.54, 0.80), horizon=_c(0.78, 0.83, 0.88), haze=_c(0.80, 0.84, 0.88),
                    water=_c(0.09, 0.20, 0.19), cloud_lit=_c(0.97, 0.97, 0.97), cloud_dark=_c(0.74, 0.77, 0.81),
                    cloud_cover=0.25, sun_strength=0.9, sun_glow=0.55, sun_disc=True, ambient=_c(0.42, 0.45, 0.50),
                    glare=0.08, glitter=1.0, saturation=0.9)
    elif weather == "cloudy":
        look = dict(zenith=_c(0.70, 0.73, 0.76), horizon=_c(0.88, 0.89, 0.89), haze=_c(0.85, 0.87, 0.87),
                    water=_c(0.10, 0.20, 0.17), cloud_lit=_c(0.95, 0.95, 0.95), cloud_dark=_c(0.64, 0.67, 0.69),
                    cloud_cover=0.7, sun_strength=0.35, sun_glow=0.25, sun_disc=False, ambient=_c(0.62, 0.64, 0.65),
                    glare=0.08, glitter=0.25, saturation=0.85)
    elif weather == "rainy":
        look = dict(zenith=_c(0.46, 0.48, 0.50), horizon=_c(0.64, 0.66, 0.67), haze=_c(0.62, 0.64, 0.65),
                    water=_c(0.10, 0.13, 0.14), cloud_lit=_c(0.62, 0.64, 0.66), cloud_dark=_c(0.36, 0.38, 0.41),
                    cloud_cover=0.92, sun_strength=0.1, sun_glow=0.05, sun_disc=False, ambient=_c(0.52, 0.53, 0.55),
                    glare=0.10, glitter=0.0, saturation=0.7)
    else:  # fog
        look = dict(zenith=_c(0.74, 0.76, 0.77), horizon=_c(0.80, 0.81, 0.81), haze=_c(0.79, 0.80, 0.80),
                    water=_c(0.20, 0.24, 0.25), cloud_lit=_c(0.80, 0.81, 0.81), cloud_dark=_c(0.74, 0.75, 0.76),
                    cloud_cover=0.0, sun_strength=0.08, sun_glow=0.12, sun_disc=False, ambient=_c(0.60, 0.61, 0.62),
                    glare=0.10, glitter=0.0, saturation=0.6)
    sun_colour = _c(1.0, 0.97, 0.90)
    night = False
    if tod == "dusk" or (tod == "day" and sun_el < math.radians(8.0)):
        warm = _c(1.0, 0.62, 0.35)
        sun_colour = warm
        k = 0.55
        look.update(zenith=look["zenith"] * _c(0.45, 0.45, 0.62), horizon=look["horizon"] * _c(0.95, 0.72, 0.58),
                    haze=look["haze"] * _c(0.85, 0.66, 0.55), water=look["water"] * 0.6,
                    cloud_lit=look["cloud_lit"] * _c(0.95, 0.62, 0.48), cloud_dark=look["cloud_dark"] * 0.45,
                    ambient=look["ambient"] * _c(0.5, 0.42, 0.42), sun_strength=look["sun_strength"] * k,
                    sun_glow=look["sun_glow"] * 1.6 + 0.2)
    if tod == "night" or sun_el < 0.0:
        night = True
        look.update(zenith=_c(0.010, 0.013, 0.030), horizon=_c(0.035, 0.040, 0.055), haze=_c(0.03, 0.035, 0.045),
                    water=_c(0.008, 0.012, 0.016), cloud_lit=_c(0.05, 0.05, 0.06), cloud_dark=_c(0.02, 0.02, 0.03),
                    ambient=_c(0.035, 0.038, 0.045), sun_strength=0.0, sun_glow=0.0, sun_disc=False,
                    glare=0.01, glitter=0.0)
    return _Look(sun_colour=sun_colour, night=night, rain=weather == "rainy",
                 visibility_m=float(cond.visibility_m), **look)


# ------------------------------------------------------------------------------------------------
# textures
# ------------------------------------------------------------------------------------------------
def _spectral_field(rng: np.random.Generator, n: int, texel_m: float, lam_min_m: float, lam_max_m: float,
                    beta: float, direction: np.ndarray | None = None, gradient: bool = True):
    """A tileable random field by FFT synthesis: its gradient (per metre), or the field itself.

    Amplitude spectrum ``k^-beta`` between the wavenumbers of ``lam_max_m`` and ``lam_min_m``
    (soft edges); with ``direction`` (unit ENU vector of propagation) a ``cos^2`` spreading
    around it plus a little energy in all directions (crossing waves).
    """
    k = (2.0 * np.pi * np.fft.fftfreq(n, d=texel_m)).astype(np.float32)
    kx, ky = np.meshgrid(k, k)  # columns east, rows north
    kk = np.hypot(kx, ky)
    kk[0, 0] = 1.0
    k_lo, k_hi = 2.0 * np.pi / lam_max_m, 2.0 * np.pi / lam_min_m
    amp = np.exp(-beta * np.log(kk)) * (1.0 - np.exp(-((kk / k_lo) ** 4))) * np.exp(-((kk / k_hi) ** 4))
    if direction is not None:
        cos = (kx * direction[0] + ky * direction[1]) / kk
        amp *= np.sqrt(0.2 + np.maximum(cos, 0.0) ** 2)
    amp[0, 0] = 0.0
    noise = rng.standard_normal((2, n, n), dtype=np.float32)
    spec = (amp * (noise[0] + 1j * noise[1])).astype(np.complex64)
    if not gradient:
        return scipy.fft.ifft2(spec).real
    fields = scipy.fft.ifft2(np.stack([1j * kx * spec, 1j * ky * spec]), axes=(1, 2)).real
    return fields[0], fields[1]


class _WaveLayer:
    """One tileable wave field moving down-wind, as directional slope textures.

    ``slope(angle)`` is the texture of surface slopes along the horizontal direction nearest to
    ``angle``: one 1-channel texture per direction (``directions`` over 180 degrees), because
    sampling one channel costs less than half of sampling both gradient components. Slopes are
    stored as ``uint8`` (``slope = (value - 128) * step``; ``step`` ~ 1/40 of the rms slope) to
    keep the textures small. The ``_TILE`` tile is repeated ``repeats`` x ``repeats`` times so
    that every coordinate within ``reach_m`` of the camera's ground point samples inside the
    array (OpenCV's remap is slow for coordinates outside it).
    """

    def __init__(self, rng, texel_m: float, slope_rms: float, direction: np.ndarray, speed_mps: float,
                 repeats: int, directions: int):
        # per-mode amplitude k^-2: a 2D height spectrum ~k^-4 (saturation range), whose slope
        # variance is the same in every octave of wavelength
        gx, gy = _spectral_field(rng, _TILE, texel_m, 4.0 * texel_m, 64.0 * texel_m, 2.0, direction)
        scale = slope_rms / max(float(np.sqrt(np.mean(gx * gx + gy * gy))), 1e-12)
        self.directions = directions
        self.step = slope_rms / 40.0
        self._slopes = []
        for k in range(directions):
            a = np.pi * k / directions
            tile = (gx * math.cos(a) + gy * math.sin(a)) * (scale / self.step) + 128.0
            self._slopes.append(np.tile(np.clip(np.round(tile), 0, 255).astype(np.uint8), (repeats, repeats)))
        self.texel_m = float(texel_m)
        self.radius = (repeats - 1) * _TILE // 2 - 2  # texels
        self.reach_m = self.radius * texel_m
        self.velocity = direction * speed_mps
        self.min_wavelength_m = 4.0 * texel_m

    def origin(self, camera_xy: np.ndarray, t: float) -> np.ndarray:
        """Texture coordinates of the camera's ground point (kept inside the texture)."""
        p = (camera_xy - self.velocity * t) / self.texel_m
        return self.radius + 1.0 + np.mod(p, _TILE)

    def slope(self, angle: float) -> tuple[np.ndarray, float]:
        """The texture of slopes nearest to the ENU direction ``angle`` (rad), and its sign."""
        n = self.directions
        k = int(round(angle / (np.pi / n))) % (2 * n)
        return (self._slopes[k], 1.0) if k < n else (self._slopes[k - n], -1.0)


def _noise_tile(rng, n: int, beta: float) -> np.ndarray:
    h = _spectral_field(rng, n, 1.0, 2.0, float(n), beta, gradient=False)
    h = (h - h.mean()) / max(float(h.std()), 1e-12)
    return h.astype(np.float32)


class _MipTexture:
    """A tileable texture (H x W x C) and versions of it blurred by 1, 3, 9 ... texels.

    :meth:`sample` picks, per sample, the blur matching a (fractional) level, so that a texture
    seen from far away, or sampled on the coarse grid, is filtered instead of aliased. Each level
    is padded by one wrapped texel so that bilinear sampling of coordinates reduced modulo the
    tile size never leaves the array (OpenCV's remap border handling is slow).
    """

    FACTOR = 3.0  # blur grows by this factor per level

    def __init__(self, texture: np.ndarray, levels: int) -> None:
        tex = texture if texture.ndim == 3 else texture[..., None]
        n, m = tex.shape[:2]
        ky = np.fft.fftfreq(n).astype(np.float32)[:, None]
        kx = np.fft.fftfreq(m).astype(np.float32)[None, :]
        spec = scipy.fft.fft2(tex.astype(np.float32), axes=(0, 1))
        self.size = (m, n)
        self.levels = []
        sigmas = [0.0] + [self.FACTOR ** (level - 1) for level in range(1, levels)]
        gains = np.stack([np.exp(-2.0 * (np.pi * sg) ** 2 * (kx * kx + ky * ky)) for sg in sigmas])[..., None]
        blurred_all = scipy.fft.ifft2(spec[None] * gains, axes=(1, 2)).real.astype(np.float32)
        for blurred in blurred_all:
            padded = np.concatenate([blurred, blurred[:1]], axis=0)
            padded = np.ascontiguousarray(np.concatenate([padded, padded[:, :1]], axis=1))
            self.levels.append(padded if texture.ndim == 3 else padded[..., 0])
        self.mean = tex.reshape(-1, tex.shape[2]).mean(axis=0).astype(np.float32)

    def sample(self, x: np.ndarray, y: np.ndarray, level: np.ndarray) -> np.ndarray:
        """Values at texel coordinates ``x``, ``y`` (any range) blurred to ``level`` (0 = sharp).

        Beyond the last level the samples blend into the texture's mean.
        """
        m, n = self.size
        x = x.astype(np.float32)
        y = y.astype(np.float32)
        x -= np.floor(x * np.float32(1.0 / m)) * np.float32(m)  # np.mod is ~6x slower
        y -= np.floor(y * np.float32(1.0 / n)) * np.float32(n)
        coords = cv2.merge([x, y])
        level = np.clip(level, 0.0, len(self.levels)).astype(np.float32)
        channels = self.mean.size
        out = np.zeros(level.shape + ((channels,) if channels > 1 else ()), np.float32)
        for k in range(int(level.min()), min(int(math.ceil(float(level.max()))), len(self.levels)) + 1):
            w = np.maximum(0.0, 1.0 - np.abs(level - k))
            # only the rows where this level has weight (exact: elsewhere it adds w * v = 0,
            # and remap computes every pixel from its own coordinates)
            rows = np.flatnonzero((w > 0).any(axis=1)) if w.ndim == 2 else None
            if rows is not None:
                if len(rows) == 0:
                    continue
                r0, r1 = int(rows[0]), int(rows[-1]) + 1
                w, dst, cs = w[r0:r1], out[r0:r1], coords[r0:r1]
            else:
                dst, cs = out, coords
            if channels > 1:
                w = cv2.merge([w] * channels)
            if k < len(self.levels):
                v = cv2.remap(self.levels[k], cs, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
                dst += cv2.multiply(v, w)
            else:
                dst += cv2.multiply(w, tuple(float(c) for c in self.mean) + (0.0,) * (4 - channels))
        return out


@lru_cache(maxsize=2)
def _textures(seed: int, sea_state: int, wind_from_deg: float, cloud_cover: float):
    """The wave layers, cloud and sea-patch textures of one camera (cached: they take ~0.2 s).

    Waves: the wind sea (texel 1/40 of the peak wavelength) and short waves/ripples (5 cm
    texels) moving down-wind at the deep-water phase speed of a mid-band wavelength.
    """
    rng = np.random.default_rng(seed)
    wind_from = math.radians(wind_from_deg)
    direction = np.array([-math.sin(wind_from), -math.cos(wind_from)])
    lam_p = _GRAVITY * SEA_STATES[sea_state][1] ** 2 / (2 * math.pi)  # deep-water peak wavelength
    slope = _SLOPE_RMS[sea_state]
    tex_a, tex_b = lam_p / 40.0, 0.05

    def speed(lam):
        return math.sqrt(_GRAVITY * lam / (2 * math.pi))

    layers = (
        _WaveLayer(rng, tex_a, slope * 0.75, direction, speed(20 * tex_a), repeats=2, directions=8),
        _WaveLayer(rng, tex_b, slope * 0.65, direction, speed(20 * tex_b), repeats=4, directions=8),
    )
    noise = _noise_tile(rng, 256, 2.2)
    clouds = None
    if cloud_cover > 0:
        threshold = float(np.quantile(noise, 1.0 - cloud_cover))
        dens = np.clip((noise - (threshold - 0.4)) / 1.2, 0.0, 1.0)
        dens = dens * dens * (3.0 - 2.0 * dens)
        shade = np.clip((noise - threshold) / 1.5, 0.0, 1.0)  # thick cloud: darker base
        clouds = _MipTexture(np.dstack([dens, shade]).astype(np.float32), 5)
    patches = _MipTexture(np.tanh(0.8 * _noise_tile(rng, 256, 1.2)), 4)
    return layers, clouds, patches


@lru_cache(maxsize=4)
def _pixel_rays(width, height, fx, fy, cx, cy, distortion, step, offset):
    """Unit optical rays (float32, rows x cols x 3) through pixels ``step * i + offset``."""
    camera = PinholeCamera(width, height, fx, fy, cx, cy, np.asarray(distortion, float))
    us = np.arange(0, width if step == 1 else -(-width // step)) * step + offset
    vs = np.arange(0, height if step == 1 else -(-height // step)) * step + offset
    uu, vv = np.meshgrid(us.astype(np.float64), vs.astype(np.float64))
    rays = camera.pixel_ray(np.column_stack([uu.ravel(), vv.ravel()]))
    rays = np.nan_to_num(rays, nan=0.0).astype(np.float32).reshape(len(vs), len(us), 3)
    rays.setflags(write=False)
    return rays


# ------------------------------------------------------------------------------------------------
# meshes
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Mesh:
    verts: np.ndarray  # (V, 3) object frame
    faces: tuple  # index arrays, convex, CCW from outside
    normals: np.ndarray  # (F, 3) unit outward
    centroids: np.ndarray  # (F, 3)
    albedo: np.ndarray  # (F, 3)
    symbol_faces: tuple  # (face index, polygon (K, 3) in object frame, colour) of sign symbols
    z_mid: float
    flat: np.ndarray  # all faces' vertex indices, concatenated
    offsets: np.ndarray  # face f is flat[offsets[f]:offsets[f + 1]]
    flat_next: np.ndarray  # the next vertex of each entry of flat around its face (edges)


def _clip_faces_above(verts: np.ndarray, faces, z_cut: float = 0.0):
    """Clip a closed convex mesh to ``z >= z_cut``: new vertices, faces (the cut cap added)."""
    z = verts[:, 2]
    if z.min() >= z_cut:
        return verts, [np.asarray(f) for f in faces]
    if z.max() <= z_cut:
        return None, []
    points = [p for p in verts]
    cut: dict[tuple[int, int], int] = {}
    out = []
    for face in faces:
        poly = []
        n = len(face)
        for i in range(n):
            a, b = int(face[i]), int(face[(i + 1) % n])
            if z[a] >= z_cut:
                poly.append(a)
            if (z[a] >= z_cut) != (z[b] >= z_cut):
                key = (min(a, b), max(a, b))
                if key not in cut:
                    s = (z_cut - z[a]) / (z[b] - z[a])
                    p = verts[a] + s * (verts[b] - verts[a])
                    p[2] = z_cut
                    cut[key] = len(points)
                    points.append(p)
                poly.append(cut[key])
        if len(poly) >= 3:
            out.append(poly)
    if len(cut) >= 3:
        ids = np.array(list(cut.values()))
        pts = np.array([points[i] for i in ids])
        ang = np.arctan2(pts[:, 1] - pts[:, 1].mean(), pts[:, 0] - pts[:, 0].mean())
        out.append(list(ids[np.argsort(-ang)]))  # clockwise from above = CCW seen from below
    used = sorted({i for f in out for i in f})
    remap = {old: new for new, old in enumerate(used)}
    new_verts = np.array([points[i] for i in used], float)
    return new_verts, [np.array([remap[i] for i in f]) for f in out]


def _face_normals(verts, faces):
    normals, centroids = [], []
    for f in faces:
        p = verts[f]
        q = np.roll(p, -1, axis=0)
        n = np.array([np.sum((p[:, 1] - q[:, 1]) * (p[:, 2] + q[:, 2])),
                      np.sum((p[:, 2] - q[:, 2]) * (p[:, 0] + q[:, 0])),
                      np.sum((p[:, 0] - q[:, 0]) * (p[:, 1] + q[:, 1]))])
        norm = np.linalg.norm(n)
        normals.append(n / norm if norm > 0 else np.array([0.0, 0.0, 1.0]))
        centroids.append(p.mean(axis=0))
    return np.array(normals).reshape(-1, 3), np.array(centroids).reshape(-1, 3)


def _symbol_polygon(symbol: str, size: float) -> list[np.ndarray]:
    """Convex pieces (2D, panel plane, centred) of a sign symbol of overall size ``size``."""
    r = 0.5 * size
    if symbol == "triangle":
        return [np.array([[-r, -0.8 * r], [r, -0.8 * r], [0.0, 0.9 * r]])]
    if symbol == "circle":
        a = 2 * np.pi * np.arange(24) / 24
        return [np.column_stack([r * np.cos(a), r * np.sin(a)])]
    # cross: two bars
    w = 0.18 * size
    return [np.array([[-r, -w], [r, -w], [r, w], [-r, w]]), np.array([[-w, -r], [w, -r], [w, r], [-w, r]])]


def _build_mesh(prim: Primitive, segments: int) -> _Mesh | None:
    verts, faces = primitive_mesh(prim, segments)
    verts, faces = _clip_faces_above(np.asarray(verts, float), faces, 0.0)
    if verts is None or len(faces) == 0:
        return None
    normals, centroids = _face_normals(verts, faces)
    albedo = np.tile(np.asarray(prim.colour, np.float32), (len(faces), 1))
    symbols = []
    if prim.symbol and prim.kind == "prism":
        lo, hi = prim.bounds()
        size = 0.8 * min(hi[1] - lo[1], hi[2] - lo[2])
        zc = 0.5 * (lo[2] + hi[2])
        for fi, n in enumerate(normals):
            if abs(n[0]) > 0.9:  # the two big faces of a panel facing +-x
                x = (hi[0] + 0.002) if n[0] > 0 else (lo[0] - 0.002)
                for piece in _symbol_polygon(prim.symbol, size):
                    poly = np.column_stack([np.full(len(piece), x), piece[:, 0] * np.sign(n[0]) + 0.5 * (lo[1] + hi[1]),
                                            piece[:, 1] + zc])
                    symbols.append((fi, poly, np.asarray(prim.symbol_colour or (0, 0, 0), np.float32)))
    z_mid = 0.5 * (float(verts[:, 2].min()) + float(verts[:, 2].max()))
    flat = np.concatenate(faces).astype(np.intp)
    offsets = np.concatenate([[0], np.cumsum([len(f) for f in faces])]).astype(np.intp)
    flat_next = np.concatenate([np.roll(f, -1) for f in faces]).astype(np.intp)
    return _Mesh(verts, tuple(faces), normals, centroids, albedo, tuple(symbols), z_mid, flat, offsets, flat_next)


_MESHES: dict[tuple[int, int], tuple[Primitive, _Mesh | None]] = {}


def _mesh(prim: Primitive, segments: int) -> _Mesh | None:
    """The above-water mesh of a primitive (cached by identity: hashing the dataclass is slow)."""
    key = (id(prim), segments)
    hit = _MESHES.get(key)
    if hit is None or hit[0] is not prim:
        hit = _MESHES[key] = (prim, _build_mesh(prim, segments))
    return hit[1]


def _lod_segments(radius_px: float) -> int:
    if radius_px < 3:
        return 6
    if radius_px < 10:
        return 8
    if radius_px < 40:
        return 12
    if radius_px < 150:
        return 16
    return 24


def _clip_polygon(poly: np.ndarray, planes: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman: keep ``n . p >= d`` for each plane row ``(nx, ny, nz, d)``."""
    for plane in planes:
        if len(poly) == 0:
            break
        dist = poly @ plane[:3] - plane[3]
        inside = dist >= 0.0
        if inside.all():
            continue
        if not inside.any():
            return poly[:0]
        out = []
        n = len(poly)
        for i in range(n):
            j = (i + 1) % n
            if inside[i]:
                out.append(poly[i])
            if inside[i] != inside[j]:
                s = dist[i] / (dist[i] - dist[j])
                out.append(poly[i] + s * (poly[j] - poly[i]))
        poly = np.array(out)
    return poly


# ------------------------------------------------------------------------------------------------
# the simulator
# ------------------------------------------------------------------------------------------------
@dataclass
class _Pose:
    t: float
    stamp_ns: int
    world_from_optical: np.ndarray  # 3x3
    optical_from_world: np.ndarray
    position: np.ndarray  # camera centre, world
    height: float
    dip: float
    rotation: Rotation
    world_from_base: RigidTransform
    ownship: OwnshipState
    camera_rpy: tuple


class _Batch:
    """Optical-frame points of one frame, projected through the camera model in one call."""

    def __init__(self) -> None:
        self._arrays: list[np.ndarray] = []
        self._n = 0
        self.uv = np.zeros((0, 2))
        self.fixed = np.zeros((0, 2), np.int32)

    def add(self, points: np.ndarray) -> int:
        start = self._n
        self._arrays.append(np.asarray(points, float).reshape(-1, 3))
        self._n += len(self._arrays[-1])
        return start

    def run(self, camera: PinholeCamera) -> None:
        if self._n:
            self.uv = camera.project(np.concatenate(self._arrays))
            # points that do not project (outside the distortion model's range) are never part
            # of a drawn polygon: every drawn polygon is clipped to a frustum inside that range
            safe = np.clip(np.nan_to_num(self.uv, nan=-1e5), -1e5, 1e5)
            self.fixed = np.round(safe * _ONE).astype(np.int32)


_Colour = tuple[float, ...]
# a face of an item: (batch start, point count or whole mesh, colour or (visible faces, colours))
_FaceSpec = tuple[int, _Mesh | int, _Colour | tuple[list[int], list[_Colour]]]


class _Item:
    """One thing to draw: coloured faces, the polygon(s) it writes into the id buffer, bounds.

    Built with point *specs* ``(start, indices)`` into a :class:`_Batch`; :meth:`resolve` turns
    them into fixed-point pixel polygons after the batch is projected.
    """

    def __init__(self, key: float, faces, ident: int, id_specs=None, hull=None,
                 concave: bool = False, mean_colour=(0.0, 0.0, 0.0), hull_face: bool = False) -> None:
        self.key = key
        self.faces = faces  # [(start, idx, colour)] -> [(pts, colour)]
        self.ident = ident
        self.id_specs = id_specs or []
        self.hull_spec = hull
        self.concave = concave
        self.mean_colour = mean_colour
        self.hull_face = hull_face  # draw the hull itself in mean_colour (mirror images)
        self.hull: np.ndarray | None = None
        self.polys: list[np.ndarray] = []
        self.bbox: tuple[int, int, int, int] | None = None

    def resolve(self, batch: _Batch, vignette=None) -> None:
        """Pixel polygons from the batch; ``vignette(u, v)`` darkens the colours by the lens
        vignetting at the item's centre."""
        px = batch.fixed
        faces = []
        for start, idx, col in self.faces:
            if isinstance(idx, _Mesh):  # col: (visible face indices, colours) of a whole mesh
                pts = px[start + idx.flat]
                o = idx.offsets
                faces += [(pts[o[f]:o[f + 1]], c) for f, c in zip(col[0], col[1], strict=True)]
            else:  # idx: the number of consecutive points
                faces.append((px[start:start + idx], col))
        self.polys = [px[start:start + n] for start, n in self.id_specs]
        if self.hull_spec is not None:
            if self.hull_spec[0] == "vertices":
                pts = px[self.hull_spec[1]:self.hull_spec[1] + self.hull_spec[2]]
            else:
                pts = np.concatenate([p for p, _ in faces]) if faces else np.zeros((0, 2), np.int32)
            if len(pts):
                self.hull = cv2.convexHull(pts.reshape(-1, 1, 2)).reshape(-1, 2)
        if self.hull_face and self.hull is not None:
            faces = [(self.hull, self.mean_colour)]
        self.faces = faces
        outline = self.hull if self.hull is not None else (
            self.polys[0] if len(self.polys) == 1 else (np.concatenate(self.polys) if self.polys else None))
        self.bbox = _bbox(outline)
        if vignette is not None and self.bbox is not None:
            g = vignette(0.5 * (self.bbox[0] + self.bbox[2]), 0.5 * (self.bbox[1] + self.bbox[3]))
            self.faces = [(pts, (c[0] * g, c[1] * g, c[2] * g)) for pts, c in self.faces]


class CameraSimulator:
    """Renders one camera of the simulated world; see the module docstring.

    Parameters
    ----------
    world: the :class:`~seawatch.sim.world.World`.
    camera_config: its :class:`~seawatch.config.CameraConfig` (the sensor's name must be one of
        the world's platform sensors, for its mount).
    masks: add ``truth["masks"]`` (semantic, reflection, instance arrays) to every frame.
    """

    def __init__(self, world, camera_config: CameraConfig, masks: bool = False) -> None:
        if not isinstance(camera_config, CameraConfig):
            raise ValueError(f"camera_config: expected a CameraConfig, got {type(camera_config).__name__}")
        self.world = world
        self.config = camera_config
        self.name = camera_config.name
        self.rate_hz = float(camera_config.rate_hz)
        self.frame_id = camera_config.frame_id
        self.masks = bool(masks)
        world.base_from_sensor(self.name)  # raises KeyError for a sensor the platform lacks
        cfg = camera_config
        self.camera = PinholeCamera(cfg.width, cfg.height, cfg.fx, cfg.fy, cfg.cx, cfg.cy,
                                    np.asarray(cfg.distortion if cfg.distortion else np.zeros(5), float))
        self.width, self.height = cfg.width, cfg.height
        key = (cfg.width, cfg.height, float(cfg.fx), float(cfg.fy), float(cfg.cx), float(cfg.cy),
               tuple(float(d) for d in self.camera.distortion))
        self._rays = _pixel_rays(*key, 1, 0.0)
        self._rays_low = _pixel_rays(*key, _LOW, 0.5 * (_LOW - 1))
        self._low_shape = self._rays_low.shape[:2]
        # normalized-coordinate extent of the image, for a culling frustum a little wider
        border = np.concatenate([self._rays[0], self._rays[-1], self._rays[:, 0], self._rays[:, -1]])
        with np.errstate(divide="ignore", invalid="ignore"):
            nx = np.abs(border[:, 0] / border[:, 2])
            ny = np.abs(border[:, 1] / border[:, 2])
        self._frustum_x = float(np.nanmax(nx)) * 1.15 + 0.02
        self._frustum_y = float(np.nanmax(ny)) * 1.15 + 0.02
        kx, ky = self._frustum_x, self._frustum_y
        self._clip_planes = np.array([[0, 0, 1, NEAR_PLANE_M], [-1, 0, kx, 0], [1, 0, kx, 0],
                                      [0, -1, ky, 0], [0, 1, ky, 0]], float)
        for row in self._clip_planes[1:]:
            row[:3] /= np.linalg.norm(row[:3])

        cond = world.conditions
        self.look = _make_look(cond)
        self._sea_state = int(cond.sea_state)
        # one draw per use, so that switching one effect on does not change the others
        rng = world.rng(f"sensor/{self.name}")
        self._seed, texture_seed, land_seed, rain_seed, noise_seed = (int(x) for x in rng.integers(0, 2**63 - 1, 5))
        az = math.radians(cond.sun_azimuth_deg)
        el = float(cond.sun_elevation)
        self._sun = np.array([math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), math.sin(el)])
        wind_from = math.radians(cond.wind_direction_deg)
        self._wave_dir = np.array([-math.sin(wind_from), -math.cos(wind_from)])
        self._layers, self._clouds, self._patches = _textures(
            texture_seed, self._sea_state, float(cond.wind_direction_deg), self.look.cloud_cover)
        self._cloud_drift = np.array([math.sin(wind_from), math.cos(wind_from)]) * -4.0  # m/s at the cloud layer
        self._noise_bank = None
        sigma = float(cond.gaussian_noise_sigma)
        if sigma > 0:  # a bank of Gaussian noise; each frame reads it from a random offset
            n = self.width * self.height * 3
            bank = np.random.default_rng(noise_seed).standard_normal(n + 65536, dtype=np.float32)
            self._noise_bank = np.clip(np.round(bank * np.float32(sigma * 255.0)), -32000, 32000).astype(np.int16)
        self._rain = self._make_rain(np.random.default_rng(rain_seed)) if self.look.rain else None
        self._land = self._prepare_land(np.random.default_rng(land_seed))
        self._vignette = self._make_vignette()
        self._vignette_rows = self._vignette.tolist()  # Python floats: cheap per-item lookups
        self._grid = None  # full-image pixel grid, made when a reflection first needs it
        self._radii: dict[str, list] = {}

    # -- protocol ---------------------------------------------------------------------------
    def sample_times(self) -> np.ndarray:
        return self.world.sample_times(self.rate_hz)

    def measure(self, t: float) -> list[SimSample]:
        image, truth = self.render(t)
        frame = CameraFrame(stamp_ns=truth["stamp_ns"], sensor=self.name, frame_id=self.frame_id, image=image)
        return [SimSample(frame, truth)]

    # -- rendering --------------------------------------------------------------------------
    def render(self, t: float, with_masks: bool | None = None):
        """Render the frame at ``t`` (s since the scenario start): ``(image, truth)``.

        ``with_masks`` (default: the constructor's ``masks``) adds ``truth["masks"]``.
        """
        if with_masks is None:
            with_masks = self.masks
        t = self._check_time(t)
        pose = self._pose(t)
        seq = np.random.SeedSequence([self._seed & 0xFFFFFFFF, self._seed >> 32, pose.stamp_ns & 0xFFFFFFFF,
                                      pose.stamp_ns >> 32])
        rngs = [np.random.default_rng(s) for s in seq.spawn(5)]
        horizon = self._horizon(pose)
        image, sea_mask, low, slopes = self._background(pose, horizon, rngs[0])
        ids = np.zeros((self.height, self.width), np.int32)
        land_items, object_items, mirror_items = self._scene(pose)
        refl_mask = self._reflections(image, sea_mask, low, mirror_items, object_items, slopes)
        self._draw_all(image, ids, land_items, object_items)
        if self.look.night:
            self._night_lights(image, ids, sea_mask, object_items, pose)
        if refl_mask is not None and with_masks:  # only the masks use it (skipping it is exact)
            refl_mask &= ids == 0
        if self._rain is not None:
            self._apply_rain(image, rngs[1])
        self._motion_blur(image, pose)
        self._apply_noise(image, rngs[2], rngs[3])
        truth = self._truth(pose, horizon, ids, object_items)
        if with_masks:
            truth["masks"] = self._masks(sea_mask, ids, refl_mask)
        return image, truth

    def _check_time(self, t) -> float:
        try:
            tf = float(t)
        except (TypeError, ValueError):
            raise ValueError(f"t: expected a time in seconds, got {t!r}") from None
        if not math.isfinite(tf) or tf < 0.0 or tf > self.world.duration_s:
            raise ValueError(f"t = {t!r} s is outside the scenario [0, {self.world.duration_s}] s")
        return tf

    def _pose(self, t: float) -> _Pose:
        own = self.world.ownship(t)
        world_from_base = own.world_from_base
        world_from_camera = world_from_base @ self.world.base_from_sensor(self.name)  # world_from_sensor
        rot = world_from_camera.rotation * OPTICAL_FROM_BODY_ROTATION.inv()
        m = rot.as_matrix()
        pos = np.asarray(world_from_camera.translation, float)
        if pos[2] < _MIN_HEIGHT_M:  # heave took a low camera into the water: render from just above it
            pos[2] = _MIN_HEIGHT_M
        h = float(pos[2])
        return _Pose(t, self.world.stamp_ns(t), m, m.T.copy(), pos, h, float(horizon_dip(h)), rot,
                     world_from_base, own, world_from_camera.rpy())

    def _horizon(self, pose: _Pose) -> dict:
        """The exact sea/sky boundary of this frame.

        A pixel is sea iff its ray's elevation is below ``-dip``. The coarse grid brackets the
        rows where that changes (``band``); there the test is made per pixel (``mask``), and
        the horizon points are where it changes along every 8th column, interpolated between
        the two pixel centres (the ray elevation is smooth, so this agrees with
        :func:`~seawatch.geometry.horizon.horizon_image_points` to ~1e-3 px; tested).
        """
        H, W = self.height, self.width
        thr = -math.sin(pose.dip)
        m2 = pose.world_from_optical[2:3].astype(np.float32)
        sea_low = cv2.transform(self._rays_low, m2) < thr
        hl = sea_low.shape[0]
        n_sea = sea_low.sum(axis=0)
        first = np.argmax(sea_low, axis=0)
        margin = 6
        if not n_sea.any():  # all sky on the coarse grid: the sea may still start below its last row
            b0, b1 = max(H - 2 * _LOW, 0), H
        elif (n_sea == hl).all():
            b0, b1 = 0, min(2 * _LOW, H)
        elif ((n_sea > 0) & (n_sea < hl) & (n_sea == hl - first)).all():  # sky above sea in every column
            off = 0.5 * (_LOW - 1)
            b0 = int(np.clip(math.floor((first.min() - 1) * _LOW + off) - margin, 0, H))
            b1 = int(np.clip(math.ceil(first.max() * _LOW + off) + margin + 1, 0, H))
        else:  # anything else (extreme attitude): test every pixel
            b0, b1 = 0, H
        z = cv2.transform(self._rays[b0:b1], m2) if b1 > b0 else np.zeros((0, W), np.float32)
        mask = z < thr
        cols = np.unique(np.append(np.arange(0, W, 8), W - 1))
        points = np.zeros((0, 2))
        if len(z) >= 2:
            zc, mc = z[:, cols], mask[:, cols]
            i = np.argmax(mc, axis=0)
            ok = mc.any(axis=0) & (i > 0)
            ok &= (mc.sum(axis=0) == len(z) - i)  # monotone in the column
            j = np.maximum(i - 1, 0)
            rows = np.arange(len(cols))
            za, zb = zc[j, rows].astype(np.float64), zc[i, rows].astype(np.float64)
            with np.errstate(divide="ignore", invalid="ignore"):
                v = b0 + j + (za - thr) / (za - zb)
            ok &= np.isfinite(v)
            points = np.column_stack([cols[ok].astype(float), v[ok]])
        line: HorizonLine | None
        if len(points) >= 2:
            line = HorizonLine.from_points(points[:, 0], points[:, 1])
        else:  # horizon out of view: the line still exists beyond the frame
            line = horizon_line(self.camera, pose.rotation, pose.height)
        # sea coverage of each band pixel for an anti-aliased horizon in the image: its signed
        # distance (px) below the horizon along the column, from the local elevation gradient
        coverage = None
        if len(z) >= 2:
            dz = np.empty_like(z)
            dz[1:-1] = 0.5 * (z[:-2] - z[2:])
            dz[0], dz[-1] = z[0] - z[1], z[-2] - z[-1]
            with np.errstate(divide="ignore", invalid="ignore"):
                below = (thr - z) / np.where(dz > 1e-12, dz, np.nan)  # > 0 exactly where mask
            coverage = np.where(np.isfinite(below), np.clip(below + 0.5, 0.0, 1.0), mask).astype(np.float32)
        return {"band": (b0, b1), "mask": mask, "points": points, "line": line, "coverage": coverage}

    # -- smooth fields ---------------------------------------------------------------------
    def _make_vignette(self) -> np.ndarray:
        """Lens vignetting (``cos^4`` law, softened) on the coarse grid: the fields' gain, and
        (looked up at its centre) each drawn item's."""
        cos = self._rays_low[..., 2]
        return (0.8 + 0.2 * cos**4).astype(np.float32)

    def _vignette_at(self, u: float, v: float) -> float:
        hl, wl = self._low_shape
        i = min(max(int(v) // _LOW, 0), hl - 1)
        j = min(max(int(u) // _LOW, 0), wl - 1)
        return self._vignette_rows[i][j]  # the same float as float(self._vignette[i, j])

    def _sky_gradient(self, z):
        """Clear-sky colour (planar 3 x ..., 0..1) at sines of elevation ``z``: zenith, horizon, haze."""
        lk = self.look
        e = np.maximum(z, 0.0)
        w = 1.0 - np.exp(e * np.float32(-1.0 / 0.22))
        band = np.exp(e * np.float32(-1.0 / 0.03)) * np.float32(0.6)
        col = _p(lk.horizon) + _p(lk.zenith - lk.horizon) * w
        return col + (_p(lk.haze) - col) * band

    def _sun_glow(self, d, z):
        """Sky glow around the sun (per pixel) for directions ``d`` (planar 3 x ...) with vertical ``z``."""
        lk = self.look
        s = self._sun.astype(np.float32)
        cosang = d[0] * s[0] + d[1] * s[1] + z * s[2]
        ang = np.sqrt(np.maximum(2.0 - 2.0 * cosang, 0.0))  # chord, = angle to first order
        glow = np.float32(0.35 * lk.sun_glow) * np.exp(ang * np.float32(-1.0 / 0.05)) + \
            np.float32(0.25 * lk.sun_glow) * np.exp(ang * np.float32(-1.0 / 0.35))
        if lk.sun_disc:
            glow += np.float32(3.0) * (ang < 0.0075)
        return glow

    _CLOUD_TEXEL_M = 35.0
    _CLOUD_HEIGHT_M = 1500.0

    def _cloud_layer(self, d, z, t: float, grazing: float, min_level: float = 0.0):
        """Cloud opacity and colour (planar) on a layer 1.5 km up along directions ``d`` (``z`` > 0).

        The texture is filtered to the footprint of a coarse-grid cell (no aliasing near the
        horizon, where the layer is seen edge on); ``min_level`` blurs it further (reflections
        on a wavy sea).
        """
        lk = self.look
        zc = np.maximum(z, np.float32(0.01))
        scale = np.float32(self._CLOUD_HEIGHT_M / self._CLOUD_TEXEL_M)
        dist = scale / zc
        x = d[0] * dist + np.float32(self._cloud_drift[0] * t / self._CLOUD_TEXEL_M)
        y = d[1] * dist + np.float32(self._cloud_drift[1] * t / self._CLOUD_TEXEL_M)
        footprint = scale * np.float32(_LOW / self.camera.fy) / (zc * zc)  # texels per cell, radially
        level = np.maximum(np.log(np.maximum(footprint, 1.0)) / math.log(_MipTexture.FACTOR) + 1.0, min_level)
        sample = self._clouds.sample(x, y, level)
        dens, shade = sample[..., 0], sample[..., 1]
        fade = np.clip(z * np.float32(1.0 / grazing), 0.0, 1.0)
        alpha = dens * (0.35 + 0.6 * fade)
        colour = _p(lk.cloud_dark) + _p(lk.cloud_lit - lk.cloud_dark) * (1.0 - shade)
        colour = colour + (_p(lk.haze) - colour) * ((1.0 - fade) * np.float32(0.7))  # far clouds melt into haze
        return alpha, colour

    def _finish(self, col, dist):
        """Haze over ``dist`` metres, desaturation and the camera's veiling glare (planar ``col``)."""
        lk = self.look
        haze = np.asarray(lk.haze, np.float32).reshape((3,) + (1,) * (col.ndim - 1))
        if dist is not None:
            f = 1.0 - np.exp(np.asarray(dist, np.float32) * np.float32(-3.0 / lk.visibility_m))
            col = col + (haze - col) * f
        if lk.saturation < 1.0:
            grey = col.mean(axis=0, keepdims=True)
            col = grey + (col - grey) * np.float32(lk.saturation)
        return col + (haze - col) * np.float32(lk.glare)

    def _low_fields(self, pose: _Pose, b0: int, b1: int) -> dict:
        """The smooth fields on the coarse grid: sky rows above ``b1``, sea rows below ``b0``."""
        hl = self._low_shape[0]
        m = pose.world_from_optical.astype(np.float32)
        fields: dict = {}
        sky_end = min(hl, -(-b1 // _LOW) + 2) if b1 > 0 else 0
        if sky_end > 0:
            d = np.moveaxis(cv2.transform(self._rays_low[:sky_end], m), -1, 0)
            z = d[2]
            col = self._sky_gradient(z)
            if self.look.sun_glow > 0:
                col += _p(self.look.sun_colour) * self._sun_glow(d, z)
            if self._clouds is not None:
                alpha, colour = self._cloud_layer(d, z, pose.t, 0.08)
                col += alpha * (colour - col)
            col = self._finish(col, None) * self._vignette[:sky_end]
            fields["sky"] = (0, _interleave(np.clip(col * 255.0, 0, 255).astype(np.uint8)))
        sea_start = max(0, b0 // _LOW - 2) if b0 < self.height else hl
        if sea_start < hl:
            fields.update(self._sea_fields(pose, sea_start, m))
        return fields

    def _sea_fields(self, pose: _Pose, row0: int, m: np.ndarray) -> dict:
        lk = self.look
        t = pose.t
        d = np.moveaxis(cv2.transform(self._rays_low[row0:], m), -1, 0)
        z = d[2]
        sin_dip = math.sin(pose.dip)
        sin_dep = np.maximum(-z.astype(np.float64), sin_dip + 1e-7)
        # ray length to the curved sea (the cancellation-free root), its ground distance
        r, h = EARTH_RADIUS_M, pose.height
        b = (r + h) * sin_dep
        c = 2.0 * r * h + h * h
        dist = c / (b + np.sqrt(np.maximum(b * b - c, 0.0)))
        cos_dep = np.sqrt(np.maximum(1.0 - sin_dep * sin_dep, 0.0))
        ground = dist * cos_dep
        horiz = np.maximum(np.hypot(d[0], d[1]), 1e-6)
        hx, hy = d[0] / horiz, d[1] / horiz
        footprint = (dist / (self.camera.fy * sin_dep)).astype(np.float32)  # along-view metres per pixel
        sin_dep32 = sin_dep.astype(np.float32)
        cos_dep32 = cos_dep.astype(np.float32)

        patches = self._sea_patches(pose, ground, hx, hy, footprint)
        water = _p(lk.water) * (1.0 + 0.12 * patches)
        f0 = np.float32(0.02)
        rough = 1.0 - 0.08 * patches
        # a rough sea shows mostly facets tilted towards the camera (by ~ the rms slope): its
        # mean reflectance is that of a steeper view, below 1 even at grazing angles, and the
        # sea below the horizon is darker than the sky above it
        f_max = np.float32(0.9 - 0.05 * self._sea_state)
        tilt = 0.7 * _SLOPE_RMS[self._sea_state]
        c_t, s_t = np.float32(math.cos(tilt)), np.float32(math.sin(tilt))

        def fresnel(sin_a):
            cos_a = np.sqrt(np.maximum(1.0 - sin_a * sin_a, 0.0))
            x = 1.0 - np.clip(sin_a * c_t + cos_a * s_t, 0.0, 1.0)
            x2 = x * x
            return np.minimum(f0 + (1 - f0) * x2 * x2 * x, f_max) * rough

        def rotated(angle):  # sin(dep + angle)
            return sin_dep32 * np.float32(math.cos(angle)) + cos_dep32 * np.float32(math.sin(angle))

        # reflected sky at the mirror direction (with clouds and sun) for the flat sea ...
        grad0 = self._sky_gradient(sin_dep32)
        refl = grad0.copy()
        if lk.sun_glow > 0:
            refl += _p(lk.sun_colour) * self._sun_glow(d, sin_dep32)
        if self._clouds is not None:
            alpha, colour = self._cloud_layer(d, sin_dep32, t, 0.05, min_level=1.5 + 5.0 * _SLOPE_RMS[self._sea_state])
            refl += alpha * (colour - refl)
        fr0 = fresnel(sin_dep32)
        base = water + (refl - water) * fr0
        # ... and its change with a facet tilted by +-delta towards the camera (linearised waves)
        delta = 0.06
        cols = []
        for sgn in (1.0, -1.0):
            refl_s = refl + (self._sky_gradient(rotated(2 * sgn * delta)) - grad0)
            cols.append(water + (refl_s - water) * fresnel(rotated(sgn * delta)))
        contrast = (cols[0] - cols[1]) * np.float32(1.0 / (2 * delta))
        # looking down, the water body itself shows the waves too (light through the wave faces);
        # near the horizon the linearised reflection exaggerates: bound it
        contrast = np.clip(contrast * (1.0 + 2.0 * sin_dep32) - 0.8 * water * sin_dep32, -1.2, 1.2)
        glint = None
        if lk.glitter > 0 and self._sun[2] > 0:
            glint = self._glint_pdf(d, sin_dep32)
            base += _p(lk.sun_colour) * (glint * np.float32(0.55 * lk.glitter))
        haze_f = (1.0 - np.exp(-3.0 * dist / lk.visibility_m)).astype(np.float32)
        base = self._finish(base, dist) * self._vignette[row0:]
        contrast *= (1.0 - haze_f) * np.float32(1.0 - lk.glare)
        # waves change the brightness: one relative gain (d luminance / d slope / luminance)
        # instead of a colour per pixel, so that they modulate the 8-bit colour in one multiply
        luminance = np.maximum(base.mean(axis=0), 1e-3)
        contrast = contrast.mean(axis=0) / luminance
        # rough water breaks reflections up: less of the mirror image survives
        calm = 1.0 - 0.12 * self._sea_state
        reflectance = np.clip(calm * fr0 * (1.0 - haze_f), 0.0, 0.9).astype(np.float32)
        maps, gains, fades = [], [], []
        contrast128 = contrast * np.float32(128.0)  # the modulation is stored as 128 * (1 + relative change)
        for layer in self._layers:
            o = layer.origin(pose.position[:2], t)
            reach = np.minimum(ground, layer.reach_m) / layer.texel_m
            maps.append(cv2.merge([(o[0] + reach * hx).astype(np.float32), (o[1] + reach * hy).astype(np.float32)]))
            # the layer fades out where a pixel's footprint exceeds its shortest waves (no aliasing)
            fade = np.exp(-((footprint / np.float32(0.45 * layer.min_wavelength_m)) ** 2))
            fade *= np.clip(2.0 - 2.0 * ground / layer.reach_m, 0.0, 1.0).astype(np.float32)
            fades.append(fade)
            gains.append((fade * contrast128 * np.float32(layer.step)).astype(np.float32))
        # far away only the waves across the view are resolved (a pixel is long along the view
        # and narrow across it): the distant chop appears as fine horizontal streaks. Sample the
        # wind-sea texture with ground coordinates across the view and rows by depression angle
        # (one texel per ~1.5 px) where the perspective layer has faded, until the texels get
        # smaller than a pixel across.
        sea = self._layers[0]
        yaw = math.atan2(pose.world_from_optical[1, 2], pose.world_from_optical[0, 2])
        across = hx * math.sin(yaw) - hy * math.cos(yaw)
        x = _TILE + across * np.minimum(ground, 0.7 * sea.radius * sea.texel_m) / sea.texel_m
        dep = np.arcsin(sin_dep)
        y = sea.radius + 4.0 + (1.5 * t) % _TILE + np.minimum(dep * self.camera.fy / 1.5, 200.0)
        maps.append(cv2.merge([x.astype(np.float32), y.astype(np.float32)]))
        far = (1.0 - fades[0]) * np.exp(-((ground / (self.camera.fx * 2.0 * sea.texel_m)) ** 2))
        far *= np.clip(1.0 - dep * 25.0, 0.0, 1.0)  # a band near the horizon only
        gains.append((far * contrast128 * np.float32(0.8 * sea.step)).astype(np.float32))
        return {"sea": (row0, _interleave(np.clip(base * np.float32(255.0), 0, 255).astype(np.uint8))),
                "glint": None if glint is None else (row0, glint),
                "reflectance": (row0, reflectance),
                "maps": [(row0, mp) for mp in maps],
                "gains": [(row0, gain) for gain in gains]}

    def _sea_patches(self, pose, ground, hx, hy, footprint):
        """Large, slowly drifting patches of rougher/smoother water (cat's paws), -1..1."""
        if self._sea_state == 0:
            return np.zeros(ground.shape, np.float32)
        texel = 9.0
        g = np.minimum(ground, 5000.0)
        x = (pose.position[0] + g * hx - 1.5 * self._wave_dir[0] * pose.t) / texel
        y = (pose.position[1] + g * hy - 1.5 * self._wave_dir[1] * pose.t) / texel
        level = np.log(np.maximum(footprint * _LOW / texel, 1.0)) / math.log(_MipTexture.FACTOR) + 1.0
        return self._patches.sample(x.astype(np.float32), y.astype(np.float32), level).astype(np.float32)

    def _glint_pdf(self, d, sin_dep):
        """Density of facets mirroring the sun into the camera (Cox & Munk 1954, isotropic)."""
        sun = self._sun.astype(np.float32)
        nx = sun[0] - d[0]
        ny = sun[1] - d[1]
        nz = np.maximum(sun[2] + sin_dep, 1e-3)
        tan2 = (nx * nx + ny * ny) / (nz * nz)
        sigma2 = np.float32(2.0 * (_SLOPE_RMS[self._sea_state] ** 2) + 0.002)
        return np.exp(-tan2 / sigma2).astype(np.float32)

    # -- background ------------------------------------------------------------------------
    def _up(self, entry, r0: int, r1: int) -> np.ndarray:
        """Full-resolution rows ``r0:r1`` of a coarse field ``(first coarse row, array)``, bilinear."""
        off, field = entry
        hl, wl = field.shape[:2]
        a = max(r0 // _LOW - 1, off)
        b = min(-(-r1 // _LOW) + 1, off + hl)
        up = cv2.resize(field[a - off:b - off], (wl * _LOW, (b - a) * _LOW), interpolation=cv2.INTER_LINEAR)
        return np.ascontiguousarray(up[r0 - a * _LOW:r1 - a * _LOW, :self.width])

    def _background(self, pose: _Pose, horizon: dict, rng):
        """Sky and sea: ``(image, sea mask, low fields, wave slopes)``."""
        H, W = self.height, self.width
        image = np.empty((H, W, 3), np.uint8)
        sea_mask = np.zeros((H, W), bool)
        b0, b1 = horizon["band"]
        low = self._low_fields(pose, b0, b1)
        sea_mask[b0:b1] = horizon["mask"]
        sea_mask[b1:] = True
        slopes = None
        if b1 > 0:
            image[:b1] = self._up(low["sky"], 0, b1)
        if b0 < H:
            sea, slopes = self._sea(pose, low, b0, rng)
            if b1 > b0:
                cov = horizon["coverage"]
                if cov is None:
                    image[b0:b1] = np.where(sea_mask[b0:b1, :, None], sea[:b1 - b0], image[b0:b1])
                else:  # anti-aliased: blend by the sea's share of each pixel
                    image[b0:b1] = cv2.blendLinear(sea[:b1 - b0], image[b0:b1], cov, 1.0 - cov)
            image[b1:] = sea[b1 - b0:]
        return image, sea_mask, low, slopes

    def _sea(self, pose: _Pose, low: dict, r0: int, rng):
        """Sea rows ``r0:`` (uint8): smooth colour plus the waves' brightness change.

        ``wave = sum_k slope_k * gain_k``: each layer's slope texture sampled at the ground
        point of every pixel, times a coarse gain (its distance fade x the colour change per
        radian of tilt), added along one colour direction.
        """
        H, W = self.height, self.width
        yaw = math.atan2(pose.world_from_optical[1, 2], pose.world_from_optical[0, 2])
        wave = np.full((H - r0, W), 128.0, np.float32)  # 128 * (1 + relative brightness change)
        raws: list[tuple[int, np.ndarray, np.ndarray, float] | None] = []
        for k, layer in enumerate(self._layers + self._layers[:1]):  # the last: far streaks (see _sea_fields)
            off, gain_low = low["gains"][k]
            live = np.nonzero(np.abs(gain_low).max(axis=1) > 0.05)[0]
            start = min(max(r0, (off + int(live[0])) * _LOW - _LOW), H) if len(live) else H
            end = min((off + int(live[-1]) + 2) * _LOW, H) if len(live) else H
            if start >= end:
                raws.append(None)
                continue
            mp = self._up(low["maps"][k], start, end)
            texture, sign = layer.slope(yaw)
            raw = cv2.remap(texture, mp, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            raws.append((start, mp, raw, sign))
            # cv2 stubs lack the array-scalar overload OpenCV accepts for src2
            sl = cv2.subtract(raw, 128.0, dtype=cv2.CV_32F)  # type: ignore[call-overload]
            cv2.multiply(sl, self._up(low["gains"][k], start, end), dst=sl, scale=sign)
            rows = wave[start - r0:end - r0]
            cv2.add(rows, sl, dst=rows)
        gain = cv2.convertScaleAbs(wave)  # (>= 0) -> uint8, saturating
        sea = cv2.multiply(self._up(low["sea"], r0, H), cv2.cvtColor(gain, cv2.COLOR_GRAY2RGB),
                           scale=1.0 / 128.0)  # GRAY2RGB: the same 3 planes as merge, faster (exact)
        if low["glint"] is not None:
            self._glitter(sea, low, r0, rng, raws)
        return sea, {"raws": raws, "yaw": yaw}

    def _slope_rows(self, raws, k, v0, v1, u0, u1, step=1):
        """Slope (rad, along the view) of wave layer ``k`` in rows v0:v1, columns u0:u1, every
        ``step``-th pixel (rows counted from v0), and the first row covered; (None, v1) if none."""
        entry = raws[k] if k < len(raws) else None
        if entry is None:
            return None, v1
        start, _, raw, sign = entry
        a = max(v0, start)
        a += (a - v0) % step
        if a >= v1:
            return None, v1
        sub = raw[a - start:v1 - start:step, u0:u1:step]
        sl = cv2.subtract(np.ascontiguousarray(sub) if step > 1 else sub, 128.0, dtype=cv2.CV_32F)
        cv2.multiply(sl, sign * self._layers[k].step, dst=sl)
        return sl, a

    def _glitter(self, sea, low, r0, rng, raws):
        """Sparse, transient sun glints where the glitter density is high (new every frame)."""
        off, g = low["glint"]
        hot = g > 0.02
        if not hot.any():
            return
        rows = np.nonzero(hot.any(axis=1))[0] + off
        cols = np.nonzero(hot.any(axis=0))[0]
        v0 = max(int(rows[0]) * _LOW - _LOW, r0)
        v1 = min(int(rows[-1]) * _LOW + 2 * _LOW, self.height)
        u0 = max(int(cols[0]) * _LOW - _LOW, 0)
        u1 = min(int(cols[-1]) * _LOW + 2 * _LOW, self.width)
        if v1 <= v0 or u1 <= u0:
            return
        dens = self._up(low["glint"], v0, v1)[:, u0:u1]
        u = rng.random(dens.shape, dtype=np.float32)
        # specks sit on the wave faces tilted towards the camera
        tilt = np.zeros(dens.shape, np.float32)
        sl, a = self._slope_rows(raws, 0, v0, v1, u0, u1)
        if sl is not None:
            tilt[a - v0:a - v0 + len(sl)] = sl
        p = dens * np.float32(0.05 * self.look.glitter) * (1.0 + 8.0 * np.clip(tilt, 0.0, None))
        specks = u < p
        if specks.any():
            roi = sea[v0 - r0:v1 - r0, u0:u1]
            roi[specks] = np.maximum(roi[specks], np.clip(self.look.sun_colour * 255.0 * 2.5, 0, 255).astype(np.uint8))

    # -- scene geometry --------------------------------------------------------------------
    def _prepare_land(self, rng):
        """All land-mass walls as one set of edges (vectorised per frame), plus wall features."""
        polys, nexts, owner = [], [], []
        masses = []
        for k, lm in enumerate(self.world.land):
            poly = np.asarray(lm.polygon, float)
            polys.append(poly)
            nexts.append(np.roll(poly, -1, axis=0))
            owner.append(np.full(len(poly), k))
            masses.append({"index": k, "mass": lm, "poly": poly, "next": nexts[-1]})
        if not masses:
            return {"masses": [], "edges": 0}
        poly, nxt, owner = np.concatenate(polys), np.concatenate(nexts), np.concatenate(owner)
        edge = nxt - poly
        length = np.hypot(edge[:, 0], edge[:, 1])
        normal = np.column_stack([edge[:, 1], -edge[:, 0]]) / np.maximum(length, 1e-9)[:, None]
        height = np.array([float(self.world.land[k].height_m) for k in owner])
        pier = np.array([self.world.land[k].kind == "pier" for k in owner])
        albedo = np.array([self._band_albedo(self.world.land[k]) for k in owner], np.float32)  # (E, 3, 3)
        # small features on the walls of natural land: houses and rocks by day, lights by night
        feats = []
        for k, lm in enumerate(self.world.land):
            if lm.kind != "land":
                continue
            ids = np.nonzero(owner == k)[0]
            n_feat = int(min(400, max(6, length[ids].sum() / 15.0)))
            e = rng.choice(ids, size=n_feat, p=length[ids] / length[ids].sum())
            feats.append(np.column_stack([e, rng.uniform(0.01, 0.99, n_feat), rng.uniform(0.15, 0.6, n_feat),
                                          rng.uniform(1.5, 3.5, n_feat), rng.uniform(1.0, 2.2, n_feat),
                                          rng.uniform(0.0, 1.0, n_feat)]))
        feats = np.concatenate(feats) if feats else np.zeros((0, 6))
        feats = feats[np.argsort(feats[:, 0], kind="stable")]
        # brightness varies slowly along the shore (vegetation, rock), not per wall segment
        along = np.concatenate([[0.0], np.cumsum(length)[:-1]])
        phases = rng.uniform(0, 2 * np.pi, 3)
        tone = (1.0 + sum(0.025 * np.sin(along / wl + ph) for wl, ph in zip((23.0, 61.0, 157.0), phases,
                                                                              strict=True))).astype(np.float32)
        return {"masses": masses, "edges": len(poly), "poly": poly, "edge": edge, "length": length,
                "normal": normal, "owner": owner, "height": height, "pier": pier, "albedo": albedo,
                "features": feats, "tone": tone}

    @staticmethod
    def _band_albedo(mass) -> np.ndarray:
        """Albedo of the three bands of a wall (main, lower, upper)."""
        colour = np.asarray(mass.colour, np.float32)
        if mass.kind == "pier":  # the dark gap under the deck, the lit deck edge on top
            return np.array([colour * 0.32, colour * 0.22, colour * 1.15])
        if mass.kind == "breakwater":
            return np.array([colour, colour * 0.78, colour * 1.05])
        return np.array([colour, np.array([0.40, 0.39, 0.35], np.float32), colour * 0.82])

    def _scene(self, pose: _Pose):
        """Draw items of land and objects (far to near) and of their mirror images.

        Every point is projected in one batch; items are resolved to pixel polygons after it.
        """
        batch = _Batch()
        land_items, mirror_items = self._land_items(pose, batch)
        entries = self._object_entries(pose, batch)
        batch.run(self.camera)
        for item in land_items + mirror_items:
            item.resolve(batch, self._vignette_at)
        land_items = [it for it in land_items if it.bbox is not None]
        mirror_items = [it for it in mirror_items if it.bbox is not None]
        land_items.sort(key=lambda it: -it.key)
        mirror_items.sort(key=lambda it: -it.key)
        land_boxes: dict[int, tuple[int, int, int, int] | None] = {}
        for it in land_items:
            land_boxes[it.ident] = _union_bbox([land_boxes.get(it.ident), it.bbox])
        for entry in entries:
            for item in entry["items"] + entry["mirrors"]:
                item.resolve(batch, self._vignette_at)
            entry["items"] = [it for it in entry["items"] if it.bbox is not None]
            entry["mirrors"] = [it for it in entry["mirrors"] if it.bbox is not None]
            uv = np.concatenate([batch.uv[start:start + n] for start, n in entry["ref"]]) if entry["ref"] \
                else np.zeros((0, 2))
            entry["ref_uv"] = uv[np.all(np.isfinite(uv), axis=1)]
            entry["occluders"] = self._occluding_land(entry, pose, land_boxes) if land_items else set()
        return land_items, entries, mirror_items

    def _to_optical(self, pts_world: np.ndarray, pose: _Pose) -> np.ndarray:
        return (pts_world - pose.position) @ pose.optical_from_world.T

    def _inside_frustum(self, p: np.ndarray) -> np.ndarray:
        z = p[..., 2]
        return (z >= NEAR_PLANE_M) & (np.abs(p[..., 0]) <= self._frustum_x * z) & (np.abs(p[..., 1]) <= self._frustum_y * z)

    def _plane_distances(self, p: np.ndarray) -> np.ndarray:
        return p @ self._clip_planes[:, :3].T - self._clip_planes[:, 3]

    def _shade(self, albedo, normals, dist):
        """Lambert-shaded, hazed colours (0..255 float) of faces with unit ``normals`` (world)."""
        lk = self.look
        normals = np.asarray(normals, np.float32)
        ndl = np.clip(normals @ self._sun.astype(np.float32), 0.0, None)[..., None]
        sky = (0.55 + 0.45 * np.clip(normals[..., 2], -1, 1))[..., None]
        light = lk.ambient * sky + lk.sun_colour * (np.float32(lk.sun_strength) * ndl)
        col = np.moveaxis(np.asarray(albedo, np.float32) * light, -1, 0)
        col = np.moveaxis(self._finish(col, dist), 0, -1)
        return np.clip(col * 255.0, 0, 255)

    def _land_items(self, pose: _Pose, batch: _Batch):
        """Draw items of all land: wall segments (three bands each), top caps, mirrored walls."""
        land = self._land
        cam = pose.position
        items: list[_Item] = []
        mirrors: list[_Item] = []
        if not land["masses"]:
            return items, mirrors
        poly, edge, length, normal = land["poly"], land["edge"], land["length"], land["normal"]
        mid = poly + 0.5 * edge
        visible = np.nonzero(np.einsum("ij,ij->i", cam[:2] - mid, normal) > 0)[0]
        if len(visible):
            # segments short enough for per-segment haze, ordering and lens distortion
            dist_mid = np.hypot(cam[0] - mid[visible, 0], cam[1] - mid[visible, 1])
            nseg = np.clip(np.ceil(length[visible] / np.clip(0.08 * dist_mid, 2.0, 60.0)), 1, 400).astype(int)
            seg_edge = np.repeat(visible, nseg)
            first = np.repeat(np.cumsum(nseg) - nseg, nseg)
            seg_index = np.arange(len(seg_edge)) - first
            seg_n = np.repeat(nseg, nseg)
            p0 = poly[seg_edge] + (seg_index / seg_n)[:, None] * edge[seg_edge]
            p1 = poly[seg_edge] + ((seg_index + 1) / seg_n)[:, None] * edge[seg_edge]
            hgt = land["height"][seg_edge]
            pier = land["pier"][seg_edge]
            lower = np.where(pier, 0.3, 0.12) * hgt
            upper = np.where(pier, 0.7, 0.75) * hgt
            zero = np.zeros(len(p0))

            def quads(z0, z1):
                return np.stack([np.column_stack([p0, z0]), np.column_stack([p1, z0]), np.column_stack([p1, z1]),
                                 np.column_stack([p0, z1])], axis=1)

            whole = self._to_optical(quads(zero, hgt), pose)
            bands = self._to_optical(np.stack([quads(zero, lower), quads(lower, upper), quads(upper, hgt)], axis=1),
                                     pose)  # (S, 3, 4, 3)
            mirror = self._to_optical(quads(zero, -hgt), pose)
            dq, dm = self._plane_distances(whole), self._plane_distances(mirror)
            keep = ~np.all(dq < 0, axis=1).any(axis=1)
            keep_m = ~np.all(dm < 0, axis=1).any(axis=1)
            inside = np.all(dq >= 0, axis=(1, 2))
            inside_m = np.all(dm >= 0, axis=(1, 2))
            segmid = 0.5 * (p0 + p1)
            d = np.hypot(cam[0] - segmid[:, 0], cam[1] - segmid[:, 1])
            tone = land["tone"][seg_edge]
            albedo = land["albedo"][seg_edge] * tone[:, None, None]
            n3 = np.repeat(np.column_stack([normal[seg_edge], zero])[:, None, :], 3, axis=1)
            cols = self._shade(albedo, n3, np.repeat(d[:, None], 3, axis=1))
            mcol = self._mirror_colour(cols[:, 0])
            walls = self._add_polygons(whole, keep, inside, batch)
            mwalls = self._add_polygons(mirror, keep_m, inside_m, batch)
            sel = np.nonzero(keep & inside)[0]
            band_start = batch.add(bands[sel].reshape(-1, 3)) if len(sel) else 0
            band_of = {j: band_start + 12 * n for n, j in enumerate(sel.tolist())}
            feats = self._features(pose, batch, seg_edge, seg_n, keep & inside, d)
            idents = (-(land["owner"][seg_edge] + 1)).tolist()
            cl = cols.tolist()
            dl = d.tolist()
            for j in np.nonzero(keep)[0].tolist():
                spec = walls[j]
                if spec is None:
                    continue
                faces: list[_FaceSpec]
                if inside[j]:
                    s0 = band_of[j]
                    faces = [(s0, 4, tuple(cl[j][1])), (s0 + 4, 4, tuple(cl[j][0])), (s0 + 8, 4, tuple(cl[j][2]))]
                else:
                    faces = [(spec[0], spec[1], tuple(cl[j][0]))]
                faces += feats.get(j, [])
                items.append(_Item(dl[j], faces, ident=idents[j], id_specs=[spec]))
            ml = mcol.tolist()
            for j in np.nonzero(keep_m)[0].tolist():
                spec = mwalls[j]
                if spec is not None:
                    mirrors.append(_Item(dl[j], [(spec[0], spec[1], tuple(ml[j]))], ident=idents[j], id_specs=[spec]))
        for lm in land["masses"]:  # the top cap, when the camera is above it
            mass = lm["mass"]
            height = float(mass.height_m)
            if cam[2] <= height:
                continue
            cap = np.column_stack([lm["poly"], np.full(len(lm["poly"]), height)])
            cap_opt = _clip_polygon(self._to_optical(cap, pose), self._clip_planes)
            if len(cap_opt) >= 3:
                start = batch.add(cap_opt)
                d = float(np.hypot(*(cam[:2] - lm["poly"].mean(axis=0))))
                col = tuple(self._shade(np.asarray(mass.colour, np.float32)[None] * 1.05,
                                        np.array([[0.0, 0.0, 1.0]]), d)[0].tolist())
                n = len(cap_opt)
                items.append(_Item(d, [(start, n, col)], ident=-(lm["index"] + 1), id_specs=[(start, n)],
                                   concave=True))
        return items, mirrors

    def _add_polygons(self, polys: np.ndarray, keep, inside, batch: _Batch) -> dict:
        """Queue polygons (N, K, 3) for projection: {index: (start, point count)} (clipped if needed)."""
        specs: dict[int, tuple[int, int] | None] = {}
        whole = np.nonzero(keep & inside)[0]
        if len(whole):
            k = polys.shape[1]
            start = batch.add(polys[whole].reshape(-1, 3))
            for n, j in enumerate(whole.tolist()):
                specs[j] = (start + n * k, k)
        for j in np.nonzero(keep & ~inside)[0].tolist():
            p = _clip_polygon(polys[j], self._clip_planes)
            specs[j] = (batch.add(p), len(p)) if len(p) >= 3 else None
        return specs

    def _features(self, pose, batch, seg_edge, seg_n, usable, dist) -> dict[int, list[_FaceSpec]]:
        """Houses (day) or lights (night) on the visible wall segments: {segment: [face specs]}."""
        land = self._land
        feats = land["features"]
        if len(feats) == 0 or not usable.any():
            return {}
        # the segment each feature falls on (the segments of one edge are consecutive)
        edges_present, first_seg = np.unique(seg_edge, return_index=True)
        edges = feats[:, 0].astype(int)
        pos = np.minimum(np.searchsorted(edges_present, edges), len(edges_present) - 1)
        ok = edges_present[pos] == edges
        if self.look.night:
            ok &= feats[:, 5] < 0.45
        if not ok.any():
            return {}
        f, e = feats[ok], edges[ok]
        first = first_seg[pos[ok]]
        n = seg_n[first]
        seg = first + np.minimum((f[:, 1] * n).astype(int), n - 1)
        good = usable[seg]
        if not good.any():
            return {}
        f, e, seg = f[good], e[good], seg[good]
        normal = np.column_stack([land["normal"][e], np.zeros(len(e))])
        along = np.column_stack([land["edge"][e] / land["length"][e][:, None], np.zeros(len(e))])
        base = land["poly"][e] + f[:, 1:2] * land["edge"][e]
        centre = np.column_stack([base, f[:, 2] * land["height"][e]]) + 0.05 * normal
        night = self.look.night
        hw = np.full((len(f), 1), 0.3) if night else 0.5 * f[:, 3:4]
        hv = np.full((len(f), 1), 0.3) if night else 0.5 * f[:, 4:5]
        up = np.array([0.0, 0.0, 1.0])
        quads = np.stack([centre - hw * along - hv * up, centre + hw * along - hv * up,
                          centre + hw * along + hv * up, centre - hw * along + hv * up], axis=1)
        q = self._to_optical(quads, pose)
        inside = self._inside_frustum(q).all(axis=1)
        if not inside.any():
            return {}
        q, f, seg, normal = q[inside], f[inside], seg[inside], normal[inside]
        d = dist[seg]
        if night:
            warm = np.array([1.0, 0.78, 0.45], np.float32)
            fade = np.exp(-3.0 * d / self.look.visibility_m)[:, None]
            cols = np.clip(warm * (0.6 + 0.9 * f[:, 5:6]) * 255.0 * fade, 0, 255)
        else:
            palette = np.array([(0.80, 0.79, 0.75), (0.62, 0.60, 0.56), (0.55, 0.33, 0.26), (0.22, 0.25, 0.19)],
                               np.float32)
            wall = land["albedo"][e[inside], 0]
            albedo = 0.55 * palette[(f[:, 5] * 4).astype(int) % 4] + 0.45 * wall  # weathered, partly hidden
            cols = self._shade(albedo, normal, d)
        start = batch.add(q.reshape(-1, 3))
        out: dict[int, list[_FaceSpec]] = {}
        for n_, (s, col) in enumerate(zip(seg.tolist(), cols.tolist(), strict=True)):
            out.setdefault(s, []).append((start + 4 * n_, 4, tuple(col)))
        return out

    def _mirror_colour(self, colour, dist=None):
        """Colour (0..255) of a reflection of ``colour``: darker and tinted towards the water."""
        lk = self.look
        c = np.asarray(colour, np.float32) / 255.0
        water = lk.water * 0.6 + lk.haze * 0.1
        c = 0.6 * c + 0.4 * water
        return np.clip(c * 255.0, 0, 255)

    def _object_entries(self, pose: _Pose, batch: _Batch) -> list[dict]:
        """Draw items of every object in view (far to near), their mirror images and truth geometry.

        All primitive instances of the frame are transformed, culled and shaded together.
        """
        state = self.world.objects_at(pose.t)
        if not len(state):
            return []
        cam = pose.position
        pos = state.positions.copy()
        pos[:, 2] = 0.0
        cos, sin = np.cos(state.yaws), np.sin(state.yaws)
        objs = [self.world.object_by_id(int(i)) for i in state.ids]
        lows = np.array([o.type.bounds[0] for o in objs])
        highs = np.array([o.type.bounds[1] for o in objs])
        mid = 0.5 * (lows + highs)
        centres = np.column_stack([pos[:, 0] + cos * mid[:, 0] - sin * mid[:, 1],
                                   pos[:, 1] + sin * mid[:, 0] + cos * mid[:, 1], mid[:, 2]])
        radius = 0.5 * np.linalg.norm(highs - lows, axis=1)
        co = self._to_optical(centres, pose)
        visible = ~np.any(self._plane_distances(co) < -radius[:, None], axis=1) & (highs[:, 2] > 0.0)
        dist = np.hypot(cam[0] - pos[:, 0], cam[1] - pos[:, 1])
        order = [int(i) for i in np.argsort(-dist, kind="stable") if visible[i]]
        # one row per primitive instance, in draw order
        inst = []  # (object row, mesh, reference mesh)
        tiny = []  # a few pixels across: drawn as one hull
        for i in order:
            zr = max(float(co[i, 2]), 0.1)
            prims = []
            for prim, radius_m in self._primitive_radii(objs[i].type):
                r_px = self.camera.fx * radius_m / zr
                mesh = _mesh(prim, _lod_segments(r_px))
                if mesh is not None:
                    ref_mesh = _mesh(prim, 16)
                    # the mesh is None only when the primitive is wholly under water, and its
                    # highest point does not depend on the tessellation
                    assert ref_mesh is not None
                    prims.append((abs(cam[2] - mesh.z_mid), mesh, ref_mesh, r_px < 2.5))
            prims.sort(key=lambda x: -x[0])  # stacked parts: the one farther from eye level first
            inst += [(i, mesh, ref) for _, mesh, ref, _ in prims]
            tiny += [small for _, _, _, small in prims]
        if not inst:
            return []
        rows = np.array([r for r, _, _ in inst])
        nv = np.array([len(m.verts) for _, m, _ in inst])
        nf = np.array([len(m.faces) for _, m, _ in inst])
        nr = np.array([len(r.verts) for _, _, r in inst])

        def place(local, counts, mirror=False):
            r = np.repeat(rows, counts)
            c, s = cos[r], sin[r]
            out = np.column_stack([c * local[:, 0] - s * local[:, 1] + pos[r, 0],
                                   s * local[:, 0] + c * local[:, 1] + pos[r, 1], local[:, 2]])
            if mirror:
                out[:, 2] *= -1.0
            return out

        verts = np.concatenate([m.verts for _, m, _ in inst])
        vw = place(verts, nv)
        vo = self._to_optical(vw, pose)
        vo_m = self._to_optical(place(verts, nv, mirror=True), pose)
        ref = self._to_optical(place(np.concatenate([r.verts for _, _, r in inst]), nr), pose)
        normals = place(np.concatenate([m.normals for _, m, _ in inst]), nf)
        normals -= np.repeat(pos[rows], nf, axis=0) * [1.0, 1.0, 0.0]
        centroids = place(np.concatenate([m.centroids for _, m, _ in inst]), nf)
        front = np.einsum("ij,ij->i", normals, cam - centroids) > 0
        fdist = np.repeat(dist[rows], nf)
        colours = np.zeros((len(front), 3))
        if front.any():
            albedo = np.concatenate([m.albedo for _, m, _ in inst])
            colours[front] = self._shade(albedo[front], normals[front], fdist[front])
        view = pose.world_from_optical[:, 2].copy()
        view[2] = 0.0
        side = -view / max(float(np.linalg.norm(view)), 1e-9)
        mean_albedo = np.array([m.albedo[0] for _, m, _ in inst])  # one colour per primitive
        mirror_cols = self._mirror_colour(self._shade(mean_albedo, np.tile(side, (len(inst), 1)), dist[rows]),
                                          None)
        inside = self._inside_frustum(vo)
        inside_m = self._inside_frustum(vo_m)
        start_v = batch.add(vo)
        start_m = batch.add(vo_m)
        start_r = batch.add(ref)
        ov = np.concatenate([[0], np.cumsum(nv)])
        of = np.concatenate([[0], np.cumsum(nf)])
        orf = np.concatenate([[0], np.cumsum(nr)])
        entries: dict[int, dict] = {}
        for k, (i, mesh, refmesh) in enumerate(inst):
            entry = entries.get(i)
            if entry is None:
                obj = objs[i]
                rot = np.array([[cos[i], -sin[i], 0.0], [sin[i], cos[i], 0.0], [0.0, 0.0, 1.0]])
                lo, hi = lows[i], highs[i]
                footprint = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]], [0, 0]])
                entry = entries[i] = {"object": obj, "position": pos[i], "yaw": float(state.yaws[i]), "rot": rot,
                                      "dist": float(dist[i]), "items": [], "mirrors": [], "ref": [],
                                      "footprint": footprint @ rot[:2, :2].T + pos[i, :2]}
            a, b = ov[k], ov[k + 1]
            fa = of[k]
            fidx = np.nonzero(front[fa:of[k + 1]])[0]
            cols = [tuple(c) for c in colours[fa + fidx].tolist()]
            ident = entry["object"].object_id
            if len(fidx) and tiny[k] and inside[a:b].all():  # a few pixels: one hull, one shade
                col = tuple(colours[fa + fidx].mean(axis=0).tolist())
                entry["items"].append(_Item(entry["dist"], [], ident=ident, hull=("vertices", start_v + a, b - a),
                                            mean_colour=col, hull_face=True))
            elif len(fidx):
                faces: list[_FaceSpec]
                hull: tuple[str, int, int] | tuple[str]
                if inside[a:b].all():
                    faces = [(start_v + a, mesh, (fidx.tolist(), cols))]
                    hull = ("vertices", start_v + a, b - a)
                else:  # clip only the faces that cross the frustum; drop those wholly outside it
                    outside_v = self._plane_distances(vo[a:b]) < 0.0  # (V, planes)
                    starts = mesh.offsets[:-1]
                    inside_f = np.logical_and.reduceat(inside[a:b][mesh.flat], starts)[fidx]
                    gone_f = np.any(np.logical_and.reduceat(outside_v[mesh.flat], starts, axis=0), axis=1)[fidx]
                    keep_f = [(f, c) for f, c, ok in zip(fidx.tolist(), cols, inside_f.tolist(), strict=True) if ok]
                    faces = [(start_v + a, mesh, ([f for f, _ in keep_f], [c for _, c in keep_f]))] if keep_f else []
                    for f, c, ok, gone in zip(fidx.tolist(), cols, inside_f.tolist(), gone_f.tolist(), strict=True):
                        if not ok and not gone:
                            p = _clip_polygon(vo[a:b][mesh.faces[f]], self._clip_planes)
                            if len(p) >= 3:
                                faces.append((batch.add(p), len(p), c))
                    hull = ("faces",)
                if mesh.symbol_faces:
                    faces += self._symbol_faces(mesh, fidx, normals[fa:of[k + 1]], entry, pose, batch)
                if faces:
                    entry["items"].append(_Item(entry["dist"], faces, ident=ident, hull=hull))
            keep = inside_m[a:b]
            if keep.any():
                col = tuple(mirror_cols[k].tolist())
                if keep.all():
                    spec = ("vertices", start_m + a, b - a)
                else:  # partly out of view: the hull of what is in view is close enough
                    sel = vo_m[a:b][keep]
                    spec = ("vertices", batch.add(sel), len(sel))
                entry["mirrors"].append(_Item(entry["dist"], [], ident=ident, hull=spec, mean_colour=col,
                                              hull_face=True))
            ra, rb = orf[k], orf[k + 1]
            if (ref[ra:rb, 2] >= NEAR_PLANE_M).all():
                entry["ref"].append((start_r + ra, rb - ra))
            else:  # the vertices of the mesh clipped at the near plane: those in front + edge crossings
                v = ref[ra:rb]
                pa, pb = v[refmesh.flat], v[refmesh.flat_next]
                za, zb = pa[:, 2] - NEAR_PLANE_M, pb[:, 2] - NEAR_PLANE_M
                cross = (za >= 0) != (zb >= 0)
                t = (za[cross] / (za[cross] - zb[cross]))[:, None]
                pts = np.concatenate([v[v[:, 2] >= NEAR_PLANE_M], pa[cross] + t * (pb[cross] - pa[cross])])
                if len(pts):
                    entry["ref"].append((batch.add(pts), len(pts)))
        return [entries[i] for i in order if i in entries]

    def _primitive_radii(self, otype) -> list:
        """``[(primitive, half its bounding-box diagonal in m)]`` of an object type (cached)."""
        radii = self._radii.get(otype.name)
        if radii is None:
            radii = self._radii[otype.name] = [
                (p, 0.5 * float(np.linalg.norm(p.bounds()[1] - p.bounds()[0]))) for p in otype.primitives]
        return radii

    def _symbol_faces(self, mesh: _Mesh, fidx, normals_w, entry, pose, batch):
        """The sign symbols painted on the visible panel faces."""
        visible = set(int(f) for f in fidx)
        sym = [(fi, poly, col) for fi, poly, col in mesh.symbol_faces if fi in visible]
        if not sym:
            return []
        cols = self._shade(np.array([col for _, _, col in sym], np.float32), normals_w[[fi for fi, _, _ in sym]],
                           entry["dist"])
        out = []
        rot, pos = entry["rot"], entry["position"]
        for (_, poly, _), col in zip(sym, cols.tolist(), strict=True):
            p = self._to_optical(poly @ rot.T + pos, pose)
            if not self._inside_frustum(p).all():
                p = _clip_polygon(p, self._clip_planes)
            if len(p) >= 3:
                out.append((batch.add(p), len(p), tuple(col)))
        return out

    # -- drawing ---------------------------------------------------------------------------
    def _draw_item(self, image, ids, item: _Item):
        for pts, col in item.faces:
            if item.concave:
                cv2.fillPoly(image, [pts], col, cv2.LINE_8, _SHIFT)
            else:
                cv2.fillConvexPoly(image, pts, col, cv2.LINE_8, _SHIFT)
        if ids is not None:
            if item.hull is not None:
                cv2.fillConvexPoly(ids, item.hull, item.ident, cv2.LINE_8, _SHIFT)
            else:
                for pts in item.polys:
                    if item.concave:
                        cv2.fillPoly(ids, [pts], item.ident, cv2.LINE_8, _SHIFT)
                    else:
                        cv2.fillConvexPoly(ids, pts, item.ident, cv2.LINE_8, _SHIFT)

    def _occluding_land(self, entry, pose, land_boxes):
        """Land masses crossed by the line of sight to the object's footprint (2D).

        Only land masses whose drawn items overlap the object in the image are tested.
        """
        box = _union_bbox([it.bbox for it in entry["items"]])
        if box is None:
            return set()
        cam = pose.position[:2]
        hits = set()
        for lm in self._land["masses"]:
            ident = -(lm["index"] + 1)
            if not _bbox_overlap(land_boxes.get(ident), box):
                continue
            if _segments_cross(cam, entry["footprint"], lm["poly"], lm["next"]):
                hits.add(ident)
        return hits

    def _draw_all(self, image, ids, land_items, object_entries):
        """Land, then objects far to near; land in front of an object is drawn again over it.

        Marks ``entry["overdrawn"]`` on objects that something drawn later may cover (only
        those need a solo silhouette for their occlusion).
        """
        for item in land_items:
            self._draw_item(image, ids, item)
        drawn = []
        for entry in object_entries:
            box = entry["box"] = _union_bbox([it.bbox for it in entry["items"]])
            entry["overdrawn"] = False
            for prev in drawn:
                if _bbox_overlap(prev["box"], box):
                    prev["overdrawn"] = True
            for item in entry["items"]:
                self._draw_item(image, ids, item)
            drawn.append(entry)
            if entry["occluders"] and box is not None:
                for item in land_items:
                    if item.ident in entry["occluders"] and _bbox_overlap(item.bbox, box):
                        self._draw_item(image, ids, item)
                        for prev in drawn:
                            if _bbox_overlap(prev["box"], item.bbox):
                                prev["overdrawn"] = True

    def _reflections(self, image, sea_mask, low, mirror_items, entries, slopes):
        """Composite the wave-distorted mirror images of land and objects onto the sea.

        The mirror images are drawn and distorted at half resolution (they are soft anyway) and
        interpolated back. Returns the reflection mask (bool, full image) or None when nothing is
        reflected.
        """
        obj_items = [it for e in entries for it in e["mirrors"]]
        if (not mirror_items and not obj_items) or "reflectance" not in low:
            return None
        H, W = self.height, self.width
        box = _union_bbox([it.bbox for it in mirror_items + obj_items])
        if box is None:
            return None
        u0, v0, u1, v1 = box
        u0, v0 = max(u0 - 8, 0), max(v0 - 8, low["reflectance"][0] * _LOW, 0)
        u1, v1 = min(u1 + 9, W), min(v1 + 24, H)
        if u1 <= u0 or v1 <= v0:
            return None
        hw, hh = -(-(u1 - u0) // 2), -(-(v1 - v0) // 2)
        layer = np.zeros((hh, hw, 4), np.uint8)  # colour and, in channel 3, coverage; half resolution
        # half-resolution pixel i is centred on full-resolution 2 i + 0.5: x_half = (x - 0.5) / 2,
        # i.e. the same fixed-point numbers read with one more fractional bit
        off = np.array([u0, v0], np.int32) * _ONE + _ONE // 2

        def draw(item):
            for pts, col in item.faces:
                cv2.fillConvexPoly(layer, pts - off, (*col, 255), cv2.LINE_8, _SHIFT + 1)

        for item in mirror_items:
            draw(item)
        for entry in entries:
            for item in entry["mirrors"]:
                draw(item)
            if entry["occluders"] and entry["mirrors"]:
                ebox = _union_bbox([it.bbox for it in entry["mirrors"]])
                for item in mirror_items:
                    if item.ident in entry["occluders"] and _bbox_overlap(item.bbox, ebox):
                        draw(item)
        if not cv2.countNonZero(cv2.extractChannel(layer, 3)):
            return None
        # waves: the reflection is smeared vertically and wobbles sideways with the wave slopes
        disp = self._reflection_displacement(slopes, u0, v0, u0 + 2 * hw, v0 + 2 * hh)
        if disp is not None:
            if self._grid is None:
                gu, gv = np.meshgrid(np.arange(W, dtype=np.float32), np.arange(H, dtype=np.float32))
                self._grid = cv2.merge([gu, gv])
            mp = cv2.scaleAdd(disp, 0.5, self._grid[:hh, :hw])
            layer = cv2.remap(layer, mp, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        layer = cv2.resize(layer, (2 * hw, 2 * hh), interpolation=cv2.INTER_LINEAR)[:v1 - v0, :u1 - u0]
        sea = sea_mask[v0:v1, u0:u1].view(np.uint8)
        coverage = cv2.multiply(cv2.extractChannel(layer, 3), sea)  # soft edges, sea pixels only
        mask = cv2.compare(coverage, 127, cv2.CMP_GT)  # the truth: covered more than half
        if not cv2.countNonZero(mask):
            return None
        layer = cv2.cvtColor(layer, cv2.COLOR_RGBA2RGB)
        # what the water mirrors there is the object instead of the sky: weight by the Fresnel
        # reflectance of the flat sea at that pixel (strong at grazing angles, weak looking down)
        alpha = self._up(low["reflectance"], v0, v1)[:, u0:u1]
        cv2.multiply(alpha, coverage, dst=alpha, scale=1.0 / 255.0, dtype=cv2.CV_32F)
        # blend only the bounding box of the covered pixels: where alpha = 0 blendLinear gives
        # the image back unchanged (exact)
        bx, by, bw, bh = cv2.boundingRect(coverage)
        if bw > 0 and bh > 0:
            sub = (slice(by, by + bh), slice(bx, bx + bw))
            a_sub = alpha[sub]
            roi = image[v0 + by:v0 + by + bh, u0 + bx:u0 + bx + bw]
            roi[...] = cv2.blendLinear(layer[sub], roi, a_sub, 1.0 - a_sub)
        full = np.zeros((H, W), bool)
        full[v0:v1, u0:u1] = mask > 0
        return full

    def _reflection_displacement(self, slopes, u0, v0, u1, v1):
        """(du, dv) displacement in full-resolution pixels (2-channel float32) of the reflection
        layer, sampled every second pixel of ``v0:v1, u0:u1`` (even sizes), or None."""
        if slopes is None or self._sea_state == 0:
            return None
        u1, v1 = min(u1, self.width), min(v1, self.height)
        hh, hw = -(-(v1 - v0) // 2), -(-(u1 - u0) // 2)
        du = np.zeros((hh, hw), np.float32)
        dv = np.zeros((hh, hw), np.float32)
        raws, yaw = slopes["raws"], slopes["yaw"]
        f = self.camera.fy
        for k in range(len(self._layers)):
            along, a = self._slope_rows(raws, k, v0, v1, u0, u1, step=2)
            if along is None:
                continue
            a = (a - v0 + 1) // 2  # first half-resolution row covered
            # a facet tilted by s moves the mirrored ray by 2 s; a fraction of that (the texture is
            # smoother than the sea) keeps the reflection recognisable yet broken on rough water
            gain = (0.3 if k == 0 else 0.15) * f
            n = len(along)
            cv2.scaleAdd(along, gain, dv[a:a + n, :along.shape[1]], dst=dv[a:a + n, :along.shape[1]])
            if k == 0:  # sideways wobble from the long waves only
                layer = self._layers[k]
                start, mp = raws[k][0], raws[k][1]
                rows = slice(v0 + 2 * a - start, v1 - start, 2)
                sub = np.ascontiguousarray(mp[rows, u0:u1:2])
                texture, sign = layer.slope(yaw + 0.5 * np.pi)
                raw = cv2.remap(texture, sub, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
                across = cv2.subtract(raw, 128.0, dtype=cv2.CV_32F)
                m = len(across)
                cv2.scaleAdd(across, 0.15 * sign * gain * layer.step, du[a:a + m, :across.shape[1]],
                             dst=du[a:a + m, :across.shape[1]])
        return cv2.merge([du, dv])

    def _night_lights(self, image, ids, sea_mask, entries, pose):
        """Navigation lights of vessels (masthead white, port red, starboard green) and their glow."""
        H, W = self.height, self.width
        for entry in entries:
            obj = entry["object"]
            if obj.type.category not in ("vessel",):
                continue
            low, high = obj.type.bounds
            rot, pos = entry["rot"], entry["position"]
            cam_obj = rot.T @ (pose.position - pos)
            deck = min(high[2], max(1.0, 0.3 * high[2]))
            lights = [((0.2 * high[0], 0.0, high[2] + 0.2), (1.0, 0.95, 0.85))]
            if cam_obj[1] > 0:
                lights.append(((0.1 * high[0], high[1] * 0.9, deck), (1.0, 0.12, 0.08)))
            else:
                lights.append(((0.1 * high[0], low[1] * 0.9, deck), (0.1, 1.0, 0.35)))
            if cam_obj[0] < 0:
                lights.append(((low[0] * 0.95, 0.0, deck), (1.0, 0.95, 0.85)))
            for p, col in lights:
                pw = rot @ np.array(p) + pos
                for mirror in (False, True):
                    q = pw.copy()
                    if mirror:
                        q[2] = -q[2]
                    po = self._to_optical(q[None], pose)[0]
                    if po[2] < NEAR_PLANE_M:
                        continue
                    uv = self.camera.project(po)
                    if not np.all(np.isfinite(uv)):
                        continue
                    u, v = int(round(uv[0])), int(round(uv[1]))
                    if not (0 <= u < W and 0 <= v < H):
                        continue
                    if not mirror and ids[v, u] not in (0, obj.object_id):
                        continue
                    if mirror and (not sea_mask[v, u] or ids[v, u] != 0):
                        continue
                    dist = max(float(np.linalg.norm(po)), 1.0)
                    r = max(0.8, 0.2 * self.camera.fx / dist)
                    fade = math.exp(-3 * dist / self.look.visibility_m)
                    c255 = np.array(col) * 255.0 * fade
                    if mirror:  # a streak broken by the waves below the light
                        self._add_glow(image, u, v + int(3 * r), (max(1, int(r)), int(8 * r) + 2), 0.3 * c255)
                    else:
                        self._add_glow(image, u, v, (int(4 * r) + 2,) * 2, 0.25 * c255)
                        self._add_glow(image, u, v, (max(1, int(round(r))),) * 2, c255 + 80.0)

    @staticmethod
    def _add_glow(image, u, v, axes, colour):
        """Add a soft filled ellipse (a light's glow) to the image, saturating."""
        H, W = image.shape[:2]
        au, av = axes
        u0, v0, u1, v1 = max(u - au - 1, 0), max(v - av - 1, 0), min(u + au + 2, W), min(v + av + 2, H)
        if u1 <= u0 or v1 <= v0:
            return
        patch = np.zeros((v1 - v0, u1 - u0, 3), np.uint8)
        cv2.ellipse(patch, (u - u0, v - v0), (au, av), 0, 0, 360, tuple(float(c) for c in np.clip(colour, 0, 255)),
                    -1, cv2.LINE_AA)
        if au > 2:
            patch = cv2.GaussianBlur(patch, (0, 0), 0.35 * au)
        cv2.add(image[v0:v1, u0:u1], patch, dst=image[v0:v1, u0:u1])

    # -- effects ---------------------------------------------------------------------------
    def _make_rain(self, rng):
        H, W = self.height, self.width
        layer = np.zeros((H + 64, W + 64), np.uint8)
        n = int(H * W / 900)
        x = rng.uniform(0, W + 64, n)
        y = rng.uniform(0, H + 64, n)
        length = rng.uniform(0.03, 0.09, n) * H
        slant = 0.18
        bright = rng.integers(18, 45, n)
        for xi, yi, li, bi in zip(x, y, length, bright, strict=True):
            cv2.line(layer, (int(xi), int(yi)), (int(xi + slant * li), int(yi + li)), int(bi), 1, cv2.LINE_AA)
        return cv2.merge([layer, layer, layer])

    def _apply_rain(self, image, rng):
        oy, ox = int(rng.integers(0, 64)), int(rng.integers(0, 64))
        streaks = self._rain[oy:oy + self.height, ox:ox + self.width]
        cv2.add(image, streaks, dst=image)

    def _motion_blur(self, image, pose):
        """Blur along the image motion of the camera's rotation during the exposure.

        A rotation ``w`` (optical frame) moves the image centre by ``(-fx w_y, fy w_x)`` px/s;
        over ``EXPOSURE_S`` that is a line kernel, applied when longer than 0.5 px. Rotation
        about the optical axis (it blurs the corners only) and translation are neglected.
        """
        if not self.world.conditions.motion_blur:
            return
        omega_base = np.asarray(pose.ownship.angular_velocity, float)
        r_opt_base = pose.optical_from_world @ pose.world_from_base.rotation.as_matrix()
        w = r_opt_base @ omega_base
        du = -self.camera.fx * w[1] * EXPOSURE_S
        dv = self.camera.fy * w[0] * EXPOSURE_S
        length = math.hypot(du, dv)
        if length <= 0.5:
            return
        k = int(2 * math.ceil(length / 2) + 1)
        kernel = np.zeros((k, k), np.float32)
        c = (k - 1) / 2
        n = max(int(math.ceil(length * 4)), 2)
        for i in range(n + 1):
            a = i / n - 0.5
            x, y = c + a * du, c + a * dv
            x0, y0 = int(math.floor(x)), int(math.floor(y))
            fx, fy = x - x0, y - y0
            for (xx, yy, ww) in ((x0, y0, (1 - fx) * (1 - fy)), (x0 + 1, y0, fx * (1 - fy)),
                                 (x0, y0 + 1, (1 - fx) * fy), (x0 + 1, y0 + 1, fx * fy)):
                if 0 <= xx < k and 0 <= yy < k:
                    kernel[yy, xx] += ww
        kernel /= kernel.sum()
        cv2.filter2D(image, -1, kernel, dst=image, borderType=cv2.BORDER_REFLECT)

    def _apply_noise(self, image, rng_gauss, rng_sp):
        """Gaussian noise (``gaussian_noise_sigma`` x 255, from the noise bank at a random offset)
        then salt and pepper: each pixel, with probability ``salt_pepper_amount``, becomes 0 or
        255 in all channels (skimage's ``random_noise(mode='s&p')`` draws per channel)."""
        if self._noise_bank is not None:
            n = image.size
            o = int(rng_gauss.integers(0, len(self._noise_bank) - n + 1))
            noise = self._noise_bank[o:o + n].reshape(image.shape)
            cv2.add(image, noise, dst=image, dtype=cv2.CV_8U)
        amount = float(self.world.conditions.salt_pepper_amount)
        if amount > 0:
            u = rng_sp.random(image.shape[:2], dtype=np.float32)
            image[u < amount * 0.5] = 0
            image[(u >= amount * 0.5) & (u < amount)] = 255

    # -- truth -----------------------------------------------------------------------------
    def _truth(self, pose: _Pose, hz: dict, ids, entries) -> dict:
        H, W = self.height, self.width
        inview = hz["points"]
        line = hz["line"]
        own = pose.ownship
        roll, pitch, _ = pose.camera_rpy
        horizon = {
            "points_uv": [[float(u), float(v)] for u, v in inview],
            "line": None if line is None else {"theta": float(line.theta), "rho": float(line.rho),
                                                "endpoints": line.endpoints(W).tolist()},
            "height_m": pose.height,
            "dip_rad": pose.dip,
            "roll": float(roll),
            "pitch": float(pitch),
            "vessel_roll": float(own.roll),
            "vessel_pitch": float(own.pitch),
        }
        base_from_world = pose.world_from_base.inverse()
        # every object position into the base frame in one call (not bit-exact: equal to the
        # per-object calls to floating rounding, ~1e-14 m; the image is unaffected)
        pbs = base_from_world.apply(np.array([e["position"] for e in entries], float).reshape(-1, 3)) \
            if entries else np.zeros((0, 3))
        objects = []
        for k_entry, entry in enumerate(entries):
            obj = entry["object"]
            uv = entry["ref_uv"]
            if len(uv) == 0:
                continue
            u0, v0 = (float(x) for x in uv.min(axis=0))
            u1, v1 = (float(x) for x in uv.max(axis=0))
            cu0, cv0 = max(u0, -0.5), max(v0, -0.5)
            cu1, cv1 = min(u1, W - 0.5), min(v1, H - 0.5)
            if cu1 <= cu0 or cv1 <= cv0:
                continue
            area = (u1 - u0) * (v1 - v0)
            trunc = 1.0 - (cu1 - cu0) * (cv1 - cv0) / area if area > 0 else 0.0
            visible, silhouette = self._pixel_counts(entry, ids)
            occlusion = 1.0 - visible / silhouette if silhouette > 0 else 0.0
            pos = entry["position"]
            pb = pbs[k_entry]
            objects.append({
                "object_id": int(obj.object_id),
                "type": obj.type.name,
                "label": obj.type.label,
                "category": obj.type.category,
                "box": [float(cu0), float(cv0), float(cu1), float(cv1)],
                "box_unclipped": [float(u0), float(v0), float(u1), float(v1)],
                "truncation": float(min(max(trunc, 0.0), 1.0)),
                "occlusion": float(min(max(occlusion, 0.0), 1.0)),
                "visible_pixels": int(visible),
                "silhouette_pixels": int(silhouette),
                "range_m": float(np.hypot(*(pos[:2] - pose.position[:2]))),
                "bearing": float(math.atan2(pb[1], pb[0])),
                "position_base": [float(x) for x in pb],
                "position_world": [float(x) for x in pos],
            })
        return {
            "stamp_ns": int(pose.stamp_ns),
            "sensor": self.name,
            "frame_id": self.frame_id,
            "t_s": float(pose.t),
            "exposure_s": EXPOSURE_S,
            "camera": {"position_world": [float(x) for x in pose.position], "height_m": pose.height,
                       "rotation_world_optical": pose.world_from_optical.tolist()},
            "horizon": horizon,
            "objects": objects,
        }

    def _pixel_counts(self, entry, ids):
        """(pixels of the object in the id buffer, pixels of its silhouette rendered alone)."""
        items = entry["items"]
        box = _union_bbox([it.bbox for it in items])
        if box is None:
            return 0, 0
        u0, v0, u1, v1 = box
        u0, v0 = max(u0, 0), max(v0, 0)
        u1, v1 = min(u1 + 1, self.width), min(v1 + 1, self.height)
        if u1 <= u0 or v1 <= v0:
            return 0, 0
        visible = int(np.count_nonzero(ids[v0:v1, u0:u1] == entry["object"].object_id))
        if not entry.get("overdrawn", True):  # nothing drawn later overlaps it: all of it shows
            return visible, visible
        solo = np.zeros((v1 - v0, u1 - u0), np.uint8)
        off = np.array([u0, v0], np.int32) * _ONE
        for it in items:
            cv2.fillConvexPoly(solo, it.hull - off, 1, cv2.LINE_8, _SHIFT)
        return visible, int(np.count_nonzero(solo))

    def _masks(self, sea_mask, ids, refl_mask) -> dict:
        sem = np.where(sea_mask, SEMANTIC_CLASSES["water"], SEMANTIC_CLASSES["sky"]).astype(np.uint8)
        sem[ids > 0] = SEMANTIC_CLASSES["obstacle"]
        sem[ids < 0] = SEMANTIC_CLASSES["land"]
        refl = np.zeros(ids.shape, np.uint8)
        if refl_mask is not None:
            sem[refl_mask] = SEMANTIC_CLASSES["reflection"]
            refl[refl_mask] = 255
        inst = np.zeros(ids.shape, np.uint16)
        inst[ids > 0] = ids[ids > 0]
        inst[ids < 0] = 65536 + ids[ids < 0]
        return {"semantic": sem, "reflection": refl, "instance": inst}


def _bbox(pts) -> tuple[int, int, int, int] | None:
    """Integer pixel bounds ``(u0, v0, u1, v1)`` (inclusive, padded by one) of fixed-point points."""
    if pts is None or len(pts) == 0:
        return None
    x, y, w, h = cv2.boundingRect(pts)
    return x >> _SHIFT, y >> _SHIFT, ((x + w - 1) >> _SHIFT) + 1, ((y + h - 1) >> _SHIFT) + 1


def _union_bbox(boxes):
    boxes = [b for b in boxes if b is not None]
    if not boxes:
        return None
    return (min(b[0] for b in boxes), min(b[1] for b in boxes), max(b[2] for b in boxes),
            max(b[3] for b in boxes))


def _bbox_overlap(a, b) -> bool:
    if a is None or b is None:
        return False
    return a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]


def _segments_cross(p, targets, a, b) -> bool:
    """Does any segment ``p -> targets[j]`` cross any segment ``a[i] -> b[i]`` (2D)?"""
    d = (targets - p)[:, None, :]  # (T, 1, 2)
    e = (b - a)[None]  # (1, E, 2)
    ap = (a - p)[None]
    den = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (ap[..., 0] * e[..., 1] - ap[..., 1] * e[..., 0]) / den
        u = (ap[..., 0] * d[..., 1] - ap[..., 1] * d[..., 0]) / den
    return bool(np.any((s > 0) & (s < 1) & (u >= 0) & (u <= 1)))
