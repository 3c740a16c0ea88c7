"""Live sources: each runs in its own thread and hands ``seawatch.types`` messages to the queues.

A source's :meth:`Source.run` loops until its ``stop`` event is set (or, for a recording, a
capture or an image folder, until its end), calling ``emit(sensor, message)`` for every message.
Bad traffic is counted in :attr:`Source.counts` (by reason) and never raised: a chart plotter
that sends garbage must not stop the lidar.

* :class:`ReplaySource`: a recording (:func:`seawatch.open_recording`) at real time x ``speed``,
  messages released when the :class:`ReplayClock` says their stamp is due;
* :class:`NmeaUdpSource`: NMEA 0183 on UDP (10110): own-ship sentences merged into ``NavState``
  (:class:`seawatch.io.bag.navsources.NmeaNav`: pynmea2, checksums checked), ``!AIVDM`` lines
  (checksum checked by pyais) as ``AisSentence`` for the pipeline's AIS chain;
* :class:`VelodyneUdpSource` / :class:`VelodynePcapSource`: VLP-16 / VLP-32 data packets
  decoded by velodyne-decoder into one ``PointCloud`` per revolution (``intensity``, ``ring``);
* :class:`NavicoSource`: radar sweeps from :class:`seawatch.io.navico.NavicoSocketSource`;
* :class:`CameraSource`: OpenCV ``VideoCapture`` (device, file, RTSP) or an image folder.

Live messages are stamped with the host's clock when they are received (``time.time_ns``):
a datagram's own time field (NMEA UTC, a Velodyne's microseconds past the hour) is not a full
timestamp, and one clock for every sensor is what the intake guard's ordering needs.
"""

from __future__ import annotations

import math
import socket
import threading
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from seawatch.live.config import (
    CameraSourceConfig,
    NavicoSourceConfig,
    NmeaSourceConfig,
    VelodyneSourceConfig,
)

__all__ = ["CameraSource", "Emit", "LiveClock", "NavicoSource", "NmeaUdpSource", "ReplayClock", "ReplaySource",
           "Source", "VelodynePcapSource", "VelodyneUdpSource", "build_sources"]

Emit = Callable[[str, Any], None]
_POLL_S = 0.2  # how often a blocking source looks at its stop event
_IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"}


class LiveClock:
    """Live sensors: a stamp is the wall time it was received."""

    def wall_of(self, stamp_ns: int) -> int:
        return int(stamp_ns)

    def stream_now(self) -> int:
        return time.time_ns()


class ReplayClock:
    """A recording at ``speed`` x real time: the first stamp is due when :meth:`start` is
    called, stamp ``s`` at ``wall0 + (s - stamp0) / speed``."""

    def __init__(self, speed: float = 1.0) -> None:
        if not (math.isfinite(speed) and speed > 0):
            raise ValueError(f"speed: must be a finite number > 0, got {speed}")
        self.speed = float(speed)
        self._stamp0: int | None = None
        self._wall0 = 0

    @property
    def started(self) -> bool:
        return self._stamp0 is not None

    def start(self, stamp_ns: int) -> None:
        if self._stamp0 is None:
            self._stamp0, self._wall0 = int(stamp_ns), time.time_ns()

    def wall_of(self, stamp_ns: int) -> int:
        if self._stamp0 is None:
            return time.time_ns()
        return self._wall0 + int((int(stamp_ns) - self._stamp0) / self.speed)

    def stream_now(self) -> int:
        if self._stamp0 is None:
            return 0
        return self._stamp0 + int((time.time_ns() - self._wall0) * self.speed)


class Source:
    """One input: ``sensors`` it feeds, ``finite`` if it ends by itself, ``counts`` of what it
    received and rejected (by reason)."""

    finite = False

    def __init__(self, name: str, sensors: tuple[str, ...]) -> None:
        self.name, self.sensors = name, sensors
        self.counts: Counter[str] = Counter()
        self.error: str | None = None  # the reason a source thread stopped early

    def run(self, emit: Emit, stop: threading.Event) -> None:
        raise NotImplementedError

    def close(self) -> None:
        """Release sockets and devices (called once its thread has ended)."""


