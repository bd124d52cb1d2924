"""``giga-render`` on a real run folder: views from keyframe poses and along an interpolated path,
and one clear error for each bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from cli_helpers import MAP_RUN_HEIGHT as HEIGHT
from cli_helpers import MAP_RUN_WIDTH as WIDTH
from cli_helpers import map_run_dataset, read_metrics, run_cli

from giga.cli.render import interpolate_poses, main
from giga.data.synthetic import SyntheticStreet
from giga.errors import DatasetError
from giga.eval.image_metrics import psnr
from giga.eval.run_camera import INTRINSICS, read_intrinsics, write_intrinsics
from giga.eval.trajectory_io import read_trajectory
from giga.geometry import make_pose, rotation_angle_deg, so3_exp


@pytest.fixture
def run_dir(map_run) -> Path:
    return map_run


def _image(path: Path) -> np.ndarray:
    return cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)


def test_keyframe_views_resemble_the_keyframes(run_dir, tmp_path):
    out = tmp_path / "views"
    proc = run_cli("giga-render", str(run_dir), "--keyframes", "--out", str(out), cwd=tmp_path,
                   env={"OMP_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    stamps, _ = read_trajectory(run_dir / "keyframes.txt", "tum")
    pngs = sorted(out.glob("frame_*.png"))
    assert len(stamps) >= 2 and len(pngs) == len(stamps)
    frames = [f.image for f in map_run_dataset()]
    scores = []
    for png, stamp in zip(pngs, stamps, strict=True):
        rendered = _image(png)
        assert rendered.shape == (HEIGHT, WIDTH, 3)
        against = [psnr(torch.from_numpy(rendered) / 255.0, torch.from_numpy(f) / 255.0) for f in frames]
        own = round(stamp * 10)
        assert int(np.argmax(against)) == own, (png.name, against)  # its own keyframe, not a neighbour
        scores.append(against[own])
    # measured 20.3-21.2 dB (neighbouring frames 16-18.9): the run's own training-view PSNR, as it must be
    assert min(scores) > 19.0, scores
    assert np.mean(scores) == pytest.approx(read_metrics(run_dir)["psnr"], abs=0.3)
    if (out / "video.mp4").exists():  # OpenCV builds without an mp4 encoder write the PNGs only
        assert (out / "video.mp4").stat().st_size > 0


def test_interpolated_path_gives_n_views_at_the_asked_width(run_dir, tmp_path):
    assert main([str(run_dir), "--interpolate", "5", "--width", "80", "--out", str(tmp_path), "--no-video"]) == 0
    pngs = sorted(tmp_path.glob("frame_*.png"))
    assert len(pngs) == 5 and not (tmp_path / "video.mp4").exists()
    assert all(_image(p).shape == (24, 80, 3) for p in pngs)


def test_explicit_camera_sets_the_size(run_dir, tmp_path):
    camera = ["--fx", "50", "--fy", "50", "--cx", "31.5", "--cy", "15.5", "--image-width", "64", "--image-height", "32"]
    args = [str(run_dir), "--keyframes", "--out", str(tmp_path), "--no-video", *camera]
    assert main(args) == 0
    assert _image(sorted(tmp_path.glob("frame_*.png"))[0]).shape == (32, 64, 3)


def test_interpolation_is_slerp_and_lerp_through_the_poses():
    a = np.eye(4)
    b = make_pose(so3_exp(np.array([0.0, np.deg2rad(90.0), 0.0])), np.array([2.0, 0.0, 4.0]))
    path = interpolate_poses(np.stack([a, b]), 3)
    assert np.allclose(path[0], a) and np.allclose(path[-1], b)
    assert np.allclose(path[1][:3, 3], [1.0, 0.0, 2.0])
    assert rotation_angle_deg(path[1][:3, :3]) == pytest.approx(45.0)


@pytest.mark.parametrize(("setup", "args", "message"), [
    ("no_map", [], "map.ply not found"),
    ("not_3dgs", [], "is not a 3DGS PLY"),
    ("keep", ["--trajectory", "missing.txt", "--format", "tum"], "missing.txt not found"),
    ("keep", ["--trajectory", "missing.txt"], "--trajectory needs --format"),
    ("keep", ["--width", "0"], "--width must be a positive"),
    ("keep", ["--fx", "50"], "missing --fy"),
    ("keep", ["--interpolate", "0"], "--interpolate needs at least 1"),
    ("no_intrinsics", [], f"{INTRINSICS} is missing"),
    ("no_intrinsics", [], "pass the camera with --fx --fy --cx --cy --image-width --image-height"),
    ("bad_intrinsics", [], f"{INTRINSICS}: fx must be positive"),
])
def test_bad_inputs_fail_before_rendering_with_one_clear_line(run_dir, tmp_path, capsys, setup, args, message):
    folder = tmp_path / "run"
    shutil.copytree(run_dir, folder)
    if setup == "no_map":
        (folder / "map.ply").unlink()
    elif setup == "not_3dgs":
        (folder / "map.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 0\n"
                                         b"property float x\nend_header\n")
    elif setup == "no_intrinsics":
        (folder / INTRINSICS).unlink()
    elif setup == "bad_intrinsics":
        values = json.loads((folder / INTRINSICS).read_text())
        (folder / INTRINSICS).write_text(json.dumps({**values, "fx": -1.0}))
    out = tmp_path / "out"
    code = main([str(folder), "--out", str(out), *[a.replace("missing.txt", str(tmp_path / "missing.txt"))
                                                   for a in args]])
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.count("\n") == 1, err
    assert not out.exists(), "nothing is written on a user error"


def _payload_config(target: Path) -> str:
    """A ``data`` node that writes ``target`` when instantiated (Path(target).write_text("pwned"))."""
    return ("data:\n  _target_: pathlib.Path.write_text\n  self:\n    _target_: pathlib.Path\n"
            f"    _args_: [{json.dumps(str(target))}]\n  data: pwned\n")


def test_a_run_folder_never_executes_its_config(run_dir, tmp_path):
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    canary = tmp_path / "canary.txt"
    instantiate(OmegaConf.create(_payload_config(canary)).data)
    assert canary.read_text() == "pwned", "the payload must be live, or this test could not fail"
    folder, payload = tmp_path / "run", tmp_path / "pwned.txt"
    shutil.copytree(run_dir, folder)
    (folder / ".hydra" / "config.yaml").write_text(_payload_config(payload))
    assert main([str(folder), "--keyframes", "--out", str(tmp_path / "out"), "--no-video"]) == 0
    assert sorted((tmp_path / "out").glob("frame_*.png")) and not payload.exists()


def test_old_run_folder_renders_with_an_explicit_camera(run_dir, tmp_path):
    folder = tmp_path / "run"
    shutil.copytree(run_dir, folder)
    (folder / INTRINSICS).unlink()
    shutil.rmtree(folder / ".hydra")
    camera = ["--fx", "50", "--fy", "50", "--cx", "31.5", "--cy", "15.5", "--image-width", "64", "--image-height", "32"]
    assert main([str(folder), "--keyframes", "--out", str(tmp_path / "out"), "--no-video", *camera]) == 0
    assert _image(sorted((tmp_path / "out").glob("frame_*.png"))[0]).shape == (32, 64, 3)


def test_intrinsics_round_trip(tmp_path):
    camera = SyntheticStreet(n_frames=30, width=WIDTH, height=HEIGHT).intrinsics
    write_intrinsics(tmp_path, camera)
    assert read_intrinsics(tmp_path) == camera
    assert sorted(json.loads((tmp_path / INTRINSICS).read_text())) == ["cx", "cy", "fx", "fy", "height", "width"]
    assert [p.name for p in tmp_path.iterdir()] == [INTRINSICS], "no temporary file is left behind"


GOOD = {"fx": 96.0, "fy": 96.0, "cx": 79.5, "cy": 23.5, "width": 160, "height": 48}


@pytest.mark.parametrize(("text", "message"), [
    ("{fx: 1", "is not valid JSON"),
    (json.dumps([1, 2]), "is not a JSON object"),
    (json.dumps({**GOOD, "fx": -1.0}), "fx must be positive, got -1.0"),
    (json.dumps({**GOOD, "fy": 0}), "fy must be positive, got 0"),
    (json.dumps(GOOD).replace("79.5", "NaN"), "is not valid JSON (NaN is not a JSON number)"),
    (json.dumps(GOOD).replace("23.5", "1e400"), "cy must be a finite number, got inf"),  # parses as inf
    (json.dumps({**GOOD, "cx": "79.5"}), "cx must be a number, got a string"),
    (json.dumps({**GOOD, "width": 160.0}), "width must be a positive whole number of pixels, got 160.0"),
    (json.dumps({**GOOD, "height": True}), "height must be a positive whole number of pixels, got a boolean"),
    (json.dumps({k: v for k, v in GOOD.items() if k != "cy"}), "cy is missing"),
])
def test_a_malformed_intrinsics_file_is_one_sentence_naming_it(tmp_path, text, message):
    (tmp_path / INTRINSICS).write_text(text)
    with pytest.raises(DatasetError) as info:
        read_intrinsics(tmp_path)
    line = str(info.value)
    assert line.startswith(str(tmp_path / INTRINSICS)) and message in line, line
    assert "\n" not in line and line.endswith("--image-width --image-height"), line


def test_a_missing_intrinsics_file_says_how_to_give_the_camera(tmp_path):
    with pytest.raises(DatasetError, match="intrinsics.json is missing: this run folder was written by an older"):
        read_intrinsics(tmp_path)
