"""The FMCW chain (range FFT, Doppler FFT, CFAR, peak grouping, angle FFT) on synthetic cubes."""

import math

import numpy as np
import pydantic
import pytest

from seawatch.config import MmWaveRadarConfig, load_config
from seawatch.radar import (
    ChirpProfile,
    FmcwProcessor,
    cfar_detect,
    design_false_alarm_rate,
    threshold_for_false_alarm_rate,
    training_cell_count,
)
from seawatch.sim.mmwave_adc import Scatterers, adc_cube


@pytest.fixture(scope="module")
def config() -> MmWaveRadarConfig:
    return load_config("floatwaste").sensor("mmwave")


@pytest.fixture(scope="module")
def processor(config) -> FmcwProcessor:
    return FmcwProcessor(config)


def _scatterers(targets) -> Scatterers:
    """``targets``: (range m, range rate m/s, azimuth rad, elevation rad, snr linear)."""
    t = np.asarray(targets, float).reshape(-1, 5)
    r, v, az, el, snr = t.T
    xyz = r[:, None] * np.column_stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    return Scatterers(xyz, v, snr, np.arange(1, len(t) + 1, dtype=np.int32))


def _cube(processor, targets, seed=0):
    return adc_cube(processor, _scatterers(targets), np.random.default_rng(seed))


def test_defaults_reproduce_the_papers_awr1843_figures(config):
    full = ChirpProfile.from_config(config, full=True)
    # RISFNet sec. 4.1: 30 m, 0.04 m, 4.10 m/s, 0.03 m/s
    assert full.max_range_m == pytest.approx(30.0, rel=0.01)
    assert full.range_resolution_m == pytest.approx(0.04, rel=0.01)
    assert full.max_velocity_mps == pytest.approx(4.10, rel=0.01)
    assert full.velocity_resolution_mps == pytest.approx(0.03, rel=0.01)
    assert full.cube_shape == (273, 12, 750)
    assert config.bandwidth_hz == pytest.approx(299792458.0 / (2 * 0.04), rel=0.001)
    # the signal-level path: same maximum range and velocity, the first 256 samples, 64 loops
    path = ChirpProfile.from_config(config)
    assert path.cube_shape == (64, 12, 256)
    assert (path.max_range_m, path.max_velocity_mps) == (full.max_range_m, full.max_velocity_mps)
    assert path.range_resolution_m == pytest.approx(0.1171, abs=1e-4)
    assert path.velocity_resolution_mps == pytest.approx(0.1281, abs=1e-4)


@pytest.mark.parametrize("target", [(12.3, -1.7, math.radians(20), math.radians(5)),
                                    (4.05, 0.6, math.radians(-35), 0.0),
                                    (27.5, 3.2, math.radians(50), math.radians(-8))])
def test_a_single_scatterer_is_recovered_within_one_cell(processor, target):
    r, v, az, el = target
    det = processor.process(_cube(processor, [(r, v, az, el, 3000.0)]))
    prof = processor.profile
    assert len(det) == 1
    r_det = float(np.linalg.norm(det.xyz[0]))
    assert r_det == pytest.approx(r, abs=prof.range_resolution_m)
    assert float(det.doppler[0]) == pytest.approx(v, abs=prof.velocity_resolution_mps)
    az_det = math.atan2(det.xyz[0, 1], det.xyz[0, 0])
    # one bin of the 64-point angle FFT is 2/64 in sin(azimuth)
    assert math.sin(az_det) * math.cos(el) == pytest.approx(math.sin(az) * math.cos(el), abs=2 / 64)
    el_det = math.asin(det.xyz[0, 2] / r_det)
    assert el_det == pytest.approx(el, abs=math.radians(4))  # the crude lambda/2 elevation pair
    assert float(det.power[0]) > 25.0


