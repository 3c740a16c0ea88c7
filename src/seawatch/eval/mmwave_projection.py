"""Projection error of mmWave points in the image against ground truth (RISFNet Fig. 5-6, eq. 1).

For each point of a simulated mmWave cloud that belongs to an object (``object_id > 0``), the
pixel given by each method of :func:`~seawatch.geometry.radar_projection.project_mmwave_points`
(``direct``: the measured z; ``fixed_height``: z = -h; ``compensated``: eq. 1 with the IMU
pitch) is compared with the pixel of that object's true water-line point (its centre at sea
level) projected through the camera at its true pose (attitude and heave of the world at the
radar frame's time). Both use the same camera model; the radar -> optical transform is the
mounts' (:class:`~seawatch.eval.risfnet.FusionGeometry`), ``h`` the radar mount height.

The error has a horizontal part that no method changes (the radar's azimuth noise, a few
degrees, and the offset of the reflecting surface from the object centre) and a vertical part
that the methods differ in: the radar's elevation is poor (z unreliable), ``fixed_height``
ignores the wave pitch, ``compensated`` carries the IMU's pitch error. Rows are binned by the
object's true horizontal range from the radar.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from seawatch.geometry.radar_projection import PROJECTION_METHODS, project_mmwave_points
from seawatch.geometry.transforms import camera_optical_from_body

__all__ = ["projection_errors", "projection_table"]


def projection_errors(source, times: Iterable[float], pitch: str = "imu",
                      methods: Iterable[str] = PROJECTION_METHODS) -> list[dict]:
    """One row per (object point, method) of the radar frames at ``times`` (s) of ``source``
    (a :class:`~seawatch.eval.risfnet.SimulatedSource`): ``method``, ``range_m``, ``du_px``,
    ``dv_px`` (method pixel minus true pixel). ``pitch``: ``"imu"`` (the IMU simulator's noisy
    pitch, as recorded) or ``"true"`` (the world's). Points whose true pixel is behind the
    camera or outside the image are left out."""
    if pitch not in ("imu", "true"):
        raise ValueError(f"pitch: expected 'imu' or 'true', got {pitch!r}")
    g = source.geometry
    world = source.world
    radar = source.radar(0.0)
    body_from_optical = camera_optical_from_body().inverse()
    rows: list[dict] = []
    for t in times:
        cloud = radar.measure(float(t))[0].message
        ids = np.asarray(cloud.fields["object_id"])
        keep = ids > 0
        if not np.any(keep):
            continue
        if pitch == "imu":
            att = source.attitude(float(t))
            pitch_rad = world.ownship(float(t)).pitch if att is None else att[1]
        else:
            pitch_rad = world.ownship(float(t)).pitch
        objects = world.objects_at(float(t))
        centres = objects.positions[ids[keep] - 1]  # object ids are 1..N in world order
        optical_from_world = (world.world_from_sensor(g.cam.name, float(t)) @ body_from_optical).inverse()
        p_opt = optical_from_world.apply(centres)
        true_px = g.camera.project(p_opt)
        visible = (p_opt[:, 2] > 0.3) & g.camera.in_image(true_px)
        radar_from_world = world.world_from_sensor(g.radar, float(t)).inverse()
        ranges = np.hypot(*radar_from_world.apply(centres)[:, :2].T)
        points = np.asarray(cloud.xyz, float)[keep]
        for method in methods:
            px = project_mmwave_points(points, g.camera, g.optical_from_radar, method, g.radar_height_m, pitch_rad)
            d = px - true_px
            for i in np.flatnonzero(visible & np.all(np.isfinite(d), axis=1)):
                rows.append({"method": method, "range_m": float(ranges[i]), "du_px": float(d[i, 0]),
                             "dv_px": float(d[i, 1])})
    return rows


def projection_table(rows: list[dict], bands=((0.0, 10.0), (10.0, 20.0), (20.0, 30.0))) -> dict:
    """``{method: {band: {n, median_v_px, p90_v_px, median_px, p90_px}}}`` of absolute vertical
    and total (Euclidean) pixel errors, per range band and ``all``."""
    out: dict = {}
    for method in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == method]
        table = {}
        for name, lo, hi in [(f"{lo:g}-{hi:g} m", lo, hi) for lo, hi in bands] + [("all", 0.0, np.inf)]:
            sel = [r for r in mine if lo <= r["range_m"] < hi]
            v = np.abs([r["dv_px"] for r in sel])
            tot = np.hypot([r["du_px"] for r in sel], [r["dv_px"] for r in sel])
            table[name] = {"n": len(sel),
                           "median_v_px": float(np.median(v)) if len(sel) else None,
                           "p90_v_px": float(np.percentile(v, 90)) if len(sel) else None,
                           "median_px": float(np.median(tot)) if len(sel) else None,
                           "p90_px": float(np.percentile(tot, 90)) if len(sel) else None}
        out[method] = table
    return out
