"""``giga-export``: a run folder's cameras, images and map for other tools.

    giga-export RUN_DIR --format colmap|nerfstudio|ply [--out DIR] [--frames keyframes|all]
                [--convention opencv|opengl] [--sh-degree 0-3] [--max-points N]

- ``colmap``: ``images/`` and a COLMAP text model in ``sparse/0/`` (one PINHOLE camera, the posed
  images, the map's points), as COLMAP, pycolmap and gsplat's trainer read it;
- ``nerfstudio``: ``images/``, ``transforms.json`` and the map's points as ``sparse_pc.ply``, for
  ``ns-train splatfacto --data DIR``;
- ``ply``: the map's splats as ``splats.ply`` (3DGS layout) at ``--sh-degree`` (default 0: no zero
  columns; 3 for viewers that insist on 45 ``f_rest`` columns).

Poses are the run's final ones, loop corrections applied; ``--frames all`` exports every frame whose
image can be found (a dataset's files; giga keeps copies of keyframes only). ``--convention``: the
world frame, ``opencv`` (giga's: y down, the first camera at the origin) or ``opengl`` (turned half a
turn about x: y up), the default for ``ply`` because splat viewers take y as up. ``export.json``
records the transform applied. Nothing in the run folder is executed. User errors: one line on
stderr, exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from giga.cli.args import ArgumentParser, run_tool
from giga.errors import ConfigError, DatasetError

FORMATS = ("colmap", "nerfstudio", "ply")
DEFAULT_CONVENTION = {"colmap": "opencv", "nerfstudio": "opencv", "ply": "opengl"}
EXPORT_NOTE = "export.json"


def _parser() -> ArgumentParser:
    from giga.export.conventions import WORLD_TRANSFORMS
    from giga.export.run_views import FRAME_CHOICES
    from giga.map.ply import MAX_SH_DEGREE

    p = ArgumentParser(prog="giga-export", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", help="a run folder written by giga")
    p.add_argument("--format", required=True, choices=FORMATS, help="what to write")
    p.add_argument("--out", help="output folder (default RUN_DIR/export_FORMAT)")
    p.add_argument("--frames", choices=FRAME_CHOICES, default="keyframes", help="which frames become images")
    p.add_argument("--convention", choices=tuple(WORLD_TRANSFORMS), help="world frame (default: opengl for ply, "
                   "else opencv)")
    p.add_argument("--sh-degree", type=int, default=0, choices=range(MAX_SH_DEGREE + 1), metavar="0-3",
                   help="ply: spherical-harmonic degree of the file (higher bands are zeros)")
    p.add_argument("--max-points", type=int, default=200_000, help="colmap, nerfstudio: at most this many map "
                   "points, the most opaque")
    return p


def run(args) -> dict:
    """Write the export ``args`` asks for; a summary of what was written."""
    import numpy as np

    from giga.export.conventions import NOTES, transformed, world_transform
    from giga.export.run_views import copy_images, load_splats, map_points, read_views

    run_dir = Path(args.run_dir)
    if not run_dir.is_dir():
        raise DatasetError(f"{run_dir} is not a folder: pass a run folder giga wrote")
    if args.max_points < 0:
        raise ConfigError(f"--max-points must be 0 or more, got {args.max_points}")
    convention = args.convention or DEFAULT_CONVENTION[args.format]
    W = world_transform(convention)
    out = Path(args.out) if args.out else run_dir / f"export_{args.format}"
    summary = {"format": args.format, "run_dir": str(run_dir.resolve()), "convention": convention,
               "world": NOTES[convention], "world_transform": W.tolist()}
    if args.format == "ply":
        from giga.export.splats import SPLATS, write_splats

        map_path = run_dir / "map.ply"
        if not map_path.is_file():
            raise DatasetError(f"{map_path} not found: export a run saved with a map and output.save_map=true")
        gaussians = load_splats(map_path)
        out.mkdir(parents=True, exist_ok=True)
        write_splats(out / SPLATS, gaussians, W, args.sh_degree)
        summary.update(files=[SPLATS], n_splats=len(gaussians), sh_degree=args.sh_degree)
    else:
        views = read_views(run_dir, args.frames)
        if not views.views:
            raise DatasetError(f"{run_dir} holds no {args.frames} to export")
        xyz, rgb = map_points(run_dir, args.max_points)
        poses, xyz = transformed(W, np.stack([v.world_T_cam for v in views.views]), xyz)
        names = copy_images(views.views, views.camera, out / "images")
        if args.format == "colmap":
            from giga.export.colmap import write_colmap

            written = write_colmap(out, views.camera, names, poses, xyz, rgb)
        else:
            from giga.export.nerfstudio import write_nerfstudio

            written = write_nerfstudio(out, views.camera, names, poses, xyz, rgb, W)
        summary.update(files=["images", str(written.relative_to(out))], n_images=len(names), n_points=len(xyz))
    (out / EXPORT_NOTE).write_text(json.dumps(summary, indent=2) + "\n")
    summary["out"] = str(out)
    return summary


def main(argv: list[str] | None = None) -> int:
    """Run giga-export with ``argv`` (default: the command line); 0 on success, 2 on a user error."""
    args = _parser().parse_args(argv)
    status, summary = run_tool("giga-export", run, args)
    if status:
        return status
    what = (f"{summary['n_splats']} splats at SH degree {summary['sh_degree']}" if args.format == "ply"
            else f"{summary['n_images']} images, {summary['n_points']} points")
    print(f"giga-export: {args.format}, {what}, {summary['convention']} world -> {summary['out']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
