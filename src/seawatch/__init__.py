"""seawatch: perception and collision avoidance for unmanned surface vehicles.

See README.md for the quick start, docs/api.md for the Python API (``seawatch.open_recording``,
``seawatch.Pipeline``, ``seawatch.simulate``) and docs/ARCHITECTURE.md for the design.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("seawatch")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = ["Pipeline", "Recording", "__version__", "open_recording", "simulate"]

_API = ("Pipeline", "Recording", "open_recording", "simulate")


def __getattr__(name: str):
    """The API (:mod:`seawatch.api`) on first use: ``import seawatch`` stays light."""
    if name in _API:
        import importlib

        # imported by name: the package root stays below every layer (lint-imports), the API above
        return getattr(importlib.import_module("seawatch.api"), name)
    raise AttributeError(f"module 'seawatch' has no attribute {name!r}")