class ReplaySource(Source):
    """Every message of ``recording`` (a :class:`seawatch.Recording`), paced by ``clock``."""

    finite = True

    def __init__(self, recording: Any, clock: ReplayClock) -> None:
        super().__init__(f"replay:{Path(recording.path).name}", tuple(s.name for s in recording.config.sensors))
        self.recording, self.clock = recording, clock
        self.late_ns_max = 0  # how far behind its due time the reader delivered (a slow reader)
        # set by the runner once the pipeline has taken the first message (its setup: imports,
        # detectors): the replay clock starts then, not while the pipeline is still being built
        self.ready = threading.Event()

    def run(self, emit: Emit, stop: threading.Event) -> None:
        for message in self.recording.messages():
            if stop.is_set():
                return
            if not self.clock.started:
                self.counts["messages"] += 1
                emit(message.sensor, message)
                while not (self.ready.wait(_POLL_S) or stop.is_set()):
                    pass
                self.clock.start(message.stamp_ns)
                continue
            wait_ns = self.clock.wall_of(message.stamp_ns) - time.time_ns()
            if wait_ns > 0 and stop.wait(wait_ns * 1e-9):
                return
            self.late_ns_max = max(self.late_ns_max, -wait_ns)
            self.counts["messages"] += 1
            emit(message.sensor, message)


class _UdpSource(Source):
    def __init__(self, name: str, sensors: tuple[str, ...], host: str, port: int, max_bytes: int) -> None:
        super().__init__(name, sensors)
        self.max_bytes = int(max_bytes)
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.socket.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * 1024 * 1024)
        try:
            self.socket.bind((host, int(port)))
        except OSError as exc:
            self.socket.close()
            raise OSError(f"{name}: cannot listen on UDP {host}:{port}: {exc}") from exc
        self.socket.settimeout(_POLL_S)
        self.port = self.socket.getsockname()[1]

    def run(self, emit: Emit, stop: threading.Event) -> None:
        while not stop.is_set():
            try:
                payload = self.socket.recv(65535)
            except TimeoutError:
                continue
            except OSError as exc:  # the socket was closed under us: stop
                self.error = f"{type(exc).__name__}: {exc}"
                return
            self.counts["datagrams"] += 1
            if len(payload) > self.max_bytes:
                self.counts["oversized"] += 1
                continue
            self.datagram(payload, time.time_ns(), emit)

    def datagram(self, payload: bytes, stamp_ns: int, emit: Emit) -> None:
        raise NotImplementedError

    def close(self) -> None:
        self.socket.close()


class NmeaUdpSource(_UdpSource):
    """``gnss``: (sensor, frame_id) that own-ship sentences feed; ``ais``: the same for AIS."""

    def __init__(self, cfg: NmeaSourceConfig, gnss: tuple[str, str] | None, ais: tuple[str, str] | None) -> None:
        from seawatch.io.bag.navsources import NmeaNav

        sensors = tuple(s[0] for s in (gnss, ais) if s is not None)
        super().__init__(f"nmea_udp:{cfg.port}", sensors, cfg.host, cfg.port, cfg.max_datagram_bytes)
        self.gnss, self.ais = gnss, ais
        self.nav = NmeaNav()

    def datagram(self, payload: bytes, stamp_ns: int, emit: Emit) -> None:
        from pyais.exceptions import InvalidNMEAMessageException
        from pyais.messages import NMEASentence

        own: list[bytes] = []
        for line in payload.splitlines():
            line = line.strip()
            if not line.startswith(b"!"):
                own.append(line)
                continue
            try:
                valid = NMEASentence(line).is_valid
            except (InvalidNMEAMessageException, ValueError, IndexError):
                valid = False
            if not valid:
                self.counts["bad_ais"] += 1
            elif self.ais is None:
                self.counts["ais_unrouted"] += 1
            else:
                self.counts["ais"] += 1
                from seawatch.types import AisSentence

                emit(self.ais[0], AisSentence(stamp_ns, self.ais[0], self.ais[1], line.decode("ascii")))
        if not own:
            return
        bad_before = self.nav.bad
        nav = self.nav.feed(b"\n".join(own).decode("ascii", "replace"), stamp_ns,
                            *(self.gnss if self.gnss is not None else ("gnss", "map")))
        self.counts["bad_nmea"] += self.nav.bad - bad_before
        if nav is not None:
            if self.gnss is None:
                self.counts["nav_unrouted"] += 1
                return
            self.counts["nav"] += 1
            emit(self.gnss[0], nav)


def _velodyne_config(cfg: VelodyneSourceConfig) -> Any:
    import velodyne_decoder as vd

    return vd.Config(model=getattr(vd.Model, cfg.model), min_range=cfg.min_range_m, max_range=cfg.max_range_m)


def _cloud(sensor: str, frame_id: str, stamp_ns: int, points: np.ndarray) -> Any:
    """A velodyne-decoder scan (columns x, y, z, intensity, time, column, ring, return type) as a
    ``PointCloud`` in the lidar's frame (x forward, y left, z up, as the ROS velodyne driver)."""
    from seawatch.types import PointCloud

    points = np.asarray(points, np.float32)
    finite = np.isfinite(points[:, :3]).all(axis=1)
    points = points[finite]
    return PointCloud(stamp_ns, sensor, frame_id, np.ascontiguousarray(points[:, :3]),
                      {"intensity": points[:, 3].copy(), "ring": points[:, 6].copy()})


