"""Make the simulated-camera pictures of docs/img/sim/ (run from the repository root).

    .venv/bin/python docs/img/sim/make_pictures.py [--out docs/img/sim]

* ``camera_<preset>.png``: the ``front`` camera of every scenario preset, seed 1, t = 5 s
  (full resolution; halved to 960 px wide when the PNG would exceed 1.5 MB).
* ``realism_side_by_side.png``: the real USV frames of ``shared/data/realism/`` (left) each next
  to a simulated frame (right; its middle 4:3, resized to 512 x 384): harbor and open-sea views
  under weather like the real frame's.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from seawatch.sim.camera import CameraSimulator
from seawatch.sim.presets import build_preset, preset_names
from seawatch.sim.world import World

MAX_BYTES = 1_500_000
REAL_DIR_CANDIDATES = (Path("shared/data/realism"), Path("/work/shared/data/realism"))


def render(preset: str, seed: int = 1, t: float = 5.0, **overrides) -> tuple[np.ndarray, dict]:
    """The front camera of a preset at time t (RGB) and its truth."""
    world = World(build_preset(preset, seed, **overrides))
    camera = next(s for s in world.config.sensors if s.type == "camera")
    return CameraSimulator(world, camera).render(t)


def write_png(path: Path, rgb: np.ndarray) -> None:
    bgr = np.ascontiguousarray(rgb[..., ::-1])
    ok, data = cv2.imencode(".png", bgr, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    if ok and len(data) > MAX_BYTES:
        h, w = bgr.shape[:2]
        bgr = cv2.resize(bgr, (960, round(h * 960 / w)), interpolation=cv2.INTER_AREA)
        ok, data = cv2.imencode(".png", bgr, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    if not ok:
        raise RuntimeError(f"PNG encoding failed for {path}")
    path.write_bytes(data.tobytes())


def side_by_side(real_dir: Path) -> np.ndarray:
    """Rows of [real frame | simulated frame], 512 x 384 each, with a label strip."""
    sims = [
        ("harbor", dict(conditions={"sea_state": 1, "weather": "cloudy"}), 8.0),
        ("harbor", dict(conditions={"sea_state": 1, "weather": "fog", "fog_visibility_m": 2500.0}), 14.0),
        ("open-sea", dict(conditions={"sea_state": 3, "weather": "sunny"}), 5.0),
        ("harbor", dict(conditions={"sea_state": 3, "weather": "cloudy"}), 20.0),
        ("open-sea", dict(conditions={"sea_state": 2, "weather": "sunny", "sun_azimuth_deg": 30.0}), 30.0),
    ]
    reals = sorted(real_dir.glob("*.jpg"))[:5]
    rows = []
    for real_path, (preset, overrides, t) in zip(reals, sims, strict=False):
        real = cv2.imread(str(real_path))[..., ::-1]
        real = cv2.resize(real, (512, 384), interpolation=cv2.INTER_AREA)
        sim, _ = render(preset, 1, t, **overrides)
        h, w = sim.shape[:2]
        cw = min(w, round(h * 4 / 3))  # the real frames are 4:3: crop the middle, do not squash
        sim = cv2.resize(sim[:, (w - cw) // 2:(w - cw) // 2 + cw], (512, 384), interpolation=cv2.INTER_AREA)
        row = np.concatenate([real, np.full((384, 8, 3), 255, np.uint8), sim], axis=1)
        label = np.full((22, row.shape[1], 3), 255, np.uint8)
        cv2.putText(label, f"real: {real_path.name}", (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1,
                    cv2.LINE_AA)
        cv2.putText(label, f"sim: {preset} t={t:g}s {overrides['conditions']}", (526, 16),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
        rows.append(np.concatenate([label, row], axis=0))
    return np.concatenate(rows, axis=0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent)
    parser.add_argument("--only", nargs="*", help="preset names (default: all) or 'realism'")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    wanted = args.only or [*preset_names(), "realism"]
    for name in preset_names():
        if name in wanted:
            image, _ = render(name)
            write_png(args.out / f"camera_{name}.png", image)
            print("wrote", args.out / f"camera_{name}.png")
    if "realism" in wanted:
        real_dir = next((d for d in REAL_DIR_CANDIDATES if d.is_dir()), None)
        if real_dir is None:
            print("no real frames found; skipping realism_side_by_side.png")
        else:
            write_png(args.out / "realism_side_by_side.png", side_by_side(real_dir))
            print("wrote", args.out / "realism_side_by_side.png")


if __name__ == "__main__":
    main()
