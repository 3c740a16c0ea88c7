"""Water-reflection removal against the simulator's reflection mask (docs/image_quality.md).

For simulated `gate` and `harbor` frames (seed 1, sunny, sea state 1, t = 2, 4, 6, 8 s) this
prints the pixel precision and recall of the removed pixels against the rendered reflection mask,
and the false detections of the classical detector (boxes with IoU < 0.3 to every true object
box) before and after removal. Usage: ``python benchmarks/reflection_table.py``.
"""

from __future__ import annotations

import numpy as np

from seawatch.camera.detect import ClassicalDetector
from seawatch.camera.reflection import mask_scores, remove_reflections
from seawatch.geometry.boxes import box_iou
from seawatch.geometry.horizon import HorizonLine
from seawatch.sim.camera import CameraSimulator
from seawatch.sim.presets import build_preset
from seawatch.sim.world import World


def false_detections(boxes, truth_boxes) -> int:
    return sum(1 for b in boxes if all(box_iou(b.box, t) < 0.3 for t in truth_boxes))


def main() -> None:
    detector = ClassicalDetector()
    print("| preset | frames | true refl. px | removed px | precision | recall | false det. before | after |")
    print("|---|---|---|---|---|---|---|---|")
    for preset in ("gate", "harbor"):
        world = World(build_preset(preset, 1, conditions={"weather": "sunny", "sea_state": 1}))
        cam = CameraSimulator(world, world.config.sensor("front"), masks=True)
        tp = pred = true = before = after = 0
        times = (2.0, 4.0, 6.0, 8.0)
        for t in times:
            image, truth = cam.render(t)
            line = truth["horizon"]["line"]
            horizon = HorizonLine(line["theta"], line["rho"])
            result = remove_reflections(image, horizon)
            scores = mask_scores(result.mask, truth["masks"]["reflection"])
            tp, pred, true = tp + scores["tp"], pred + scores["predicted"], true + scores["true"]
            truth_boxes = [np.asarray(o["box"]) for o in truth["objects"]]
            before += false_detections(detector(image, horizon), truth_boxes)
            after += false_detections(detector(result.image, horizon), truth_boxes)
        precision = tp / pred if pred else float("nan")
        recall = tp / true if true else float("nan")
        print(f"| {preset} | {len(times)} | {true} | {pred} | {precision:.2f} | {recall:.2f} | {before} | {after} |")


if __name__ == "__main__":
    main()
