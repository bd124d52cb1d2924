"""``giga-report``: a sweep's jobs (or any run folders) side by side, as markdown and CSV.

    giga-report SWEEP_DIR | RUN_DIR [RUN_DIR ...] [--out DIR] [--figures ate_rmse_m,psnr,...] [--paper TABLE]

One row per job: the settings the jobs differ in (their command-line overrides) and their figures
(default: status, ATE, RPE, KITTI drift, PSNR / SSIM / LPIPS, novel-view PSNR, frames/s, peak memory).
Prints the markdown table and writes ``report.md``, ``report.csv`` and, when exactly one setting
varies, ``report.png`` (each figure against it) to ``--out`` (default: the sweep's folder, or the
current one for several runs). Jobs of an experiment that reproduces one of the paper's tables
(``eval.paper_table``, or ``--paper``: kitti_tracking, kitti_rendering, voxel_hierarchy,
components) get the paper's figure beside each of theirs (``paper_*``) and the difference
(``diff_*``); for the tracking tables ``trajectories.png`` shows every job's trajectory beside the
truth. Nothing in the folders is executed. User errors: one line, exit 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from giga.cli.args import ArgumentParser, run_tool
from giga.errors import DatasetError


def _parser() -> ArgumentParser:
    from giga.eval.report import FIGURES

    p = ArgumentParser(prog="giga-report", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("folders", nargs="+", help="a sweep's folder (giga -m), or run folders")
    p.add_argument("--out", help="where report.md/.csv/.png go")
    p.add_argument("--figures", default=",".join(FIGURES), help="metrics.json keys to show, comma-separated; "
                   "a dotted key reaches into a group (map.n_anchors, stage_s.tracking)")
    p.add_argument("--paper", help="the paper's table to put beside the jobs (default: their eval.paper_table)")
    return p


def run(args) -> dict:
    from giga.eval.metrics_file import unknown_figure
    from giga.eval.report import build_report, plot_report, plot_trajectories
    from giga.eval.run_folder import is_run_folder, sweep_jobs

    figures = tuple(f for f in args.figures.split(",") if f)
    for figure in figures:
        if problem := unknown_figure(figure):
            raise DatasetError(f"--figures: {problem}")
    folders = [Path(f) for f in args.folders]
    for folder in folders:
        if not folder.is_dir():
            raise DatasetError(f"{folder} is not a folder: pass a sweep's folder or run folders giga wrote")
    if len(folders) == 1 and not is_run_folder(folders[0]):
        jobs = sweep_jobs(folders[0])
        if not jobs:
            raise DatasetError(f"{folders[0]} holds no run folder: pass a sweep's folder (giga -m) or run folders")
    else:
        jobs = folders
        for job in jobs:
            if not is_run_folder(job):
                raise DatasetError(f"{job} is not a run folder (no metrics.json, frames.jsonl or trajectory.txt)")
    report = build_report(jobs, figures, args.paper)
    out = Path(args.out) if args.out else (folders[0] if len(folders) == 1 else Path.cwd())
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.md").write_text(report.markdown())
    (out / "report.csv").write_text(report.csv())
    plotted = plot_report(report, out / "report.png")
    tracks = plot_trajectories(report, jobs, out / "trajectories.png")
    return {"report": report, "out": out, "plotted": plotted, "trajectories": tracks}


def main(argv: list[str] | None = None) -> int:
    """Run giga-report with ``argv`` (default: the command line); 0 on success, 2 on a user error."""
    status, summary = run_tool("giga-report", run, _parser().parse_args(argv))
    if status:
        return status
    print(summary["report"].markdown(), end="")
    written = ("report.md, report.csv" + (", report.png" if summary["plotted"] else "")
               + (", trajectories.png" if summary["trajectories"] else ""))
    print(f"giga-report: {len(summary['report'].rows)} jobs -> {summary['out']} ({written})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
