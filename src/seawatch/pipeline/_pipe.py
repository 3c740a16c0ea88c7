"""Length-prefixed pickles between ``seawatch run`` and its own child processes.

Both ends are this package, started by the parent with ``sys.executable -m ...``
(:mod:`seawatch.pipeline.bag_source`, :mod:`seawatch.pipeline.camera_worker`); nothing read from
a file or the network is ever unpickled.
"""

from __future__ import annotations

import pickle
import struct

__all__ = ["read_item", "write_item"]


def write_item(stream, item, flush: bool = True) -> None:
    """Write ``item`` as an 8-byte little-endian length and its pickle."""
    data = pickle.dumps(item, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(struct.pack("<Q", len(data)))
    stream.write(data)
    if flush:
        stream.flush()


def read_item(stream):
    """The next item of ``stream``, or ``None`` at its end: a cut-off length or a cut-off pickle
    (the writer died mid-item) end the stream too, so a dead child reads as an ended one."""
    head = stream.read(8)
    if len(head) < 8:
        return None
    (n,) = struct.unpack("<Q", head)
    data = stream.read(n)
    if len(data) < n:
        return None
    return pickle.loads(data)
