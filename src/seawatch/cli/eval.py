"""``seawatch eval ...``: evaluate the stages against ground truth.

* ``tracking``: GOSPA/OSPA and track statistics of the trackers on the Autoferry dataset;
* ``pointcloud``: precision, recall and centroid RMSE of lidar/radar obstacles per range band;
* ``horizon``: sea-sky line detectors on simulated frames, a bag or labelled images;
* ``detection``: AP, precision/recall and range error of the camera detector;
* ``detection-tables``: the markdown tables of ``docs/camera-detection.md`` from saved results;
* ``segmentation``: water / sky / obstacle IoU and water-edge error of the segmenter.
"""

from __future__ import annotations

import json
import time
from contextlib import nullcontext
from functools import partial
from pathlib import Path
from typing import Any

import typer

from seawatch.cli._format import JSON_OPTION, fail, fmt, print_json, print_table

__all__ = ["doc_tables", "eval_app", "markdown_rows"]

eval_app = typer.Typer(help="Evaluate stages against ground truth (tracking, pointcloud, horizon, detection).",
                       no_args_is_help=True)

# -- tracking ----------------------------------------------------------------------------------

ALL_SENSORS = ["lidar", "radar", "eo", "ir"]
_TRACKING_COLUMNS = ["scenario", "sensors", "mode", "gospa_mean", "gospa_localisation", "gospa_missed",
                     "gospa_false", "ospa_mean", "track_breaks", "id_switches", "false_tracks", "rmse_m",
                     "coverage"]


def _fusion_override(text: str):
    """The Autoferry phase-two FusionConfig with the fields of the JSON object ``text`` replaced."""
    from seawatch.config import ConfigError
    from seawatch.config.tracking import fusion_config_from_dict
    from seawatch.datasets.autoferry import autoferry_fusion_config

    try:
        update = json.loads(text)
        if not isinstance(update, dict):
            raise ValueError("expected a JSON object")
        return fusion_config_from_dict({**autoferry_fusion_config().model_dump(), **update}, "--fusion-override")
    except ConfigError as exc:
        fail(f"eval tracking: {exc}")
    except ValueError as exc:
        fail(f"eval tracking: --fusion-override: {exc}")


def _sensor_sets(sensors: str, each_sensor: bool) -> list[list[str]]:
    """The sensor sets to score: every chosen sensor alone (``each_sensor``), then all together."""
    chosen = [s.strip() for s in sensors.split(",") if s.strip()]
    unknown = set(chosen) - set(ALL_SENSORS)
    if unknown:
        fail(f"eval tracking: unknown sensors {sorted(unknown)}; known: {ALL_SENSORS}")
    return ([[s] for s in chosen] if each_sensor and len(chosen) > 1 else []) + [chosen]


def _track_writer(handle):
    """An ``on_estimate`` callback writing every scored estimate to ``handle`` (JSON lines)."""
    def on_estimate(scenario, sens, mode, stamp, est):
        for tid, xy in est.items():
            handle.write(json.dumps({"scenario": scenario, "sensors": ",".join(sens), "mode": mode,
                                     "time": stamp * 1e-9, "track_id": int(tid), "north": float(xy[1]),
                                     "east": float(xy[0])}) + "\n")
    return on_estimate


def _print_loso(root: Path, sets: list[list[str]], modes: list[str], as_json: bool) -> None:
    """``eval tracking --loso``: the leave-one-scenario-out rows of every sensor set and mode."""
    from seawatch.eval.tracking import evaluate_loso

    start = time.perf_counter()
    rows = [row for sens in sets for mode in (modes if len(sens) > 1 else ["phase_one"])
            for row in evaluate_loso(root, mode, sens)]
    if as_json:
        print_json({"loso": rows, "elapsed_s": time.perf_counter() - start}, indent=1)
        return
    print_table(rows, ["scenario", "sensors", "mode", "loso_gospa_mean", "in_sample_gospa_mean", "chosen"],
                spec=".2f", missing=None, title="Autoferry leave-one-scenario-out GOSPA (c=20 m, p=2, alpha=2)")


