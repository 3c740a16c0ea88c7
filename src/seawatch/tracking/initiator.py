"""Track initiation with M-of-N confirmation (Stone Soup ``MultiMeasurementInitiator`` in
spirit: a new track is tentative until enough of its first updates were hits)."""

from __future__ import annotations

import itertools

import numpy as np

from seawatch.tracking.base import BoolArray, Deleter, Initiator
from seawatch.tracking.scan import Measurements
from seawatch.tracking.state import TrackState

__all__ = ["MofNInitiator"]


class MofNInitiator(Initiator):
    """Starts a tentative track from every candidate detection of a sensor that may initiate
    (``SensorModelConfig.can_initiate``): position and covariance from the measurement model's
    inversion of one measurement (bearing-only: at the sensor's range prior), velocity zero
    with sigma ``initial_speed_sigma_mps`` per axis. Confirms a tentative track once it has
    ``m`` hits in its first ``n`` updates and deletes it as soon as that can no longer happen.
    A new track is reviewed at once (``m = 1``: confirmed) and, with a ``deleter`` (as Stone
    Soup's ``MultiMeasurementInitiator`` has one), left out when that deleter rejects it (an
    initial position covariance wider than the deletion limit). Track ids count from 1, per
    initiator."""

    def __init__(
        self,
        m: int,
        n: int,
        initial_speed_sigma_mps: float = 5.0,
        deleter: Deleter | None = None,
    ) -> None:
        self.m, self.n = m, n
        self.initial_speed_sigma_mps = float(initial_speed_sigma_mps)
        self.deleter = deleter
        self._ids = itertools.count(1)

    def initiate(self, measurements: Measurements, candidates: BoolArray) -> list[TrackState]:
        cfg, model, scan = measurements.config, measurements.model, measurements.scan
        if not cfg.can_initiate:
            return []
        now, sensor = measurements.stamp_ns, measurements.sensor
        new = []
        for j in np.flatnonzero(candidates):
            pos, Ppos = model.initiate(
                measurements.z[j], measurements.R[j], scan.origin,
                cfg.initial_range_m, cfg.initial_range_sigma_m,
            )
            x = np.concatenate([pos, np.zeros(2)])
            P = np.zeros((4, 4))
            P[:2, :2] = Ppos
            P[2:, 2:] = np.eye(2) * self.initial_speed_sigma_mps**2
            t = TrackState(next(self._ids), x, P, now, now)
            t.history.append(True)
            t.sensors_seen.add(sensor)
            t.last_update_ns[sensor] = now
            t.last_hit_ns = now
            t.absorb(*scan.attributes(int(measurements.index[j])))
            t.status = self.review(t)
            if t.status == "deleted":
                continue
            if self.deleter is not None and self.deleter.check_for_deletion(t, now):
                continue
            new.append(t)
        return new

    def review(self, track: TrackState) -> str:
        if track.status != "tentative":
            return track.status
        seen = list(track.history)[: self.n]
        hits = sum(seen)
        if hits >= self.m:
            return "confirmed"
        if hits + (self.n - len(seen)) < self.m:
            return "deleted"
        return "tentative"
