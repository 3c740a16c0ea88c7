"""Box IoU: one vectorised function, both call styles, the same bits as the scalar formula."""

from __future__ import annotations

import numpy as np

from seawatch.geometry.boxes import box_iou


def _scalar_reference(a, b) -> float:
    iw = min(a[2], b[2]) - max(a[0], b[0])
    ih = min(a[3], b[3]) - max(a[1], b[1])
    if iw <= 0 or ih <= 0:
        return 0.0
    inter = iw * ih
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return float(inter / union) if union > 0 else 0.0


def test_two_boxes_give_a_float_and_rows_give_a_matrix():
    assert box_iou((0, 0, 2, 2), [1, 1, 3, 3]) == 1 / 7 and isinstance(box_iou((0, 0, 2, 2), (0, 0, 2, 2)), float)
    assert box_iou((0, 0, 1, 1), (2, 2, 3, 3)) == 0.0 and box_iou((0, 0, 0, 0), (0, 0, 0, 0)) == 0.0
    m = box_iou([[0, 0, 2, 2]], [[1, 1, 3, 3], [0, 0, 2, 2], [5, 5, 6, 6]])
    assert m.shape == (1, 3) and np.allclose(m, [[1 / 7, 1.0, 0.0]])
    assert box_iou((0, 0, 2, 2), [[0, 0, 2, 2], [0, 0, 1, 1]]).shape == (1, 2)
    assert box_iou(np.zeros((0, 4)), [[0, 0, 1, 1]]).shape == (0, 1)


def test_same_bits_as_the_scalar_formula():
    rng = np.random.default_rng(1)
    lo = rng.uniform(0, 600, (300, 2))
    boxes = np.hstack([lo, lo + rng.uniform(0, 80, (300, 2))])
    boxes[::7] = np.round(boxes[::7])  # integer corners too
    a, b = [tuple(float(x) for x in r) for r in boxes[:150]], [list(r) for r in boxes[150:].tolist()]
    matrix = box_iou(a, b)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            assert box_iou(x, y) == matrix[i, j] == _scalar_reference(x, y)
