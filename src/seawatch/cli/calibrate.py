"""``seawatch calibrate intrinsics|homography``: camera and radar-camera calibration.

* ``seawatch calibrate intrinsics IMAGES... --columns 9 --rows 6 --square-m 0.1 [--json]``;
* ``seawatch calibrate homography PAIRS.csv [--threshold-px 3]`` (CSV rows
  ``x_m, y_m, u_px, v_px``).
"""

from __future__ import annotations

from pathlib import Path

import typer

from seawatch.cli._format import fail, print_json

__all__ = ["calibrate_app"]

calibrate_app = typer.Typer(help="Camera, camera-lidar and radar-camera calibration.")


@calibrate_app.command("intrinsics")
def calibrate_intrinsics_cmd(
    images: list[Path] = typer.Argument(..., exists=True),
    columns: int = typer.Option(9, help="inner corners along the board's width"),
    rows: int = typer.Option(6, help="inner corners along the board's height"),
    square_m: float = typer.Option(0.1, help="square size, m"),
    json_out: bool = typer.Option(False, "--json"),
) -> None:
    """Camera intrinsics and distortion from checkerboard images."""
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
) -> None:
    """World-plane -> image homography from correspondences (RANSAC), with its error."""
    import numpy as np

    from seawatch.calibration import solve_homography_ransac

    data = np.loadtxt(pairs, delimiter=",", ndmin=2)
    if data.shape[1] != 4:
        fail("error: expected 4 columns x_m, y_m, u_px, v_px")
    try:
        fit = solve_homography_ransac(data[:, :2], data[:, 2:], threshold_px)
    except ValueError as exc:
        fail(f"error: {exc}")
    print_json({"homography": fit.homography.tolist(), "inliers": int(fit.inliers.sum()), "pairs": len(data),
                "rms_reprojection_px": fit.rms_reprojection_px}, indent=2)
