"""Track state inside a tracker (:class:`TrackState`), the snapshot a tracker hands to
track fusion (:class:`SensorTrack`) and the :class:`seawatch.types.Track` message.

A track of a ranging sensor carries an oriented box: the extents ``(length, width, height)``
(m) and the yaw of the length axis in the tracking frame (ENU: counter-clockwise from east,
in ``[-pi/2, pi/2)``: a box has no bow), from the newest :data:`BOX_WINDOW` detections that
carried a size (:func:`box_estimate`). A track that never had one (a camera's) has none.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from seawatch.types import Track

__all__ = ["BOX_WINDOW", "SensorTrack", "TrackState", "best_label", "box_estimate", "oriented_box",
           "to_track_message"]

FloatArray = NDArray[np.float64]

#: boxes a track keeps: its extents are the largest of its newest ``BOX_WINDOW`` (1 s of a 10 Hz
#: lidar). The largest, because a partial view (the far side hidden, the lower rings cut as
#: water) only ever shortens a box; the newest only, so that one cluster merged with a
#: neighbour or with spray does not inflate the box for the rest of the track's life.
BOX_WINDOW = 10


def best_label(label_best: Mapping[str, float]) -> tuple[str, float]:
    """The label with the best probability seen so far (``"obstacle"``, 1.0 when none)."""
    if not label_best:
        return "obstacle", 1.0
    label = max(label_best, key=lambda k: label_best[k])
    return label, label_best[label]


def _history() -> deque[bool]:
    return deque(maxlen=64)


def _boxes() -> deque[FloatArray]:
    return deque(maxlen=BOX_WINDOW)


def oriented_box(size: FloatArray, yaw: float | None) -> FloatArray:
    """``[length, width, height, yaw]`` of one detection's box, with length >= width when
    the yaw is known (a swap turns the yaw by pi/2) and the yaw wrapped to ``[-pi/2, pi/2)``;
    yaw NaN when the detection gave none (its extents are then kept as given)."""
    length, width, height = (float(v) for v in size)
    if yaw is None or not math.isfinite(yaw):
        return np.array([length, width, height, np.nan])
    if width > length:
        length, width, yaw = width, length, yaw + math.pi / 2
    return np.array([length, width, height, (yaw + math.pi / 2) % math.pi - math.pi / 2])


def box_estimate(boxes: Sequence[FloatArray]) -> tuple[FloatArray, float | None]:
    """Extents (the largest of ``boxes``, see :data:`BOX_WINDOW`) and yaw of a track's box.

    The yaw is the axial mean (period pi) of the boxes' yaws weighted by their elongation
    ``length - width``: a nearly square cluster (a buoy) says little about its axis, an
    elongated one (a hull seen broadside) a lot. ``None`` when no box had a yaw."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    size = b[:, :3].max(axis=0)
    with_yaw = b[np.isfinite(b[:, 3])]
    if not len(with_yaw):
        return size, None
    weight = with_yaw[:, 0] - with_yaw[:, 1]
    if not weight.sum() > 0:  # all square: every box counts alike
        weight = np.ones(len(with_yaw))
    mean = complex(np.sum(weight * np.exp(2j * with_yaw[:, 3])))
    yaw = 0.5 * math.atan2(mean.imag, mean.real)
    return size, (yaw + math.pi / 2) % math.pi - math.pi / 2


