"""A network capture as a recording: ``seawatch run CAPTURE.pcap --config CFG``.

A ``.pcap`` / ``.pcapng`` (optionally ``.gz``) of a boat's network is read like a bag:

* Navico radar spokes (:mod:`seawatch.io.navico`), one :class:`~seawatch.types.RadarSweep` per
  revolution, become the messages of the config's marine radar (its name and frame);
* NMEA 0183 own-ship sentences on the same network (:mod:`seawatch.io.nmea0183`) become
  :class:`~seawatch.types.NavState` of the config's GNSS sensor (position from RMC/GGA/GLL,
  speed and course from RMC/VTG, a true heading from HDT/THS, else the radar's own heading
  when its spokes carry a true one);
* AIS sentences are decoded (multi-part joined, bad payloads counted in
  ``stats["navico"]`` / ``stats["ais_reports"]``) and each report becomes an
  :class:`AisReportMessage` of the config's ``ais`` sensor, which the run's AIS target table
  takes (:mod:`seawatch.pipeline.ais`); without an ``ais`` sensor they are only counted.

:class:`CaptureReader` offers what the run needs of a :class:`~seawatch.io.bag.BagReader`
(iteration, ``stats``, ``warnings``, ``topics``, ``read_embedded``); :func:`open_reader` picks
the reader for a path. A capture without NMEA positions gives radar sweeps but no own ship, so
the run has no pose to place them with: it says so in its warnings.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from seawatch.config import SeawatchConfig, load_config
from seawatch.io.bag.navsources import yaw_from_bearing

__all__ = ["AisReportMessage", "CAPTURE_SUFFIXES", "CaptureReader", "is_capture", "open_reader"]

CAPTURE_SUFFIXES = (".pcap", ".pcapng", ".pcap.gz", ".pcapng.gz", ".cap")
RADAR_TOPIC = "navico/spokes"
NMEA_TOPIC = "nmea"
AIS_TOPIC = "ais"


@dataclass(frozen=True)
class AisReportMessage:
    """An AIS report the capture's NMEA decoder already decoded, as a message of the ``ais`` sensor."""

    stamp_ns: int
    sensor: str
    frame_id: str
    report: Any  # seawatch.io.nmea0183.AisReport
    kind: ClassVar[str] = "ais_report"


def is_capture(path) -> bool:
    name = Path(path).name.lower()
    return any(name.endswith(suffix) for suffix in CAPTURE_SUFFIXES)


def open_reader(path, config=None, topic_map=None, **reader_options: Any):
    """A :class:`CaptureReader` for a network capture, else a :class:`~seawatch.io.bag.BagReader`."""
    if is_capture(path):
        return CaptureReader(path, config)
    from seawatch.io.bag import BagReader

    return BagReader(path, config, topic_map, **reader_options)


class CaptureReader:
    """A Navico / NMEA network capture read as a recording (see the module docstring)."""

    def __init__(self, path, config: SeawatchConfig | str | Path | None):
        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"{self.path}: no such capture")
        if config is None:
            raise ValueError(f"{self.path}: a network capture holds no platform config; pass one with --config")
        self.config = load_config(config) if isinstance(config, str | Path) else config
        radars = self.config.sensors_of_type("marine_radar")
        if not radars:
            raise ValueError(f"{self.path}: the platform config has no marine_radar sensor to read the "
                             "capture's spokes into")
        self.radar = radars[0]
        gnss = self.config.sensors_of_type("gnss")
        self.gnss = gnss[0] if gnss else None
        ais = self.config.sensors_of_type("ais")
        self.ais = ais[0] if ais else None
        self.scenario = None
        self.camera_info: dict[str, Any] = {}
        self.static_transforms: dict[str, Any] = {}
        self._reset()

    def _reset(self) -> None:
        self.topics: dict[str, str] = {}
        self.warnings: list[str] = []
        self.stats: dict[str, Any] = {"counts": Counter(), "yielded": Counter(), "corrupt": 0, "truncated": False,
                                      "unknown_topics": [], "out_of_order": 0, "unsupported_encodings": []}

    def read_embedded(self) -> tuple[None, SeawatchConfig]:
        return None, self.config

    def __iter__(self) -> Iterator[Any]:
        from seawatch.io.bag.navsources import NmeaNav
        from seawatch.io.navico import read_navico_capture

        self._reset()
        capture = read_navico_capture(self.path, sensor=self.radar.name, frame_id=self.radar.frame_id)
        nav = NmeaNav()
        done = done_ais = 0
        for navico in capture.sweeps():
            records = capture.nmea.own_ship
            heading = _true_heading(navico)
            for record in records[done:]:
                self.stats["counts"][NMEA_TOPIC] += 1
                state = nav.from_record(record, self.gnss.name, self.gnss.frame_id) if self.gnss else None
                if state is None:
                    continue
                if heading is not None and not nav.has_heading(state.stamp_ns):
                    state = replace(state, yaw=yaw_from_bearing(heading))  # the radar's compass
                self.stats["yielded"][NMEA_TOPIC] += 1
                yield state
            done = len(records)
            reports = capture.nmea.ais
            if self.ais is not None:
                for report in reports[done_ais:]:
                    self.stats["counts"][AIS_TOPIC] += 1
                    self.stats["yielded"][AIS_TOPIC] += 1
                    yield AisReportMessage(report.stamp_ns, self.ais.name, self.ais.frame_id, report)
            done_ais = len(reports)
            self.topics.setdefault(RADAR_TOPIC, "navico spokes (pcap)")
            self.stats["counts"][RADAR_TOPIC] += 1
            self.stats["yielded"][RADAR_TOPIC] += 1
            yield navico.sweep
        self._finish(capture)

    def _finish(self, capture: Any) -> None:
        stats = capture.stats
        if capture.nmea.own_ship or capture.nmea.ais:
            self.topics.setdefault(NMEA_TOPIC, "NMEA 0183 over UDP (pcap)")
        self.stats["truncated"] = bool(stats.truncated_capture)
        self.stats["corrupt"] = int(stats.bad_packets + stats.wrong_length_frames + stats.wrong_length_spokes
                                    + stats.unknown_frame_headers + stats.incomplete_datagrams)
        self.stats["ais_reports"] = len(capture.nmea.ais)
        self.stats["navico"] = {k: (dict(v) if isinstance(v, Counter) else v) for k, v in vars(stats).items()}
        if self.gnss is None:
            self.warnings.append(f"{self.path}: the config has no gnss sensor: the capture's NMEA own ship is not used")
        elif not self.stats["yielded"][NMEA_TOPIC]:
            self.warnings.append(f"{self.path}: no NMEA position in the capture: the radar sweeps have no own-ship "
                                 "pose to be placed with, so the run reports no obstacles")
        if stats.truncated_capture:
            self.warnings.append(f"{self.path}: the capture is truncated; read up to the cut")


def _true_heading(navico: Any) -> float | None:
    """The sweep's true heading (rad, clockwise from north: the circular mean of its spokes'), if
    its spokes carry one."""
    heading = np.asarray(navico.heading_rad, float)
    ok = np.isfinite(heading) & np.asarray(navico.heading_true, bool)
    if not ok.any():
        return None
    return float(np.mod(np.arctan2(np.sin(heading[ok]).mean(), np.cos(heading[ok]).mean()), 2 * np.pi))
