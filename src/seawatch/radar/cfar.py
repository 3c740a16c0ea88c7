"""CFAR detection on a range-Doppler map: cell-averaging (CA) and ordered-statistic (OS).

The detector of the FMCW chain of risfnet-camera-mmwave-radar-fusion, section 3.1 (its Fig. 4):
a cell is detected when its power exceeds its local noise estimate times the *threshold factor*
(``threshold_db``). The estimate comes from the training cells of a cross-shaped window around
the cell under test: ``training[0]`` cells each side along range and ``training[1]`` each side
along Doppler, beyond ``guard`` cells (the range and Doppler windows of the TI mmWave SDK's
CFAR, used at once; Richards, *Fundamentals of Radar Signal Processing*, ch. 7):

* **CA-CFAR**: the mean of the training cells (1-D box sums, :func:`scipy.ndimage.uniform_filter1d`);
* **OS-CFAR** (Rohling 1983): the ``os_rank`` quantile of the training cells
  (:func:`scipy.ndimage.rank_filter` over the cross footprint; a full 2-D ring costs 40 ms a
  frame there, the cross 5 ms). A strong target among the training cells lifts the CA mean and
  masks a weak neighbour; it only moves the OS estimate by one rank.

Input: ``power`` ``(range bins, Doppler bins)``, linear, the mean over ``n_integrated``
antennas of ``|X|^2`` (non-coherent integration: thermal noise in a cell is then
Gamma(``n_integrated``) distributed). The Doppler axis is circular (``wrap``); the range axis
is mirrored at its ends. :func:`design_false_alarm_rate` gives the false-alarm probability of
both detectors for independent Gamma cells, the number to check a threshold factor against.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from scipy import integrate, ndimage, optimize, stats

__all__ = [
    "CfarKind",
    "cfar_noise_estimate",
    "cfar_detect",
    "training_cell_count",
    "design_false_alarm_rate",
    "threshold_for_false_alarm_rate",
]

CfarKind = Literal["ca", "os"]


def _check_window(guard: tuple[int, int], training: tuple[int, int]) -> None:
    if len(guard) != 2 or len(training) != 2 or min(guard) < 0 or min(training) < 1:
        raise ValueError(
            f"cfar_guard_cells {guard} / cfar_training_cells {training}: need (range, Doppler) "
            "pairs, guard >= 0 and training >= 1"
        )


def training_cell_count(guard: tuple[int, int], training: tuple[int, int]) -> int:
    """Cells of the cross-shaped training window: both arms, both sides."""
    _check_window(guard, training)
    return 2 * (training[0] + training[1])


def _os_rank_index(os_rank: float, n_training: int) -> int:
    """0-based index of the ``os_rank`` quantile among ``n_training`` sorted cells."""
    if not 0.0 < os_rank <= 1.0:
        raise ValueError(f"cfar_os_rank: must lie in (0, 1], got {os_rank}")
    return min(n_training, max(1, math.ceil(os_rank * n_training))) - 1


def cfar_noise_estimate(power: np.ndarray, guard: tuple[int, int], training: tuple[int, int],
                        kind: CfarKind = "ca", os_rank: float = 0.75) -> np.ndarray:
    """Local noise estimate of every cell of ``power`` (float64, same shape)."""
    _check_window(guard, training)
    p = np.asarray(power, np.float64)
    if p.ndim != 2:
        raise ValueError(f"CFAR power map: expected (range, Doppler), got shape {p.shape}")
    modes = ("mirror", "wrap")  # range mirrored at its ends, Doppler circular
    n_training = training_cell_count(guard, training)
    if kind == "ca":
        total = np.zeros_like(p)
        for axis in (0, 1):
            g, t = guard[axis], training[axis]
            outer, inner = 2 * (g + t) + 1, 2 * g + 1
            # box means times box sizes are box sums; float64 keeps their difference exact
            # enough beside a target 80 dB over the noise
            total += ndimage.uniform_filter1d(p, outer, axis=axis, mode=modes[axis]) * outer
            total -= ndimage.uniform_filter1d(p, inner, axis=axis, mode=modes[axis]) * inner
        return np.maximum(total, 0.0) / n_training
    if kind == "os":
        (g_r, g_d), (t_r, t_d) = guard, training
        footprint = np.zeros((2 * (g_r + t_r) + 1, 2 * (g_d + t_d) + 1), bool)
        footprint[:, g_d + t_d] = True
        footprint[g_r + t_r, :] = True
        footprint[t_r:t_r + 2 * g_r + 1, g_d + t_d] = False
        footprint[g_r + t_r, t_d:t_d + 2 * g_d + 1] = False
        # rank_filter takes one boundary mode: wrap the Doppler axis by padding it; float32
        # halves its time and an order statistic needs no more precision
        pad = g_d + t_d
        padded = np.pad(p.astype(np.float32), ((0, 0), (pad, pad)), mode="wrap")
        ranked = ndimage.rank_filter(padded, _os_rank_index(os_rank, n_training), footprint=footprint,
                                     mode="mirror")
        return ranked[:, pad:pad + p.shape[1]].astype(np.float64)
    raise ValueError(f"cfar_kind: expected 'ca' or 'os', got {kind!r}")


def cfar_detect(power: np.ndarray, threshold_db: float, guard: tuple[int, int],
                training: tuple[int, int], kind: CfarKind = "ca",
                os_rank: float = 0.75) -> tuple[np.ndarray, np.ndarray]:
    """``(mask, noise)``: cells above ``10^(threshold_db/10)`` times their noise estimate."""
    if not math.isfinite(threshold_db):
        raise ValueError(f"cfar_threshold_db: must be finite, got {threshold_db}")
    noise = cfar_noise_estimate(power, guard, training, kind, os_rank)
    return np.asarray(power) > noise * 10.0 ** (threshold_db / 10.0), noise


def design_false_alarm_rate(threshold_db: float, kind: CfarKind, n_training: int,
                            n_integrated: int = 1, os_rank: float = 0.75) -> float:
    """False-alarm probability per cell for independent Gamma(``n_integrated``) noise cells.

    CA: with X the cell and Y the training sum (Gamma(n) and Gamma(K n) in units of one
    antenna's noise power), a false alarm is ``X > (alpha / K) Y``, and ``X / (X + Y)`` is
    Beta(n, K n) distributed. OS: with F the cells' distribution, ``F(Z_k)`` of the k-th
    smallest training cell is Beta(k, K + 1 - k); the rate is ``E[sf(alpha Z_k)]`` over it.
    """
    alpha = 10.0 ** (threshold_db / 10.0)
    n = int(n_integrated)
    if kind == "ca":
        t = alpha / n_training
        return float(stats.beta.sf(t / (1.0 + t), n, n_training * n))
    if kind == "os":
        k = _os_rank_index(os_rank, n_training) + 1
        cell = stats.gamma(n, scale=1.0 / n)
        order = stats.beta(k, n_training + 1 - k)

        def integrand(u: float) -> float:
            return float(cell.sf(alpha * cell.ppf(u)) * order.pdf(u))

        value, _ = integrate.quad(integrand, 0.0, 1.0, limit=200, points=[order.mean()])
        return float(value)
    raise ValueError(f"cfar_kind: expected 'ca' or 'os', got {kind!r}")


def threshold_for_false_alarm_rate(false_alarm_rate: float, kind: CfarKind, n_training: int,
                                   n_integrated: int = 1, os_rank: float = 0.75) -> float:
    """The threshold factor (dB) whose :func:`design_false_alarm_rate` is ``false_alarm_rate``."""
    if not 0.0 < false_alarm_rate < 1.0:
        raise ValueError(f"false_alarm_rate: must lie in (0, 1), got {false_alarm_rate}")
    target = math.log(false_alarm_rate)

    def gap(db: float) -> float:
        return math.log(max(design_false_alarm_rate(db, kind, n_training, n_integrated, os_rank), 1e-300)) - target

    return float(optimize.brentq(gap, -10.0, 40.0, xtol=1e-4))
