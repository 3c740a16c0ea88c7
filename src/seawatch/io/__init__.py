"""Input/output: ROS bags and MCAP files (``bag``), ROS 2 message conversions (``rosmsgs``)."""

from seawatch.io.bag import (
    BagError,
    BagLayout,
    BagReader,
    Truth,
    TruthMask,
    UndecodedFrame,
    config_from_bag,
    read_bag,
    scenario_from_bag,
)

__all__ = [
    "BagError",
    "BagLayout",
    "BagReader",
    "Truth",
    "TruthMask",
    "UndecodedFrame",
    "config_from_bag",
    "read_bag",
    "scenario_from_bag",
]
