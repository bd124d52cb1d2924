"""The optimisation loop both maps share: decode, render, loss, one guarded Adam step.

A map supplies ``decode(view) -> Decoded`` (the Gaussians seen from the view and the parameter rows
they came from) and ``loss(out, view, decoded)``; the loop sums the views' losses, steps only the
rows that were seen and counts steps refused for being non-finite (``ParamSet.step`` leaves
parameters and Adam state as they were).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import torch

from giga.heartbeat import Heartbeat
from giga.interfaces import Renderer
from giga.map.params import ParamSet
from giga.map.views import View
from giga.types import Gaussians, RenderOutput


@dataclass
class Decoded:
    gaussians: Gaussians
    rows: dict[str, torch.Tensor]  # row space -> int64 indices of the ParamSet rows a step may change


@contextlib.contextmanager
def torch_threads(n: int | None) -> Iterator[None]:
    """torch's (and the CPU rasteriser's OpenMP) thread count set to ``n`` inside, restored after;
    None leaves it. On a CPU shared with other work a second thread that is preempted stalls every
    parallel op, and one thread is faster (measured in docs/benchmarks.md)."""
    if n is None:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(before)


def _union(rows: list[dict[str, torch.Tensor]]) -> dict[str, torch.Tensor]:
    spaces = {s for r in rows for s in r}
    return {s: torch.unique(torch.cat([r[s] for r in rows if s in r])) for s in spaces}


def fit(
    views_for: Callable[[int], Sequence[View]],
    decode: Callable[[View], Decoded],
    loss: Callable[[RenderOutput, View, Decoded], tuple[torch.Tensor, dict[str, float]]],
    renderer: Renderer,
    params: ParamSet,
    iterations: int,
    before_step: Callable[[], None] | None = None,
    progress: str | None = None,
) -> dict[str, float | int]:
    """Run ``iterations`` steps over ``views_for(i)``; returns loss and PSNR of the first and last
    step (means over their views), steps rolled back and seconds per step. With ``progress`` (a
    name), a line every half minute says how far it is (``giga.heartbeat``)."""
    history: list[dict[str, float]] = []
    rolled_back = 0
    start = time.perf_counter()
    heartbeat = Heartbeat(progress, iterations) if progress else None
    for i in range(iterations):
        if heartbeat is not None:
            heartbeat.tick(i)
        if before_step is not None:
            before_step()
        params.zero_grad()
        total, used, figures = None, [], []
        for view in views_for(i):
            decoded = decode(view)
            if len(decoded.gaussians) == 0:
                continue
            out = renderer.render(decoded.gaussians, view.camera)
            value, terms = loss(out, view, decoded)
            total = value if total is None else total + value
            used.append(decoded.rows)
            figures.append((float(value.detach()), terms["psnr"]))
        if total is None:
            continue  # nothing of the map is seen from these views
        (total / len(used)).backward()
        if not params.step(_union(used)):
            rolled_back += 1
        history.append({"loss": sum(f[0] for f in figures) / len(figures),
                        "psnr": sum(f[1] for f in figures) / len(figures)})
    first, last = (history[0], history[-1]) if history else ({}, {})
    return {
        "loss_first": first.get("loss"), "loss": last.get("loss"),
        "psnr_first": first.get("psnr"), "psnr": last.get("psnr"),
        "iterations": len(history), "rolled_back": rolled_back,
        "s_per_iteration": (time.perf_counter() - start) / len(history) if history else None,
    }
