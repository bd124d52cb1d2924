"""An optional on-disk cache of depth predictions (``depth.cache=~/.cache/giga/depth``).

A sweep over trackers or maps runs the same depth network on the same frames again and again; the
cache keys each prediction by what determines it (model, weight revision, image content and the
model's input parameters) so only the first run pays for it.

Depth is kept as float32 in a compressed ``.npz``: float16 would halve the files, but its steps are
6 cm at 80 m (3 cm rounding), coarse for outdoor metric depth. Writes go to a temporary file renamed
into place, so parallel runs and interrupted ones never leave a half-written entry; an entry that
cannot be read anyway is reported, ignored and recomputed.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
import zipfile
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np

from giga.types import DepthPrediction, Intrinsics

log = logging.getLogger("giga")

#: Bumped when the stored layout changes, so old entries are never misread.
FORMAT = 1


def cache_key(model: str, revision: str, image: np.ndarray, **params) -> str:
    """A hex digest of everything a prediction depends on; ``params`` must be JSON-able."""
    meta = {"format": FORMAT, "model": model, "revision": revision, "shape": list(image.shape),
            "dtype": str(image.dtype), "params": params}
    digest = hashlib.sha256(json.dumps(meta, sort_keys=True).encode())
    digest.update(np.ascontiguousarray(image).data)
    return digest.hexdigest()


class DepthCache:
    """Predictions stored as ``<root>/<key[:2]>/<key>.npz``."""

    def __init__(self, root: str | os.PathLike):
        self.root = Path(root).expanduser()

    def path(self, key: str) -> Path:
        return self.root / key[:2] / f"{key}.npz"

    def get(self, key: str) -> DepthPrediction | None:
        """The stored prediction, or None when absent or unreadable (then it will be recomputed)."""
        path = self.path(key)
        if not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                return decode_depth(data)
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            log.warning("depth cache: ignoring unreadable %s (%s); recomputing it", path, exc)
            return None

    def put(self, key: str, pred: DepthPrediction) -> None:
        """Store ``pred`` atomically; a failed write only costs the saving."""
        path = self.path(key)
        tmp = None
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile(dir=path.parent, prefix=f".{key[:8]}", suffix=".tmp", delete=False) as f:
                tmp = f.name
                np.savez_compressed(f, **encode_depth(pred))
            os.replace(tmp, path)
        except OSError as exc:
            log.warning("depth cache: cannot write %s (%s)", path, exc)
            if tmp is not None and os.path.exists(tmp):
                os.unlink(tmp)

    def get_or_compute(self, key: str, compute: Callable[[], DepthPrediction]) -> DepthPrediction:
        pred = self.get(key)
        if pred is None:
            pred = compute()
            self.put(key, pred)
        return pred


def encode_depth(pred: DepthPrediction) -> dict[str, np.ndarray]:
    arrays = {"depth": np.asarray(pred.depth, np.float32), "is_metric": np.asarray(pred.is_metric),
              "source": np.asarray(pred.source)}
    if pred.confidence is not None:
        arrays["confidence"] = np.asarray(pred.confidence, np.float32)
    if pred.intrinsics is not None:
        k = pred.intrinsics
        arrays["intrinsics"] = np.array([k.fx, k.fy, k.cx, k.cy, k.width, k.height], np.float64)
    return arrays


def decode_depth(data) -> DepthPrediction:
    depth = data["depth"]
    if depth.ndim != 2 or depth.dtype != np.float32:
        raise ValueError(f"depth entry is {depth.dtype} {depth.shape}, not a float32 [H, W] map")
    intrinsics = None
    if "intrinsics" in data:
        fx, fy, cx, cy, w, h = data["intrinsics"].tolist()
        intrinsics = Intrinsics(fx, fy, cx, cy, int(w), int(h))
    confidence = data["confidence"] if "confidence" in data else None
    return DepthPrediction(depth=depth, is_metric=bool(data["is_metric"]), confidence=confidence,
                           intrinsics=intrinsics, source=str(data["source"]))