def test_two_targets_two_bins_apart_are_resolved_one_bin_apart_merge(processor):
    prof = processor.profile
    dr, dv = prof.range_resolution_m, prof.velocity_resolution_mps
    r0, v0 = 40 * dr, 8 * dv  # on bin centres: the Hann main lobe is 2 bins wide at -6 dB
    for offset, expected in ((2, 2), (1, 1)):
        in_range = processor.process(_cube(processor, [(r0, v0, 0.2, 0, 5000), (r0 + offset * dr, v0, 0.2, 0, 5000)], 3))
        in_doppler = processor.process(_cube(processor, [(r0, v0, 0.2, 0, 5000), (r0, v0 + offset * dv, 0.2, 0, 5000)], 3))
        assert len(in_range) == expected
        assert len(in_doppler) == expected
    resolved = processor.process(_cube(processor, [(r0, v0, 0.2, 0, 5000), (r0 + 2 * dr, v0, 0.2, 0, 5000)], 3))
    np.testing.assert_allclose(np.sort(np.linalg.norm(resolved.xyz, axis=1)), [r0, r0 + 2 * dr], atol=1e-4)


def test_two_bottles_in_one_cell_give_two_points_by_multi_object_beamforming(processor):
    det = processor.process(_cube(processor, [(10.0, 0.0, math.radians(-30), 0, 2000),
                                              (10.0, 0.0, math.radians(25), 0, 2000)], 5))
    azimuths = np.sort(np.degrees(np.arctan2(det.xyz[:, 1], det.xyz[:, 0])))
    np.testing.assert_allclose(azimuths, [-30, 25], atol=3.0)


@pytest.mark.parametrize("kind", ["ca", "os"])
def test_false_alarm_rate_on_noise_matches_the_design(config, kind):
    training = training_cell_count(config.cfar_guard_cells, config.cfar_training_cells)
    design = 1e-3
    threshold = threshold_for_false_alarm_rate(design, kind, training, 12, config.cfar_os_rank)
    assert design_false_alarm_rate(threshold, kind, training, 12, config.cfar_os_rank) == pytest.approx(design, rel=1e-3)
    processor = FmcwProcessor(config.model_copy(update={"cfar_kind": kind}))
    rng = np.random.default_rng(7)
    alarms = cells = 0
    for _ in range(12):
        det = processor.detect(processor.range_doppler(adc_cube(processor, _scatterers([]), rng)), threshold)
        alarms += int(det.cfar_mask.sum())
        cells += det.cfar_mask[1:].size  # range bin 0 is never detected
    measured = alarms / cells
    # the windows correlate neighbouring cells, which the design (independent cells) ignores
    assert design / 2 < measured < design * 2


def test_design_false_alarm_rates_match_the_closed_forms_for_one_antenna():
    alpha_db, k = 10.0, 16
    alpha = 10 ** (alpha_db / 10)
    assert design_false_alarm_rate(alpha_db, "ca", k, 1) == pytest.approx((1 + alpha / k) ** -k, rel=1e-6)
    rank = 12  # Rohling: prod_{i<rank} (K - i) / (K - i + alpha)
    closed = np.prod([(k - i) / (k - i + alpha) for i in range(rank)])
    assert design_false_alarm_rate(alpha_db, "os", k, 1, os_rank=rank / k) == pytest.approx(closed, rel=1e-4)


def test_os_cfar_keeps_a_weak_target_beside_a_strong_one_where_ca_masks_it(config):
    prof = ChirpProfile.from_config(config)
    dr = prof.range_resolution_m
    targets = [(60 * dr, 1.0, 0.1, 0, 1e5), (65 * dr, 1.0, 0.1, 0, 300.0)]  # 50 dB and 25 dB, 5 bins apart
    found = {}
    for kind in ("ca", "os"):
        processor = FmcwProcessor(config.model_copy(update={"cfar_kind": kind}))
        det = processor.process(_cube(processor, targets, 11))
        found[kind] = np.round(np.linalg.norm(det.xyz, axis=1) / dr).astype(int).tolist()
    assert 60 in found["ca"] and 65 not in found["ca"]
    assert 60 in found["os"] and 65 in found["os"]


