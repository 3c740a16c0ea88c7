"""FMCW mmWave radar signal processing: ADC cube -> range-Doppler map -> CFAR -> angle -> points.

The chain of risfnet-camera-mmwave-radar-fusion section 3.1 (Fig. 4) for a TI AWR1843-class
radar: :mod:`seawatch.radar.fmcw` (FFTs, peak grouping, angle FFT) and
:mod:`seawatch.radar.cfar` (CA- and OS-CFAR, their design false-alarm rates). Imports only
``config`` and ``types``; the simulator (:mod:`seawatch.sim.mmwave_adc`) builds on it.
"""

from seawatch.radar.cfar import (
    cfar_detect,
    cfar_noise_estimate,
    design_false_alarm_rate,
    threshold_for_false_alarm_rate,
    training_cell_count,
)
from seawatch.radar.fmcw import ChirpProfile, FmcwDetections, FmcwProcessor, RangeDoppler

__all__ = [
    "ChirpProfile",
    "FmcwDetections",
    "FmcwProcessor",
    "RangeDoppler",
    "cfar_detect",
    "cfar_noise_estimate",
    "design_false_alarm_rate",
    "threshold_for_false_alarm_rate",
    "training_cell_count",
]
