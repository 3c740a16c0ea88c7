"""The camera chain of a run: frame scheduling, the worker, and bearing + range scans.

Per frame the processing is :class:`~seawatch.pipeline.chains.camera_chain.CameraChain`
(quality gate, horizon with the IMU prior, detection + WAM-V eq. 32, monocular range), with
``processing.camera`` as its settings. This module schedules it: which frames are processed is
decided where the bag is read (:class:`~seawatch.pipeline.bag_source.CameraGate`, at
``processing.camera.rate_hz``); the others arrive as stubs and are only counted. The chain
runs in a child process (:mod:`seawatch.pipeline.camera_worker`), a thread or inline
(``RunOptions.camera_worker``); a frame's result enters the tracker at the first fusion tick at
least ``processing.camera.latency_s`` of stream time after the frame, so the result does not
depend on where the chain ran or on the machine's speed (the run only waits when the chain is
slower than that latency).
"""

from __future__ import annotations

import time
from collections import Counter, deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from seawatch.geometry.angles import wrap_angle
from seawatch.pipeline.bag_source import MessageStub
from seawatch.pipeline.chains import (
    ChainContext,
    ChainOutput,
    PoseState,
    SensorChain,
    pose_from_nav,
    register_chain,
)
from seawatch.pipeline.chains.camera_chain import CameraChain, CameraResult
from seawatch.pipeline.events import CameraEvent
from seawatch.types import CameraFrame, NavState

__all__ = ["CameraSensorChain"]


@dataclass
class _PendingFrame:
    frame: CameraFrame
    nav: NavState | None
    result: Future | CameraResult


class CameraSensorChain(SensorChain):
    """One camera: see the module docstring."""

    ranging = False
    messages = (CameraFrame, MessageStub)

    def __init__(self, sensor, context: ChainContext):
        super().__init__(sensor, context)
        self.settings = context.config.processing.camera
        self.chain = CameraChain(sensor, self.settings)
        self.latency_ns = int(self.settings.latency_s * 1e9)
        self.pending: deque[_PendingFrame] = deque()
        self.stats: dict[str, Any] = {"frames": 0, "before_nav": 0, "decimated": 0, "processed": 0,
                                      "denoised": 0, "boxes": 0, "skipped": Counter(), "degraded": Counter()}
        self.worker = self.executor = None
        if context.camera_worker == "process":
            from seawatch.pipeline.camera_worker import CameraProcess

            self.worker = CameraProcess(sensor, self.settings)
        elif context.camera_worker == "thread":
            self.executor = ThreadPoolExecutor(1, thread_name_prefix=f"camera-{self.sensor}")

    def handle(self, message, pose: PoseState) -> list[ChainOutput]:
        if isinstance(message, MessageStub):
            if message.reason is not None:  # a frame the gate did not take
                self.stats["frames"] += 1
                self.stats[message.reason] = self.stats.get(message.reason, 0) + 1
            return []
        self.stats["frames"] += 1
        want = self.context.want_sample
        keep = bool(want is not None and want(self.sensor, message.stamp_ns))
        nav = pose.nav
        if self.worker is not None:
            result: Future | CameraResult = self.worker.submit(message, nav, keep)
        elif self.executor is not None:
            result = self.executor.submit(self.chain.process, message, nav, keep)
        else:
            try:
                result = self.chain.process(message, nav, keep)
            except Exception as exc:  # noqa: BLE001 - a chain failure drops the frame
                self.context.error(f"{self.sensor}/camera_chain", exc, message.stamp_ns)
                return []
        self.pending.append(_PendingFrame(message, nav, result))
        return []

    def flush(self, tick_ns: int | None) -> list[ChainOutput]:
        out = []
        while self.pending and (tick_ns is None or self.pending[0].frame.stamp_ns + self.latency_ns <= tick_ns):
            item = self.pending.popleft()
            result = self._result(item)
            if result is None:
                continue
            try:
                out.append(self._output(item, result))
            except Exception as exc:  # noqa: BLE001
                self.context.error(f"{self.sensor}/camera_tracking", exc, item.frame.stamp_ns)
        return out

    def _result(self, item: _PendingFrame) -> CameraResult | None:
        if not isinstance(item.result, Future):
            return item.result
        t0 = time.perf_counter()
        try:
            return item.result.result()
        except Exception as exc:  # noqa: BLE001 - a chain failure drops the frame
            self.context.error(f"{self.sensor}/camera_chain", exc, item.frame.stamp_ns)
            return None
        finally:
            self.context.timer.add("camera wait (main thread)", time.perf_counter() - t0)

    def _output(self, item: _PendingFrame, res: CameraResult) -> ChainOutput:
        stats = self.stats
        stats["processed"] += 1
        for step, seconds in res.seconds.items():
            self.context.timer.add(f"{self.sensor}/{step}", seconds)
        if res.skipped:
            stats["skipped"][res.skipped] += 1
        if res.degraded:
            stats["degraded"][res.degraded] += 1
        stats["denoised"] += int(res.denoised)
        stats["boxes"] += len(res.boxes)
        event = CameraEvent(item.frame, item.nav, res)
        if res.skipped or res.degraded or item.nav is None:
            return ChainOutput(event=event)
        return ChainOutput(scan=self._scan(item, res), event=event)

    def _scan(self, item: _PendingFrame, res: CameraResult):
        """Bearing (ENU, from the heading) and monocular range of each detection."""
        from seawatch.tracking.tracker import Scan

        assert item.nav is not None  # frames without a fix give no scan (see _output)
        base = pose_from_nav(item.nav, self.context.plane).translation[:2]
        dets = res.detections
        if not dets:
            return Scan(item.frame.stamp_ns, self.sensor, np.zeros((0, 2)), origin=base)
        yaw = item.nav.yaw
        z = np.array([[yaw + _value(d.bearing), _value(d.range_m)] for d in dets])
        z[:, 0] = wrap_angle(z[:, 0])
        R = np.array([np.diag([_value(d.bearing_sigma) ** 2, _value(d.range_sigma_m) ** 2]) for d in dets])
        return Scan(item.frame.stamp_ns, self.sensor, z, R, origin=base, labels=[d.label for d in dets],
                    scores=np.array([d.score for d in dets]))

    def close(self) -> None:
        if self.executor is not None:
            self.executor.shutdown(wait=True, cancel_futures=True)
        if self.worker is not None:
            self.worker.close()

    def degraded(self) -> str | None:
        st = self.stats
        if st["frames"] and not st["processed"]:
            return (f"none of its {st['frames']} frames was processed ({st['before_nav']} before the first fix, "
                    f"{st['decimated']} decimated, the others undecodable)")
        return None

    def summary(self) -> dict[str, Any]:
        st = self.stats
        return {**{k: v for k, v in st.items() if not isinstance(v, Counter)},
                "skipped": dict(st["skipped"]), "degraded": dict(st["degraded"]),
                "rate_hz": self.settings.rate_hz, "detect_scale": self.settings.detect_scale}


def _value(x: float | None) -> float:
    """A field the monocular ranger always sets on a camera detection."""
    if x is None:
        raise ValueError("a camera detection without bearing or range reached the tracker")
    return float(x)


@register_chain("camera", sensor_types=("camera",))
def camera_chain(sensor, context: ChainContext, params=None) -> CameraSensorChain:
    return CameraSensorChain(sensor, context)
