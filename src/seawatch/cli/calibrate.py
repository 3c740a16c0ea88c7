"""``seawatch calibrate intrinsics|homography|camera-lidar``: camera, radar-camera and
camera-lidar calibration.

* ``seawatch calibrate intrinsics IMAGES... --columns 9 --rows 6 --square-m 0.1 [--json]``;
* ``seawatch calibrate homography PAIRS.csv [--threshold-px 3] [--json]`` (CSV rows
  ``x_m, y_m, u_px, v_px``);
* ``seawatch calibrate camera-lidar --config CONFIG (--correspondences FILE | --board DIR)
  [--camera NAME] [--lidar NAME] [--solve lidar|camera] [--write-config OUT.yaml] [--json]``:
  the solvers of :mod:`seawatch.calibration.camera_lidar`, the input files of
  :mod:`seawatch.calibration.files`, the result as a config mount
  (:mod:`seawatch.calibration.mounts`).
"""

from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import Any

import typer

from seawatch.cli._format import JSON_OPTION, fail, print_json, say

__all__ = ["calibrate_app"]

calibrate_app = typer.Typer(help="Camera, camera-lidar and radar-camera calibration.", no_args_is_help=True)


@calibrate_app.command("intrinsics")
def calibrate_intrinsics_cmd(
    images: list[Path] = typer.Argument(..., exists=True),
    columns: int = typer.Option(9, help="inner corners along the board's width"),
    rows: int = typer.Option(6, help="inner corners along the board's height"),
    square_m: float = typer.Option(0.1, help="square size, m"),
    json_out: bool = JSON_OPTION,
) -> None:
    """Camera intrinsics and distortion from checkerboard images.

    JSON keys: width, height, fx, fy, cx, cy, distortion, rms_reprojection_px, views_used, views
    """
    import cv2

    from seawatch.calibration import calibrate_intrinsics

    imgs = []
    for p in images:
        img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        if img is None:
            fail(f"error: {p}: not a readable image")
        imgs.append(img)
    try:
        res = calibrate_intrinsics(imgs, columns, rows, square_m)
    except ValueError as exc:
        fail(f"error: {exc}")
    c = res.camera
    out = {"width": c.width, "height": c.height, "fx": c.fx, "fy": c.fy, "cx": c.cx, "cy": c.cy,
           "distortion": c.distortion.tolist(), "rms_reprojection_px": res.rms_reprojection_px,
           "views_used": len(res.used_views), "views": len(imgs)}
    if json_out:
        print_json(out, indent=2)
    else:
        typer.echo("\n".join(f"{k}: {v}" for k, v in out.items()))


@calibrate_app.command("homography")
def calibrate_homography_cmd(
    pairs: Path = typer.Argument(..., exists=True, help="CSV: x_m, y_m, u_px, v_px per row"),
    threshold_px: float = typer.Option(3.0, help="RANSAC inlier threshold, px"),
    as_json: bool = JSON_OPTION,
) -> None:
    """World-plane -> image homography from correspondences (RANSAC), with its error.

    JSON keys: homography, inliers, pairs, rms_reprojection_px
    """
    import numpy as np

    from seawatch.calibration import solve_homography_ransac

    try:
        data = np.loadtxt(pairs, delimiter=",", ndmin=2)
    except ValueError as exc:
        fail(f"error: {pairs}: {exc}")
    if data.shape[1] != 4:
        fail(f"error: {pairs}: expected 4 columns x_m, y_m, u_px, v_px, got {data.shape[1]}")
    try:
        fit = solve_homography_ransac(data[:, :2], data[:, 2:], threshold_px)
    except ValueError as exc:
        fail(f"error: {exc}")
    out = {"homography": fit.homography.tolist(), "inliers": int(fit.inliers.sum()), "pairs": len(data),
           "rms_reprojection_px": fit.rms_reprojection_px}
    if as_json:
        print_json(out)
    else:
        typer.echo("\n".join(f"{k}: {v}" for k, v in out.items()))


# -- camera-lidar ------------------------------------------------------------------------------


def _stats(values: Any) -> dict[str, Any]:
    """Median, max and RMS of ``values`` and their count (``None`` for none)."""
    import numpy as np

    v = np.abs(np.asarray(values, float).ravel())
    if not v.size:
        return {"median": None, "max": None, "rms": None, "n": 0}
    return {"median": float(np.median(v)), "max": float(v.max()), "rms": float(np.sqrt(np.mean(v**2))),
            "n": int(v.size)}


def _sensors(config, camera: str | None, lidar: str | None):
    """The camera's and the lidar's config (named, or the first of their type); exit 2 when absent."""
    def pick(name: str | None, kind: str, flag: str):
        found = [s for s in config.sensors if s.type == kind and (name is None or s.name == name)]
        if not found:
            have = ", ".join(s.name for s in config.sensors if s.type == kind) or "none"
            fail(f"{flag}: the config has no {kind} {name or ''} (its {kind}s: {have})".replace("  ", " "))
        return found[0]

    return pick(camera, "camera", "--camera"), pick(lidar, "lidar", "--lidar")


