"""JSON without NaN: non-finite floats as ``null`` (shared by the CLI's ``--json`` and the batch files)."""

from __future__ import annotations

import math
from typing import Any

__all__ = ["finite_or_none"]


def finite_or_none(value: Any) -> Any:
    """``value`` with every non-finite float (NaN, inf) in it, through dicts and lists, as ``None``
    (JSON ``null``)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite_or_none(v) for v in value]
    return value
