"""The camera chain in a child process: frames in, :class:`CameraResult` out, in order.

``seawatch run`` does the camera chain (:class:`~seawatch.pipeline.chains.camera_chain.CameraChain`) in
one worker: a thread of the main process (``RunOptions.camera_worker="thread"``) or, by
default, this child process (``"process"``): ``python -m seawatch.pipeline.camera_worker``, a
fresh interpreter, so the chain's NumPy/OpenCV work runs beside the main process's Python work
instead of sharing its GIL. Frames go to the child's stdin and results come back on its stdout
as length-prefixed pickles, each pipe served by a thread of the parent (so neither side ever
blocks the other: the main thread only queues a frame, and collects a result when the pipeline
needs it). Frames are processed strictly in order (the chain's horizon filter has state), so
the results are those of the same chain run inline (tested through ``seawatch run``).

:meth:`CameraProcess.submit` returns a :class:`concurrent.futures.Future`; an exception in the
chain comes back as the future's exception, and a dead child fails every pending future with a
``RuntimeError`` naming its exit code.
"""

from __future__ import annotations

import pickle
import sys
from concurrent.futures import Future

from seawatch.pipeline._pipe import read_item, write_item

__all__ = ["CameraProcess"]




class CameraProcess:
    """A :class:`~seawatch.pipeline.chains.camera_chain.CameraChain` for ``camera_config`` in a child process."""

    def __init__(self, camera_config, options):
        import queue
        import subprocess
        import threading

        self._proc = subprocess.Popen([sys.executable, "-m", "seawatch.pipeline.camera_worker"],
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE, bufsize=1 << 20)
        self._requests: queue.Queue = queue.Queue()
        self._pending: queue.Queue = queue.Queue()  # futures in submission order
        self._lock = threading.Lock()
        self._dead: str | None = None  # why the child is gone; later submits fail at once
        self._requests.put(("init", camera_config, options))
        self._writer = threading.Thread(target=self._write_loop, name="camera-worker-in", daemon=True)
        self._reader = threading.Thread(target=self._read_loop, name="camera-worker-out", daemon=True)
        self._writer.start()
        self._reader.start()

    def submit(self, frame, nav, keep_image: bool = False) -> Future:
        future: Future = Future()
        with self._lock:
            if self._dead is not None:
                future.set_exception(RuntimeError(self._dead))
                return future
            self._pending.put(future)
        self._requests.put(("frame", frame, nav, keep_image))
        return future

    def _write_loop(self) -> None:
        stdin = self._proc.stdin
        while True:
            item = self._requests.get()
            if item is None:
                break
            try:
                write_item(stdin, item)
            except (BrokenPipeError, OSError, ValueError):
                break
        try:
            stdin.close()
        except OSError:
            pass

    def _read_loop(self) -> None:
        stdout = self._proc.stdout
        while True:
            try:
                item = read_item(stdout)
            except Exception:  # noqa: BLE001 - a torn pickle: the child died mid-write
                item = None
            if item is None:
                break
            future = self._pending.get()
            kind, payload = item
            if kind == "ok":
                future.set_result(payload)
            else:
                future.set_exception(payload if isinstance(payload, BaseException) else RuntimeError(str(payload)))
        code = self._proc.wait()
        with self._lock:
            self._dead = f"the camera worker process ended (exit code {code})"
            while not self._pending.empty():
                self._pending.get().set_exception(RuntimeError(self._dead))

    def close(self) -> None:
        """Finish the queued frames, then stop the child."""
        self._requests.put(None)
        self._writer.join(timeout=60.0)
        self._reader.join(timeout=60.0)
        if self._proc.poll() is None:
            self._proc.terminate()
            self._proc.wait(timeout=5.0)


def _child_main() -> None:
    import signal
    import warnings

    # a Ctrl-C reaches the whole process group: the parent finishes the run and closes stdin
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    warnings.simplefilter("ignore")
    from seawatch.pipeline.chains.camera_chain import CameraChain

    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    chain = None
    while True:
        item = read_item(stdin)
        if item is None:
            return
        if item[0] == "init":
            chain = CameraChain(item[1], item[2])
            continue
        _, frame, nav, keep = item
        if chain is None:
            raise RuntimeError("camera worker: a frame arrived before its init message")
        result: tuple[str, object]
        try:
            result = ("ok", chain.process(frame, nav, keep))
        except Exception as exc:  # noqa: BLE001 - handed to the parent's future
            result = ("error", exc)
        try:
            write_item(stdout, result)
        except BrokenPipeError:
            return
        except (pickle.PicklingError, TypeError, AttributeError):  # an exception that does not pickle
            write_item(stdout, ("error", RuntimeError(repr(result[1]))))


if __name__ == "__main__":
    # through the package module, so that pickles name the real classes
    from seawatch.pipeline.camera_worker import _child_main as _main

    _main()
