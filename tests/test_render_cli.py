"""``giga-render`` on a real run folder: views from keyframe poses and along an interpolated path,
and one clear error for each bad input."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from cli_helpers import ORACLE, read_metrics, run_cli

from giga.cli.render import interpolate_poses, main
from giga.data.synthetic import SyntheticStreet
from giga.eval.image_metrics import psnr
from giga.eval.trajectory_io import read_trajectory
from giga.geometry import make_pose, rotation_angle_deg, so3_exp

N_FRAMES, WIDTH, HEIGHT = 8, 160, 48
RUN = [*ORACLE, "map=gaussians", "renderer=cpu", "data.n_frames=30", f"data.end={N_FRAMES}", f"data.width={WIDTH}",
       f"data.height={HEIGHT}", "tracker.max_interval=3", "eval.lpips=false"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    cwd = tmp_path_factory.mktemp("render")
    proc = run_cli("giga", *RUN, f"hydra.run.dir={cwd}/run", cwd=cwd, env={"OMP_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (cwd / "run" / "map.ply").is_file()
    return cwd / "run"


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
    frames = [f.image for f in SyntheticStreet(n_frames=30, width=WIDTH, height=HEIGHT, end=N_FRAMES)]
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
    ("no_hydra", [], "pass the camera with --fx"),
])
def test_bad_inputs_fail_before_rendering_with_one_clear_line(run_dir, tmp_path, capsys, setup, args, message):
    folder = tmp_path / "run"
    shutil.copytree(run_dir, folder)
    if setup == "no_map":
        (folder / "map.ply").unlink()
    elif setup == "not_3dgs":
        (folder / "map.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 0\n"
                                         b"property float x\nend_header\n")
    elif setup == "no_hydra":
        shutil.rmtree(folder / ".hydra")
    out = tmp_path / "out"
    code = main([str(folder), "--out", str(out), *[a.replace("missing.txt", str(tmp_path / "missing.txt"))
                                                   for a in args]])
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.count("\n") == 1, err
    assert not out.exists(), "nothing is written on a user error"