def _from_correspondences(path: Path, camera, threshold_px: float) -> tuple[Any, dict[str, Any]]:
    from seawatch.calibration.camera_lidar import camera_lidar_from_correspondences
    from seawatch.calibration.files import read_correspondences

    pairs = read_correspondences(path)
    fit = camera_lidar_from_correspondences(camera, pairs.points_m, pairs.pixels, threshold_px)
    return fit.optical_from_lidar, {"method": "correspondences", "pairs": len(fit.errors_px),
                                    "inliers": int(fit.inliers.sum()),
                                    "reprojection_px": _stats(fit.errors_px[fit.inliers]),
                                    "reprojection_px_all_pairs": _stats(fit.errors_px)}


def _from_board(folder: Path, camera, board: tuple[int, int, float], plane_threshold_m: float):
    """PnP per view where the board is found, then :func:`calibrate_camera_lidar`."""
    import numpy as np

    from seawatch.calibration import (
        board_object_points,
        board_pose_pnp,
        calibrate_camera_lidar,
        find_board_corners,
    )
    from seawatch.calibration.files import CalibrationInputError, read_board_views

    columns, rows, square_m = board
    poses, clouds, corner_errors, skipped = [], [], [], {}
    for view in read_board_views(folder):
        if view.image.shape != (camera.height, camera.width):
            raise CalibrationInputError(f"{folder / view.name}: image {view.image.shape[1]}x{view.image.shape[0]}, "
                                        f"the camera's is {camera.width}x{camera.height}")
        corners = find_board_corners(view.image, columns, rows)
        if corners is None or len(view.lidar_points_m) < 10:
            skipped[view.name] = "board not found" if corners is None else "fewer than 10 lidar points"
            continue
        pose, _ = board_pose_pnp(camera, corners, columns, rows, square_m)
        projected = camera.project(pose.apply(board_object_points(columns, rows, square_m)))
        corner_errors.append(np.linalg.norm(projected - corners, axis=1))
        poses.append(pose)
        clouds.append(view.lidar_points_m)
    result = calibrate_camera_lidar(poses, clouds, plane_threshold_m)
    return result.optical_from_lidar, {
        "method": "board", "views_used": len(poses), "views_skipped": skipped,
        "reprojection_px": _stats(np.concatenate(corner_errors)),
        "point_to_plane_m": _stats(result.residuals_m),
        "point_to_plane_px": _stats(result.residuals_m * camera.fx / result.depths_m)}


def _transform_json(tf) -> dict[str, list[float]]:
    """Translation and quaternion (no Euler angles: an optical frame's are at gimbal lock)."""
    return {"translation_m": tf.translation.tolist(), "quaternion_xyzw": tf.quaternion_xyzw().tolist()}


def _print_camera_lidar(doc: dict[str, Any]) -> None:
    px = doc["reprojection_px"]
    what = "board corners (PnP)" if doc["method"] == "board" else f"{doc['inliers']} of {doc['pairs']} pairs"
    say(f"{doc['camera']} <- {doc['lidar']} from {doc['method']}: reprojection {px['median']:.3f} px median, "
        f"{px['max']:.3f} px max over {what}")
    if doc["method"] == "board":
        plane = doc["point_to_plane_m"]
        say(f"{doc['views_used']} views used; lidar point-to-plane {plane['median'] * 100:.2f} cm median, "
            f"{plane['max'] * 100:.2f} cm max" + "".join(f"; {k}: {v}" for k, v in doc["views_skipped"].items()))
    t = doc["optical_from_lidar"]
    say(f"T_optical_lidar: translation {[round(v, 4) for v in t['translation_m']]} m, "
        f"quaternion xyzw {[round(v, 6) for v in t['quaternion_xyzw']]}")
    say(f"# {doc['solved']}'s mount in the config's form ({doc['reference']}'s mount in {doc['config']} is the "
        "reference):")
    typer.echo(doc["yaml"].rstrip())
    if doc["written"]:
        say(f"wrote {doc['written']}")