@eval_app.command("tracking")
def tracking(
    autoferry: Path | None = typer.Option(None, help="Autoferry dataset folder (scenarioN/ inside)"),
    bag: Path | None = typer.Option(None, help="simulated bag (not yet supported)"),
    sensors: str = typer.Option("lidar,radar,eo,ir", help="comma-separated sensors to fuse"),
    modes: str = typer.Option("phase_two,single_stage", help="phase_two, single_stage, ipda, stonesoup"),
    each_sensor: bool = typer.Option(True, help="also score every sensor alone"),
    as_json: bool = typer.Option(False, "--json", help="print JSON instead of a table"),
    save_tracks: Path | None = typer.Option(None, help="write every scored estimate (JSON lines)"),
    fusion_override: str | None = typer.Option(
        None,
        help="JSON object of FusionConfig fields that replace the Autoferry phase-two settings "
        "(a sensitivity sweep), e.g. '{\"prior_existence_probability\": 0.4}'",
    ),
    loso: bool = typer.Option(
        False, help="leave-one-scenario-out: each scenario scored with the settings chosen on the "
        "others (seawatch.eval.tracking.LOSO_GRIDS), beside the in-sample figure"),
) -> None:
    """GOSPA/OSPA, breaks, switches, false tracks, RMSE and coverage per scenario.

    JSON keys: results (one row per scenario, sensor set and mode), detections (precision and
    recall per scenario), elapsed_s
    """
    if bag is not None:
        fail("eval tracking --bag: not yet implemented (the bag reader is in progress)")
    if autoferry is None:
        fail("eval tracking: give --autoferry DIR")
    if not autoferry.is_dir():
        fail(f"eval tracking: {autoferry}: no such folder")
    from seawatch.eval.tracking import detection_precision_recall, evaluate_autoferry

    fusion_config = _fusion_override(fusion_override) if fusion_override else None
    sets = _sensor_sets(sensors, each_sensor)
    if loso:
        _print_loso(autoferry, sets, modes.split(","), as_json)
        return
    with save_tracks.open("w") if save_tracks else nullcontext() as handle:
        start = time.perf_counter()
        results = evaluate_autoferry(autoferry, sets, modes.split(","), fusion_config,
                                     on_estimate=_track_writer(handle) if handle else None)
    elapsed = time.perf_counter() - start
    if as_json:
        from seawatch.datasets.autoferry import list_scenarios, load_scenario

        pr = {f.name: detection_precision_recall(load_scenario(f)) for f in list_scenarios(autoferry)}
        print_json({"results": results, "detections": pr, "elapsed_s": elapsed}, indent=1)
        return
    print_table(results, _TRACKING_COLUMNS, spec=".2f", missing=None,
                title=f"Autoferry tracking (GOSPA c=20 m, p=2, alpha=2; {elapsed:.0f} s)")


# -- point clouds ------------------------------------------------------------------------------

_f2 = partial(fmt, spec=".2f", floats_only=False, finite=True)  # "-" for None, NaN and inf


def _print_pointcloud_report(report: dict) -> None:
    rows = [{"range band (m)": band, "TP": str(m["tp"]), "FP": str(m["fp"]), "FN": str(m["fn"]),
             "land FP": str(m["land_fp"]), "precision": _f2(m["precision"]), "recall": _f2(m["recall"]),
             "RMSE (m)": _f2(m["centroid_rmse_m"])} for band, m in report["bands"].items()]
    print_table(rows, ["range band (m)", "TP", "FP", "FN", "land FP", "precision", "recall", "RMSE (m)"],
                title=f"{report['sensor']} obstacles ({report['frames']} frames, "
                      f"chart masking {'on' if report['chart_masking'] else 'off'})")