class VelodyneUdpSource(_UdpSource):
    """Data packets (1206 bytes: 12 blocks flagged ``0xFFEE``, 4 timestamp bytes, return mode,
    product id) on ``cfg.port``; anything else is counted (``wrong_size``, ``bad_block_flag``,
    ``undecodable``: e.g. a VLP-32 packet to a VLP-16 decoder)."""

    def __init__(self, cfg: VelodyneSourceConfig, sensor: str, frame_id: str) -> None:
        import velodyne_decoder as vd

        super().__init__(f"velodyne_udp:{cfg.port}", (sensor,), cfg.host, cfg.port, 65535)
        self.sensor, self.frame_id = sensor, frame_id
        self.decoder = vd.StreamDecoder(_velodyne_config(cfg))
        self.packet_size = int(vd.PACKET_SIZE)

    def datagram(self, payload: bytes, stamp_ns: int, emit: Emit) -> None:
        if len(payload) != self.packet_size:
            self.counts["wrong_size"] += 1
            return
        flags = np.frombuffer(payload, np.uint8, count=1200).reshape(12, 100)[:, :2]
        if not ((flags[:, 0] == 0xFF) & (flags[:, 1] == 0xEE)).all():
            self.counts["bad_block_flag"] += 1
            return
        try:
            scan = self.decoder.decode(stamp_ns * 1e-9, payload)
        except (RuntimeError, ValueError, TypeError):
            self.counts["undecodable"] += 1
            return
        self.counts["packets"] += 1
        if scan is not None:
            self.counts["scans"] += 1
            emit(self.sensor, _cloud(self.sensor, self.frame_id, stamp_ns, scan[1]))


class VelodynePcapSource(Source):
    """A ``.pcap`` of Velodyne packets as if it were live: scans released at the capture's
    pace and stamped with the time they are released."""

    finite = True

    def __init__(self, cfg: VelodyneSourceConfig, sensor: str, frame_id: str, speed: float = 1.0) -> None:
        super().__init__(f"velodyne_pcap:{Path(cfg.path or '').name}", (sensor,))
        self.path = Path(cfg.path or "")
        if not self.path.is_file():
            raise FileNotFoundError(f"live.sources.{sensor}.path: no such file {self.path}")
        self.cfg, self.sensor, self.frame_id, self.speed = cfg, sensor, frame_id, float(speed)

    def run(self, emit: Emit, stop: threading.Event) -> None:
        import velodyne_decoder as vd

        first: tuple[float, int] | None = None
        try:
            for stamp_s, points in vd.read_pcap(str(self.path), _velodyne_config(self.cfg)):
                first = first or (float(stamp_s), time.time_ns())
                wait_s = (float(stamp_s) - first[0]) / self.speed - (time.time_ns() - first[1]) * 1e-9
                if stop.is_set() or (wait_s > 0 and stop.wait(wait_s)):
                    return
                self.counts["scans"] += 1
                emit(self.sensor, _cloud(self.sensor, self.frame_id, time.time_ns(), points))
        except (RuntimeError, ValueError, OSError) as exc:
            self.error = f"{self.path}: {type(exc).__name__}: {exc}"


class NavicoSource(Source):
    """Radar sweeps of a Navico radar. What the decoder rejects (:class:`seawatch.io.navico.
    NavicoStats`: wrong-length frames and spokes, unknown headers, bad status, non-Navico
    datagrams) is copied into :attr:`counts` as it is read."""

    #: the decoder's counters copied into ``counts`` (those that are not zero)
    STATS = ("datagrams", "spoke_frames", "spokes", "unknown_frame_headers", "wrong_length_frames",
             "wrong_length_spokes", "bad_status_spokes", "no_range_spokes", "non_navico_datagrams",
             "nmea_datagrams", "stamps_backwards")

    def __init__(self, cfg: NavicoSourceConfig, sensor: str, frame_id: str) -> None:
        from seawatch.io.navico import NavicoSocketSource

        super().__init__("navico", (sensor,))
        self.sensor = sensor
        self.source = NavicoSocketSource([(a, int(p)) for a, p in cfg.groups], interface=cfg.interface,
                                         sensor=sensor, frame_id=frame_id, idle_timeout_s=_POLL_S)

    def _copy_stats(self) -> None:
        stats = self.source.stats
        for name in self.STATS:
            if getattr(stats, name):
                self.counts[name] = int(getattr(stats, name))

    def run(self, emit: Emit, stop: threading.Event) -> None:
        while not stop.is_set():
            for sweep in self.source:  # ends after _POLL_S without a datagram: look at stop
                self.counts["sweeps"] += 1
                self._copy_stats()
                emit(self.sensor, sweep)
                if stop.is_set():
                    break
            self._copy_stats()

    def close(self) -> None:
        self.source.close()


