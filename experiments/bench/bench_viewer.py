"""What the live viewer costs the run: the same run without a viewer and with ``viewer=viser`` and a
page connected throughout (a client that receives everything the browser would), alternated.

Each run is a fresh ``giga`` process on the embedded synthetic street (the default pipeline, first
``--frames`` frames); printed per run: wall seconds and the seconds of each stage from its
metrics.json, the viewer's redraws and the CPU seconds its drawing thread took (from giga.log), then
the ratios viewer / none of the tracking stage and of the wall time (the issue's bound: tracking no
more than 10 % slower).

    python experiments/bench/bench_viewer.py [--frames N] [--repeat R] [--viewer viewer.KEY=V ...] [giga overrides ...]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import viser
from _common import report
from websockets.sync.client import connect

GIGA = Path(sys.executable).parent / "giga"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _page(port: int, stop: threading.Event, received: list[int]) -> None:
    """A browser page: connects as soon as the server is up and takes every message until ``stop``."""
    while not stop.is_set():
        try:
            with connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None) as ws:
                while not stop.is_set():
                    try:
                        received[0] += len(ws.recv(timeout=0.2))
                    except TimeoutError:
                        continue
        except OSError:
            time.sleep(0.1)
        except Exception:  # the server went away at the run's end
            return


def run(frames: int, viewer: bool, extra: list[str], viewer_extra: list[str] = ()) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        args = [str(GIGA), f"data.end={frames}", *extra, f"hydra.run.dir={tmp}/run"]
        stop, received, page = threading.Event(), [0], None
        if viewer:
            port = _free_port()
            args += ["viewer=viser", f"viewer.port={port}", "viewer.keep_serving=false", *viewer_extra]
            page = threading.Thread(target=_page, args=(port, stop, received), daemon=True)
            page.start()
        start = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True)
        wall = time.perf_counter() - start
        stop.set()
        if page is not None:
            page.join(timeout=5)
        metrics = json.loads((Path(tmp) / "run" / "metrics.json").read_text())
        drawing = re.search(r"viewer: (\d+) redraws, ([\d.]+) s of CPU", (Path(tmp) / "run" / "giga.log").read_text())
    return {"wall_s": round(wall, 2), "stage_s": metrics["stage_s"], "page_bytes": received[0],
            "viewer_redraws": int(drawing[1]) if drawing else 0, "viewer_cpu_s": float(drawing[2]) if drawing else 0.0,
            "ate_rmse_m": metrics.get("ate_rmse_m"), "psnr": metrics.get("psnr")}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=40)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--viewer", nargs="*", default=[], help="overrides of the viewer's settings")
    args, extra = parser.parse_known_args()
    figures = {"frames": args.frames, "overrides": extra, "viewer_overrides": args.viewer,
               "load_average_at_start": os.getloadavg()[0], "runs": []}
    for _ in range(args.repeat):
        for viewer in (False, True):
            figures["runs"].append({"viewer": viewer, **run(args.frames, viewer, extra, args.viewer)})
            print(figures["runs"][-1], flush=True)

    def total(viewer: bool, key: str) -> float:
        runs = [r for r in figures["runs"] if r["viewer"] == viewer]
        return sum(r["wall_s"] if key == "wall" else r["stage_s"].get(key, 0.0) for r in runs)

    for key in ("tracking", "mapping", "wall"):
        figures[f"{key}_ratio"] = round(total(True, key) / total(False, key), 3)
    figures["load_average_at_end"] = os.getloadavg()[0]
    report("viewer", figures)


if __name__ == "__main__":
    main()
