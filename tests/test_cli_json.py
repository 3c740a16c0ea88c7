"""``--json`` on every command: stdout holds exactly one JSON document with the keys the
command's help lists (``JSON keys: ...``), everything else goes to stderr.

The commands are enumerated from the app's click group, so a new command without ``--json``,
without its keys in its help or without a case below fails here. Each case runs the command
in-process on small inputs (a 2 s recording, half a second of simulation, one frame).
"""

from __future__ import annotations

import csv
import json
import re
import subprocess
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from seawatch.cli import app

ROOT = Path(__file__).resolve().parents[1]
AUTOFERRY = ROOT.parent / "shared" / "data" / "autoferry"

# commands without --json, each with the reason (none: every command produces a result)
WITHOUT_JSON: dict[str, str] = {}


def _commands(group=None, prefix: tuple[str, ...] = ()) -> Iterator[tuple[str, object]]:
    """``("eval horizon", click command)`` for every leaf command of the app."""
    group = typer.main.get_command(app) if group is None else group
    for name, command in sorted(group.commands.items()):
        if hasattr(command, "commands"):
            yield from _commands(command, (*prefix, name))
        else:
            yield " ".join((*prefix, name)), command


COMMANDS = dict(_commands())


def _has_json(command) -> bool:
    return any("--json" in getattr(p, "opts", ()) for p in command.params)


def _documented_keys(command) -> dict[str, set[str]]:
    """The keys of the help's ``JSON keys:`` text: ``""`` the keys every document holds, and
    each ``LABEL: keys`` part after a ``;`` (the keys of one kind of input)."""
    match = re.search(r"JSON keys:(.*?)(?:\n\s*\n|$)", command.help or "", re.S)
    if match is None:
        return {}
    parts: dict[str, set[str]] = {}
    for part in " ".join(match.group(1).split()).split(";"):
        label, _, keys = part.rpartition(":") if re.match(r"^\s*[\w -]+:", part) else ("", "", part)
        keys = re.sub(r"\([^)]*\)", "", keys)
        parts[label.strip()] = {k.strip() for k in keys.split(",") if k.strip()}
    return parts


@dataclass
class Inputs:
    """What the cases run on, made once for the module."""

    tmp: Path
    bag: Path
    images: list[Path]
    homography_csv: Path
    correspondences_csv: Path


@pytest.fixture(scope="module")
def inputs(tmp_path_factory, lidar_bag) -> Inputs:
    import cv2

    from seawatch.calibration import apply_homography, homography_from_camera_pose
    from seawatch.geometry import PinholeCamera, RigidTransform, camera_optical_from_body
    from seawatch.sim.calibration_board import Checkerboard, look_at_board, render_checkerboard

    tmp = tmp_path_factory.mktemp("cli-json")
    camera = PinholeCamera(640, 480, 520.0, 515.0, 322.0, 241.0)
    board = Checkerboard(9, 6, 0.1)
    images = []
    for k, (d, yaw, pitch, roll) in enumerate([(1.2, 0.0, 0.0, 0.0), (1.3, 0.4, 0.0, 0.1), (1.1, -0.4, 0.2, -0.1),
                                               (1.4, 0.0, 0.45, 0.2)]):
        images.append(tmp / f"board{k}.png")
        cv2.imwrite(str(images[-1]), render_checkerboard(camera, look_at_board(d, yaw, pitch, roll, board)))
    world = np.column_stack([np.linspace(20, 200, 12), np.linspace(-30, 30, 12) ** 2 / 30 - 15])
    h = homography_from_camera_pose(PinholeCamera.from_fov(1280, 720, 1.0),
                                    RigidTransform.from_euler_rpy(0, 0.05, 0, (0, 0, 2)))
    homography_csv = tmp / "pairs.csv"
    np.savetxt(homography_csv, np.column_stack([world, apply_homography(h, world)]), delimiter=",")
    correspondences_csv = tmp / "lidar-pixels.csv"
    points = np.column_stack([np.linspace(5, 30, 10), np.linspace(-4, 4, 10) ** 2 - 8, np.linspace(-1, 1, 10) ** 3])
    optical_from_lidar = RigidTransform(camera_optical_from_body().rotation, (0.0, 0.3, 0.0))  # lidar 30 cm above
    wamv = PinholeCamera(1280, 1024, 1289.193642, 1289.865271, 654.435167, 568.754916)
    with correspondences_csv.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["x_m", "y_m", "z_m", "u_px", "v_px"])
        writer.writerows(np.column_stack([points, wamv.project(optical_from_lidar.apply(points))]).tolist())
    return Inputs(tmp, lidar_bag, images, homography_csv, correspondences_csv)


