"""The FMCW signal chain of a TI AWR1843-class radar: ADC cube -> RDM -> CFAR -> angle -> points.

Section 3.1 of risfnet-camera-mmwave-radar-fusion (its Fig. 4), as the TI mmWave SDK runs it:

1. **range FFT** of each chirp (Hann window, fast time), complex baseband: bin ``k`` is range
   ``k * R_max / N`` with ``R_max = f_s c / (2 slope)``;
2. **Doppler FFT** over the chirp loops of each range bin and virtual antenna (Hann window,
   slow time), centred: bin ``j`` is range rate ``(j - M/2) * v_res`` (positive receding),
   aliased into ``[-v_max, v_max)``;
3. **non-coherent integration**: the range-Doppler map (RDM) is the mean of ``|X|^2`` over the
   virtual antennas;
4. **CFAR** (:mod:`seawatch.radar.cfar`, CA or OS, threshold factor ``cfar_threshold_db``),
   then **peak grouping**: a detected cell is kept only where it is the maximum of its 3x3
   neighbourhood (the SDK's peak grouping), so one scatterer gives one point, not its window's
   main lobe;
5. **angle FFT**: per detection, the TDM-MIMO Doppler phase of each transmitter slot is removed,
   the azimuth row of virtual antennas (``tx_azimuth_antennas x rx_antennas``, lambda/2 apart)
   is zero padded to ``angle_fft_size`` and transformed: the peak bin ``b`` gives the direction
   cosine ``u_y = 2 b / F``; further local peaks above ``multi_object_beamforming`` times the
   strongest give more points of the same cell (the SDK's multi-object beamforming: two
   bottles at one range and speed). **Elevation** (crude, as on the AWR1843): the elevated transmitter's
   virtual row sits lambda/2 above the middle of the azimuth row; the phase between the two rows'
   FFTs at the azimuth peak is ``pi * u_z``. Without that row z is 0.

Cube layout: ``(chirp loops, virtual antennas, samples)`` complex, virtual antenna ``s * rx + r``
for transmitter slot ``s`` (azimuth transmitters first) and receiver ``r``.

Output: :class:`FmcwDetections`, with the RDM, the CFAR mask and the noise estimate for
pictures, and per point the sensor-frame ``xyz`` (x forward, y left, z up), ``doppler`` (m/s,
range rate, positive receding) and ``power`` (dB of the cell over its CFAR noise estimate, the
SDK's detection SNR): the fields of :class:`seawatch.sim.mmwave.MmWaveSimulator`'s clouds.
Speed: the FFTs run in float32 with precomputed windows on one worker (``benchmarks/bench_fmcw.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft
from scipy import ndimage

from seawatch.config import MmWaveRadarConfig
from seawatch.radar.cfar import CfarKind, cfar_detect
from seawatch.types import PointCloud

__all__ = ["ChirpProfile", "RangeDoppler", "FmcwDetections", "FmcwProcessor"]


@dataclass(frozen=True)
class ChirpProfile:
    """The cube a chain processes: sizes, axes and the virtual array (from the config)."""

    samples: int
    chirps: int
    tx_azimuth: int
    tx_elevation: int
    rx: int
    wavelength_m: float
    max_range_m: float
    max_velocity_mps: float
    chirp_period_s: float

    @classmethod
    def from_config(cls, config: MmWaveRadarConfig, *, full: bool = False) -> ChirpProfile:
        """The signal-level path's profile (``adc_path_*``), or the sensor's ``full`` one."""
        return cls(
            samples=config.adc_samples_per_chirp if full else config.adc_path_samples_per_chirp,
            chirps=config.chirps_per_frame if full else config.adc_path_chirps_per_frame,
            tx_azimuth=config.tx_azimuth_antennas, tx_elevation=config.tx_elevation_antennas,
            rx=config.rx_antennas, wavelength_m=config.wavelength_m,
            max_range_m=config.chirp_max_range_m, max_velocity_mps=config.chirp_max_velocity_mps,
            chirp_period_s=config.chirp_period_s,
        )

    @property
    def tx(self) -> int:
        return self.tx_azimuth + self.tx_elevation

    @property
    def virtual_antennas(self) -> int:
        return self.tx * self.rx

    @property
    def cube_shape(self) -> tuple[int, int, int]:
        return (self.chirps, self.virtual_antennas, self.samples)

    @property
    def range_resolution_m(self) -> float:
        return self.max_range_m / self.samples

    @property
    def velocity_resolution_mps(self) -> float:
        return 2.0 * self.max_velocity_mps / self.chirps

    @property
    def loop_period_s(self) -> float:
        return self.tx * self.chirp_period_s

    @property
    def range_axis_m(self) -> np.ndarray:
        return np.arange(self.samples) * self.range_resolution_m

    @property
    def velocity_axis_mps(self) -> np.ndarray:
        return (np.arange(self.chirps) - self.chirps // 2) * self.velocity_resolution_mps

    @property
    def virtual_positions(self) -> tuple[np.ndarray, np.ndarray]:
        """``(horizontal, vertical)`` of each virtual antenna, in lambda/2 (y left, z up).

        Azimuth transmitter ``s`` sits ``s * rx`` half-wavelengths along y (a filled row of
        ``tx_azimuth * rx``); the elevated one ``rx // 2`` along and one up (AWR1843: Tx2).
        """
        horizontal: list[float] = []
        vertical: list[float] = []
        for slot in range(self.tx):
            elevated = slot >= self.tx_azimuth
            offset = self.rx // 2 if elevated else slot * self.rx
            horizontal.extend(offset + np.arange(self.rx))
            vertical.extend([1.0 if elevated else 0.0] * self.rx)
        return np.asarray(horizontal), np.asarray(vertical)

    @property
    def slot_of_antenna(self) -> np.ndarray:
        return np.repeat(np.arange(self.tx), self.rx)


@dataclass(frozen=True, eq=False)
class RangeDoppler:
    """The two FFTs of one cube: ``spectrum`` ``(chirps, virtual, range)`` complex64, Doppler
    unshifted; ``rdm`` ``(range, Doppler)`` float64 mean power over antennas, Doppler centred."""

    spectrum: np.ndarray
    rdm: np.ndarray


@dataclass(frozen=True, eq=False)
class FmcwDetections:
    """One frame through the chain (pictures: ``rdm``, ``cfar_mask``, ``peaks``, axes)."""

    rdm: np.ndarray  # (range bins, Doppler bins), linear, mean over antennas
    noise: np.ndarray  # CFAR noise estimate, same shape
    cfar_mask: np.ndarray  # cells over threshold
    peaks: np.ndarray  # cells kept after peak grouping (the points)
    range_axis_m: np.ndarray
    velocity_axis_mps: np.ndarray
    range_bin: np.ndarray  # (D,) int, of each point's cell
    doppler_bin: np.ndarray  # (D,) int, index into the centred Doppler axis
    xyz: np.ndarray  # (D, 3) float32, sensor frame
    doppler: np.ndarray  # (D,) float32 m/s, positive receding
    power: np.ndarray  # (D,) float32 dB over the noise estimate
    threshold_db: float

    def __len__(self) -> int:
        return len(self.range_bin)

    def point_cloud(self, stamp_ns: int, sensor: str, frame_id: str,
                    extra_fields: dict[str, np.ndarray] | None = None) -> PointCloud:
        fields = {"doppler": self.doppler, "power": self.power, **(extra_fields or {})}
        return PointCloud(int(stamp_ns), sensor, frame_id, self.xyz, fields)


class FmcwProcessor:
    """The chain for one radar config; windows and axes are computed once.

    ``process(cube)`` runs everything; ``range_doppler`` and ``detect`` split it so that a
    threshold sweep (RISFNet Fig. 8-9) transforms a cube once and detects at many factors.
    """

    def __init__(self, config: MmWaveRadarConfig, *, full_profile: bool = False) -> None:
        if not isinstance(config, MmWaveRadarConfig):
            raise ValueError(f"FmcwProcessor.config: expected a MmWaveRadarConfig, got {type(config).__name__}")
        problem = config.chirp_mismatch()
        if problem is not None:  # a point-list sensor's config may leave its chirp unset
            raise ValueError(f"sensor {config.name!r}: the signal-level path needs a chirp that gives the "
                             f"sensor's figures: {problem} (set its chirp fields, docs/mmwave.md)")
        self.config = config
        self.profile = ChirpProfile.from_config(config, full=full_profile)
        prof = self.profile
        window = (np.hanning(prof.chirps + 2)[1:-1, None, None] * np.hanning(prof.samples + 2)[None, None, 1:-1])
        self._window = window.astype(np.float32)
        #: coherent over incoherent gain of the two windows: a scatterer of amplitude ``a`` on a
        #: bin centre has the per-antenna cell SNR ``|a|^2 * window_gain`` (unit noise per sample)
        self.window_gain = float(window.sum() ** 2 / (window ** 2).sum())
        self._range_axis = prof.range_axis_m
        self._velocity_axis = prof.velocity_axis_mps
        horizontal, vertical = prof.virtual_positions
        self._azimuth_row = np.flatnonzero(vertical == 0)
        self._elevation_row = np.flatnonzero(vertical > 0)
        self._row_position = horizontal.astype(int)
        self._slot_fraction = prof.slot_of_antenna / prof.tx

    def _check_cube(self, cube) -> np.ndarray:
        cube = np.asarray(cube)
        if not np.iscomplexobj(cube):
            raise ValueError(f"ADC cube: expected complex baseband samples, got dtype {cube.dtype}")
        if cube.shape != self.profile.cube_shape:
            raise ValueError(
                f"ADC cube shape {cube.shape} does not match the config's (chirps, virtual antennas, "
                f"samples) = {self.profile.cube_shape} (adc_path_chirps_per_frame, tx/rx antennas, "
                "adc_path_samples_per_chirp)"
            )
        bad = int(cube.size - np.count_nonzero(np.isfinite(cube)))
        if bad:
            raise ValueError(f"ADC cube: {bad} non-finite samples (NaN or inf)")
        return cube

    def range_doppler(self, cube) -> RangeDoppler:
        """Windowed range and Doppler FFTs and the non-coherent RDM."""
        cube = self._check_cube(cube)
        spectrum = scipy.fft.fftn(cube.astype(np.complex64, copy=False) * self._window, axes=(0, 2),
                                  workers=1, overwrite_x=True)
        power = spectrum.real ** 2 + spectrum.imag ** 2
        rdm = np.fft.fftshift(power.mean(axis=1, dtype=np.float64).T, axes=1)
        return RangeDoppler(spectrum, rdm)

    def detect(self, rd: RangeDoppler, threshold_db: float | None = None,
               kind: CfarKind | None = None) -> FmcwDetections:
        """CFAR, peak grouping and angles (``threshold_db``/``kind``: the config's by default)."""
        cfg, prof = self.config, self.profile
        threshold = cfg.cfar_threshold_db if threshold_db is None else float(threshold_db)
        mask, noise = cfar_detect(rd.rdm, threshold, cfg.cfar_guard_cells, cfg.cfar_training_cells,
                                  kind or cfg.cfar_kind, cfg.cfar_os_rank)
        mask[0] = False  # range bin 0 holds DC and the Tx-Rx leakage on a real chip
        local_max = ndimage.maximum_filter(rd.rdm, size=3, mode=("nearest", "wrap"))
        peaks = mask & (rd.rdm >= local_max)
        cell_r, cell_d = np.nonzero(peaks)
        signed = cell_d - prof.chirps // 2
        # the spectrum's Doppler axis is unshifted
        snapshots = rd.spectrum[signed % prof.chirps, :, cell_r]  # (cells, virtual antennas)
        cell, u_y, u_z = self._angles(snapshots, signed)
        r_bin, d_bin = cell_r[cell], cell_d[cell]
        r = self._range_axis[r_bin]
        u_x = np.sqrt(np.clip(1.0 - u_y ** 2 - u_z ** 2, 0.0, 1.0))
        xyz = (r[:, None] * np.column_stack([u_x, u_y, u_z])).astype(np.float32)
        power = 10.0 * np.log10(rd.rdm[r_bin, d_bin] / np.maximum(noise[r_bin, d_bin], 1e-30))
        return FmcwDetections(rd.rdm, noise, mask, peaks, self._range_axis, self._velocity_axis,
                              r_bin, d_bin, xyz, self._velocity_axis[d_bin].astype(np.float32),
                              power.astype(np.float32), threshold)

    def _angles(self, snapshots: np.ndarray, signed_doppler: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(cell, u_y, u_z)`` per point: the detected cell it comes from and its direction
        cosines; a cell gives one point per azimuth peak (``multi_object_beamforming``)."""
        prof = self.profile
        n_fft = self.config.angle_fft_size
        if len(snapshots) == 0:
            return np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
        # TDM-MIMO: slot s transmits s/tx of a loop late, so it carries that much Doppler phase
        compensation = np.exp(-2j * np.pi * np.outer(signed_doppler / prof.chirps, self._slot_fraction))
        x = snapshots * compensation
        padded = np.zeros((len(x), n_fft), np.complex128)
        padded[:, self._row_position[self._azimuth_row]] = x[:, self._azimuth_row]
        azimuth_fft = np.fft.fft(padded, axis=1)
        spectrum = np.abs(azimuth_fft) ** 2
        strongest = spectrum.max(axis=1, keepdims=True)
        is_peak = (spectrum >= np.roll(spectrum, 1, axis=1)) & (spectrum > np.roll(spectrum, -1, axis=1))
        is_peak &= spectrum >= self.config.multi_object_beamforming * strongest
        is_peak[np.arange(len(x)), np.argmax(spectrum, axis=1)] = True
        cell, peak = np.nonzero(is_peak)
        # bin b of the FFT is the phase step 2 pi b / F per element = pi u_y
        u_y = 2.0 * (((peak + n_fft // 2) % n_fft) - n_fft // 2) / n_fft
        if len(self._elevation_row) == 0:
            return cell, u_y, np.zeros_like(u_y)
        padded[:] = 0.0
        padded[:, self._row_position[self._elevation_row]] = x[:, self._elevation_row]
        elevation_fft = np.fft.fft(padded, axis=1)
        phase = np.angle(elevation_fft[cell, peak] * np.conj(azimuth_fft[cell, peak]))
        return cell, u_y, np.clip(phase / np.pi, -1.0, 1.0)

    def process(self, cube, threshold_db: float | None = None) -> FmcwDetections:
        return self.detect(self.range_doppler(cube), threshold_db)
