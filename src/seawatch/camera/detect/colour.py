"""Colour rules of the camera detectors: the name of an object's colour from its pixels.

* :func:`classify_colour`: the classical detector's rule, on CIE Lab pixels with thresholds
  relative to the local water (fog and rain grey the water and desaturate the objects), six
  colours (red, yellow, green, blue, white, black) and the vote fractions.
* :func:`post_colour_vote`: a plain RGB vote red / green / white over the pixels of a gate
  post's window (the closed-loop missions, :mod:`seawatch.pipeline.closed_loop`, count it on
  the window a confirmed lidar track projects to, 0.2-1.5 m above the water).
"""

from __future__ import annotations

import numpy as np

__all__ = ["classify_colour", "post_colour_vote"]


def classify_colour(lab: np.ndarray, water_l: float, water_ab=None) -> tuple[str | None, dict[str, float]]:
    """Colour name of ``N x 3`` Lab pixels (L 0..100, a, b signed), and the vote fractions.

    Thresholds are relative to the local water (``water_l``, and its ``(a, b)`` ``water_ab``
    when given), so that fog and rain, which grey the water and desaturate and brighten or
    darken every object, keep the colours apart. Chromatic votes need chroma above
    ``max(10, water chroma + 8)`` (18 without ``water_ab``): red hue in [-30, 40) deg (and L <
    75), yellow [70, 115) (and L > 30, not olive; fog turns it towards green), green
    [120, 200), blue [230, 320) (orange and brown fall between and vote nothing); achromatic
    pixels (chroma < 14) vote white when 8 L-units brighter than the water, black when 15
    darker and below L 35. A colour needs 15 % of the votes; black wins only when no other
    colour has 10 % (a buoy's shaded underside votes black; a black buoy's highlights are fewer).
    """
    if len(lab) == 0:
        return None, {}
    l_, a, b = lab[:, 0], lab[:, 1], lab[:, 2]
    chroma = np.hypot(a, b)
    hue = np.degrees(np.arctan2(b, a)) % 360.0
    water_chroma = 10.0 if water_ab is None else float(np.hypot(*water_ab))
    chromatic = chroma > max(10.0, water_chroma + 8.0)
    votes = {
        "red": chromatic & ((hue >= 330) | (hue < 40)) & (l_ < 75),
        "yellow": chromatic & (hue >= 70) & (hue < 115) & (l_ > 30.0),
        "green": chromatic & (hue >= 120) & (hue < 200),
        "blue": chromatic & (hue >= 230) & (hue < 320),
        "white": (chroma < 14.0) & (l_ > water_l + 8.0),
        "black": (chroma < 14.0) & (l_ < min(water_l - 15.0, 35.0)),
    }
    fractions = {k: float(np.mean(v)) for k, v in votes.items()}
    # the shaded underside of any buoy votes black: black wins only when no other colour has
    # a vote of its own (>= 0.15)
    coloured = {k: v for k, v in fractions.items() if k != "black"}
    best = max(coloured, key=coloured.__getitem__)
    if coloured[best] >= 0.15 or (coloured[best] >= 0.1 and fractions["black"] >= 0.15):
        return best, fractions
    return ("black" if fractions["black"] >= 0.15 else None), fractions


def post_colour_vote(pixels: np.ndarray) -> str | None:
    """``red``/``green``/``white`` or None from RGB pixels ``(k, 3)`` uint8 of a post window.

    Each pixel votes red (``r > 70`` and ``r > 1.8 g``, ``r > 1.8 b``), green (``g > 50`` and
    ``g > 1.4 r``, ``g > 1.1 b``) or white (every channel above 170, spread below 40); the
    colour with the most votes wins when it has at least two.
    """
    p = np.asarray(pixels, float).reshape(-1, 3)
    if len(p) == 0:
        return None
    r, g, b = p[:, 0], p[:, 1], p[:, 2]
    red = np.count_nonzero((r > 70) & (r > 1.8 * g) & (r > 1.8 * b))
    green = np.count_nonzero((g > 50) & (g > 1.4 * r) & (g > 1.1 * b))
    white = np.count_nonzero((np.minimum(np.minimum(r, g), b) > 170) & (np.ptp(p, axis=1) < 40))
    counts = {"red": red, "green": green, "white": white}
    best = max(counts, key=counts.__getitem__)
    return best if counts[best] >= 2 else None