def _autoferry(i: Inputs) -> list[str]:
    if not (AUTOFERRY / "scenario2").is_dir():
        pytest.skip(f"no Autoferry data at {AUTOFERRY}")
    one = i.tmp / "autoferry"
    one.mkdir(exist_ok=True)
    if not (one / "scenario2").exists():
        (one / "scenario2").symlink_to(AUTOFERRY / "scenario2")
    return ["--autoferry", str(one), "--sensors", "lidar", "--modes", "phase_two", "--no-each-sensor"]


def _detection_tables(i: Inputs) -> list[str]:
    saved = i.tmp / "detection.json"
    if not saved.exists():
        result = _invoke(["eval", "detection", "--simulate", "gate", "--frames", "1", "--json"])
        assert result.exit_code == 0, result.stderr
        saved.write_text(result.stdout)
    return [f"gate={saved}"]


def _train_segmenter(i: Inputs) -> list[str]:
    pytest.importorskip("torch")  # the train extra (CI installs no torch)
    return ["--simulate", "open-sea", "--weathers", "sunny", "--seeds", "1", "--frames", "1", "--val-seeds", "2",
            "--steps", "2", "--batch", "2", "--width", "64", "--height", "48", "--out", str(i.tmp / "seg.onnx"),
            "--work", str(i.tmp / "seg-work"), "--cache", str(i.tmp / "seg-cache")]


def _train_detector(i: Inputs) -> list[str]:
    pytest.importorskip("torch")  # the train extra (CI installs no torch)
    return ["--simulate", "gate", "--weathers", "sunny", "--seeds", "1", "--frames", "3", "--val-seeds", "",
            "--epochs", "1", "--steps", "1", "--batch", "2", "--patch", "64", "--out", str(i.tmp / "det.onnx"),
            "--cache", str(i.tmp / "det-cache")]


def _train_risfnet(i: Inputs) -> list[str]:
    torch = pytest.importorskip("torch")  # the train extra (CI installs no torch)
    from seawatch.train.risfnet import Risfnet

    anchors = np.array([[4, 3], [7, 5], [12, 8], [18, 12], [28, 18], [45, 30]], float)
    stats = {k: [0.0, 0.0, 0.0] if k.endswith("mean") else [1.0, 1.0, 1.0]
             for k in ("image_mean", "image_std", "rpdm_mean", "rpdm_std")}
    torch.save({"model": Risfnet(anchors).state_dict(), "anchors": anchors, "fusion": True, "stats": stats,
                "seed": 0, "epoch": 0}, i.tmp / "risfnet.pt")
    return ["--out", str(i.tmp / "risfnet-work"), "--export", str(i.tmp / "risfnet.pt"),
            "--onnx", str(i.tmp / "risfnet.onnx")]