@eval_app.command("pointcloud")
def eval_pointcloud(
    bag: Path = typer.Option(..., "--bag", exists=True, help="a bag recorded by seawatch simulate"),
    sensor: str = typer.Option("lidar", "--sensor", help="lidar or radar (a sensor name)"),
    json_out: bool = typer.Option(False, "--json", help="emit JSON instead of a table"),
    chart: bool = typer.Option(False, "--chart", help="mask the scenario's charted land"),
) -> None:
    """Precision, recall and centroid RMSE of cluster obstacles per range band.

    JSON keys: sensor, frames, chart_masking, bands (tp, fp, fn, land_fp, precision, recall,
    centroid_rmse_m per band)
    """
    from seawatch.eval.pointcloud import bag_frames, evaluate_sensor
    from seawatch.io.bag import config_from_bag, scenario_from_bag
    from seawatch.sim.world import World

    try:
        world = World(scenario_from_bag(bag), config_from_bag(bag))
        world.config.sensor(sensor)
    except (ValueError, KeyError) as exc:
        fail(f"error: {exc}")
    report = evaluate_sensor(bag_frames(bag, sensor), world, sensor, chart=chart)
    if json_out:
        print_json(report, indent=2, clean=True)
    else:
        _print_pointcloud_report(report)


# -- horizon -----------------------------------------------------------------------------------


def _horizon_samples(simulate, bag, images, labels, frames, weather, sea_state, time_of_day, seed) -> list:
    """The frames with horizon truth from exactly one source (``BadParameter`` otherwise)."""
    from seawatch.eval.horizon import bag_frames, labelled_images, simulated_frames

    if sum(x is not None for x in (simulate, bag, images)) != 1:
        raise typer.BadParameter("give exactly one of --simulate, --bag, --images (with --labels)")
    if simulate is not None:
        return list(simulated_frames(simulate, frames, weather, sea_state, time_of_day, seed))
    if bag is not None:
        return list(bag_frames(bag))
    if labels is None:
        raise typer.BadParameter("--images needs --labels")
    return list(labelled_images(images, labels))


def _svm_model(svm_model, modality, samples):
    """The SVM model: read from ``--svm-model``, else the one shipped for ``--modality`` (``auto``:
    thermal when every image is single-channel, else visible)."""
    from seawatch.camera.horizon import SvmModel, modality_of, shipped_model

    if modality not in ("auto", "visible", "thermal"):
        raise typer.BadParameter(f"--modality: expected auto, visible or thermal, got {modality!r}")
    if svm_model is not None:
        return SvmModel.load(svm_model)
    if modality == "auto":
        modality = "thermal" if samples and all(modality_of(s.image) == "thermal" for s in samples) else "visible"
    return shipped_model(modality)


def _honest_samples(samples, model, simulate, seed, source) -> tuple[list, int]:
    """``samples`` less the model's training images; ``ValueError`` when none is left or the
    simulated preset and seed were trained on."""
    from seawatch.eval.horizon import check_simulated_sources, without_training_images

    if simulate is not None:
        check_simulated_sources(model, simulate, seed)
    kept, excluded = without_training_images(samples, model)
    if samples and not kept:
        raise ValueError(f"all {len(samples)} images were used to train the svm model ({source}): score them with "
                         "--split time (each half by a model trained on the other), or give --svm-model trained "
                         "without them")
    return kept, excluded


