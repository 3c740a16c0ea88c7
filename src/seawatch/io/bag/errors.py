"""The bag reader's error and warning classes."""

from __future__ import annotations

__all__ = ["BagError", "BagWarning"]


class BagError(ValueError):
    """A file that is not a bag seawatch can read (wrong format, unreadable)."""


class BagWarning(UserWarning):
    """A message skipped or a file read only in part (truncated, corrupt image...)."""

