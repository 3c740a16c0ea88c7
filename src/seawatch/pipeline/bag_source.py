"""Where ``seawatch run`` gets its messages: the bag reader inline, in a thread, or in a process.

Reading a bag costs decompression, CDR deserialisation, the JPEG decoding of the frames
processed and the IMU attitude merged into each GNSS fix (about 2 s of CPU for a 30 s harbor
mission with all sensors, a twentieth of the pipeline's), so by default :class:`BagSource` runs :class:`seawatch.io.bag.BagReader` in a child process
(``mode="process"``: ``python -m seawatch.pipeline.bag_source``, a fresh interpreter, so nothing
of the caller's ``__main__`` is re-run) that sends the messages in batches of pickles through a
pipe (the pipe's buffer bounds how far it reads ahead); ``mode="thread"`` reads in a thread of this process (JPEG decoding and
zstd release the GIL), ``mode="inline"`` in the caller's loop.

What crosses the process boundary is only what the pipeline uses: a camera frame the pipeline
will not process (:class:`CameraGate`: decimated, duplicated, late, or before the first nav fix)
and every IMU sample travel as a :class:`MessageStub` (stamp, sensor, kind, reason) instead of
their arrays; ground truth of sensors the evaluation does not use is dropped. The reader is
asked for only what is used: the gate decides as the reader reads each frame
(``BagReader(decode_images=...)``), so only the frames processed are JPEG-decoded, and only the
truth streams of ``truth_sensors`` are parsed (``BagReader(truth=...)``). In every mode the
gate runs where the reader runs (in thread mode, the reader's thread). The same
:class:`CameraGate` decides in every mode, so the three modes give the same result (tested).
The reader's ``stats`` and ``warnings`` come back at the end (warnings are re-issued here as
:class:`~seawatch.io.bag.BagWarning`), and an exception raised by the reader is re-raised in the
caller.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

__all__ = ["BagSource", "CameraGate", "MessageStub"]

#: messages per batch handed over from the reader process
BATCH = 48


@dataclass(frozen=True)
class MessageStub:
    """A message whose payload the pipeline does not need: ``reason`` says why (camera frames)."""

    stamp_ns: int
    sensor: str
    kind: str
    reason: str | None = None


class CameraGate:
    """Which camera frames the pipeline processes: after the first nav fix (when ``expect_nav``),
    not a duplicate or late frame, at most ``rate_hz`` per second of stream time (0 = all)."""

    def __init__(self, rate_hz: float, expect_nav: bool):
        self.rate_hz = float(rate_hz)
        self.expect_nav = bool(expect_nav)
        self.nav_seen = False
        self.last: dict[str, int] = {}
        self.last_processed: dict[str, int] = {}

    def observe_nav(self) -> None:
        self.nav_seen = True

    def decide(self, stamp_ns: int, sensor: str) -> str | None:
        """``None``: process the frame; else the reason it is not processed."""
        last = self.last.get(sensor)
        if last is not None and stamp_ns <= last:
            return "duplicate" if stamp_ns == last else "late"
        self.last[sensor] = stamp_ns
        if self.expect_nav and not self.nav_seen:
            return "before_nav"
        done = self.last_processed.get(sensor)
        # a small tolerance so that 15 Hz frames decimated to 5 Hz take every third one
        if self.rate_hz > 0 and done is not None and stamp_ns - done < 1e9 / self.rate_hz - 5e6:
            return "decimated"
        self.last_processed[sensor] = stamp_ns
        return None


class _ThreadedIterator:
    """Iterates ``iterable`` in a producer thread through a bounded queue; re-raises its errors."""

    _END = object()

    def __init__(self, iterable, maxsize: int = 256):
        import queue
        import threading

        self._queue: queue.Queue = queue.Queue(maxsize)
        self._stop = threading.Event()
        self._full = queue.Full
        self._thread = threading.Thread(target=self._produce, args=(iterable,), name="bag-reader", daemon=True)
        self._thread.start()

    def _put(self, item) -> bool:
        while not self._stop.is_set():
            try:
                self._queue.put(item, timeout=0.1)
                return True
            except self._full:
                continue
        return False

    def _produce(self, iterable) -> None:
        try:
            for item in iterable:
                if not self._put((None, item)):
                    return
            self._put((self._END, None))
        except BaseException as exc:  # noqa: BLE001 - handed to the consumer
            self._put((self._END, exc))

    def __iter__(self):
        while True:
            tag, item = self._queue.get()
            if tag is self._END:
                if item is not None:
                    raise item
                return
            yield item

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)


def _slim(message, gate: CameraGate, camera_sensors: frozenset, truth_sensors: frozenset,
          reasons: dict | None = None):
    """The message as the pipeline needs it, a stub, or ``None`` (not needed at all).

    ``reasons``: ``(sensor, stamp) -> reason`` of the frames the reader left undecoded because
    the gate did not take them (see :func:`_reader`).
    """
    from seawatch.io.bag import Truth, TruthMask, UndecodedFrame
    from seawatch.types import CameraFrame, ImuSample, NavState

    if isinstance(message, Truth):
        return message if message.sensor in truth_sensors else None
    if isinstance(message, TruthMask):
        return None
    if isinstance(message, ImuSample):
        return MessageStub(message.stamp_ns, message.sensor, message.kind)
    if isinstance(message, UndecodedFrame):
        reason = (reasons or {}).pop((message.sensor, message.stamp_ns), None)
        return MessageStub(message.stamp_ns, message.sensor, message.kind, reason)
    if isinstance(message, NavState):
        gate.observe_nav()
    elif isinstance(message, CameraFrame) and message.sensor in camera_sensors and reasons is None:
        reason = gate.decide(message.stamp_ns, message.sensor)
        if reason is not None:
            return MessageStub(message.stamp_ns, message.sensor, message.kind, reason)
    return message


def _reader(path, config, topic_map, gate: CameraGate, camera_sensors: frozenset, truth_sensors: frozenset):
    """``(reader, slimmed messages)``: a :class:`BagReader` that decodes only the frames the gate
    takes and parses only the truth of ``truth_sensors``, and its messages through :func:`_slim`."""
    from seawatch.io.bag import BagReader

    reasons: dict = {}

    def decode(stamp_ns: int, sensor: str) -> bool:
        # frames of cameras without a chain are not decoded: the pipeline only counts them
        reason = gate.decide(stamp_ns, sensor) if sensor in camera_sensors else None
        if sensor in camera_sensors and reason is None:
            return True
        reasons[(sensor, stamp_ns)] = reason
        return False

    reader = BagReader(path, config, topic_map, truth=truth_sensors, decode_images=decode)

    def messages():
        for message in reader:
            slim = _slim(message, gate, camera_sensors, truth_sensors, reasons)
            if slim is not None:
                yield slim

    return reader, messages()


def _child_main(argv) -> None:
    """Reader process (``python -m seawatch.pipeline.bag_source ARGS_JSON``): length-prefixed
    pickles on stdout, batches of slimmed messages, then ``("end", stats, warnings, error)``."""
    import json
    import sys

    from seawatch.pipeline._pipe import write_item

    warnings.simplefilter("ignore")  # collected in reader.warnings and re-issued by the parent
    from seawatch.config import parse_config

    args = json.loads(argv[0])
    out = sys.stdout.buffer

    def send(item) -> None:
        write_item(out, item, flush=False)

    reader = None
    error = None
    try:
        config = parse_config(args["config"], f"{args['path']} (config)") if args["config"] is not None else None
        gate = CameraGate(args["rate_hz"], args["expect_nav"])
        cameras, truths = frozenset(args["camera_sensors"]), frozenset(args["truth_sensors"])
        reader, messages = _reader(args["path"], config, args["topic_map"], gate, cameras, truths)
        batch: list = []
        for slim in messages:
            batch.append(slim)
            if len(batch) >= BATCH:
                send(("msgs", batch))
                batch = []
        send(("msgs", batch))
    except BrokenPipeError:
        return  # the parent stopped reading
    except BaseException as exc:  # noqa: BLE001 - handed to the parent
        error = exc
    try:
        stats = dict(reader.stats) if reader is not None else {}
        send(("end", stats, list(reader.warnings) if reader is not None else [], error))
        out.flush()
    except BrokenPipeError:
        return


class BagSource:
    """Iterate the pipeline's messages of a bag (see the module docstring).

    ``stats`` / ``warnings``: the reader's, valid after the iteration.
    """

    def __init__(self, path, config, topic_map, mode: str, rate_hz: float, expect_nav: bool,
                 camera_sensors, truth_sensors):
        if mode not in ("process", "thread", "inline"):
            raise ValueError(f"reader mode: expected process, thread or inline, got {mode!r}")
        self.path, self.config, self.topic_map, self.mode = path, config, topic_map, mode
        self.rate_hz, self.expect_nav = float(rate_hz), bool(expect_nav)
        self.camera_sensors = frozenset(camera_sensors)
        self.truth_sensors = frozenset(truth_sensors)
        self.stats: dict[str, Any] = {}
        self.warnings: list[str] = []
        self._process = None
        self._thread_iter = None

    def __iter__(self) -> Iterator[Any]:
        if self.mode == "process":
            yield from self._from_process()
            return
        gate = CameraGate(self.rate_hz, self.expect_nav)
        reader, source = _reader(self.path, self.config, self.topic_map, gate, self.camera_sensors,
                                 self.truth_sensors)
        if self.mode == "thread":  # the gate decides in the reader's thread, in reading order
            self._thread_iter = source = _ThreadedIterator(source)
        try:
            yield from source
        finally:
            self.stats, self.warnings = dict(reader.stats), list(reader.warnings)

    def _from_process(self) -> Iterator[Any]:
        import json
        import subprocess
        import sys

        from seawatch.io.bag import BagWarning
        from seawatch.pipeline._pipe import read_item

        args = {"path": str(self.path), "topic_map": self.topic_map, "rate_hz": self.rate_hz,
                "expect_nav": self.expect_nav, "camera_sensors": sorted(self.camera_sensors),
                "truth_sensors": sorted(self.truth_sensors),
                "config": None if self.config is None else self.config.model_dump(mode="json")}
        # a fresh interpreter (not multiprocessing): nothing of the caller's __main__ is re-run
        self._process = subprocess.Popen([sys.executable, "-m", "seawatch.pipeline.bag_source", json.dumps(args)],
                                         stdout=subprocess.PIPE, bufsize=1 << 20)
        stream = self._process.stdout
        try:
            while True:
                item = read_item(stream)
                if item is None:
                    code = self._process.wait()
                    raise RuntimeError(f"{self.path}: the bag reader process ended early (exit code {code})")
                if item[0] == "msgs":
                    yield from item[1]
                    continue
                _, self.stats, self.warnings, error = item
                for text in self.warnings:
                    warnings.warn(text, BagWarning, stacklevel=2)
                if error is not None:
                    raise error
                return
        finally:
            self.close()

    def close(self) -> None:
        if self._thread_iter is not None:
            self._thread_iter.close()
        if self._process is not None:
            proc, self._process = self._process, None
            if proc.poll() is None:
                proc.terminate()
            proc.stdout.close()
            proc.wait(timeout=5.0)


if __name__ == "__main__":
    import sys as _sys

    # through the package module, so that pickles name seawatch.pipeline.bag_source.MessageStub
    from seawatch.pipeline.bag_source import _child_main as _main

    _main(_sys.argv[1:])
