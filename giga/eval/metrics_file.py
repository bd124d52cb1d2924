"""metrics.json, a run folder's summary: every key it may hold, with its JSON type, unit and meaning.

One table, ``KEYS``, serves every reader and writer: the run and ``giga-eval`` write through
``write_metrics`` (which stamps ``schema_version`` and checks each key against the table), the
CLI's summary takes its units from it, ``giga-report`` refuses a figure it does not know,
``giga-eval --schema`` prints it as a JSON Schema for other tools, and docs/metrics.md lists it
(a test keeps the two in step). A key's type or meaning never changes under the same
``schema_version``.
"""

from __future__ import annotations

import difflib
import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from giga.atomic import write_json
from giga.errors import DatasetError

log = logging.getLogger("giga")

METRICS = "metrics.json"
SCHEMA_VERSION = 1
STATUSES = ("running", "completed", "degraded", "failed", "interrupted")

#: Python's JSON values by their JSON Schema type names.
_PYTHON = {"string": (str,), "integer": (int,), "number": (int, float), "boolean": (bool,), "array": (list,),
           "object": (dict,), "null": (type(None),)}


@dataclass(frozen=True)
class Key:
    """One key of metrics.json."""

    types: str  # JSON Schema type names joined by "|" ("number|null")
    doc: str
    unit: str = ""  # of a number, as the run's summary prints it
    group: str = "run"  # the section of docs/metrics.md
    entries: str = ""  # an object's values: "number" (seconds per stage), "fallback", or "" (free-form)

    def allows(self, value: Any) -> bool:
        if isinstance(value, bool):  # JSON has no boolean among its numbers
            return "boolean" in self.types.split("|")
        return any(isinstance(value, _PYTHON[t]) for t in self.types.split("|"))


def _keys(group: str, **keys: Key) -> dict[str, Key]:
    return {name: Key(k.types, k.doc, k.unit, group, k.entries) for name, k in keys.items()}


KEYS: dict[str, Key] = {
    **_keys(
        "run",
        schema_version=Key("integer", "the version of this layout (a key never changes type or meaning within one)"),
        status=Key("string", "running, completed, degraded (no frame processed, or more than eval.max_lost_fraction "
                   "of them lost), failed (an error stopped the run) or interrupted (Ctrl-C, SIGTERM, killed)"),
        error=Key("string|null", "what stopped the run"),
        pid=Key("integer", "the process of a run still running"),
        started=Key("string", "when a run still running started (UTC, ISO 8601)"),
        n_frames=Key("integer", "frames processed"),
        n_keyframes=Key("integer", "keyframes"),
        n_loops=Key("integer", "loop closures accepted"),
        n_lost=Key("integer", "frames the tracker lost"),
        n_predicted=Key("integer", "frames whose pose was predicted rather than measured"),
        n_stationary=Key("integer", "frames the tracker found standing still"),
        skipped_frames=Key("integer", "unreadable frames the dataset skipped"),
        skipped_files=Key("array", "their files"),
        callback_errors=Key("array", "callbacks switched off during the run, and why"),
        wall_s=Key("number", "the run's wall time", " s"),
        stage_s=Key("object", "seconds spent in each stage (reading, depth, tracking, loop, backend, mapping, "
                    "mapping_wait, map_catch_up, checkpoint, refine, image_evaluation)", " s", entries="number"),
        fps=Key("number|null", "frames processed per second of wall time"),
        peak_rss_mb=Key("number", "peak resident memory", " MB"),
        components=Key("object", "each config group's component: its class, and what it chose to run with",
                       entries="string|null"),
        fallbacks=Key("object", "each group whose option could not run here: requested, used and reason",
                      entries="fallback"),
        dataset=Key("object", "name, frames, has_gt_poses, has_gt_depth, width and height of the data"),
        giga_version=Key("string", "the giga that wrote the run"),
    ),
    **_keys(
        "trajectory",
        ate_rmse_m=Key("number|null", "absolute trajectory error, RMSE over every frame after ate_alignment", " m"),
        ate_alignment=Key("string", "sim3, se3 or none: how the estimate was aligned to the ground truth"),
        ate_frames=Key("integer", "frames the ATE is over"),
        ate_rmse_keyframes_m=Key("number|null", "the ATE of the keyframes alone, aligned on their own", " m"),
        rpe_trans_m=Key("number|null", "relative pose error between consecutive frames, translation RMSE", " m"),
        rpe_rot_deg=Key("number|null", "the same, rotation", " deg"),
        kitti_t_err_pct=Key("number|null", "KITTI devkit drift over 100-800 m segments, translation", " %"),
        kitti_r_err_deg_per_100m=Key("number|null", "the same, rotation", " deg/100 m"),
        eval_note=Key("string|null", "why a trajectory figure is null"),
        trajectory_note=Key("string", "why the trajectory files could not be written"),
    ),
    **_keys(
        "images",
        psnr=Key("number|null", "mean PSNR of the map's renders at the keyframes (training views)", " dB"),
        ssim=Key("number|null", "mean SSIM at the keyframes"),
        lpips=Key("number|null", "mean LPIPS (AlexNet) at the keyframes"),
        psnr_novel=Key("number|null", "mean PSNR at held-out frames (novel views)", " dB"),
        ssim_novel=Key("number|null", "mean SSIM at held-out frames"),
        lpips_novel=Key("number|null", "mean LPIPS at held-out frames"),
        n_eval_train=Key("integer", "training views scored"),
        n_eval_novel=Key("integer", "novel views scored"),
        n_gaussians_rendered_mean=Key("number|null", "Gaussians rendered per view"),
        frustum_anchors_mean=Key("array", "anchors in the view frustum per level of detail, per view"),
        frustum_anchors_total=Key("number", "anchors in the view frustum over all levels, per view"),
        lpips_note=Key("string", "why LPIPS is null"),
        image_metrics_note=Key("string", "why every image figure is null"),
    ),
    **_keys(
        "map",
        map=Key("object", "the map's own figures at its last step: anchors (per level), its loss and PSNR on its "
                "training window, seconds per iteration; not the evaluation's"),
        map_file=Key("string|null", "the saved map in the folder (map.ply)"),
    ),
}