@dataclass
class TrackState:
    """Mutable state of one track inside a tracker.

    ``stamp_ns``: the stamp of the tracker's latest scan (``x``, ``P`` are at that time);
    ``history``: hit (True) or miss per update, newest last; ``last_update_ns``: per sensor,
    its latest hit; ``last_hit_ns``: the latest hit by any sensor; ``size``, ``yaw``: its
    oriented box (:func:`box_estimate` of ``boxes``, the newest detections' boxes), ``None``
    while no detection carried a size.
    """

    track_id: int
    x: FloatArray
    P: FloatArray
    stamp_ns: int
    created_ns: int
    status: str = "tentative"
    hits: int = 1
    misses: int = 0
    updates: int = 1
    history: deque[bool] = field(default_factory=_history)
    sensors_seen: set[str] = field(default_factory=set)
    last_update_ns: dict[str, int] = field(default_factory=dict)
    label_best: dict[str, float] = field(default_factory=dict)
    size: FloatArray | None = None
    last_hit_ns: int | None = None
    yaw: float | None = None
    boxes: deque[FloatArray] = field(default_factory=_boxes)
    existence: float = 1.0  # the existence tracker's probability (the GNN tracker keeps 1.0)

    @property
    def label(self) -> tuple[str, float]:
        return best_label(self.label_best)

    def record_hit(self, sensor: str, stamp_ns: int) -> None:
        """An update by a detection of ``sensor`` (its state is written by the tracker)."""
        self.hits += 1
        self.updates += 1
        self.misses = 0
        self.history.append(True)
        self.sensors_seen.add(sensor)
        self.last_update_ns[sensor] = stamp_ns
        self.last_hit_ns = stamp_ns

    def record_miss(self) -> None:
        """A scan in which the track found no detection."""
        self.misses += 1
        self.updates += 1
        self.history.append(False)

    def absorb(self, label: str | None, score: float, size: FloatArray | None,
               yaw: float | None = None) -> None:
        """Keep the best probability per label, and the detection's box (``size``: its
        extents, ``yaw``: of its length axis in the tracking frame, see :func:`oriented_box`)."""
        if label is not None:
            self.label_best[label] = max(self.label_best.get(label, 0.0), score)
        if size is not None and np.all(np.isfinite(size)):
            self.boxes.append(oriented_box(size, yaw))
            self.size, self.yaw = box_estimate(self.boxes)


@dataclass(frozen=True, slots=True)
class SensorTrack:
    """A sensor tracker's track as track fusion sees it: predicted to ``stamp_ns``.

    ``scan_ns``: the stamp of the tracker's latest scan of this track (older than the fusion
    step when the sensor is silent); ``last_update_ns``: its latest hit by any sensor (None if
    never); ``history``: hit (True) or miss per update, newest last (the last 64 at most);
    ``labels``: the best probability seen per label; ``size``, ``yaw``: its oriented box
    (see :class:`TrackState`).
    """

    track_id: int
    stamp_ns: int
    x: FloatArray
    P: FloatArray
    scan_ns: int
    last_update_ns: int | None
    status: str
    hits: int
    misses: int
    updates: int
    history: tuple[bool, ...]
    labels: Mapping[str, float]
    size: FloatArray | None
    yaw: float | None = None

    @property
    def label(self) -> tuple[str, float]:
        return best_label(self.labels)

    @classmethod
    def from_state(
        cls,
        track: TrackState,
        x: FloatArray | None = None,
        P: FloatArray | None = None,
        stamp_ns: int | None = None,
    ) -> SensorTrack:
        """A snapshot of ``track``, with ``x``, ``P`` predicted to ``stamp_ns`` if given."""
        return cls(
            track_id=track.track_id,
            stamp_ns=int(track.stamp_ns if stamp_ns is None else stamp_ns),
            x=track.x if x is None else x,
            P=track.P if P is None else P,
            scan_ns=int(track.stamp_ns),
            last_update_ns=max(track.last_update_ns.values()) if track.last_update_ns else None,
            status=track.status,
            hits=track.hits,
            misses=track.misses,
            updates=track.updates,
            history=tuple(track.history),
            labels=MappingProxyType(dict(track.label_best)),
            size=track.size,
            yaw=track.yaw,
        )


def to_track_message(
    t: TrackState,
    sensor: str,
    frame_id: str,
    x: FloatArray | None = None,
    P: FloatArray | None = None,
    stamp_ns: int | None = None,
) -> Track:
    """A :class:`seawatch.types.Track` (6D CV state, z = 0) from a planar track."""
    x = t.x if x is None else x
    P = t.P if P is None else P
    state = np.array([x[0], x[1], 0.0, x[2], x[3], 0.0])
    cov = np.zeros((6, 6))
    ix = np.array([0, 1, 3, 4])
    cov[np.ix_(ix, ix)] = P
    cov[2, 2] = cov[5, 5] = 1e-6
    label, prob = t.label
    return Track(
        stamp_ns=int(t.stamp_ns if stamp_ns is None else stamp_ns),
        sensor=sensor,
        frame_id=frame_id,
        track_id=t.track_id,
        state=state,
        covariance=0.5 * (cov + cov.T),
        label=label,
        label_probability=float(np.clip(prob, 0.0, 1.0)),
        status="confirmed" if t.status == "confirmed" else "tentative",
        size=t.size,
        hits=t.hits,
        misses=t.misses,
    )
