"""Input files of ``seawatch calibrate camera-lidar``: point correspondences and board views.

* :func:`read_correspondences`: 3-D lidar points and the pixels where the camera sees them, one
  pair per row, from CSV (header ``x_m,y_m,z_m,u_px,v_px``; lidar frame, metres; pixels of the
  raw, distorted image) or JSON (an array of objects with those five keys).
* :func:`read_board_views`: a folder of checkerboard images, each with the lidar's hits on the
  board in the same view: ``NAME.png`` (or ``.jpg``, ``.jpeg``, ``.bmp``, ``.tif``, ``.tiff``)
  beside ``NAME.csv`` (header ``x_m,y_m,z_m``) or ``NAME.npy`` (an ``N x 3`` array), lidar frame.

A malformed file raises :class:`CalibrationInputError` naming the file and the row (1 = the
first data row; the CSV line number too) and the column at fault; nothing is skipped silently.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

__all__ = ["BoardView", "CORRESPONDENCE_COLUMNS", "CalibrationInputError", "Correspondences",
           "IMAGE_SUFFIXES", "POINT_COLUMNS", "read_board_views", "read_correspondences", "read_points"]

CORRESPONDENCE_COLUMNS = ("x_m", "y_m", "z_m", "u_px", "v_px")
POINT_COLUMNS = ("x_m", "y_m", "z_m")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


class CalibrationInputError(ValueError):
    """A calibration input file that cannot be used; the message names the file and the row."""


@dataclass(frozen=True)
class Correspondences:
    """``points_m`` ``N x 3`` (lidar frame) seen at ``pixels`` ``N x 2`` (raw image)."""

    points_m: np.ndarray
    pixels: np.ndarray


@dataclass(frozen=True)
class BoardView:
    """One view of the board: the image (grey ``uint8``) and the lidar's board hits ``N x 3``."""

    name: str
    image: np.ndarray
    lidar_points_m: np.ndarray


def _number(path: Path, where: str, column: str, value: object) -> float:
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise CalibrationInputError(f"{path}: {where}: {column}: not a number ({value!r})") from None
    if not math.isfinite(number):
        raise CalibrationInputError(f"{path}: {where}: {column}: not finite ({value!r})")
    return number


def _csv_rows(path: Path, columns: tuple[str, ...]) -> list[list[float]]:
    """The rows of a CSV file with exactly ``columns`` in its header (any order)."""
    with path.open(newline="", encoding="utf-8") as handle:
        reader = csv.reader(handle)
        header = [h.strip() for h in next(reader, [])]
        if sorted(header) != sorted(columns):
            raise CalibrationInputError(f"{path}: line 1: expected the header {','.join(columns)}, "
                                        f"got {','.join(header) or 'an empty file'}")
        order = [header.index(c) for c in columns]
        rows = []
        for row_number, cells in enumerate(reader, start=1):
            if not cells or all(not c.strip() for c in cells):
                continue
            where = f"row {row_number} (line {reader.line_num})"
            if len(cells) != len(columns):
                raise CalibrationInputError(f"{path}: {where}: expected {len(columns)} values "
                                            f"({','.join(header)}), got {len(cells)}")
            rows.append([_number(path, where, columns[k], cells[i].strip()) for k, i in enumerate(order)])
    return rows


def _json_rows(path: Path, columns: tuple[str, ...]) -> list[list[float]]:
    """The rows of a JSON array of objects with the keys ``columns``."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise CalibrationInputError(f"{path}: line {exc.lineno}: not JSON: {exc.msg}") from None
    if not isinstance(data, list):
        raise CalibrationInputError(f"{path}: expected a JSON array of objects with the keys {', '.join(columns)}")
    rows = []
    for row_number, item in enumerate(data, start=1):
        where = f"row {row_number}"
        if not isinstance(item, dict):
            raise CalibrationInputError(f"{path}: {where}: expected an object with the keys {', '.join(columns)}")
        missing = [c for c in columns if c not in item]
        extra = sorted(set(item) - set(columns))
        if missing or extra:
            problem = f"missing {', '.join(missing)}" if missing else f"unknown keys {', '.join(extra)}"
            raise CalibrationInputError(f"{path}: {where}: {problem} (keys: {', '.join(columns)})")
        rows.append([_number(path, where, c, item[c]) for c in columns])
    return rows


def _rows(path: Path, columns: tuple[str, ...]) -> np.ndarray:
    path = Path(path)
    if not path.is_file():
        raise CalibrationInputError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        rows = _csv_rows(path, columns)
    elif suffix == ".json":
        rows = _json_rows(path, columns)
    else:
        raise CalibrationInputError(f"{path}: expected a .csv or .json file")
    return np.array(rows, float).reshape(-1, len(columns))


def read_correspondences(path: Path | str) -> Correspondences:
    """Lidar points and their pixels from a CSV or JSON file (module docstring)."""
    data = _rows(Path(path), CORRESPONDENCE_COLUMNS)
    return Correspondences(data[:, :3], data[:, 3:])


def read_points(path: Path | str) -> np.ndarray:
    """``N x 3`` lidar points (m) from a CSV file (header ``x_m,y_m,z_m``) or an ``.npy`` array."""
    path = Path(path)
    if path.suffix.lower() != ".npy":
        return _rows(path, POINT_COLUMNS)
    try:
        points = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise CalibrationInputError(f"{path}: not a NumPy array file: {exc}") from None
    if points.ndim != 2 or points.shape[1] != 3 or not np.issubdtype(points.dtype, np.number):
        raise CalibrationInputError(f"{path}: expected an N x 3 array of numbers, got {points.dtype} {points.shape}")
    bad = np.flatnonzero(~np.isfinite(points).all(axis=1))
    if bad.size:
        raise CalibrationInputError(f"{path}: row {bad[0] + 1}: not finite ({points[bad[0]].tolist()})")
    return points.astype(float)


def read_board_views(folder: Path | str) -> list[BoardView]:
    """Every image of ``folder`` with its lidar board points (module docstring), by name."""
    folder = Path(folder)
    if not folder.is_dir():
        raise CalibrationInputError(f"{folder}: no such folder")
    views = []
    for image_path in sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES):
        points_path = next((q for q in (image_path.with_suffix(".csv"), image_path.with_suffix(".npy"))
                            if q.is_file()), None)
        if points_path is None:
            raise CalibrationInputError(f"{image_path}: no lidar points beside it "
                                        f"({image_path.stem}.csv or {image_path.stem}.npy)")
        image = cv2.imread(str(image_path), cv2.IMREAD_GRAYSCALE)
        if image is None:
            raise CalibrationInputError(f"{image_path}: not a readable image")
        views.append(BoardView(image_path.stem, image, read_points(points_path)))
    if not views:
        raise CalibrationInputError(f"{folder}: no board image ({', '.join(IMAGE_SUFFIXES)})")
    return views
