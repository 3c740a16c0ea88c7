"""Where ``seawatch run`` gets its messages: the bag reader inline, in a thread, or in a process.

Reading a bag costs decompression, CDR deserialisation, the JPEG decoding of the frames
processed and the IMU attitude merged into each GNSS fix (about 2 s of CPU for a 30 s harbor
mission with all sensors, a twentieth of the pipeline's), so by default :class:`BagSource` runs :class:`seawatch.io.bag.BagReader` in a child process
(``mode="process"``: ``python -m seawatch.pipeline.bag_source``, a fresh interpreter, so nothing
of the caller's ``__main__`` is re-run) that sends the messages in batches of pickles through a
pipe (the pipe's buffer bounds how far it reads ahead); ``mode="thread"`` reads in a thread of this process (JPEG decoding and
zstd release the GIL), ``mode="inline"`` in the caller's loop.

The intake guard (:class:`~seawatch.pipeline.intake.IntakeGuard`: time order within
``pipeline.reorder_tolerance_s``, late, duplicate, unrouted and gap counts) runs where the
reader runs, on every message the reader yields, so that nothing downstream sees a late or
duplicated message and frames are decoded only after the order is known. The reader decodes no
image itself (``BagReader(decode_images=False)``); after the guard, :class:`CameraGate` picks
the frames the camera chain processes (decimated to ``rate_hz``, none before the first nav
fix) and only those are JPEG-decoded. What crosses the process boundary is only what the
pipeline uses: the other camera frames and every IMU sample travel as a :class:`MessageStub`
(stamp, sensor, kind, reason); ground truth of sensors the evaluation does not use is dropped
(only the truth streams of ``truth_sensors`` are parsed, ``BagReader(truth=...)``). The same
guard and gate decide in every mode, so the three modes give the same result (tested). The
guard's counts come with every batch (``BagSource.intake``), the reader's ``stats`` and
``warnings`` at the end (warnings are re-issued here as :class:`~seawatch.io.bag.BagWarning`),
and an exception raised by the reader is re-raised in the caller.
"""

from __future__ import annotations

