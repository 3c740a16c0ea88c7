"""The RISFNet evaluation: per-band AP bookkeeping, the sweep transforms, the sources' geometry
and timing, and the projection error of eq. 1 against ground truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seawatch.config import load_config
from seawatch.eval.mmwave_projection import projection_errors, projection_table
from seawatch.eval.risfnet import (
    DEFAULT_PFA,
    FusionGeometry,
    SimulatedSource,
    bag_samples,
    false_alarm_rate,
    low_light,
    score_frames,
)


def _box(u, v, w=10.0, h=6.0):
    return [u - w / 2, v - h / 2, u + w / 2, v + h / 2]


def _truth(u, v, r, label="obstacle"):
    return {"box": _box(u, v), "label": "object", "range_m": r, "truth_label": label}


def _det(u, v, score, r=None):
    return {"box": _box(u, v), "label": "object", "score": score, "range_m": r}


def test_a_box_at_15_m_counts_in_the_10_20_band_only():
    frames = [{"detections": [_det(100, 300, 0.9, 14.0)], "truth": [_truth(100, 300, 15.0)], "s": 0.01}]
    result = score_frames(frames)
    bands = result["bands"]
    assert bands["10-20 m"]["n_truth"] == 1 and bands["10-20 m"]["tp@AP50"] == 1
    assert bands["10-20 m"]["AP50"] == pytest.approx(1.0) and bands["10-20 m"]["AP35"] == pytest.approx(1.0)
    for other in ("0-10 m", "20-30 m"):
        assert bands[other]["n_truth"] == 0 and bands[other]["tp@AP50"] == 0 and bands[other]["fp@AP50"] == 0
        assert math.isnan(bands[other]["AP50"])
    assert result["AP50"] == pytest.approx(1.0) and result["ms_per_frame"] == pytest.approx(10.0)


def test_perfect_detector_scores_one_and_no_detector_zero_in_every_band():
    truths = [_truth(100, 300, 5.0), _truth(300, 300, 12.0), _truth(500, 300, 25.0), _truth(700, 300, 18.0)]
    perfect = [{"detections": [_det(t["box"][0] + 5, 300, 0.5 + 0.1 * k, t["range_m"]) for k, t in enumerate(truths)],
                "truth": truths}]
    none = [{"detections": [], "truth": truths}]
    good, empty = score_frames(perfect), score_frames(none)
    assert good["AP50"] == pytest.approx(1.0) and good["AP35"] == pytest.approx(1.0)
    assert empty["AP50"] == 0.0 and empty["AP35"] == 0.0
    for band, n in (("0-10 m", 1), ("10-20 m", 2), ("20-30 m", 1)):
        assert good["bands"][band]["n_truth"] == n and good["bands"][band]["AP50"] == pytest.approx(1.0)
        assert empty["bands"][band]["AP50"] == 0.0


def test_a_false_positive_counts_in_the_band_of_its_range_and_lowers_ap():
    truths = [_truth(100, 300, 15.0)]
    frames = [{"detections": [_det(600, 300, 0.95, 5.0), _det(100, 300, 0.5, 15.0)], "truth": truths}]
    bands = score_frames(frames)["bands"]
    assert bands["0-10 m"]["fp@AP50"] == 1 and bands["10-20 m"]["fp@AP50"] == 0
    assert bands["10-20 m"]["AP50"] == pytest.approx(1.0)  # the FP is another band's
    assert score_frames(frames)["AP50"] == pytest.approx(0.5, abs=0.01)  # overall: precision 1/2 at recall 1


def test_ignored_truths_and_their_detections_are_left_out():
    truths = [_truth(100, 300, 15.0), _truth(400, 300, 28.0, "buoy_yellow")]
    frames = [{"detections": [_det(400, 300, 0.99, 28.0), _det(100, 300, 0.6, 15.0)], "truth": truths}]
    everything, waste = score_frames(frames), score_frames(frames, ignore=("buoy_",))
    assert everything["n_truth"] == 2 and waste["n_truth"] == 1
    assert waste["fp@AP50"] == 0 and waste["AP50"] == pytest.approx(1.0)
    assert waste["bands"]["20-30 m"]["n_truth"] == 0


def test_cfar_threshold_factor_in_db():
    assert false_alarm_rate(0.0) == pytest.approx(DEFAULT_PFA)
    t0 = -math.log(DEFAULT_PFA)
    assert -math.log(false_alarm_rate(3.0)) / t0 == pytest.approx(10 ** 0.3)
    assert -math.log(false_alarm_rate(-6.0)) / t0 == pytest.approx(10 ** -0.6)


def test_low_light_scales_the_mean_level_and_adds_noise():
    image = np.full((60, 80, 3), 160, np.uint8)
    assert low_light(image, 1.0, np.random.default_rng(0)) is image
    for b in (0.6, 0.35, 0.2):
        out = low_light(image, b, np.random.default_rng(1))
        assert out.dtype == np.uint8 and out.shape == image.shape
        assert out.mean() == pytest.approx(160 * b, rel=0.05)  # the encoded level scales by b
        assert out.std() > 2.0  # shot and read noise
        assert np.array_equal(out, low_light(image, b, np.random.default_rng(1)))  # seeded
    noisier = [low_light(image, b, np.random.default_rng(2)).std() / (160 * b) for b in (0.6, 0.2)]
    assert noisier[1] > 1.5 * noisier[0]  # relative noise grows as the light falls
    with pytest.raises(ValueError, match="brightness"):
        low_light(image, 0.0, np.random.default_rng(0))


def test_geometry_projects_a_point_ahead_where_the_mounts_say():
    g = FusionGeometry.from_config(load_config("floatwaste"))
    assert g.radar == "mmwave" and g.radar_height_m == pytest.approx(0.5) and g.cam.name == "front"
    # radar (0.7, 0, 0.5) m, camera (0.6, 0, 0.8) m pitched 5 deg down: a point 10 m ahead of the
    # radar at its height is 0.3 m below and 10.1 m ahead of the camera
    u, v = g.camera.project(g.optical_from_radar.apply(np.array([[10.0, 0.0, 0.0]])))[0]
    angle = math.radians(5.0) - math.atan2(0.3, 10.1)  # above the optical axis
    assert u == pytest.approx(640.0, abs=0.01)
    assert v == pytest.approx(360.0 - 914.0 * math.tan(angle), abs=0.05)


def test_simulated_source_windows_and_attitude():
    src = SimulatedSource(2000, sea_state=3)
    t = src.frame_times(3)[1]
    sample = src.sample(t)
    stamps = [c.stamp_ns for c, _ in sample.clouds]
    assert len(stamps) == 3 and stamps == sorted(stamps) and stamps[-1] <= sample.stamp_ns
    assert sample.stamp_ns - stamps[0] < 0.35e9  # three 10 Hz frames
    true_pitch = src.world.ownship(t).pitch
    assert abs(sample.pitch_rad - true_pitch) < math.radians(0.6)  # the IMU's 0.1 deg noise
    assert sample.truth and all(t["range_m"] > 0 for t in sample.truth)
    # a higher CFAR threshold keeps a subset of the same draws: never more target points
    n = [int(np.sum(c.fields["object_id"] > 0)) for db in (0.0, 6.0) for c, _ in src.clouds(t, db)[-1:]]
    assert n[1] <= n[0]


def test_bag_samples_pair_frames_with_truth_and_the_clouds_before_them(tmp_path):
    from seawatch.api import simulate

    bag = tmp_path / "fw.mcap"
    simulate("floating-waste", bag, seed=2001, duration_s=1.0)
    geometry, samples = bag_samples(bag)
    got = list(samples)
    assert geometry.radar == "mmwave" and len(got) == 15  # 15 Hz camera, 1 s
    for s in got[3:]:
        stamps = [c.stamp_ns for c, _ in s.clouds]
        assert len(stamps) == 3 and stamps[-1] <= s.stamp_ns < stamps[-1] + 100_000_000
        assert s.pitch_rad is not None and s.truth
    assert len(list(bag_samples(bag, max_frames=4)[1])) == 4


def test_compensated_projection_beats_direct_under_pitch():
    """Sea state 3 (pitch 1.8 deg, roll 3.5 deg significant amplitude): eq. 1 with the IMU pitch
    lands the points within a fifth of the direct projection's vertical error (whose z comes
    from a 10 deg elevation estimate), and no worse than fixed height."""
    src = SimulatedSource(2003, sea_state=3)
    table = projection_table(projection_errors(src, src.radar_times[5:60:5]))
    comp, direct, fixed = (table[m]["all"] for m in ("compensated", "direct", "fixed_height"))
    assert comp["n"] >= 30
    assert comp["median_v_px"] < 0.2 * direct["median_v_px"]
    assert comp["p90_v_px"] < 0.3 * direct["p90_v_px"]
    assert comp["median_v_px"] <= 1.1 * fixed["median_v_px"]
