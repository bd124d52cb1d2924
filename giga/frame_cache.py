"""An on-disk cache of what a model computes from one frame, shared by the runs of a sweep.

A sweep over trackers, maps or thresholds runs the same depth network and the same feature network
on the same frames again and again (``depth.cache=DIR``, ``tracker.features.cache=DIR``). An entry is
keyed by everything that determines it (model, weights, image content, the model's input
parameters), so only the first run pays. Entries are compressed ``.npz`` files of plain arrays,
written to a temporary file and renamed into place: runs in parallel (``hydra/launcher=joblib``,
a cluster's jobs on one file system) and interrupted ones never leave a half-written entry, and one
that cannot be read anyway is reported, ignored and recomputed.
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
from typing import Generic, TypeVar

import numpy as np

log = logging.getLogger("giga")

#: Bumped when the stored layout changes, so old entries are never misread.
FORMAT = 1

T = TypeVar("T")


def cache_key(model: str, revision: str, image: np.ndarray, **params) -> str:
    """A hex digest of everything a result depends on; ``params`` must be JSON-able."""
    meta = {"format": FORMAT, "model": model, "revision": revision, "shape": list(image.shape),
            "dtype": str(image.dtype), "params": params}
    digest = hashlib.sha256(json.dumps(meta, sort_keys=True).encode())
    digest.update(np.ascontiguousarray(image).data)
    return digest.hexdigest()


def file_digest(path: str | os.PathLike) -> str:
    """The SHA-256 of a weights file: the revision of the model it holds."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()[:16]


class FrameCache(Generic[T]):
    """Results stored as ``<root>/<key[:2]>/<key>.npz``, through ``encode`` (result -> arrays) and
    ``decode`` (the stored arrays -> result; raises ValueError or KeyError on a malformed entry)."""

    def __init__(self, root: str | os.PathLike, what: str, encode: Callable[[T], dict[str, np.ndarray]],
                 decode: Callable[..., T]):
        self.root, self.what = Path(root).expanduser(), what
        self._encode, self._decode = encode, decode

    def path(self, key: str) -> Path:
        return self.root / key[:2] / f"{key}.npz"

    def get(self, key: str) -> T | None:
        """The stored result, or None when absent or unreadable (then it will be recomputed)."""
        path = self.path(key)
        if not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                return self._decode(data)
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            log.warning("%s cache: ignoring unreadable %s (%s); recomputing it", self.what, path, exc)
            return None

    def put(self, key: str, result: T) -> None:
        """Store ``result`` atomically; a failed write only costs the saving."""
        path = self.path(key)
        tmp = None
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile(dir=path.parent, prefix=f".{key[:8]}", suffix=".tmp", delete=False) as f:
                tmp = f.name
                np.savez_compressed(f, **self._encode(result))
            os.replace(tmp, path)
        except OSError as exc:
            log.warning("%s cache: cannot write %s (%s)", self.what, path, exc)
            if tmp is not None and os.path.exists(tmp):
                os.unlink(tmp)

    def get_or_compute(self, key: str, compute: Callable[[], T]) -> T:
        result = self.get(key)
        if result is None:
            result = compute()
            self.put(key, result)
        return result
