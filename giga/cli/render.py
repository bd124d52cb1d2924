"""``giga-render``: render a saved map from a run's poses, or along a path through them.

    giga-render RUN_DIR [--keyframes | --trajectory FILE --format tum|kitti] [--interpolate N]
                [--width W] [--renderer cpu|torch|gsplat] [--out DIR] [--fps F] [--no-video]
                [--fx FX --fy FY --cx CX --cy CY --image-width W0 --image-height H0]

The map is ``RUN_DIR/map.ply`` (the 3DGS layout giga writes; ``--map`` for another file). Poses:
the run's ``trajectory.txt`` (every frame, TUM), its ``keyframes.txt`` with ``--keyframes``, or any
KITTI/TUM file with ``--trajectory``. ``--interpolate N`` renders N views evenly spaced along the
poses instead (rotations by SLERP, positions linearly, uniform in pose index).

Intrinsics: the run writes the camera it uses to ``RUN_DIR/intrinsics.json`` at its start, and
they are read from there (plain JSON, six numbers, each checked). Nothing in a run folder is ever
executed: its saved Hydra config is never read, so a folder from someone else cannot run code. A
folder without ``intrinsics.json`` (written by an older giga) needs all six of ``--fx --fy --cx --cy
--image-width --image-height``, which also override the file when given. ``--width`` scales the
camera to that many pixels wide (height in proportion; default: the camera's own size).

Writes ``frame_00000.png``, ... and, when OpenCV can encode it, ``video.mp4`` into ``--out``
(default ``RUN_DIR/novel_views``). User errors: one line on stderr, exit status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from giga.cli.args import ArgumentParser, run_tool
from giga.errors import ConfigError, DatasetError
from giga.types import Intrinsics

RENDERERS = ("cpu", "torch", "gsplat")
CAMERA_FLAGS = ("fx", "fy", "cx", "cy", "image_width", "image_height")


def _parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="giga-render", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", help="a run folder written by giga (map.ply, trajectory.txt, intrinsics.json)")
    p.add_argument("--map", help="the 3DGS PLY to render (default RUN_DIR/map.ply)")
    poses = p.add_mutually_exclusive_group()
    poses.add_argument("--keyframes", action="store_true", help="render the keyframes only (RUN_DIR/keyframes.txt)")
    poses.add_argument("--trajectory", help="a trajectory file of poses to render (needs --format)")
    p.add_argument("--format", choices=("tum", "kitti"), help="format of --trajectory")
    p.add_argument("--interpolate", type=int, metavar="N", help="render N views along the poses instead")
    p.add_argument("--width", type=int, help="render this many pixels wide (height in proportion)")
    p.add_argument("--renderer", choices=RENDERERS, default="cpu", help="rasteriser (gsplat needs CUDA)")
    p.add_argument("--out", help="output folder (default RUN_DIR/novel_views)")
    p.add_argument("--fps", type=float, default=10.0, help="frame rate of video.mp4")
    p.add_argument("--no-video", action="store_true", help="write the PNGs only")
    for flag in CAMERA_FLAGS:
        kind = int if flag.startswith("image_") else float
        p.add_argument(f"--{flag.replace('_', '-')}", type=kind, help="camera (all six or none)")
    return p


# -- inputs, all checked before any rendering ------------------------------------------------------
def _check_map(path: Path) -> None:
    """A readable 3DGS PLY header, or a DatasetError naming the file."""
    if not path.is_file():
        raise DatasetError(f"{path} not found: render a run saved with output.save_map=true, or pass --map FILE")
    with open(path, "rb") as fh:
        head = fh.read(1 << 16)
    if not head.startswith(b"ply") or b"end_header" not in head:
        raise DatasetError(f"{path} is not a PLY file: pass the map.ply a giga run wrote")
    header = head[:head.index(b"end_header")].decode("ascii", errors="replace").split()
    missing = [f for f in ("x", "f_dc_0", "opacity", "scale_0", "rot_0") if f not in header]
    if missing:
        raise DatasetError(f"{path} is not a 3DGS PLY (no {', '.join(missing)} property): pass a map.ply giga wrote")


def _poses(args: argparse.Namespace, run_dir: Path) -> np.ndarray:
    """[N, 4, 4] world_T_cam to render (before interpolation)."""
    from giga.eval.run_folder import KEYFRAMES, TRAJECTORY
    from giga.eval.trajectory_io import read_trajectory

    if args.trajectory:
        if not args.format:
            raise ConfigError("--trajectory needs --format tum or --format kitti")
        path, fmt = Path(args.trajectory), args.format
    else:
        path, fmt = run_dir / (KEYFRAMES if args.keyframes else TRAJECTORY), "tum"
    if not path.is_file():
        raise DatasetError(f"trajectory {path} not found: pass a run folder giga wrote, or --trajectory FILE")
    _, poses = read_trajectory(path, fmt)
    if len(poses) == 0:
        raise DatasetError(f"{path} holds no poses")
    return poses


def interpolate_poses(poses: np.ndarray, n: int) -> np.ndarray:
    """[n, 4, 4] poses evenly spaced in index along ``poses`` [M, 4, 4]: SLERP rotations, linear positions."""
    from scipy.spatial.transform import Rotation, Slerp

    if n < 1:
        raise ConfigError(f"--interpolate needs at least 1 view, got {n}")
    if len(poses) == 1:
        return np.repeat(poses, n, axis=0)
    knots = np.arange(len(poses), dtype=np.float64)
    query = np.linspace(0.0, knots[-1], n)
    out = np.tile(np.eye(4), (n, 1, 1))
    out[:, :3, :3] = Slerp(knots, Rotation.from_matrix(poses[:, :3, :3]))(query).as_matrix()
    out[:, :3, 3] = np.stack([np.interp(query, knots, poses[:, i, 3]) for i in range(3)], axis=1)
    return out


def _intrinsics(args: argparse.Namespace, run_dir: Path) -> Intrinsics:
    given = {f: getattr(args, f) for f in CAMERA_FLAGS if getattr(args, f) is not None}
    if given:
        if len(given) != len(CAMERA_FLAGS):
            missing = [f"--{f.replace('_', '-')}" for f in CAMERA_FLAGS if f not in given]
            raise ConfigError(f"an explicit camera needs all six flags; missing {' '.join(missing)}")
        try:
            return Intrinsics(args.fx, args.fy, args.cx, args.cy, args.image_width, args.image_height)
        except ValueError as e:
            raise ConfigError(f"bad camera flags: {e}") from None
    from giga.eval.run_camera import read_intrinsics

    return read_intrinsics(run_dir)


def _render_camera(K: Intrinsics, width: int | None) -> Intrinsics:
    if width is None:
        return K
    if width < 1:
        raise ConfigError(f"--width must be a positive number of pixels, got {width}")
    height = max(1, round(K.height * width / K.width))
    return K.scaled(width, height)


def _renderer(name: str):
    from giga.renderer.renderers import CpuRenderer, GsplatRenderer, TorchRenderer

    return {"cpu": CpuRenderer, "torch": TorchRenderer, "gsplat": GsplatRenderer}[name]()


# -- rendering --------------------------------------------------------------------------------------
def render_views(map_path: Path, poses: np.ndarray, K: Intrinsics, renderer, out_dir: Path) -> list[Path]:
    """Render ``poses`` [N, 4, 4] with camera ``K`` to ``out_dir/frame_%05d.png``; the written paths."""
    import cv2
    import torch

    from giga.map.ply import load_ply
    from giga.types import Camera

    gaussians = load_ply(str(map_path))
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    with torch.no_grad():
        for i, pose in enumerate(poses):
            color = renderer.render(gaussians, Camera(pose, K)).color.clamp(0, 1)
            rgb = (color.cpu().numpy() * 255.0 + 0.5).astype(np.uint8)
            path = out_dir / f"frame_{i:05d}.png"
            cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
            paths.append(path)
    return paths


def write_video(paths: list[Path], path: Path, fps: float) -> bool:
    """``path`` (mp4) from the PNGs; False when this OpenCV build cannot encode mp4."""
    import cv2

    first = cv2.imread(str(paths[0]))
    h, w = first.shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    if not writer.isOpened():
        return False
    try:
        for p in paths:
            writer.write(cv2.imread(str(p)))
    finally:
        writer.release()
    return path.is_file() and path.stat().st_size > 0


def run(args: argparse.Namespace) -> dict:
    run_dir = Path(args.run_dir)
    if not run_dir.is_dir():
        raise DatasetError(f"{run_dir} is not a folder: pass a run folder giga wrote")
    map_path = Path(args.map) if args.map else run_dir / "map.ply"
    _check_map(map_path)
    if args.fps <= 0:
        raise ConfigError(f"--fps must be positive, got {args.fps}")
    poses = _poses(args, run_dir)
    if args.interpolate is not None:
        poses = interpolate_poses(poses, args.interpolate)
    K = _render_camera(_intrinsics(args, run_dir), args.width)
    renderer = _renderer(args.renderer)
    out_dir = Path(args.out) if args.out else run_dir / "novel_views"
    paths = render_views(map_path, poses, K, renderer, out_dir)
    video = None
    if not args.no_video:
        video = out_dir / "video.mp4"
        if not write_video(paths, video, args.fps):
            print("giga-render: warning: this OpenCV cannot write mp4; the PNGs are written", file=sys.stderr)
            video = None
    return {"frames": len(paths), "width": K.width, "height": K.height, "out": str(out_dir),
            "video": str(video) if video else None}


def main(argv: list[str] | None = None) -> int:
    """Run giga-render with ``argv`` (default: the command line); 0 on success, 2 on a user error."""
    from giga.device import sleeping_idle_threads

    sleeping_idle_threads()
    args = _parser().parse_args(argv)
    status, summary = run_tool("giga-render", run, args)
    if status:
        return status
    print(f"giga-render: {summary['frames']} views at {summary['width']}x{summary['height']} -> {summary['out']}"
          + (f" (video {summary['video']})" if summary["video"] else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
