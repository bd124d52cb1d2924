"""The table of a sweep: one row per job, the settings its jobs differ in, and their figures.

Everything comes from the jobs' own files (``metrics.json``, and ``.hydra/overrides.yaml`` read as
data: a list of ``key=value`` strings), never from instantiating their configs.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path

import yaml

from giga.errors import DatasetError
from giga.eval.run_folder import METRICS

FIGURES = ("status", "ate_rmse_m", "rpe_trans_m", "kitti_t_err_pct", "psnr", "ssim", "lpips", "psnr_novel",
           "fps", "peak_rss_mb")
IGNORED_SETTINGS = ("hydra.", "resume")  # where a job ran, not what it ran


@dataclass(frozen=True)
class Report:
    settings: list[str]  # the override keys the jobs differ in
    figures: list[str]  # the metrics at least one job has
    rows: list[dict]  # per job: "job", then each setting and figure

    def markdown(self) -> str:
        columns = ["job", *self.settings, *self.figures]
        lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
        lines += ["| " + " | ".join(_cell(row.get(c)) for c in columns) + " |" for row in self.rows]
        return "\n".join(lines) + "\n"

    def csv(self) -> str:
        out = io.StringIO()
        writer = csv.DictWriter(out, ["job", *self.settings, *self.figures], extrasaction="ignore")
        writer.writeheader()
        writer.writerows(self.rows)
        return out.getvalue()


def build_report(jobs: list[Path], figures: tuple[str, ...] = FIGURES) -> Report:
    """The report of run folders ``jobs`` (a sweep's, or any runs side by side)."""
    if not jobs:
        raise DatasetError("no run folders to report on: pass a sweep's folder or run folders giga wrote")
    settings = {job: _settings(job) for job in jobs}
    metrics = {job: _metrics(job) for job in jobs}
    keys = sorted({k for s in settings.values() for k in s})
    varying = [k for k in keys if len({s.get(k) for s in settings.values()}) > 1] if len(jobs) > 1 else keys
    present = [f for f in figures if any(_figure(metrics[job], f) is not None for job in jobs)]
    rows = [{"job": _job_name(job, jobs), **{k: settings[job].get(k) for k in varying},
             **{f: _figure(metrics[job], f) for f in present}} for job in jobs]
    return Report(varying, present, rows)


def plot_report(report: Report, path: Path) -> bool:
    """Each numeric figure against the one setting the jobs differ in, one panel each; False (nothing
    written) unless exactly one setting varies."""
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
        ax.plot(range(len(labels)), [r.get(figure) for r in report.rows], "o-")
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
    return {k: v for k, _, v in pairs if not k.startswith(IGNORED_SETTINGS)}


def _metrics(job: Path) -> dict:
    path = job / METRICS
    if not path.is_file():
        return {"status": "no metrics.json"}
    try:
        return json.loads(path.read_text())
    except ValueError as e:
        raise DatasetError(f"{path} is not valid JSON ({e})") from None


def _figure(metrics: dict, key: str):
    """``metrics[key]``; a dotted key reaches into a group (``map.n_anchors``, ``stage_s.tracking``).
    A list (anchors per level) is shown whole."""
    value = metrics
    for part in key.split("."):
        value = value.get(part) if isinstance(value, dict) else None
    return value if not isinstance(value, dict) else None


def _job_name(job: Path, jobs: list[Path]) -> str:
    parents = {j.parent for j in jobs}
    return job.name if len(parents) == 1 else str(job)


def _cell(value) -> str:
    if value is None:
        return ""
    return f"{value:.4g}" if isinstance(value, float) else str(value)
