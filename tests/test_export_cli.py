"""``giga-export`` on real run folders: a COLMAP model pycolmap reads, a nerfstudio dataset, splats in
the viewers' world, and one clear error for each bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pycolmap
import pytest
import torch
from cli_helpers import NO_MAP, map_run_dataset, run_cli

from giga.cli.export import main
from giga.eval.trajectory_io import read_trajectory
from giga.export.conventions import world_transform
from giga.map.ply import load_ply
from giga.renderer.renderers import CpuRenderer
from giga.types import Camera

OPENGL = np.diag([1.0, -1.0, -1.0, 1.0])


def _export(run: Path, out: Path, *args: str) -> Path:
    assert main([str(run), "--out", str(out), *args]) == 0
    return out


def _keyframes(run: Path) -> np.ndarray:
    return read_trajectory(run / "keyframes.txt", "tum")[1]


def _header(path: Path) -> str:
    return path.read_bytes().split(b"end_header")[0].decode()


def test_colmap_model_is_read_by_pycolmap_with_the_runs_cameras_and_images(map_run, tmp_path):
    out = _export(map_run, tmp_path / "colmap", "--format", "colmap")
    model = pycolmap.Reconstruction(str(out / "sparse" / "0"))
    camera = map_run_dataset().intrinsics
    (cam,) = model.cameras.values()
    assert cam.model.name == "PINHOLE" and (cam.width, cam.height) == (camera.width, camera.height)
    assert np.allclose(cam.params, [camera.fx, camera.fy, camera.cx, camera.cy])
    poses, frames = _keyframes(map_run), list(map_run_dataset())
    images = sorted(model.images.values(), key=lambda im: im.name)
    assert len(images) == len(poses) >= 2
    for image, pose in zip(images, poses, strict=True):
        world_T_cam = np.eye(4)
        world_T_cam[:3] = image.cam_from_world().inverse().matrix()
        assert np.allclose(world_T_cam, pose, atol=1e-9)
        # the image the keyframe was tracked on (kept by the run: synthetic frames come from no file)
        saved = cv2.cvtColor(cv2.imread(str(out / "images" / image.name)), cv2.COLOR_BGR2RGB)
        original = frames[int(Path(image.name).stem)].image
        assert np.array_equal(saved, original)
    splats = load_ply(str(map_run / "map.ply"))
    assert len(model.points3D) == len(splats)
    xyz = np.array([p.xyz for p in model.points3D.values()])
    assert np.allclose(np.sort(xyz, axis=0), np.sort(splats.means.double().numpy(), axis=0), atol=1e-5)


def test_a_world_convention_moves_cameras_and_points_together(map_run, tmp_path):
    """The OpenGL world turns everything: every point projects to the same pixel of every image."""
    pixels = []
    for convention in ("opencv", "opengl"):
        out = _export(map_run, tmp_path / convention, "--format", "colmap", "--convention", convention,
                      "--max-points", "50")
        model = pycolmap.Reconstruction(str(out / "sparse" / "0"))
        cam = next(iter(model.cameras.values()))
        xyz = np.array([p.xyz for _, p in sorted(model.points3D.items())])
        per_image = []
        for _, image in sorted(model.images.items()):
            X = xyz @ image.cam_from_world().rotation.matrix().T + image.cam_from_world().translation
            per_image.append(np.array([cam.img_from_cam(x) for x in X]))
        pixels.append(np.stack(per_image))
    assert len(xyz) == 50
    assert np.allclose(pixels[0], pixels[1], atol=1e-6)


def test_nerfstudio_transforms_hold_opengl_cameras_and_the_points(map_run, tmp_path):
    out = _export(map_run, tmp_path / "ns", "--format", "nerfstudio")
    transforms = json.loads((out / "transforms.json").read_text())
    camera = map_run_dataset().intrinsics
    assert (transforms["w"], transforms["h"], transforms["fl_x"], transforms["cy"]) == \
        (camera.width, camera.height, camera.fx, camera.cy)
    poses = _keyframes(map_run)
    assert len(transforms["frames"]) == len(poses)
    for frame, pose in zip(transforms["frames"], poses, strict=True):
        assert (out / frame["file_path"]).is_file()
        assert np.allclose(np.array(frame["transform_matrix"]) @ OPENGL, pose)  # OpenGL camera axes
    assert np.allclose(transforms["applied_transform"], np.eye(4)[:3])
    header = _header(out / transforms["ply_file_path"])
    assert f"element vertex {len(load_ply(str(map_run / 'map.ply')))}" in header and "property uchar red" in header


def test_splats_turned_to_opengl_render_the_same_views(map_run, tmp_path):
    """Splats and camera turned by the same transform: the same picture, so the orientations turned too."""
    out = _export(map_run, tmp_path / "ply", "--format", "ply")
    assert json.loads((out / "export.json").read_text())["world_transform"] == world_transform("opengl").tolist()
    assert "f_rest" not in _header(out / "splats.ply")
    original, turned = load_ply(str(map_run / "map.ply")), load_ply(str(out / "splats.ply"))
    assert torch.allclose(turned.means, original.means * torch.tensor([1.0, -1.0, -1.0]), atol=1e-6)
    camera, renderer = map_run_dataset().intrinsics, CpuRenderer()
    for pose in _keyframes(map_run):
        before = renderer.render(original, Camera(pose, camera)).color
        after = renderer.render(turned, Camera(world_transform("opengl") @ pose, camera)).color
        assert before.std() > 0.05
        assert torch.allclose(before, after, atol=2e-3)


def test_sh_degree_3_adds_the_45_zero_columns_viewers_may_insist_on(map_run, tmp_path):
    full = _export(map_run, tmp_path / "ply3", "--format", "ply", "--sh-degree", "3") / "splats.ply"
    header = _header(full)
    assert "property float f_rest_44" in header and "f_rest_45" not in header
    assert len(load_ply(str(full))) == len(load_ply(str(map_run / "map.ply")))
    small = _export(map_run, tmp_path / "ply0", "--format", "ply") / "splats.ply"
    assert small.stat().st_size < 0.30 * full.stat().st_size  # 17 of 62 columns: what the zeros cost


@pytest.mark.slow
def test_kitti_frames_are_exported_from_their_files(tmp_path, kitti_root):
    """A dataset read from files keeps no copies: each frame's own PNG is exported, the keyframes by
    default, every frame with --frames all, with the run's camera."""
    proc = run_cli("giga", "data=kitti", f"data.root={kitti_root}", "data.sequence=06", "data.end=12",
                   "tracker=dfvo", "tracker/features=sift", "depth=none", *NO_MAP, f"hydra.run.dir={tmp_path}/run",
                   cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    run = tmp_path / "run"
    assert not (run / "keyframe_images").exists()
    model = pycolmap.Reconstruction(str(_export(run, tmp_path / "kf", "--format", "colmap") / "sparse" / "0"))
    assert len(model.images) == len(_keyframes(run)) >= 3
    camera = json.loads((run / "intrinsics.json").read_text())
    (cam,) = model.cameras.values()
    assert (cam.width, cam.height) == (camera["width"], camera["height"])
    assert np.allclose(cam.params, [camera["fx"], camera["fy"], camera["cx"], camera["cy"]])
    out = _export(run, tmp_path / "all", "--format", "colmap", "--frames", "all")
    names = sorted(p.name for p in (out / "images").iterdir())
    assert names == [f"{i:06d}.png" for i in range(12)]
    source = kitti_root / "sequences" / "06" / "image_0" / "000003.png"
    assert (out / "images" / "000003.png").read_bytes() == source.read_bytes()
    model = pycolmap.Reconstruction(str(out / "sparse" / "0"))
    assert len(model.images) == 12 and len(model.points3D) == 0  # no map, no points


def _without_keyframe_images(run: Path) -> None:
    shutil.rmtree(run / "keyframe_images")


def _without_intrinsics(run: Path) -> None:
    (run / "intrinsics.json").unlink()


@pytest.mark.parametrize(("setup", "args", "message"), [
    (None, ["--format", "colmap", "--frames", "all"], "came from no image file"),
    (_without_keyframe_images, ["--format", "nerfstudio"], "keyframe_images"),
    (_without_intrinsics, ["--format", "colmap"], "intrinsics.json is missing"),
    (lambda run: (run / "map.ply").unlink(), ["--format", "ply"], "map.ply not found"),
    (lambda run: (run / "map.ply").write_bytes(b"ply\nformat ascii 1.0\nend_header\n"), ["--format", "ply"],
     "is not a map giga can read"),
    (None, ["--format", "colmap", "--max-points", "-1"], "--max-points"),
])
def test_bad_inputs_fail_with_one_clear_line(map_run, tmp_path, capsys, setup, args, message):
    run = tmp_path / "run"
    shutil.copytree(map_run, run)
    if setup is not None:
        setup(run)
    assert main([str(run), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("giga-export: error:") and "\n" not in err and message in err, err


def test_usage_errors_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main([str(tmp_path), "--format", "obj"])
    assert exit_.value.code == 2
    assert main([str(tmp_path / "nothing"), "--format", "ply"]) == 2
    assert "is not a folder" in capsys.readouterr().err