import pickle
import subprocess
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from seawatch.pipeline.intake import IntakeGuard, IntakeStats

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
    at most ``rate_hz`` per second of stream time (0 = all). It sees the intake guard's output,
    so late and duplicate frames never reach it."""

    def __init__(self, rate_hz: float, expect_nav: bool):
        self.rate_hz = float(rate_hz)
        self.expect_nav = bool(expect_nav)
        self.nav_seen = False
        self.last_processed: dict[str, int] = {}

    def observe_nav(self) -> None:
        self.nav_seen = True

    def decide(self, stamp_ns: int, sensor: str) -> str | None:
        """``None``: process the frame; else the reason it is not processed."""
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


def _slim(message, gate: CameraGate, camera_sensors: frozenset, truth_sensors: frozenset, reader):
    """The message as the pipeline needs it, a stub, or ``None`` (not needed at all).

    Runs on the intake guard's output (ordered, no late or duplicate messages): camera frames of
    a chain's camera are decoded here when the gate takes them, the others become stubs.
    """
    from seawatch.io.bag import Truth, TruthMask, UndecodedFrame
    from seawatch.types import ImuSample, NavState

    if isinstance(message, Truth):
        return message if message.sensor in truth_sensors else None
    if isinstance(message, TruthMask):
        return None
    if isinstance(message, ImuSample):
        return MessageStub(message.stamp_ns, message.sensor, message.kind)
    if isinstance(message, UndecodedFrame):
        if message.sensor not in camera_sensors:  # a camera without a chain: only counted
            return MessageStub(message.stamp_ns, message.sensor, message.kind)
        reason = gate.decide(message.stamp_ns, message.sensor)
        if reason is not None:
            return MessageStub(message.stamp_ns, message.sensor, message.kind, reason)
        try:
            return message.decode()
        except ValueError as exc:
            reader._corrupt(f"{message.sensor}: frame at {message.stamp_ns} skipped ({exc})")
            return None
    if isinstance(message, NavState):
        gate.observe_nav()
    return message


def _reader(path, config, topic_map, gate: CameraGate, guard: IntakeGuard, camera_sensors: frozenset,
            truth_sensors: frozenset):
    """``(reader, slimmed messages)``: a :class:`BagReader` that decodes no frame itself and parses
    only the truth of ``truth_sensors``; its messages go through the intake guard, then
    :func:`_slim` (which decodes the frames the gate takes)."""
    from seawatch.io.capture import open_reader

    reader = open_reader(path, config, topic_map, truth=truth_sensors, decode_images=False)

    def messages():
        for message in reader:
            for accepted in guard.push(message):
                slim = _slim(accepted, gate, camera_sensors, truth_sensors, reader)
                if slim is not None:
                    yield slim
        for accepted in guard.flush():
            slim = _slim(accepted, gate, camera_sensors, truth_sensors, reader)
            if slim is not None:
                yield slim

    return reader, messages()


def _child_main(argv) -> None:
    """Reader process (``python -m seawatch.pipeline.bag_source ARGS_JSON``): length-prefixed
    pickles on stdout, batches of slimmed messages with the intake guard's counts, then
    ``("end", stats, warnings, error)``."""
    import json
    import signal
    import sys

    from seawatch.pipeline._pipe import write_item

    # a Ctrl-C reaches the whole process group: the parent stops the run and closes the pipe
    signal.signal(signal.SIGINT, signal.SIG_IGN)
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
        guard = IntakeGuard(args["reorder_tolerance_s"], args["known_sensors"], args["clock_jump_s"])
        cameras, truths = frozenset(args["camera_sensors"]), frozenset(args["truth_sensors"])
        reader, messages = _reader(args["path"], config, args["topic_map"], gate, guard, cameras, truths)
        batch: list = []
        for slim in messages:
            batch.append(slim)
            if len(batch) >= BATCH:  # the guard's counts ride along: an interrupted run keeps them
                send(("msgs", batch, guard.stats))
                batch = []
        send(("msgs", batch, guard.stats))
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

    ``stats`` / ``warnings``: the reader's, valid after the iteration; ``intake``: the intake
    guard's counts (:class:`~seawatch.pipeline.intake.IntakeStats`), current as messages arrive.
    """

    def __init__(self, path, config, topic_map, mode: str, rate_hz: float, expect_nav: bool,
                 camera_sensors, truth_sensors, reorder_tolerance_s: float = 0.0,
                 known_sensors: Iterable[str] | None = None, clock_jump_s: float = 5.0):
        if mode not in ("process", "thread", "inline"):
            raise ValueError(f"reader mode: expected process, thread or inline, got {mode!r}")
        self.path, self.config, self.topic_map, self.mode = path, config, topic_map, mode
        self.rate_hz, self.expect_nav = float(rate_hz), bool(expect_nav)
        self.camera_sensors = frozenset(camera_sensors)
        self.truth_sensors = frozenset(truth_sensors)
        self.reorder_tolerance_s = float(reorder_tolerance_s)
        self.clock_jump_s = float(clock_jump_s)
        self.known_sensors = None if known_sensors is None else sorted(known_sensors)
        self.intake = IntakeStats()
        self.stats: dict[str, Any] = {}
        self.warnings: list[str] = []
        self._process: subprocess.Popen[bytes] | None = None
        self._thread_iter: _ThreadedIterator | None = None

    def __iter__(self) -> Iterator[Any]:
        if self.mode == "process":
            yield from self._from_process()
            return
        gate = CameraGate(self.rate_hz, self.expect_nav)
        guard = IntakeGuard(self.reorder_tolerance_s, self.known_sensors, self.clock_jump_s)
        self.intake = guard.stats
        reader, source = _reader(self.path, self.config, self.topic_map, gate, guard, self.camera_sensors,
                                 self.truth_sensors)
        if self.mode == "thread":  # the gate decides in the reader's thread, in reading order
            self._thread_iter = source = _ThreadedIterator(source)
        try:
            yield from source
        finally:
            self.stats, self.warnings = dict(reader.stats), list(reader.warnings)

    def _from_process(self) -> Iterator[Any]:
        import json
        import sys

        from seawatch.io.bag import BagWarning
        from seawatch.pipeline._pipe import read_item

        args = {"path": str(self.path), "topic_map": self.topic_map, "rate_hz": self.rate_hz,
                "expect_nav": self.expect_nav, "camera_sensors": sorted(self.camera_sensors),
                "truth_sensors": sorted(self.truth_sensors), "reorder_tolerance_s": self.reorder_tolerance_s,
                "clock_jump_s": self.clock_jump_s,
                "known_sensors": self.known_sensors,
                "config": None if self.config is None else self.config.model_dump(mode="json")}
        # a fresh interpreter (not multiprocessing): nothing of the caller's __main__ is re-run
        process = subprocess.Popen([sys.executable, "-m", "seawatch.pipeline.bag_source", json.dumps(args)],
                                   stdout=subprocess.PIPE, bufsize=1 << 20)
        self._process = process
        stream = process.stdout
        try:
            while True:
                try:
                    item = read_item(stream)
                except (pickle.UnpicklingError, EOFError, ValueError):  # torn by a dying child
                    item = None
                if item is None:
                    code = process.poll()
                    if code is None:  # the stream broke but the child lives (blocked on the pipe)
                        process.terminate()
                        code = process.wait(timeout=5.0)
                    raise RuntimeError(f"{self.path}: the bag reader process ended early (exit code {code})")
                if item[0] == "msgs":
                    self.intake = item[2]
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
            if proc.stdout is not None:
                proc.stdout.close()
            proc.wait(timeout=5.0)


if __name__ == "__main__":
    import sys as _sys

    # through the package module, so that pickles name seawatch.pipeline.bag_source.MessageStub
    from seawatch.pipeline.bag_source import _child_main as _main

    _main(_sys.argv[1:])