@eval_app.command("horizon")
def eval_horizon(
    method: str = typer.Option("gradient", help="ettinger, svm, imu, gradient, hough, segment, or imu+METHOD (fused)"),
    simulate: str = typer.Option(None, help="scenario preset to render (e.g. open-sea)"),
    frames: int = typer.Option(20, help="frames to render with --simulate"),
    weather: str = typer.Option("sunny", help="sunny, cloudy, rainy, fog"),
    sea_state: int = typer.Option(2, help="0-5"),
    time_of_day: str = typer.Option("day", help="day, dusk, night"),
    seed: int = typer.Option(0),
    bag: Path = typer.Option(None, help="recorded bag with camera frames and horizon truth"),
    images: Path = typer.Option(None, help="folder the label paths are relative to"),
    labels: Path = typer.Option(None, help="labels.jsonl: {image, x: [...], y: [...]} per line"),
    svm_model: Path = typer.Option(None, help="SVM model JSON (method svm; default: the shipped model)"),
    modality: str = typer.Option("auto", help="shipped SVM model: visible, thermal, or auto (thermal when every "
                                 "image is single-channel)"),
    split: str = typer.Option("none", help="none, or time (labelled images: train or choose parameters on one "
                              "half, score the other, both ways)"),
    imu_sigma_deg: float = typer.Option(0.2, help="IMU attitude noise added to the true attitude (method imu)"),
    threads: int = typer.Option(1, help="cv2.setNumThreads"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
    per_image: bool = typer.Option(False, help="include per-image errors in the JSON"),
) -> None:
    """Errors of METHOD against ground truth: position at the centre column and angle.

    An SVM model never scores its training images: they are left out (counted in
    excluded_training_images), and a simulated preset and seed it was trained on is refused.

    JSON keys: method, n, median_position_error_px, median_position_error_frac, median_angle_error_deg,
    p95_position_error_frac, ms_per_image_median; with --split time: method, split, n, folds, held_out
    """
    import cv2
    import numpy as np

    from seawatch.camera.horizon.svm import shipped_model_path
    from seawatch.eval.horizon import evaluate, evaluate_time_split

    cv2.setNumThreads(int(threads))
    if split not in ("none", "time") or (split == "time" and images is None):
        raise typer.BadParameter("--split: none, or time with --images and --labels")
    try:
        samples = _horizon_samples(simulate, bag, images, labels, frames, weather, sea_state, time_of_day, seed)
        base, _, fused = method.partition("+")
        image_method = fused if base == "imu" and fused else None
        model = _svm_model(svm_model, modality, samples) if (image_method or base) == "svm" else None
        if split == "time":
            result = evaluate_time_split(samples, method, model, labels.name if labels else None)
        else:
            excluded = 0
            kwargs: dict[str, Any] = {"model": model} if model is not None else {}
            if model is not None:
                source = svm_model or shipped_model_path(model.modality)
                samples, excluded = _honest_samples(samples, model, simulate, seed, source)
            if image_method:
                kwargs = {"image_method": image_method, "image_kwargs": kwargs}
            result = evaluate(samples, base, imu_sigma_rad=float(np.radians(imu_sigma_deg)), **kwargs)
            result.update(method=method, excluded_training_images=excluded)
    except ValueError as exc:
        fail(f"error: {exc}")
    _print_result(result, per_image, as_json)


# -- camera detection --------------------------------------------------------------------------

_f3 = partial(fmt, spec=".3f", missing="nan", floats_only=False)  # "nan" for None and NaN


def markdown_rows(run: str, result: dict) -> dict[str, list[str]]:
    """Markdown table rows of one evaluation result (``{mode: evaluate_detections(...)}``).

    Keys: ``"overall"`` (| run | mode | frames | truths | AP50 | AP35 | agnostic AP50 | P | R |
    TP | FP | horizon error median / max px |), ``"bands"`` (| run | mode | then AP50 / AP35
    (TP/FP/n) per band |), ``"classes"`` (| run | mode | class | n | AP50 | AP35 |) and ``"range"``
    (| run | band | n | median | p90 | median signed |, bearing in the last row).
    """
    rows: dict[str, list[str]] = {"overall": [], "bands": [], "classes": [], "range": []}
    for mode, r in result.items():
        hz = (f"{_f3(r.get('horizon_error_px_median'))} / {_f3(r.get('horizon_error_px_max'))}"
              if r.get("horizon_error_px_median") is not None else "–")
        rows["overall"].append(
            f"| {run} | {mode} | {r['frames']} | {r.get('n_truth', 0)} | {_f3(r['AP50'])} | {_f3(r['AP35'])} | "
            f"{_f3(r['AP50_class_agnostic'])} | {_f3(r['precision@AP50'])} | {_f3(r['recall@AP50'])} | "
            f"{r.get('tp@AP50', 0)} | {r.get('fp@AP50', 0)} | {hz} |")
        bands = " | ".join(f"{_f3(b['AP50'])} / {_f3(b['AP35'])} ({b['tp@AP50']}/{b['fp@AP50']}/{b['n_truth']})"
                           for b in r.get("bands", {}).values())
        rows["bands"].append(f"| {run} | {mode} | {bands} |")
        for c, v in sorted(r["classes"].items()):
            if v["AP50"]["n_truth"] > 0:
                rows["classes"].append(f"| {run} | {mode} | {c} | {v['AP50']['n_truth']} | {_f3(v['AP50']['ap'])} | "
                                       f"{_f3(v['AP35']['ap'])} |")
    last = result.get("eq32") or next(iter(result.values()))
    for band, v in last["range_error"].items():
        if isinstance(v, dict) and v["n"]:
            rows["range"].append(f"| {run} | {band} | {v['n']} | {_f3(v['median_abs_rel'])} | "
                                 f"{_f3(v['p90_abs_rel'])} | {_f3(v['median_signed_rel'])} |")
    rows["range"].append(f"| {run} | bearing median abs (deg) | | {_f3(last['range_error']['bearing_median_abs_deg'])} | | |")
    return rows


def _check_detection_options(weather, detector, horizon, bag, sea_state) -> None:
    if weather is not None and weather not in ("sunny", "cloudy", "rainy", "fog"):
        fail(f"eval detection: unknown weather {weather!r}")
    if detector not in ("classical", "flow", "learned", "blob", "risfnet", "image"):
        fail(f"eval detection: unknown detector {detector!r} (classical, flow, learned, blob, risfnet or image)")
    if horizon not in ("imu", "image"):
        fail(f"eval detection: unknown horizon {horizon!r} (imu or image)")
    if bag is not None:
        if not bag.exists():
            fail(f"eval detection: no such bag {bag}")
        if weather is not None or sea_state is not None:
            fail("eval detection: --weather/--sea-state apply to --simulate only")


def _by_mode(stream) -> dict:
    """``evaluate_detections`` per detector mode of a stream of ``{mode: frame}``."""
    from seawatch.eval.detection import MODES, evaluate_detections

    per_mode: dict = {m: [] for m in MODES}
    for f in stream:
        for m, fr in f.items():
            per_mode[m].append(fr)
    return {m: evaluate_detections(v) for m, v in per_mode.items()}


def _detect_bag(bag, camera, frames, detector, horizon, attitude_sigma_deg, window, every) -> dict:
    from seawatch.eval.detection import (
        bag_frames_modes,
        bag_sequence,
        evaluate_detections,
        flow_frames,
    )

    n = frames if frames > 0 else None
    if detector == "flow":
        cam, samples = bag_sequence(bag, camera, n)
        result = {"flow": evaluate_detections(flow_frames(samples, cam, window, horizon, attitude_sigma_deg))}
    else:
        result = _by_mode(bag_frames_modes(bag, camera, n, horizon=horizon, attitude_sigma_deg=attitude_sigma_deg,
                                           every=every))
    if next(iter(result.values()))["frames"] == 0:
        fail(f"eval detection: {bag} has no camera frame with a matching camera truth", code=1)
    return result


def _detect_simulated(simulate, frames, seed, weather, sea_state, detector, horizon, attitude_sigma_deg,
                      window) -> dict:
    from seawatch.eval.detection import (
        evaluate_detections,
        flow_frames,
        simulated_frames_modes,
        simulated_sequence,
    )

    if detector == "flow":
        cam, samples = simulated_sequence(simulate, frames, seed, weather, sea_state)
        return {"flow": evaluate_detections(flow_frames(samples, cam, window, horizon, attitude_sigma_deg))}
    return _by_mode(simulated_frames_modes(simulate, frames, seed, weather, sea_state, horizon=horizon,
                                           attitude_sigma_deg=attitude_sigma_deg))


def _print_detection(result: dict) -> None:
    for name, r in result.items():
        typer.echo(f"{name}: frames {r['frames']} truths {r.get('n_truth', 0)} AP50 {_f3(r['AP50'])} "
                   f"AP35 {_f3(r['AP35'])} agnostic AP50 {_f3(r['AP50_class_agnostic'])} "
                   f"P {_f3(r['precision@AP50'])} R {_f3(r['recall@AP50'])} "
                   f"TP {r.get('tp@AP50', 0)} FP {r.get('fp@AP50', 0)}")
        for band, b in r.get("bands", {}).items():
            typer.echo(f"  {band}: n {b['n_truth']} AP50 {_f3(b['AP50'])} AP35 {_f3(b['AP35'])} "
                       f"TP {b['tp@AP50']} FP {b['fp@AP50']}")
    last = result.get("water_search") or next(iter(result.values()))
    typer.echo("range error:")
    for band, v in last["range_error"].items():
        typer.echo(f"  {band}: {v}")


@eval_app.command("detection")
def detection(
    simulate: str | None = typer.Option(None, help="render frames of this scenario preset"),
    frames: int = typer.Option(10, help="frames to render (with --bag: at most this many, 0 = all)"),
    seed: int = typer.Option(0, help="scenario seed"),
    weather: str | None = typer.Option(None, help="override the preset's weather: sunny, cloudy, rainy, fog"),
    sea_state: int | None = typer.Option(None, help="override the preset's sea state (0-5)"),
    images: Path | None = typer.Option(None, help="folder of real images (with --coco)"),
    coco: Path | None = typer.Option(None, help="COCO-format labels"),
    bag: Path | None = typer.Option(None, help="recorded seawatch bag (camera frames + /truth/<camera>)"),
    camera: str | None = typer.Option(None, help="camera sensor of the bag (default: the first)"),
    detector: str = typer.Option("classical", help="classical (three modes: eq32, no_eq32, water_search), flow, "
                                 "learned or blob (modes eq32, no_eq32), risfnet (camera + mmWave fusion) or "
                                 "image (its image-only peer; both: floating-waste bags or --simulate)"),
    model: Path | None = typer.Option(None, help="--detector learned, risfnet or image: ONNX file (default: the "
                                      "packaged model)"),
    horizon: str = typer.Option("imu", help="imu: image line searched around the attitude prediction; image: "
                                            "the image alone"),
    attitude_sigma_deg: float = typer.Option(0.2, help="1-sigma attitude error assumed for the IMU horizon band"),
    window: int = typer.Option(15, help="flow detector window (frames)"),
    every: int = typer.Option(1, help="classical detector on a bag: use every n-th frame"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
    markdown: str | None = typer.Option(None, help="print markdown table rows, this run name in the first column"),
) -> None:
    """AP50/AP35 per class and per range band, precision/recall, TP/FP, range error, with and without eq. 32.

    JSON keys: eq32, no_eq32, water_search (the classical detector's modes, each with frames,
    n_truth, AP50, AP35, AP50_class_agnostic, classes, bands, range_error, fp_per_image,
    ms_per_frame, null where not measured); --detector flow: flow; --detector learned or blob:
    eq32, no_eq32 (same keys); --images with --coco: water_search (classical); --detector risfnet:
    risfnet (class-agnostic, bands 0-10, 10-20, 20-30 m, with ms_rpdm_per_frame and source, see
    seawatch.eval.risfnet); --detector image: image (the same keys)
    """
    _check_detection_options(weather, detector, horizon, bag, sea_state)
    if detector in ("risfnet", "image"):
        from seawatch.eval.risfnet import cli_detection as fusion_detection

        if bag is None and not simulate:
            fail(f"eval detection --detector {detector}: give --bag FILE or --simulate floating-waste")
        try:
            result = fusion_detection(detector, model, simulate=simulate, frames=frames, seed=seed,
                                      sea_state=sea_state, weather=weather, bag=bag, camera=camera)
        except (ValueError, FileNotFoundError) as exc:
            fail(f"eval detection: {exc}")
    elif detector in ("learned", "blob"):
        from seawatch.train.detector_eval import cli_detection

        if not (bag is not None or simulate or (images is not None and coco is not None)):
            fail("eval detection: give --simulate PRESET, --bag FILE or --images DIR --coco FILE")
        try:
            result = cli_detection(detector, model, simulate=simulate, frames=frames, seed=seed, weather=weather,
                                   sea_state=sea_state, bag=bag, camera=camera, images=images, coco=coco,
                                   horizon=horizon)
        except (ValueError, FileNotFoundError) as exc:
            fail(f"eval detection: {exc}")
    elif bag is not None:
        result = _detect_bag(bag, camera, frames, detector, horizon, attitude_sigma_deg, window, every)
    elif simulate:
        result = _detect_simulated(simulate, frames, seed, weather, sea_state, detector, horizon,
                                   attitude_sigma_deg, window)
    elif images is not None and coco is not None:
        from seawatch.eval.detection import coco_frames, evaluate_detections

        result = {"water_search": evaluate_detections(coco_frames(images, coco))}
    else:
        fail("eval detection: give --simulate PRESET, --bag FILE or --images DIR --coco FILE")
    for r in result.values():  # the keys every detector's result has
        r.setdefault("fp_per_image", r.get("fp@AP50", 0) / max(r["frames"], 1))
        r.setdefault("ms_per_frame", None)
    if as_json:
        print_json(result, indent=1, default=float)
    elif markdown is not None:
        typer.echo("\n\n".join("\n".join(v) for v in markdown_rows(markdown, result).values()))
    else:
        _print_detection(result)


def doc_tables(named: dict[str, dict]) -> str:
    """The tables of ``docs/camera-detection.md`` from saved ``--json`` results.

    ``named``: run name -> result of ``seawatch eval detection ... --json`` (a classical run
    holds the modes ``eq32``, ``no_eq32``, ``water_search``; a flow run holds ``flow``).
    """
    head_overall = ("| run | mode | frames | truths | AP50 | AP35 | class-agnostic AP50 | P | R | TP | FP | "
                    "horizon error median / max (px) |\n|---|---|---|---|---|---|---|---|---|---|---|---|")
    head_bands = ("| run | mode | 0-20 m AP50 / AP35 (TP/FP/n) | 20-50 m | 50+ m |\n|---|---|---|---|---|")
    head_range = "| run | band | n | median abs rel | p90 abs rel | median signed rel |\n|---|---|---|---|---|---|"
    parts = {"overall": [head_overall], "bands": [head_bands], "range": [head_range]}
    ablation = ["| run | TP no eq. 32 | TP eq. 32 | TP lost | FP no eq. 32 | FP eq. 32 | FP cut |",
                "|---|---|---|---|---|---|---|"]
    classes: dict[str, dict[str, str]] = {}
    for run, result in named.items():
        rows = markdown_rows(run, result)
        parts["overall"] += rows["overall"]
        parts["bands"] += rows["bands"]
        parts["range"] += rows["range"]
        if "eq32" in result and "no_eq32" in result:
            a, b = result["no_eq32"], result["eq32"]
            cut = 1.0 - b["fp@AP50"] / a["fp@AP50"] if a["fp@AP50"] else float("nan")
            ablation.append(f"| {run} | {a['tp@AP50']} | {b['tp@AP50']} | {a['tp@AP50'] - b['tp@AP50']} | "
                            f"{a['fp@AP50']} | {b['fp@AP50']} | {100 * cut:.0f} % |")
        main = result.get("eq32") or result.get("flow")
        if main is None:
            raise ValueError(f"{run}: a detection result holds 'eq32' (classical) or 'flow' (flow run)")
        for c, v in main["classes"].items():
            if v["AP50"]["n_truth"] > 0:
                classes.setdefault(c, {})[run] = (f"{_f3(v['AP50']['ap'])} / {_f3(v['AP35']['ap'])} "
                                                  f"({v['AP50']['n_truth']})")
    runs = [r for r in named if "eq32" in named[r]]
    cls = [f"| class | {' | '.join(runs)} |", "|---|" + "---|" * len(runs)]
    for c in sorted(classes):
        cls.append(f"| {c} | " + " | ".join(classes[c].get(r, "–") for r in runs) + " |")
    return "\n\n".join(["### Overall (IoU 0.5 for P, R, TP, FP)", "\n".join(parts["overall"]),
                        "### Eq. 32 ablation (TP and FP at IoU 0.5, all classes)", "\n".join(ablation),
                        "### Per range band", "\n".join(parts["bands"]),
                        "### Per class, eq. 32 mode: AP50 / AP35 (truths)", "\n".join(cls),
                        "### Range and bearing error of matched detections (eq. 32 mode, IoU >= 0.35)",
                        "\n".join(parts["range"])])


@eval_app.command("detection-tables")
def detection_tables(
    results: list[str] = typer.Argument(..., help="NAME=FILE.json pairs of saved `eval detection --json` results"),
    as_json: bool = JSON_OPTION,
) -> None:
    """Print the markdown tables of docs/camera-detection.md from saved results.

    JSON keys: runs (the names), markdown (the tables)
    """
    named = {}
    for item in results:
        name, sep, path = item.partition("=")
        if not sep or not Path(path).exists():
            fail(f"eval detection-tables: expected NAME=FILE.json with an existing file, got {item!r}")
        try:
            named[name] = json.loads(Path(path).read_text())
        except json.JSONDecodeError as exc:
            fail(f"eval detection-tables: {path}: not JSON: {exc}")
    try:
        markdown = doc_tables(named)
    except (KeyError, TypeError, ValueError) as exc:
        fail(f"eval detection-tables: not an `eval detection --json` result: {type(exc).__name__}: {exc}")
    if as_json:
        print_json({"runs": list(named), "markdown": markdown})
    else:
        typer.echo(markdown)


# -- segmentation ------------------------------------------------------------------------------


@eval_app.command("segmentation")
def segmentation(
    images: Path = typer.Option(None, help="folder of images"),
    masks: Path = typer.Option(None, help="folder of MaSTr1325 label PNGs (0 obstacle, 1 water, 2 sky; same stem)"),
    simulate: str = typer.Option(None, help="scenario preset to render with its truth masks"),
    frames: int = typer.Option(10, min=1, help="frames to render with --simulate"),
    weather: str = typer.Option("sunny", help="sunny, cloudy, rainy, fog"),
    sea_state: int = typer.Option(2, min=0, max=5),
    time_of_day: str = typer.Option("day", help="day, dusk, night"),
    seed: int = typer.Option(9001, help="scenario seed (keep it out of the segmenter's training seeds)"),
    model: Path = typer.Option(None, help="segmenter ONNX file (default: the packaged model)"),
    threads: int = typer.Option(1, min=1, help="ONNX Runtime threads"),
    as_json: bool = JSON_OPTION,
    per_image: bool = typer.Option(False, help="include per-image figures in the JSON"),
) -> None:
    """IoU per class and water-edge error of the segmenter on labelled images or simulated frames.

    JSON keys: n, water_iou, sky_iou, obstacle_iou, water_edge_rmse_px, water_edge_rmse_frac, ms_per_image_median
    """
    from seawatch.camera.segment import Segmenter
    from seawatch.eval.segmentation import evaluate_segmentation, labelled_pairs, simulated_pairs

    if (images is None) != (masks is None) or (images is None) == (simulate is None):
        fail("error: give --images with --masks, or --simulate PRESET")
    try:
        segmenter = Segmenter(model, threads=threads)
        pairs = (labelled_pairs(images, masks) if images is not None
                 else simulated_pairs(simulate, frames, seed, weather, sea_state, time_of_day))
        result = evaluate_segmentation(pairs, segmenter)
    except ValueError as exc:
        fail(f"error: {exc}")
    if simulate is not None:
        result["source"] = {"simulate": simulate, "seed": seed, "weather": weather, "sea_state": sea_state,
                            "time_of_day": time_of_day}
    _print_result(result, per_image, as_json)


def _print_result(result: dict, per_image: bool, as_json: bool) -> None:
    """A horizon or segmentation result: the one JSON document, or one ``key: value`` line each
    (``per_image`` rows only when asked for)."""
    if not per_image:
        result.pop("per_image", None)
    if as_json:
        print_json(result)
        return
    for key, value in result.items():
        if key != "per_image":
            typer.echo(f"{key}: {fmt(value, '.4g', missing=None)}")
