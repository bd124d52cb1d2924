"""The camera of a run folder, ``intrinsics.json``: written by the run at its start, read by the tools.

Tools that read a run folder (``giga-render``) need the intrinsics the run used. They take them from
this plain-JSON file of six numbers rather than from the run's saved Hydra config, because building
anything from that config would run whatever ``_target_`` it names: a run folder from someone else
must never execute code. Nothing here is instantiated, imported or evaluated; the file is checked
value by value.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from giga.atomic import write_json
from giga.errors import DatasetError
from giga.types import Intrinsics

INTRINSICS = "intrinsics.json"
CAMERA_FIX = "pass the camera with --fx --fy --cx --cy --image-width --image-height"
_FOCAL, _CENTRE, _SIZE = ("fx", "fy"), ("cx", "cy"), ("width", "height")


def write_intrinsics(run_dir: str | Path, intrinsics: Intrinsics) -> None:
    """Write ``run_dir/intrinsics.json`` (atomically, so a killed run never leaves half a file)."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    K = intrinsics
    write_json(run_dir / INTRINSICS, {"fx": float(K.fx), "fy": float(K.fy), "cx": float(K.cx), "cy": float(K.cy),
                                      "width": int(K.width), "height": int(K.height)})


def read_intrinsics(run_dir: str | Path) -> Intrinsics:
    """The checked ``run_dir/intrinsics.json``; a DatasetError of one sentence naming the file otherwise."""
    path = Path(run_dir) / INTRINSICS
    if not path.is_file():
        raise DatasetError(f"{path} is missing: this run folder was written by an older giga; {CAMERA_FIX}")
    values = _load(path)
    return Intrinsics(*(float(values[k]) for k in _FOCAL + _CENTRE), *(int(values[k]) for k in _SIZE))


def _load(path: Path) -> dict[str, Any]:
    """The JSON object of ``path`` with every camera key a valid number."""
    fix = f"repair it or {CAMERA_FIX}"
    try:
        # NaN/Infinity are not JSON; reject them at parse time rather than as a later odd value
        values = json.loads(path.read_text(encoding="utf-8"), parse_constant=_not_json)
    except (OSError, ValueError, RecursionError) as e:  # UnicodeDecodeError and JSONDecodeError are ValueErrors
        raise DatasetError(f"{path} is not valid JSON ({_reason(e)}): {fix}") from None
    if not isinstance(values, dict):
        raise DatasetError(f"{path} is not a JSON object of fx, fy, cx, cy, width, height: {fix}")
    for key in _FOCAL + _CENTRE + _SIZE:
        problem = _problem(key, values[key]) if key in values else "is missing"
        if problem:
            raise DatasetError(f"{path}: {key} {problem}: {fix}")
    return values


def _problem(key: str, value: Any) -> str | None:
    """Why ``value`` is not a valid ``key`` of the camera, or None when it is."""
    if key in _SIZE:  # bool is an int subclass: reject true/false explicitly
        ok = isinstance(value, int) and not isinstance(value, bool) and value > 0
        return None if ok else f"must be a positive whole number of pixels, got {_shown(value)}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"must be a number, got {_shown(value)}"
    try:
        number = float(value)
    except OverflowError:  # an integer too large for a float
        number = math.inf
    if not math.isfinite(number):
        return f"must be a finite number, got {_shown(value)}"
    if key in _FOCAL and number <= 0:
        return f"must be positive, got {_shown(value)}"
    return None


def _shown(value: Any) -> str:
    """``value`` for an error line: numbers as they are, anything else by its JSON type only."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        text = repr(value)
        return text if len(text) <= 24 else f"{text[:20]}..."
    return {bool: "a boolean", str: "a string", list: "a list", dict: "an object"}.get(type(value), "null")


def _reason(e: Exception) -> str:
    """A short cause for an error line (never the file's content)."""
    if isinstance(e, json.JSONDecodeError):
        return f"{e.msg} at line {e.lineno}"
    if isinstance(e, OSError):
        return e.strerror or type(e).__name__
    return "nested too deeply" if isinstance(e, RecursionError) else str(e)


def _not_json(name: str) -> None:
    raise ValueError(f"{name} is not a JSON number")
