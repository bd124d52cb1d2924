"""Files replaced whole or not at all.

An output is written under a temporary name beside its final one and renamed over it only once it
is complete (``os.replace`` is atomic on one file system): a run killed mid-write, or a full disk,
leaves the previous file whole rather than half of the new one.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def replacing(path: str | Path) -> Iterator[Path]:
    """A temporary path to write instead of ``path``; renamed to ``path`` when the block succeeds.

    The temporary name keeps the extension (``.tmp-map.ply``), for writers that choose the format by it.
    """
    path = Path(path)
    tmp = path.with_name(f".tmp-{path.name}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_json(path: str | Path, values: dict) -> None:
    """``values`` as indented JSON at ``path``, replaced whole or not at all."""
    with replacing(path) as tmp:
        tmp.write_text(json.dumps(values, indent=2) + "\n")