def test_cfar_mask_is_the_threshold_over_the_noise_estimate():
    power = np.ones((64, 32))
    power[30, 10] = 100.0
    mask, noise = cfar_detect(power, 10.0, (1, 1), (4, 2), "ca")
    assert mask.sum() == 1 and mask[30, 10]
    assert noise[30, 10] == pytest.approx(1.0)
    # the Doppler axis wraps: a target in the first Doppler bin raises the last bins' estimate
    power[30, 0] = 1000.0
    _, noise = cfar_detect(power, 10.0, (1, 1), (4, 2), "ca")
    assert noise[30, 30] > 10.0


def test_velocity_beyond_the_maximum_aliases(processor):
    prof = processor.profile
    v = prof.max_velocity_mps + 0.6
    det = processor.process(_cube(processor, [(15.0, v, 0.0, 0.0, 3000.0)]))
    assert len(det) == 1
    assert float(det.doppler[0]) == pytest.approx(v - 2 * prof.max_velocity_mps, abs=prof.velocity_resolution_mps)


def test_inconsistent_chirps_are_rejected_naming_the_field(config):
    base = config.model_dump()
    cases = {
        "max_velocity_mps": {"idle_time_s": 20e-6},
        "range_resolution_m": {"bandwidth_hz": 2.0e9},
        "adc_samples_per_chirp": {"adc_samples_per_chirp": 1000},
        "max_range_m": {"sample_rate_hz": 9e6, "adc_samples_per_chirp": 675},  # 27 m
        "chirps_per_frame": {"chirps_per_frame": 500, "velocity_resolution_mps": 0.0164},
        "adc_path_samples_per_chirp": {"adc_path_samples_per_chirp": 800},
    }
    for field, change in cases.items():
        with pytest.raises(pydantic.ValidationError, match=field):
            MmWaveRadarConfig(**{**base, **change})


def test_bad_cubes_get_an_error_naming_the_problem(processor):
    good = _cube(processor, [])
    with pytest.raises(ValueError, match="cube shape"):
        processor.process(good[:, :8])
    with pytest.raises(ValueError, match="complex"):
        processor.process(good.real)
    bad = good.copy()
    bad[3, 2, 100] = np.nan
    with pytest.raises(ValueError, match="1 non-finite"):
        processor.process(bad)


def test_the_chain_is_deterministic(processor):
    cube = _cube(processor, [(8.0, -0.5, 0.3, 0.0, 500.0), (20.0, 1.5, -0.4, 0.0, 200.0)], 9)
    a, b = processor.process(cube), processor.process(cube.copy())
    assert a.xyz.tobytes() == b.xyz.tobytes()
    assert a.power.tobytes() == b.power.tobytes()
    again = _cube(processor, [(8.0, -0.5, 0.3, 0.0, 500.0), (20.0, 1.5, -0.4, 0.0, 200.0)], 9)
    assert again.tobytes() == cube.tobytes()


def test_point_cloud_carries_the_point_level_fields(processor):
    det = processor.process(_cube(processor, [(9.0, 0.4, 0.0, 0.0, 1000.0)]))
    cloud = det.point_cloud(123, "mmwave", "mmwave", {"object_id": np.ones(len(det), np.int32)})
    assert cloud.stamp_ns == 123 and cloud.frame_id == "mmwave"
    assert set(cloud.fields) == {"doppler", "power", "object_id"}
    assert cloud.fields["doppler"].dtype == np.float32 and cloud.xyz.dtype == np.float32


def test_a_point_list_config_without_a_chirp_stays_valid_but_the_adc_path_refuses_it():
    """A recording made before the chirp fields existed (max_velocity_mps 5, no chirp) still
    loads; only the signal-level path, which needs the chirp, refuses it, naming the field."""
    old = MmWaveRadarConfig(name="mmwave", topic="/mmwave/points", frame_id="mmwave", rate_hz=10,
                            max_velocity_mps=5.0)
    assert "max_velocity_mps" in old.chirp_mismatch()
    with pytest.raises(ValueError, match="signal-level path needs a chirp.*max_velocity_mps"):
        FmcwProcessor(old)
    assert MmWaveRadarConfig(**old.model_dump()) == old  # a dump reloads
    with pytest.raises(pydantic.ValidationError, match="max_velocity_mps"):
        MmWaveRadarConfig(**{**old.model_dump(), "idle_time_s": 5e-6})  # a chirp of its own: checked