# command -> (its arguments besides --json, the parts of its "JSON keys" checked)
CASES: dict[str, tuple[Callable[[Inputs], list[str]], tuple[str, ...]]] = {
    "version": (lambda i: [], ("",)),
    "config list": (lambda i: [], ("",)),
    "config show": (lambda i: ["wamv"], ("",)),
    "config validate": (lambda i: [str(ROOT / "configs" / "wamv.yaml")], ("",)),
    "simulate": (lambda i: ["--scenario", "gate", "--duration", "0.5", "--out", str(i.tmp / "sim.mcap"),
                            "--no-progress"], ("",)),
    "inspect": (lambda i: [str(i.bag)], ("",)),
    "run": (lambda i: [str(i.bag), "--out", str(i.tmp / "run"), "-q", "--no-workers", "--no-report", "--no-mcap"],
            ("",)),
    "convert": (lambda i: [str(i.bag), str(i.tmp / "converted"), "--format", "sqlite3", "--overwrite"], ("",)),
    "live": (lambda i: ["--replay", str(i.bag), "--speed", "8", "-q", "--out", str(i.tmp / "live")], ("",)),
    "demo": (lambda i: ["--out", str(i.tmp / "demo"), "--duration", "0.5", "-q"], ("",)),
    "bench": (lambda i: ["--duration", "0.5", "--no-peer", "--out", str(i.tmp / "bench.json"),
                         "--cache", str(i.tmp / "bench"), "-q"], ("",)),
    "batch": (lambda i: [str(i.bag), "--out", str(i.tmp / "batch"), "--workers", "0", "-q", "--no-mcap",
                         "--no-report"], ("",)),
    "sweep": (lambda i: ["--scenario", "gate", "--seeds", "0", "--duration", "0.5", "--sensors", "lidar,imu,gnss",
                         "--workers", "0", "--out", str(i.tmp / "sweep"), "-q"], ("",)),
    "mission": (lambda i: ["gate", "--seed", "0", "--out", str(i.tmp / "mission.json")], ("",)),
    "eval tracking": (_autoferry, ("",)),
    "eval pointcloud": (lambda i: ["--bag", str(i.bag), "--sensor", "lidar"], ("",)),
    "eval radar-ais": (lambda i: [str(i.bag)], ("",)),
    "eval horizon": (lambda i: ["--simulate", "open-sea", "--frames", "2"], ("",)),
    "eval detection": (lambda i: ["--simulate", "gate", "--frames", "1"], ("",)),
    "eval detection-tables": (_detection_tables, ("",)),
    "eval segmentation": (lambda i: ["--simulate", "open-sea", "--frames", "1"], ("",)),
    "calibrate intrinsics": (lambda i: [str(p) for p in i.images], ("",)),
    "calibrate homography": (lambda i: [str(i.homography_csv)], ("",)),
    "calibrate camera-lidar": (lambda i: ["--config", "wamv", "--correspondences", str(i.correspondences_csv)],
                               ("", "correspondences")),
    "train horizon-svm": (lambda i: ["--simulate", "open-sea", "--weathers", "sunny", "--seeds", "1001", "--frames",
                                     "1", "--sim-samples-per-image", "200", "--out", str(i.tmp / "svm.json")], ("",)),
    "train segmenter": (_train_segmenter, ("",)),
    "train detector": (_train_detector, ("",)),
    "train risfnet": (_train_risfnet, ("",)),
}


def _invoke(args: list[str]):
    return CliRunner().invoke(app, args)


def test_every_command_has_json_documented_keys_and_a_case():
    assert len(COMMANDS) >= 22 and "calibrate camera-lidar" in COMMANDS
    for name, command in COMMANDS.items():
        if name in WITHOUT_JSON:
            assert not _has_json(command), f"{name} has --json now: drop it from WITHOUT_JSON"
            continue
        assert _has_json(command), f"seawatch {name}: no --json (or list it in WITHOUT_JSON with a reason)"
        assert _documented_keys(command), f"seawatch {name}: its help lists no 'JSON keys: ...'"
        assert name in CASES, f"seawatch {name}: add small, fast arguments for it to CASES"
    assert set(CASES) <= set(COMMANDS), f"cases of commands that are gone: {set(CASES) - set(COMMANDS)}"


def test_the_help_parser_reads_labels_and_notes():
    class Help:
        help = "Does it.\n\n    JSON keys: a, b (notes, here),\n    c; with --x: d, e\n\n    More text."

    assert _documented_keys(Help) == {"": {"a", "b", "c"}, "with --x": {"d", "e"}}