class CameraSource(Source):
    """``uri``: an image folder (read in name order), else OpenCV ``VideoCapture`` (a digit is a
    device index; a file or URL otherwise). A folder and a video file end by themselves and are
    paced (:class:`~seawatch.live.config.CameraSourceConfig`); a device or a stream delivers at
    its own pace. Frames are stamped with the host clock when handed on, so the stamps increase."""

    def __init__(self, cfg: CameraSourceConfig, sensor: str, frame_id: str, rate_hz: float) -> None:
        super().__init__(f"camera:{cfg.uri}", (sensor,))
        self.sensor, self.frame_id = sensor, frame_id
        folder = Path(cfg.uri)
        self.images = sorted(p for p in folder.iterdir() if p.suffix.lower() in _IMAGE_SUFFIXES) \
            if folder.is_dir() else None
        self.is_file = folder.is_file()
        self.finite = self.images is not None or self.is_file
        self.capture: Any = None
        rate = cfg.rate_hz
        if self.images is None:
            import cv2

            self.capture = cv2.VideoCapture(int(cfg.uri) if cfg.uri.isdigit() else cfg.uri)
            if not self.capture.isOpened():
                raise OSError(f"live.sources.{sensor}.uri: OpenCV cannot open {cfg.uri!r}")
            file_fps = float(self.capture.get(cv2.CAP_PROP_FPS) or 0.0)
            rate = rate or (file_fps if self.is_file and 0 < file_fps < 1000 else None)
        elif not self.images:
            raise FileNotFoundError(f"live.sources.{sensor}.uri: no images in {folder}")
        self.period_s = 1.0 / float(rate or rate_hz)
        self.paced = self.images is not None or self.is_file  # a device or stream paces itself
        self.intervals_s: list[float] | None = None
        if self.images is not None and cfg.pace == "mtime":
            mtimes = [p.stat().st_mtime_ns for p in self.images]
            self.intervals_s = [max(0.0, (b - a) * 1e-9) for a, b in zip(mtimes[:-1], mtimes[1:], strict=True)]

    def _frames(self, stop: threading.Event):
        import cv2

        if self.images is not None:
            for i, path in enumerate(self.images):
                bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
                if bgr is None:
                    self.counts["unreadable"] += 1
                    continue
                yield i, bgr
            return
        k = 0
        while not stop.is_set():
            ok, bgr = self.capture.read()
            if not ok:  # the end of a file, or a device that went away
                return
            yield k, bgr
            k += 1

    def run(self, emit: Emit, stop: threading.Event) -> None:
        import cv2

        from seawatch.types import CameraFrame

        due = time.monotonic()
        for k, bgr in self._frames(stop):
            if self.paced:  # a file or folder at its rate (or its files' mtime intervals)
                if stop.wait(max(0.0, due - time.monotonic())):
                    return
                intervals = self.intervals_s
                due += intervals[k] if intervals is not None and k < len(intervals) else self.period_s
            self.counts["frames"] += 1
            emit(self.sensor, CameraFrame(time.time_ns(), self.sensor, self.frame_id,
                                          cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)))
            if stop.is_set():
                return

    def close(self) -> None:
        if self.capture is not None:
            self.capture.release()


def build_sources(config: Any, live: Any, speed: float = 1.0) -> list[Source]:
    """One source per entry of ``live.sources`` (NMEA sensors on one host:port share one)."""
    sources: list[Source] = []
    nmea: dict[tuple[str, int], dict[str, Any]] = {}
    try:
        for name, src in live.sources.items():
            sensor = config.sensor(name)
            frame_id = sensor.frame_id or name
            if isinstance(src, NmeaSourceConfig):
                slot = nmea.setdefault((src.host, src.port), {"cfg": src, "gnss": None, "ais": None})
                slot["ais" if sensor.type == "ais" else "gnss"] = (name, frame_id)
            elif isinstance(src, VelodyneSourceConfig):
                sources.append(VelodynePcapSource(src, name, frame_id, speed) if src.kind == "velodyne_pcap"
                               else VelodyneUdpSource(src, name, frame_id))
            elif isinstance(src, NavicoSourceConfig):
                sources.append(NavicoSource(src, name, frame_id))
            else:
                sources.append(CameraSource(src, name, frame_id, sensor.rate_hz))
        for slot in nmea.values():
            sources.append(NmeaUdpSource(slot["cfg"], slot["gnss"], slot["ais"]))
    except BaseException:
        for s in sources:
            s.close()
        raise
    return sources
