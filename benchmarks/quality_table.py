"""The Fig. 6/7 trend of the WAM-V paper on a simulated frame: E, PSNR and SSIM against
salt-and-pepper intensity 0.02-0.2, before and after each denoiser (docs/image_quality.md).

Usage: ``python benchmarks/quality_table.py`` (prints the Markdown table; about a minute with BM3D,
which is skipped when the optional ``bm3d`` package is absent).
"""

from __future__ import annotations

import importlib.util

import cv2

from seawatch.camera.quality import (
    add_salt_pepper,
    denoise,
    no_reference_e,
    psnr,
    quality_index_e,
    ssim,
)
from seawatch.sim.camera import CameraSimulator
from seawatch.sim.presets import build_preset
from seawatch.sim.world import World


def main() -> None:
    world = World(build_preset("harbor", 1, conditions={"weather": "sunny", "sea_state": 2}))
    clean, _ = CameraSimulator(world, world.config.sensor("front")).render(5.0)
    clean = cv2.resize(clean, (320, 180), interpolation=cv2.INTER_AREA)
    methods = ["median", "nlmeans"] + (["bm3d"] if importlib.util.find_spec("bm3d") else [])
    head = "| noise | E | E no-ref | PSNR dB | SSIM | " + " | ".join(f"{m}: E / PSNR / SSIM" for m in methods) + " |"
    print(head)
    print("|" + "---|" * (5 + len(methods)))
    for amount in (0.02, 0.05, 0.1, 0.15, 0.2):
        noisy = add_salt_pepper(clean, amount, seed=0)
        cells = [f"{amount:g}", f"{quality_index_e(clean, noisy):.1f}", f"{no_reference_e(noisy):.1f}",
                 f"{psnr(clean, noisy):.2f}", f"{ssim(clean, noisy):.3f}"]
        for method in methods:
            out = denoise(noisy, method)
            cells.append(f"{quality_index_e(clean, out):.1f} / {psnr(clean, out):.2f} / {ssim(clean, out):.3f}")
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
