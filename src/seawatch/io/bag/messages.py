"""What the bag reader yields besides the core messages: ground truth and undecoded frames."""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Any

import numpy as np

from seawatch.io import rosmsgs
from seawatch.types import CameraFrame

__all__ = ["Truth", "TruthMask", "UndecodedFrame", "image_header_ok"]


@dataclass(frozen=True, eq=False)
class Truth:
    """Ground truth of one simulated sample (``sensor`` ``"world"`` for the world state).

    ``data`` is the JSON the simulator produced; ``topic`` tells a radar sweep's truth
    (``/truth/radar``) from its derived cloud's (``/truth/radar/points``).
    """

    stamp_ns: int
    sensor: str
    data: dict[str, Any]
    topic: str = ""
    kind = "truth"


@dataclass(frozen=True, eq=False)
class TruthMask:
    """A ground-truth image mask (``name`` ``None`` when the simulator gave a single mask)."""

    stamp_ns: int
    sensor: str
    name: str | None
    mask: np.ndarray
    kind = "truth_mask"


@dataclass(frozen=True, eq=False)
class UndecodedFrame:
    """A camera frame read but not decoded (``BagReader(decode_images=...)``).

    ``decode()`` gives the :class:`CameraFrame` the reader would have yielded (same pixels);
    it raises ``ValueError`` for data that does not decode.
    """

    stamp_ns: int
    sensor: str
    frame_id: str
    msg: Any
    msgtype: str
    kind = "camera_frame"

    def decode(self) -> CameraFrame:
        image, encoding = rosmsgs.image_from_ros(self.msg, self.msgtype)
        return CameraFrame(self.stamp_ns, self.sensor, self.frame_id, image, encoding)


def image_header_ok(msg, msgtype: str) -> bool:
    """Whether a ``CompressedImage`` has a readable image header (Pillow reads only the header)."""
    if not msgtype.endswith("CompressedImage"):
        return True  # raw images: checked by their size when decoded
    from PIL import Image, UnidentifiedImageError

    data = bytes(memoryview(msg.data))
    if not data:
        return False
    try:
        with Image.open(io.BytesIO(data)) as image:
            return image.size[0] > 0 and image.size[1] > 0
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError):
        return False
