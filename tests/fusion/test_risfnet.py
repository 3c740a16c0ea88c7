"""The shipped RISFNet-style detectors (ONNX Runtime): contract, errors, a can at 10 m."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("onnxruntime")

from seawatch.fusion.risfnet import (  # noqa: E402
    BAND_HW,
    CLASSES,
    DEFAULT_MODELS,
    RPDM_HW,
    SIGMA_PX,
    RisfnetDetector,
    horizon_band,
)
from seawatch.fusion.rpdm import N_FRAMES, RpdmWindow  # noqa: E402


@pytest.mark.parametrize("kind", ["fusion", "image"])
def test_shipped_models_load_and_their_metadata_agree(kind):
    det = RisfnetDetector(kind=kind)
    assert det.path == DEFAULT_MODELS[kind] and det.path.stat().st_size <= 10 * 2**20
    assert det.kind == kind and det.n_frames == N_FRAMES == 3 and det.classes == CLASSES
    assert det.band_hw == BAND_HW and det.rpdm_hw == RPDM_HW
    assert det.sigma_px == pytest.approx(SIGMA_PX, abs=1e-3)
    inputs = [i.name for i in det.session.get_inputs()]
    assert inputs == (["image", "rpdm"] if kind == "fusion" else ["image"])
    # the configuration's expectations, met
    RisfnetDetector(kind=kind, input_size=(BAND_HW[1], BAND_HW[0]), classes=CLASSES, n_frames=3)


def test_bad_files_and_disagreeing_configs_name_the_file_and_field(tmp_path):
    bad = tmp_path / "broken.onnx"
    bad.write_bytes(b"not a model" * 10)
    with pytest.raises(ValueError, match="broken.onnx.*not a readable ONNX"):
        RisfnetDetector(bad)
    with pytest.raises(ValueError, match="missing.onnx.*not found"):
        RisfnetDetector(tmp_path / "missing.onnx")
    with pytest.raises(ValueError, match=r"risfnet.onnx.*input_size.*metadata_props.input_width/input_height"):
        RisfnetDetector(kind="fusion", input_size=(640, 256))
    with pytest.raises(ValueError, match=r"risfnet.onnx.*classes.*metadata_props.classes"):
        RisfnetDetector(kind="fusion", classes=("bottle", "can"))
    with pytest.raises(ValueError, match=r"risfnet_image.onnx.*metadata_props.kind is 'image'"):
        RisfnetDetector(DEFAULT_MODELS["image"], kind="fusion")
    with pytest.raises(ValueError, match="kind"):
        RisfnetDetector(kind="radar")


def test_a_model_without_a_metadata_field_is_refused(tmp_path):
    onnx = pytest.importorskip("onnx")
    model = onnx.load(str(DEFAULT_MODELS["fusion"]))
    kept = [p for p in model.metadata_props if p.key != "rpdm_std"]
    del model.metadata_props[:]
    model.metadata_props.extend(kept)
    path = tmp_path / "no_std.onnx"
    onnx.save(model, str(path))
    with pytest.raises(ValueError, match=r"no_std.onnx: metadata_props.rpdm_std"):
        RisfnetDetector(path)


def test_detect_checks_its_inputs():
    det = RisfnetDetector(kind="fusion")
    image = np.zeros((720, 1280, 3), np.uint8)
    with pytest.raises(ValueError, match=r"rpdm must be \(3, 3, 64, 320\)"):
        det.detect(image, np.zeros((2, 3, 64, 320), np.float32))
    with pytest.raises(ValueError, match="uint8"):
        det.detect(image.astype(np.float32), None)


def _world(seed):
    from seawatch.sim.camera import CameraSimulator
    from seawatch.sim.mmwave import MmWaveSimulator
    from seawatch.sim.nav import ImuSimulator
    from seawatch.sim.presets import build_preset
    from seawatch.sim.world import World
    from seawatch.train.risfnet_data import optical_from_radar

    # one can 10 m ahead of the camera, the own boat creeping towards it
    scenario = build_preset("floating-waste", seed, objects=[{"type": "can", "x_m": 0.8, "y_m": 10.6}],
                            ownship={"speed_mps": 0.3, "waypoints": [[0.0, 100.0]]})
    world = World(scenario)
    sensors = {s.type: s for s in world.config.sensors}
    cam, radar, imu = sensors["camera"], sensors["mmwave_radar"], sensors["imu"]
    return (world, CameraSimulator(world, cam), MmWaveSimulator(world, radar), ImuSimulator(world, imu),
            optical_from_radar(world, cam.name, radar.name), float(world.base_from_sensor(radar.name).translation[2]))


def _box_iou(a, b):
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]) + 1)
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]) + 1)
    area = (a[2] - a[0] + 1) * (a[3] - a[1] + 1) + (b[2] - b[0] + 1) * (b[3] - b[1] + 1)
    return ix * iy / (area - ix * iy)


def test_fusion_model_finds_a_can_at_10_m_on_an_unseen_seed():
    from scipy.spatial.transform import Rotation

    world, cam, radar, imu, t_optical_radar, height = _world(950)  # not a training, validation or test seed
    base_from_imu = world.base_from_sensor("imu").rotation.inv()
    det = RisfnetDetector(kind="fusion")
    window = RpdmWindow()
    found, pushed = [], -1.0
    for t in (0.4, 0.8, 1.2):
        for tr in radar.sample_times()[radar.sample_times() <= t + 1e-9][-N_FRAMES:]:
            if tr <= pushed:
                continue
            pushed = float(tr)
            msg = imu.measure(float(tr))[0].message
            pitch = float((Rotation.from_quat(msg.orientation_xyzw) * base_from_imu).as_euler("ZYX")[1])
            window.push(radar.measure(float(tr))[0].message, pitch)
        image, truth = cam.render(t)
        can = next(o for o in truth["objects"] if o["type"] == "can")
        assert 8.5 < can["range_m"] < 10.5
        rpdm = det.rpdm_for(window, world.stamp_ns(t), cam.camera, t_optical_radar, height)
        assert rpdm.shape == (3, 3, *RPDM_HW) and rpdm[-1, 2].max() > 0  # the radar sees the can
        boxes = det.detect(image, rpdm)
        best = max((_box_iou(b.box, can["box"]), b.score) for b in boxes) if boxes else (0.0, 0.0)
        found.append(best[0] >= 0.4 and best[1] >= det.score_threshold)
        # nothing else is in the water: at most one stray box
        assert sum(_box_iou(b.box, can["box"]) < 0.1 for b in boxes) <= 1
    assert all(found), found


def test_the_band_follows_the_imu_pitch():
    world, cam, _, _, t_optical_radar, height = _world(950)
    level = horizon_band(cam.camera, t_optical_radar, 0.0, height)
    assert level == RisfnetDetector(kind="image").meta["nominal_crop"]
    nose_down = horizon_band(cam.camera, t_optical_radar, 0.02, height)
    # pitching 0.02 rad nose-down lifts the horizon by about fy * 0.02 = 18 px
    assert level[1] - nose_down[1] == pytest.approx(914.0 * 0.02, abs=1.5)
    assert nose_down[3] - nose_down[1] == BAND_HW[0] and nose_down[2] == 1280