@pytest.mark.parametrize("name", sorted(CASES))
def test_json_output_is_one_document_with_the_documented_keys(name, inputs):
    arguments, parts = CASES[name]
    result = _invoke([*name.split(), *arguments(inputs), "--json"])
    assert result.exit_code == 0, f"exit {result.exit_code}\n{result.stderr}\n{result.exception!r}"
    document = json.loads(result.stdout)  # exactly one document: anything else on stdout fails here
    assert isinstance(document, dict) and "error" not in document
    documented = _documented_keys(COMMANDS[name])
    expected = set().union(*(documented[p] for p in parts))
    assert expected and expected <= set(document), f"missing keys: {sorted(expected - set(document))}"
    assert "NaN" not in result.stdout and "Infinity" not in result.stdout


@pytest.mark.parametrize("detector", ["risfnet", "image"])
def test_eval_detection_of_the_fusion_detectors_has_its_documented_keys(detector):
    """``eval detection --detector risfnet|image``: the second kind of input of one command."""
    from seawatch.fusion.risfnet import DEFAULT_MODELS

    if not DEFAULT_MODELS["fusion" if detector == "risfnet" else "image"].is_file():
        pytest.skip("no shipped RISFNet model")
    result = _invoke(["eval", "detection", "--detector", detector, "--simulate", "floating-waste", "--seed", "2000",
                      "--frames", "1", "--json"])
    assert result.exit_code == 0, f"exit {result.exit_code}\n{result.stderr}\n{result.exception!r}"
    document = json.loads(result.stdout)
    documented = _documented_keys(COMMANDS["eval detection"])[f"--detector {detector}"]
    assert documented == {detector} and set(document) == documented
    assert set(document[detector]["bands"]) == {"0-10 m", "10-20 m", "20-30 m"}
    assert {"AP50", "AP35", "ms_per_frame", "ms_rpdm_per_frame", "source"} <= set(document[detector])
    assert "NaN" not in result.stdout


def test_the_human_output_goes_to_stdout_without_json(inputs):
    """The contrast: the same command without --json prints its text on stdout, and with --json
    that text moves to stderr (where it does not spoil the document)."""
    plain = _invoke(["calibrate", "camera-lidar", "--config", "wamv", "--correspondences",
                     str(inputs.correspondences_csv)])
    assert plain.exit_code == 0 and "mount:" in plain.stdout
    as_json = _invoke(["mission", "gate", "--seed", "0", "--json"])
    assert "seed 0:" in as_json.stderr and "seed 0:" not in as_json.stdout
    assert json.loads(as_json.stdout)["runs"] == 1


@pytest.mark.parametrize(("args", "code", "message"), [
    (["inspect", "nope.mcap"], 2, "no such bag"),
    (["config", "show", "nosuch"], 2, "invalid config"),
    (["mission", "nosuch"], 2, "unknown mission 'nosuch'"),
    (["calibrate", "camera-lidar", "--config", "wamv"], 2, "give one of --correspondences FILE or --board DIR"),
    (["eval", "tracking"], 2, "give --autoferry DIR"),
])
def test_errors_with_json_are_one_error_document(args, code, message):
    result = _invoke([*args, "--json"])
    assert result.exit_code == code
    document = json.loads(result.stdout)
    assert document["exit_code"] == code and message in document["error"]
    assert message in result.stderr  # the human message as without --json


def test_json_mode_sends_every_stray_write_to_stderr():
    """In a real process: print(), rich, a warning, a child process and a raw write to file
    descriptor 1 during the command all land on stderr; stdout is the document alone."""
    script = """
import os, subprocess, sys, warnings
from seawatch.cli._format import console, json_mode, print_json
with json_mode(True):
    print("a print")
    console.print("a rich line")
    warnings.warn("a warning")
    os.write(1, b"a raw write\\n")
    subprocess.run([sys.executable, "-c", "print('a child process')"], check=True)
    print_json({"value": float("nan"), "n": 1})
"""
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    assert result.stdout == '{"value": null, "n": 1}\n'
    for text in ("a print", "a rich line", "a warning", "a raw write", "a child process"):
        assert text in result.stderr
