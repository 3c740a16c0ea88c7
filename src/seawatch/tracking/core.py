"""What every tracker of seawatch shares (the GNN :class:`~seawatch.tracking.tracker.Tracker`
and the IPDA :class:`~seawatch.tracking.existence.ExistenceTracker`): the track list, the
time invariant (a scan older than the last one is counted and ignored), the scan
preparation and its counters, and the outputs (predicted snapshots, ``Track`` messages)."""

from __future__ import annotations

from typing import Self

from seawatch.config.tracking import TrackerConfig
from seawatch.tracking.base import Predictor
from seawatch.tracking.scan import Measurements, Scan, prepare_scan
from seawatch.tracking.state import SensorTrack, TrackState, to_track_message
from seawatch.types import Track

__all__ = ["TrackerCore"]


class TrackerCore:
    """Base of the trackers; subclasses set ``predictor`` and implement ``update``."""

    config: TrackerConfig
    predictor: Predictor

    def _start(self, config: TrackerConfig, name: str, frame_id: str) -> None:
        self.config, self.name, self.frame_id = config, name, frame_id
        self.tracks: list[TrackState] = []
        self.last_stamp_ns: int | None = None
        self.stats: dict[str, int] = {
            "scans": 0, "out_of_order": 0, "bad_covariance": 0, "bad_measurement": 0
        }

    @classmethod
    def from_config(cls, config: TrackerConfig, name: str = "tracker", frame_id: str = "map") -> Self:
        """The tracker with its default components, built from ``config``."""
        return cls(config, name=name, frame_id=frame_id)  # type: ignore[call-arg]

    def _in_order(self, scan: Scan) -> bool:
        """The invariant: time never runs backwards inside a tracker (an older scan is counted
        in ``stats["out_of_order"]`` and not processed)."""
        if self.last_stamp_ns is not None and scan.stamp_ns < self.last_stamp_ns:
            self.stats["out_of_order"] += 1
            return False
        self.last_stamp_ns = scan.stamp_ns
        return True

    def _measurements(self, scan: Scan) -> Measurements:
        measurements = prepare_scan(scan, self.config.sensor(scan.sensor))
        self.stats["scans"] += 1
        self.stats["bad_measurement"] += measurements.bad_measurement
        self.stats["bad_covariance"] += measurements.bad_covariance
        return measurements

    def _confirmed(self) -> list[TrackState]:
        return [t for t in self.tracks if t.status == "confirmed"]

    def predicted(self, stamp_ns: int, confirmed_only: bool = True) -> list[SensorTrack]:
        """The tracks (confirmed only, by default) predicted to ``stamp_ns``, as
        :class:`SensorTrack` snapshots; the tracker does not change."""
        tracks = [t for t in self.tracks if t.status == "confirmed" or not confirmed_only]
        prediction = self.predictor.predict(tracks, stamp_ns)
        return [
            SensorTrack.from_state(t, x, P, stamp_ns)
            for t, x, P in zip(tracks, prediction.x, prediction.P, strict=True)
        ]

    def confirmed_tracks(self) -> list[Track]:
        """The confirmed tracks as :class:`seawatch.types.Track` messages."""
        return [to_track_message(t, self.name, self.frame_id) for t in self._confirmed()]
