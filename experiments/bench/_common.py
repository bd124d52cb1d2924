"""Shared by the benchmarks: best-of-N timing and a JSON record next to the script."""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path


def best_of(fn, repeat: int = 3) -> float:
    """The fastest of ``repeat`` wall-clock timings of ``fn()``, in seconds."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def report(name: str, figures: dict) -> None:
    """Print the figures and write them to ``results/<name>.json``."""
    record = {"benchmark": name, "machine": f"{platform.machine()} {os.cpu_count()} cpus", **figures}
    out = Path(__file__).parent / "results"
    out.mkdir(exist_ok=True)
    (out / f"{name}.json").write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps(record, indent=2))