def _camera_lidar(config: str, camera: str | None, lidar: str | None, solver, solve: str,
                  write_config: Path | None) -> dict[str, Any]:
    """Load the config, run ``solver(camera model)``, express the result as the solved sensor's
    mount (and write the config copy): the command's document."""
    import numpy as np

    from seawatch.calibration.files import CalibrationInputError
    from seawatch.calibration.mounts import config_with_mount, mount_yaml, solved_mount
    from seawatch.config import ConfigError, load_config
    from seawatch.geometry import PinholeCamera

    try:
        cfg = load_config(config)
    except ConfigError as exc:
        fail(f"invalid config\n{exc}")
    cam_cfg, lidar_cfg = _sensors(cfg, camera, lidar)
    model = PinholeCamera(cam_cfg.width, cam_cfg.height, cam_cfg.fx, cam_cfg.fy, cam_cfg.cx, cam_cfg.cy,
                          np.asarray(cam_cfg.distortion or [0.0] * 5, float))
    try:
        tf, found = solver(model)
    except CalibrationInputError as exc:
        fail(str(exc))
    except ValueError as exc:  # valid files that do not determine the extrinsics
        fail(str(exc), code=1)
    sensor, mount = solved_mount(cfg, cam_cfg.name, lidar_cfg.name, tf, solve)  # type: ignore[arg-type]
    if write_config is not None:
        try:
            write_config.write_text(config_with_mount(config, sensor, mount), encoding="utf-8")
        except (ConfigError, ValueError, OSError) as exc:
            fail(f"--write-config {write_config}: {exc}")
    return {**found, "config": config, "camera": cam_cfg.name, "lidar": lidar_cfg.name, "solved": sensor,
            "reference": lidar_cfg.name if sensor == cam_cfg.name else cam_cfg.name,
            "optical_from_lidar": _transform_json(tf), "mount": {"sensor": sensor, **mount.model_dump()},
            "yaml": mount_yaml(sensor, mount), "written": None if write_config is None else str(write_config)}


@calibrate_app.command("camera-lidar")
def calibrate_camera_lidar_cmd(
    config: str = typer.Option(..., "--config", help="platform config (preset or YAML file): the camera's "
                               "intrinsics and the reference mount"),
    correspondences: Path | None = typer.Option(None, "--correspondences", help="CSV or JSON of lidar points "
                                                "and pixels (see above)"),
    board: Path | None = typer.Option(None, "--board", help="folder of board images with lidar points (see above)"),
    camera: str | None = typer.Option(None, "--camera", help="camera sensor (default: the config's first)"),
    lidar: str | None = typer.Option(None, "--lidar", help="lidar sensor (default: the config's first)"),
    solve: str = typer.Option("lidar", "--solve", help="the sensor whose mount is solved: lidar or camera"),
    columns: int = typer.Option(9, help="--board: inner corners along the board's width"),
    rows: int = typer.Option(6, help="--board: inner corners along the board's height"),
    square_m: float = typer.Option(0.1, help="--board: square size, m"),
    threshold_px: float = typer.Option(3.0, help="--correspondences: RANSAC inlier threshold, px"),
    plane_threshold_m: float = typer.Option(0.03, help="--board: RANSAC distance of the lidar board plane, m"),
    write_config: Path | None = typer.Option(None, "--write-config", help="write a copy of the config with "
                                             "the solved mount here"),
    as_json: bool = JSON_OPTION,
) -> None:
    """Camera-lidar extrinsics from point correspondences or board views, as a config mount.

    --correspondences FILE: one lidar point and the pixel where the camera
    sees it per row; CSV with the header x_m,y_m,z_m,u_px,v_px, or JSON, an
    array of objects with those keys (lidar frame, metres; pixels of the
    raw, distorted image). Solved by PnP (RANSAC, then Levenberg-Marquardt)
    in the config camera's intrinsics; reprojection error over the inliers.

    --board DIR: NAME.png (or .jpg ...) checkerboard images, each beside
    NAME.csv (x_m,y_m,z_m) or NAME.npy (N x 3) holding the lidar's hits on
    the board in that view (lidar frame; at least 3 views with the board
    tilted differently). Board plane from PnP and from the lidar, joint
    point-to-plane fit; the reprojection error is that of the board corners.

    The result moves one sensor's mount (--solve lidar: the camera's mount
    is the reference; camera: the lidar's is), printed as the YAML of its
    config entry; --write-config writes a copy of the config with it.

    JSON keys: method, config, camera, lidar, solved, reference,
    optical_from_lidar, reprojection_px (median, max, rms, n), mount, yaml,
    written; correspondences: pairs, inliers; board: views_used,
    views_skipped, point_to_plane_m, point_to_plane_px
    """
    if correspondences is not None and board is None:
        solver = partial(_from_correspondences, correspondences, threshold_px=threshold_px)
    elif board is not None and correspondences is None:
        solver = partial(_from_board, board, board=(columns, rows, square_m), plane_threshold_m=plane_threshold_m)
    else:
        fail("calibrate camera-lidar: give one of --correspondences FILE or --board DIR")
    if solve not in ("lidar", "camera"):
        fail(f"--solve: expected lidar or camera, got {solve!r}")
    doc = _camera_lidar(config, camera, lidar, solver, solve, write_config)
    if as_json:
        print_json(doc)
    else:
        _print_camera_lidar(doc)
