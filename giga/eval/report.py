"""The table of a sweep: one row per job, the settings its jobs differ in, and their figures.

Everything comes from the jobs' own files (``metrics.json``, and ``.hydra/overrides.yaml`` read as
data: a list of ``key=value`` strings), never from instantiating their configs. When the jobs belong
to one of the paper's tables (``eval.paper_table``), each row also holds the paper's figure
(``paper_<figure>``) and ours minus the paper's (``diff_<figure>``).
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import yaml

from giga.errors import DatasetError
from giga.eval.metrics_file import METRICS, read_metrics
from giga.eval.paper import PaperTable, job_settings, paper_table
from giga.eval.run_folder import figure_of

FIGURES = ("status", "ate_rmse_m", "rpe_trans_m", "kitti_t_err_pct", "psnr", "ssim", "lpips", "psnr_novel",
           "fps", "peak_rss_mb")
IGNORED_SETTINGS = ("hydra.", "resume")  # where a job ran, not what it ran


@dataclass(frozen=True)
class Report:
    settings: list[str]  # the override keys the jobs differ in
    figures: list[str]  # the metrics at least one job has
    rows: list[dict]  # per job: "job", then each setting and figure (and the paper's columns)
    paper: PaperTable | None = None  # the paper's table the jobs belong to
    paper_columns: tuple[str, ...] = ()  # paper_<figure> and diff_<figure>, in order

    @property
    def columns(self) -> list[str]:
        return ["job", *self.settings, *self.figures, *self.paper_columns]

    def markdown(self) -> str:
        columns = self.columns
        lines = [f"{self.paper.caption} (paper: `{self.paper.source}`); paper_: its figure, diff_: ours minus it\n"
                 ] if self.paper else []
        lines += ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
        lines += ["| " + " | ".join(_cell(row.get(c)) for c in columns) + " |" for row in self.rows]
        return "\n".join(lines) + "\n"

    def csv(self) -> str:
        out = io.StringIO()
        writer = csv.DictWriter(out, self.columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(self.rows)
        return out.getvalue()


def build_report(jobs: list[Path], figures: tuple[str, ...] = FIGURES, paper: str | None = None) -> Report:
    """The report of run folders ``jobs`` (a sweep's, or any runs side by side), beside the paper's
    table ``paper`` (default: the ``eval.paper_table`` the jobs share, if any)."""
    if not jobs:
        raise DatasetError("no run folders to report on: pass a sweep's folder or run folders giga wrote")
    settings = {job: _settings(job) for job in jobs}
    metrics = {job: _metrics(job) for job in jobs}
    keys = sorted({k for s in settings.values() for k in s})
    varying = [k for k in keys if len({s.get(k) for s in settings.values()}) > 1] if len(jobs) > 1 else keys
    lookups = {job: job_settings(job, settings[job]) for job in jobs}
    table = _paper_of(lookups.values(), paper)
    if table:
        figures = (*figures, *(f for f in table.figures if f not in figures))
    present = [f for f in figures if any(figure_of(metrics[job], f) is not None for job in jobs)]
    rows = [{"job": _job_name(job, jobs), **{k: settings[job].get(k) for k in varying},
             **{f: figure_of(metrics[job], f) for f in present}} for job in jobs]
    if table is None:
        return Report(varying, present, rows)
    columns = []
    for job, row in zip(jobs, rows, strict=True):
        published = table.row_for(lookups[job]) or {}
        for figure in table.figures:
            row[f"paper_{figure}"] = published.get(figure)
            ours = row.get(figure)
            if isinstance(ours, (int, float)) and isinstance(published.get(figure), (int, float)):
                row[f"diff_{figure}"] = ours - published[figure]
    for figure in table.figures:
        columns += [f"paper_{figure}"] + ([f"diff_{figure}"] if figure in present else [])
    return Report(varying, present, rows, table, tuple(columns))


def plot_trajectories(report: Report, jobs: list[Path], path: Path) -> bool:
    """Every job's trajectory (Sim(3)-aligned to its ground truth) beside the truth, one panel each, for
    the paper's tracking tables; False (nothing written) for other reports or without trajectories."""
    from giga.eval.plot import plot_trajectory_panels
    from giga.eval.run_folder import read_run
    from giga.eval.trajectory import align_trajectory

    if report.paper is None or "ate_rmse_m" not in report.paper.figures:
        return False
    panels = []
    for job, row in zip(jobs, report.rows, strict=True):
        try:
            _, est, gt, _ = read_run(job)
        except DatasetError:
            continue  # a job that wrote no trajectory has no panel; its row says why
        if gt is not None and len(est) >= 3:
            est = align_trajectory(est, gt, "sim3")
        label = ", ".join(f"{k}={row[k]}" for k in report.settings) or row["job"]
        ate = row.get("ate_rmse_m")
        title = f"{label}\nATE {ate:.3g} m" if isinstance(ate, (int, float)) else label
        panels.append((title, est[:, :3, 3], None if gt is None else gt[:, :3, 3]))
    if not panels:
        return False
    plot_trajectory_panels(path, panels)
    return True


def _paper_of(lookups, name: str | None) -> PaperTable | None:
    """``name``'s table, else the ``eval.paper_table`` every job names, if they name one."""
    if name:
        return paper_table(name)
    named = {setting("eval.paper_table") for setting in lookups}
    return paper_table(named.pop()) if len(named) == 1 and None not in named else None


def plot_report(report: Report, path: Path) -> bool:
    """Each numeric figure against the one setting the jobs differ in, one panel each (the paper's
    beside it where the report has them); False (nothing written) unless exactly one setting varies."""
    numeric = [f for f in report.figures if all(isinstance(r.get(f), (int, float)) or r.get(f) is None
                                                  for r in report.rows) and f != "status"]
    if len(report.settings) != 1 or not numeric:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    setting = report.settings[0]
    labels = [str(r[setting]) for r in report.rows]
    fig, axes = plt.subplots(1, len(numeric), figsize=(3.2 * len(numeric), 3.0), squeeze=False)
    for ax, figure in zip(axes[0], numeric, strict=True):
        ax.plot(range(len(labels)), [r.get(figure) for r in report.rows], "o-", label="giga")
        published = [r.get(f"paper_{figure}") for r in report.rows]
        if any(v is not None for v in published):
            ax.plot(range(len(labels)), [float("nan") if v is None else v for v in published], "s--", label="paper")
            ax.legend(fontsize="small")
        ax.set_xticks(range(len(labels)), labels, rotation=30)
        ax.set_xlabel(setting)
        ax.set_title(figure)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return True


def _settings(job: Path) -> dict[str, str]:
    path = job / ".hydra" / "overrides.yaml"
    if not path.is_file():
        return {}
    try:
        overrides = yaml.safe_load(path.read_text()) or []
    except (OSError, yaml.YAMLError) as e:
        raise DatasetError(f"{path} cannot be read ({e}): it is not a Hydra overrides file") from None
    if not isinstance(overrides, list):
        raise DatasetError(f"{path} is not a list of overrides")
    pairs = (str(o).lstrip("+~").partition("=") for o in overrides)
    return {k: _unquoted(v) for k, _, v in pairs if not k.startswith(IGNORED_SETTINGS)}


def _unquoted(value: str) -> str:
    """An override's value as Hydra reads it: ``data.sequence="06"`` is the string 06."""
    return value[1:-1] if len(value) >= 2 and value[0] == value[-1] and value[0] in "'\"" else value


def _metrics(job: Path) -> dict:
    path = job / METRICS
    if not path.is_file():
        return {"status": "no metrics.json"}
    return read_metrics(path)


def _job_name(job: Path, jobs: list[Path]) -> str:
    parents = {j.parent for j in jobs}
    return job.name if len(parents) == 1 else str(job)


def _cell(value) -> str:
    if value is None:
        return ""
    return f"{value:.4g}" if isinstance(value, float) else str(value)
