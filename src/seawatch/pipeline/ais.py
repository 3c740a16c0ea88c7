"""The AIS target table of a run: ``!AIVDM`` sentences in, one target per MMSI out.

Issue 16, item 5 (AIS in ``obstacles.jsonl``, the report's map, ``perception.mcap``). Input:
:class:`~seawatch.types.AisSentence` messages of the config's ``ais`` sensor (a bag's
``nmea_msgs/Sentence`` topic, the simulator's receiver) in stream order, or the reports a
capture's NMEA decoder made (:class:`~seawatch.io.capture.AisReportMessage`; its bad payloads
are counted in the reader's statistics).
They are decoded by :class:`seawatch.io.nmea0183.Nmea0183Decoder` (pyais; multi-part
messages joined, "not available" values missing), and :class:`AisTable` keeps per MMSI the
latest value of every field. A target whose latest position is older than
``processing.ais.max_age_s`` is aged out (and counted). ``!AIVDO`` reports (the receiver's own
ship) are kept apart: they are not targets. The table holds every MMSI heard (its static data
stays for when a stale target reports again); only fresh ones are reported.

Output: :meth:`AisTable.entries` -- the ``ais`` list of the obstacle report, positions in the
run's ``map`` frame -- and :meth:`AisTable.stats` for ``summary.json``. With ``keep_history``
the table also keeps every position report per MMSI, so an evaluation can interpolate a
target to a spoke's time (:func:`AisTable.position_at`).

AIS is not a tracking sensor here: nothing of this table enters the trackers or fusion.
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Any

import numpy as np

from seawatch.io.nmea0183 import AisReport, AisTarget, Nmea0183Decoder, merge_ais
from seawatch.pipeline.events import Sink
from seawatch.pipeline.summary import AisStats, RunSummary
from seawatch.types import AisSentence

__all__ = ["AisTable", "AisStatsSink"]


class AisTable:
    """See the module docstring. ``max_age_s``: ``processing.ais.max_age_s``."""

    def __init__(self, max_age_s: float, keep_history: bool = False):
        if not (math.isfinite(max_age_s) and max_age_s > 0):
            raise ValueError(f"processing.ais.max_age_s: must be a finite number > 0, got {max_age_s}")
        self.max_age_ns = int(max_age_s * 1e9)
        self.decoder = Nmea0183Decoder()
        #: MMSI -> the merge of its reports (:func:`~seawatch.io.nmea0183.merge_ais`: its
        #: ``stamp_ns`` is the time of its latest position)
        self.targets: dict[int, AisTarget] = {}
        self.own: AisTarget | None = None
        self.keep_history = keep_history
        #: MMSI -> (stamp_ns, latitude_deg, longitude_deg) of every position report (keep_history)
        self.history: dict[int, list[tuple[int, float, float]]] = defaultdict(list)
        self.sentences = 0
        self.decoded = 0  # reports decoded before they came here (a capture's)
        self.aged_out = 0
        self._stale: set[int] = set()

    def take(self, message: Any) -> None:
        """A message of the ``ais`` sensor: an :class:`~seawatch.types.AisSentence` (decoded
        here) or a capture's :class:`~seawatch.io.capture.AisReportMessage` (decoded already)."""
        if isinstance(message, AisSentence):
            self.feed(message.sentence, message.stamp_ns)
        else:
            self.decoded += 1
            self.add(message.report)

    def feed(self, sentence: str, stamp_ns: int) -> None:
        """One NMEA line (or several) as received at ``stamp_ns``; bad ones are counted."""
        self.sentences += 1
        for record in self.decoder.feed(sentence, stamp_ns):
            if isinstance(record, AisReport):
                self.add(record)
        self.decoder.ais.clear()  # the table holds what is needed; the decoder's list would grow
        self.decoder.own_ship.clear()

    def add(self, report: AisReport) -> None:
        """Merge one decoded report into its MMSI's target."""
        if report.own_vessel:
            self.own = merge_ais(self.own, report)
        else:
            self.targets[report.mmsi] = merge_ais(self.targets.get(report.mmsi), report)
        if report.latitude_deg is not None and report.longitude_deg is not None:
            if self.keep_history and not report.own_vessel:
                self.history[report.mmsi].append((report.stamp_ns, report.latitude_deg, report.longitude_deg))

    def current(self, stamp_ns: int) -> list[AisTarget]:
        """The targets whose latest position is no older than ``max_age_s`` at ``stamp_ns``, by
        MMSI (a target going stale is counted in ``aged_out`` once; its static data is kept
        for when it reports again)."""
        out = []
        for mmsi in sorted(self.targets):
            target = self.targets[mmsi]
            if target.latitude_deg is None or target.longitude_deg is None:
                continue
            if stamp_ns - target.stamp_ns > self.max_age_ns:
                if mmsi not in self._stale:
                    self._stale.add(mmsi)
                    self.aged_out += 1
                continue
            self._stale.discard(mmsi)
            out.append(target)
        return out

    def position_at(self, mmsi: int, stamp_ns: int) -> tuple[float, float] | None:
        """Latitude and longitude (deg) of ``mmsi`` at ``stamp_ns``: linear between the two
        reports around it, the nearest report within ``max_age_s`` outside them (needs
        ``keep_history``)."""
        reports = self.history.get(mmsi)
        if not reports:
            return None
        stamps = np.array([r[0] for r in reports], np.int64)
        i = int(np.searchsorted(stamps, stamp_ns))
        if 0 < i < len(reports):
            (t0, la0, lo0), (t1, la1, lo1) = reports[i - 1], reports[i]
            if t1 - t0 <= self.max_age_ns:
                w = (stamp_ns - t0) / (t1 - t0) if t1 > t0 else 0.0
                return la0 + w * (la1 - la0), lo0 + w * (lo1 - lo0)
        near = min(reports[max(i - 1, 0):i + 1], key=lambda r: abs(r[0] - stamp_ns))
        return (near[1], near[2]) if abs(near[0] - stamp_ns) <= self.max_age_ns else None

    def entries(self, stamp_ns: int, plane: Any, ownship_position: Any = None) -> list[dict[str, Any]]:
        """The report's ``ais`` list at ``stamp_ns`` (see docs/outputs.md): ``plane`` the run's
        :class:`~seawatch.geometry.geodesy.LocalTangentPlane` (``None``: no ``map`` positions)."""
        out = []
        own = None if ownship_position is None else np.asarray(ownship_position, float)[:2]
        for t in self.current(stamp_ns):
            assert t.latitude_deg is not None and t.longitude_deg is not None
            position = rng = bearing = None
            if plane is not None:
                e, n, _ = plane.geodetic_to_enu(t.latitude_deg, t.longitude_deg, 0.0)
                position = [round(float(e), 3), round(float(n), 3), 0.0]
                if own is not None:
                    de, dn = float(e) - own[0], float(n) - own[1]
                    rng = round(math.hypot(de, dn), 3)
                    bearing = round(math.atan2(de, dn) % (2 * math.pi), 6)
            out.append({
                "mmsi": t.mmsi, "name": t.name, "callsign": t.callsign, "ship_type": t.ship_type,
                "latitude_deg": t.latitude_deg, "longitude_deg": t.longitude_deg, "position": position,
                "course_over_ground_true_rad": _round(t.cog_rad), "speed_over_ground_mps": _round(t.sog_mps),
                "heading_true_rad": _round(t.heading_rad), "nav_status": t.nav_status,
                "length_m": t.length_m, "width_m": t.width_m, "to_bow_m": t.to_bow_m, "to_stern_m": t.to_stern_m,
                "to_port_m": t.to_port_m, "to_starboard_m": t.to_starboard_m,
                "age_s": round((stamp_ns - t.stamp_ns) * 1e-9, 3), "range_m": rng,
                "bearing_true_rad": bearing, "n_reports": t.n_reports,
            })
        return out

    def stats(self) -> AisStats:
        """What ``summary.json``'s ``ais`` says."""
        s = self.decoder.stats
        return AisStats(sentences=self.sentences, messages=s.ais_messages + self.decoded, targets=len(self.targets),
                        own_vessel_reports=0 if self.own is None else self.own.n_reports,
                        bad_payloads=s.ais_malformed, bad_checksums=s.bad_checksum + s.missing_checksum,
                        incomplete_fragments=s.ais_incomplete, unparsable=s.unparsable,
                        unsupported_types={str(k): v for k, v in sorted(s.ais_unsupported.items())},
                        aged_out=self.aged_out)


