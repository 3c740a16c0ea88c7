"""CLI sub-apps of the point-cloud and calibration issue (mounted by ``seawatch.cli``):

* ``pointcloud_eval_app``: ``seawatch eval pointcloud --bag FILE --sensor lidar|radar [--json]
  [--chart]`` -- precision, recall and centroid RMSE per range band;
* ``calibrate_app``: ``seawatch calibrate intrinsics IMAGES... --columns 9 --rows 6
  --square-m 0.1 [--json]`` and ``seawatch calibrate homography PAIRS.csv [--threshold-px 3]``
  (CSV rows ``x_m, y_m, u_px, v_px``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

__all__ = ["pointcloud_eval_app", "calibrate_app"]

pointcloud_eval_app = typer.Typer(help="Evaluate point-cloud obstacles against ground truth.")
calibrate_app = typer.Typer(help="Camera, camera-lidar and radar-camera calibration.")


def _clean(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    return value


def _fmt(x) -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.2f}"


def print_report(report: dict, console: Console | None = None) -> None:
    console = console or Console()
    table = Table(title=f"{report['sensor']} obstacles ({report['frames']} frames, "
                        f"chart masking {'on' if report['chart_masking'] else 'off'})")
    for col in ("range band (m)", "TP", "FP", "FN", "land FP", "precision", "recall", "RMSE (m)"):
        table.add_column(col)
    for band, m in report["bands"].items():
        table.add_row(band, str(m["tp"]), str(m["fp"]), str(m["fn"]), str(m["land_fp"]),
                      _fmt(m["precision"]), _fmt(m["recall"]), _fmt(m["centroid_rmse_m"]))
    console.print(table)


@pointcloud_eval_app.command("pointcloud")
def eval_pointcloud(
    bag: Path = typer.Option(..., "--bag", exists=True, help="a bag recorded by seawatch simulate"),
    sensor: str = typer.Option("lidar", "--sensor", help="lidar or radar (a sensor name)"),
    json_out: bool = typer.Option(False, "--json", help="emit JSON instead of a table"),
    chart: bool = typer.Option(False, "--chart", help="mask the scenario's charted land"),
) -> None:
    """Precision, recall and centroid RMSE of cluster obstacles per range band."""
    from seawatch.eval.pointcloud import bag_frames, evaluate_sensor
    from seawatch.io.bag import config_from_bag, scenario_from_bag
    from seawatch.sim.world import World

    try:
        world = World(scenario_from_bag(bag), config_from_bag(bag))
        world.config.sensor(sensor)
    except (ValueError, KeyError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    report = evaluate_sensor(bag_frames(bag, sensor), world, sensor, chart=chart)
    if json_out:
        typer.echo(json.dumps(_clean(report), indent=2))
    else:
        print_report(report)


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
            typer.echo(f"error: {p}: not a readable image", err=True)
            raise typer.Exit(2)
        imgs.append(img)
    try:
        res = calibrate_intrinsics(imgs, columns, rows, square_m)
    except ValueError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    c = res.camera
    out = {"width": c.width, "height": c.height, "fx": c.fx, "fy": c.fy, "cx": c.cx, "cy": c.cy,
           "distortion": c.distortion.tolist(), "rms_reprojection_px": res.rms_reprojection_px,
           "views_used": len(res.used_views), "views": len(imgs)}
    typer.echo(json.dumps(out, indent=2) if json_out else
               "\n".join(f"{k}: {v}" for k, v in out.items()))


@calibrate_app.command("homography")
def calibrate_homography_cmd(
    pairs: Path = typer.Argument(..., exists=True, help="CSV: x_m, y_m, u_px, v_px per row"),
    threshold_px: float = typer.Option(3.0, help="RANSAC inlier threshold, px"),
) -> None:
    """World-plane -> image homography from correspondences (RANSAC), with its error."""
    from seawatch.calibration import solve_homography_ransac

    data = np.loadtxt(pairs, delimiter=",", ndmin=2)
    if data.shape[1] != 4:
        typer.echo("error: expected 4 columns x_m, y_m, u_px, v_px", err=True)
        raise typer.Exit(2)
    try:
        fit = solve_homography_ransac(data[:, :2], data[:, 2:], threshold_px)
    except ValueError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    typer.echo(json.dumps({"homography": fit.homography.tolist(),
                           "inliers": int(fit.inliers.sum()), "pairs": len(data),
                           "rms_reprojection_px": fit.rms_reprojection_px}, indent=2))