GROUPS = {"run": "The run", "trajectory": "Trajectory (with ground truth)", "images": "Images (with a map)",
          "map": "The map"}
_FALLBACK = ("requested", "used", "reason")


def problems(metrics: dict) -> list[str]:
    """What in ``metrics`` the table does not allow: unknown keys, wrong types, an unknown status."""
    out = []
    for name, value in metrics.items():
        key = KEYS.get(name)
        if key is None:
            out.append(f"unknown key {name!r}")
        elif not key.allows(value):
            out.append(f"{name} is {type(value).__name__} {value!r:.40}, not {key.types}")
        elif key.entries and isinstance(value, dict):
            out += _entry_problems(name, key.entries, value)
    if "status" in metrics and metrics["status"] not in STATUSES:
        out.append(f"status {metrics['status']!r} is none of {', '.join(STATUSES)}")
    return out


def _entry_problems(name: str, entries: str, values: dict) -> list[str]:
    if entries == "fallback":
        return [f"{name}.{g} needs {', '.join(_FALLBACK)}" for g, v in values.items()
                if not isinstance(v, dict) or set(v) != set(_FALLBACK)]
    entry = Key(entries, "")
    return [f"{name}.{k} is {type(v).__name__}, not {entries}" for k, v in values.items() if not entry.allows(v)]


def write_metrics(path: str | Path, metrics: dict) -> dict:
    """Write ``metrics`` (stamped with ``schema_version``) whole or not at all; returns what was written.

    A key the table does not know is a bug in giga or a plugin: it is logged, and the file written
    all the same, since the run's figures must not be lost over their layout.
    """
    if "schema_version" not in metrics:
        metrics = {"schema_version": SCHEMA_VERSION, **metrics}
    found = problems(metrics)
    if found:
        log.error("%s: %s (not in giga.eval.metrics_file.KEYS: a bug to report)", path, "; ".join(found))
    write_json(path, metrics)
    return metrics


def read_metrics(path: str | Path) -> dict:
    """A metrics.json as a dict; one sentence naming the file when it is not a JSON object."""
    path = Path(path)
    try:
        metrics = json.loads(path.read_text())
    except ValueError as e:
        raise DatasetError(f"{path} is not valid JSON ({e}): remove or repair it") from None
    if not isinstance(metrics, dict):
        raise DatasetError(f"{path} holds a JSON {type(metrics).__name__}, not the object giga writes")
    return metrics


def merge_metrics(path: str | Path, values: dict) -> dict:
    """Update the metrics.json at ``path`` (if any) with ``values``, keeping its other keys."""
    merged = read_metrics(path) if Path(path).is_file() else {}
    return write_metrics(path, {**merged, **values})


def unknown_figure(figure: str) -> str | None:
    """Why metrics.json never holds ``figure``, naming the closest keys, or None when it may (a
    dotted key reaches into a group whose keys the map or the run choose: ``map.n_anchors``)."""
    top, dot, _ = figure.partition(".")
    if top in KEYS and (not dot or KEYS[top].types == "object"):
        return None
    close = difflib.get_close_matches(top, KEYS, n=3)
    hint = f"; did you mean {' or '.join(close)}?" if close else " (giga-eval --schema lists them)"
    return f"{figure!r} is not a metrics.json figure{hint}"


def json_schema() -> dict:
    """The table as a JSON Schema (draft 2020-12) that a finished or running metrics.json satisfies."""
    def prop(key: Key) -> dict:
        types = key.types.split("|")
        out: dict = {"type": types[0] if len(types) == 1 else types, "description": key.doc + _unit(key)}
        if key.entries == "fallback":
            out["additionalProperties"] = {"type": "object", "required": list(_FALLBACK),
                                           "properties": {k: {"type": "string"} for k in _FALLBACK},
                                           "additionalProperties": False}
        elif key.entries:
            entry = key.entries.split("|")
            out["additionalProperties"] = {"type": entry[0] if len(entry) == 1 else entry}
        return out

    properties = {name: prop(key) for name, key in KEYS.items()}
    properties["status"]["enum"] = list(STATUSES)
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": "giga metrics.json",
            "description": f"giga's run summary, schema_version {SCHEMA_VERSION}", "type": "object",
            "required": ["status"], "properties": properties, "additionalProperties": False}


def _unit(key: Key) -> str:
    return f" ({key.unit.strip()})" if key.unit else ""


def markdown() -> str:
    """docs/metrics.md: the keys by section, as a table each."""
    lines = ["# metrics.json", "",
             f"Every run folder holds a `metrics.json` (schema_version {SCHEMA_VERSION}). This page is made from",
             "`giga/eval/metrics_file.py` (`python -m giga.eval.metrics_file > docs/metrics.md`); `giga-eval",
             "--schema` prints the same as a JSON Schema. A figure that cannot be computed is `null`, and a",
             "`*_note` key says why.", ""]
    for group, title in GROUPS.items():
        lines += [f"## {title}", "", "| key | type | meaning |", "|---|---|---|"]
        lines += [f"| `{name}` | {key.types.replace('|', ' or ')} | {key.doc}{_unit(key)} |"
                  for name, key in KEYS.items() if key.group == group]
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    print(markdown(), end="")