def _round(value: float | None) -> float | None:
    return None if value is None else round(float(value), 6)


class AisStatsSink(Sink):
    """Puts the table's counts into ``summary.json`` (``ais``) when the run closes."""

    name = "ais"
    needs_summary = True

    def __init__(self, table: AisTable):
        self.table = table

    def close(self, summary: RunSummary | None) -> None:
        if summary is not None:
            self.table.decoder.finish()  # fragments still waiting are incomplete now
            summary.ais = self.table.stats()


# -- radar against AIS (seawatch eval radar-ais) ----------------------------------------------

#: the radar chain with clutter suppression and land masking off ("before" in eval radar-ais):
#: no background excess, no CFAR, no clutter-spike width test, no own-peak test, no size limit
#: that calls a blob land, no land memory (and, by the caller, no chart)
RAW_RADAR_OVERRIDES: dict[str, Any] = {
    "processing.marine_radar.min_excess_db": 0.0, "processing.marine_radar.cfar_method": "none",
    "processing.marine_radar.blob_min_beam_fraction": 0.0, "processing.marine_radar.blob_peak_beams": 0.0,
    "processing.marine_radar.blob_max_length_m": 1e6, "processing.marine_radar.blob_max_width_m": 1e6,
    "processing.marine_radar.land_memory": False,
}


