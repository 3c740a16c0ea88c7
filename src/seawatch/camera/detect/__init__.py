"""Object detection on the water: the detector interface, a classical colour/saliency detector,
and the WAM-V paper's sea-sky false-positive elimination (section III.E, eq. 32).

Learned detectors plug in by following :class:`Detector` (``detector(image) -> list[BoxDetection]``).
Monocular range and bearing of the boxes: :mod:`seawatch.camera.ranging`; optical-flow
obstacles: :mod:`seawatch.camera.flow`; reactive sector scores of the ranged detections:
:mod:`seawatch.planning.sectors`. Box IoU: :func:`seawatch.geometry.boxes.box_iou`.
"""

from seawatch.camera.detect.base import (
    DETECTOR_LABELS,
    BoxDetection,
    Detector,
    sea_sky_filter,
    self_mask_image,
)
from seawatch.camera.detect.classical import ClassicalDetector
from seawatch.camera.detect.colour import classify_colour, post_colour_vote

__all__ = [
    "DETECTOR_LABELS",
    "BoxDetection",
    "ClassicalDetector",
    "Detector",
    "classify_colour",
    "post_colour_vote",
    "sea_sky_filter",
    "self_mask_image",
]
