"""seawatch: perception and collision avoidance for unmanned surface vehicles.

See README.md for the quick start and docs/ARCHITECTURE.md for the design.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("seawatch")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