class _SweepRecorder(Sink):
    """Keeps, per processed revolution of ``radar``, what eval radar-ais scores."""

    name = "radar-ais"

    def __init__(self, trackers: dict[str, Any], radar: str):
        self.trackers, self.radar = trackers, radar
        self.sweeps: list[dict[str, Any]] = []

    def on_sweep(self, event: Any) -> None:
        sweep, pose = event.sweep, event.world_from_sensor
        if sweep.sensor != self.radar:
            return
        dets = pose.apply(np.array([d.position for d in event.detections]))[:, :2] if event.detections \
            else np.zeros((0, 2))
        tracks = [t.x[:2] for t in self.trackers[self.radar].predicted(sweep.stamp_ns)]
        self.sweeps.append({"stamp_ns": sweep.stamp_ns, "pose": pose, "azimuths": np.asarray(sweep.azimuths),
                            "spoke_stamps_ns": np.asarray(sweep.spoke_stamps_ns), "detections": dets,
                            "tracks": np.array(tracks, float).reshape(-1, 2)})


def record_radar_ais(path: Any, config: Any = None, raw: bool = False,
                     overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run the radar chain (and only it) over a capture or bag and return what
    :func:`seawatch.eval.radar_ais.evaluate` needs: ``revolutions``
    (:class:`~seawatch.eval.radar_ais.RadarRevolutionInput`), ``radar``, ``ais_targets`` (MMSIs
    heard), ``own_mmsi``. ``raw``: the chain with clutter suppression and land masking off
    (:data:`RAW_RADAR_OVERRIDES`, and no chart); ``overrides``: dotted config fields for both."""
    from seawatch.pipeline.recording import open_recording
    from seawatch.pipeline.run import Run, RunOptions

    recording = open_recording(path, config, overrides=overrides)
    cfg = recording.config
    radars = cfg.sensors_of_type("marine_radar")
    if not radars:
        raise ValueError(f"{path}: the platform config has no marine_radar sensor")
    radar = radars[0]
    others = {s.name: "none" for s in cfg.sensors if s.type in ("camera", "lidar", "mmwave_radar")}
    radar_only: dict[str, Any] = {"pipeline.chains": {**cfg.pipeline.chains, **others}}
    land = [np.asarray(a.polygon, float) for a in recording.scenario.land] if recording.scenario else []
    if raw:
        radar_only.update(RAW_RADAR_OVERRIDES)
        if recording.scenario is not None:
            recording.scenario = recording.scenario.model_copy(update={"land": []})
    options = RunOptions(camera_worker="inline", reader="inline", samples=0, report_html=False,
                         perception_mcap=False, planning="off")
    run = Run(None, options, recording=recording, overrides=radar_only)
    if run.ais is None:
        run.ais = AisTable(run.config.processing.ais.max_age_s)
    run.ais.keep_history = True
    recorder = _SweepRecorder(run.trackers, radar.name)
    run.sinks.insert(0, recorder)
    run.run()
    chain = run.config.processing.marine_radar_for(radar)
    return {"revolutions": [_revolution(s, run, chain, land) for s in recorder.sweeps], "radar": radar.name,
            "ais_targets": sorted(run.ais.targets), "own_mmsi": None if run.ais.own is None else run.ais.own.mmsi,
            "beamwidth_deg": chain.beamwidth_deg, "max_range_m": chain.max_range_m}


def _revolution(sweep: dict[str, Any], run: Any, chain: Any, land: list[np.ndarray]) -> Any:
    """One revolution for the scoring: each AIS target at the time its spoke was measured."""
    from seawatch.eval.radar_ais import AisTruth, RadarRevolutionInput

    table: AisTable = run.ais
    pose = sweep["pose"]
    antenna = (float(pose.translation[0]), float(pose.translation[1]))
    inverse = pose.inverse()
    targets = []
    for mmsi, state in sorted(table.targets.items()):
        where = table.position_at(mmsi, sweep["stamp_ns"])
        if where is None or run.plane is None:
            continue
        east, north, _ = run.plane.geodetic_to_enu(where[0], where[1], 0.0)
        local = inverse.apply(np.array([float(east), float(north), 0.0]))
        azimuth = math.atan2(local[1], local[0])  # which spoke looked at it, and when
        gap = np.abs(np.angle(np.exp(1j * (sweep["azimuths"] - azimuth))))
        stamp = int(sweep["spoke_stamps_ns"][int(np.argmin(gap))])
        where = table.position_at(mmsi, stamp) or where
        east, north, _ = run.plane.geodetic_to_enu(where[0], where[1], 0.0)
        targets.append(AisTruth(mmsi, float(east), float(north), state.length_m, state.width_m))
    return RadarRevolutionInput(antenna, sweep["detections"], sweep["tracks"], targets, float(chain.max_range_m),
                                math.radians(chain.beamwidth_deg), float(chain.range_resolution_m), land,
                                None if table.own is None else table.own.mmsi)


def radar_ais_report(path: Any, config: Any = None, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """``seawatch eval radar-ais``: the radar chain scored against the input's AIS targets
    (:func:`seawatch.eval.radar_ais.evaluate`), as run (``all``, ``bands``, ``sizes``,
    ``tracks``) and with clutter suppression and land masking off (``before``: the same keys)."""
    from dataclasses import asdict

    from seawatch.eval.radar_ais import MatchRules, evaluate

    after = record_radar_ais(path, config, overrides=overrides)
    before = record_radar_ais(path, config, raw=True, overrides=overrides)
    out = {"input": str(path), "radar": after["radar"], "ais_targets": after["ais_targets"],
           "own_mmsi": after["own_mmsi"], "max_range_m": after["max_range_m"],
           "beamwidth_deg": after["beamwidth_deg"], **evaluate(after["revolutions"])}
    out["before"] = evaluate(before["revolutions"])
    out["rules"] = {**asdict(MatchRules()), "before": "processing.marine_radar with "
                    + ", ".join(f"{k.rsplit('.', 1)[1]}={v}" for k, v in RAW_RADAR_OVERRIDES.items()) + ", no chart"}
    return out
