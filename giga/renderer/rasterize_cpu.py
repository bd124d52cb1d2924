"""The native CPU rasteriser: C++/OpenMP kernels (``csrc/``) behind a ``torch.autograd.Function``.

Same math as ``giga.renderer.rasterize_torch`` (the tests hold it to that), tile-based like gsplat:
per-Gaussian projection, 16x16 tiles with depth-sorted lists, front-to-back compositing that keeps
each pixel's final transmittance and last contributor, and a back-to-front backward. Float32 (and
float64, for gradcheck) tensors on the CPU.

The extension is compiled on first use, never at import: once per source or flag change, cached
in torch's extensions folder (``TORCH_EXTENSIONS_DIR``, default ``~/.cache/torch_extensions``).
"""

from __future__ import annotations

import functools
import hashlib
import logging
import os
import platform
import shutil
import sys
from pathlib import Path

import torch

from giga.errors import ComponentUnavailable
from giga.renderer.inputs import EPS2D, NEAR_PLANE, View, check_inputs

log = logging.getLogger(__name__)

CSRC = Path(__file__).parent / "csrc"
SOURCES = ("bindings.cpp", "project.cpp", "composite.cpp")
CFLAGS = ("-O3", "-fopenmp", "-march=native")


def _put_environment_scripts_on_path() -> None:
    """The ``ninja`` PyPI package installs its binary beside this Python; torch looks it up on PATH,
    which lacks that folder when the environment is not activated (``.venv/bin/python -m pytest``)."""
    scripts = os.path.dirname(sys.executable)
    if scripts not in os.environ.get("PATH", "").split(os.pathsep):
        os.environ["PATH"] = scripts + os.pathsep + os.environ.get("PATH", "")


def build_problem() -> str | None:
    """Why the extension cannot be built here (no C++ compiler, no ninja), or None."""
    _put_environment_scripts_on_path()
    compiler = os.environ.get("CXX", "c++")
    if shutil.which(compiler) is None:
        return f"the CPU rasteriser needs a C++ compiler ({compiler!r} not found): install g++ or set CXX"
    from torch.utils.cpp_extension import is_ninja_available

    if not is_ninja_available():
        return "the CPU rasteriser needs ninja to build its C++ extension: pip install ninja"
    return None


def cpu_tag() -> str:
    """A short hash of this CPU's instruction-set flags: the build is ``-march=native``, so a cached
    build must never be loaded on another kind of CPU (a shared home directory)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
        flags = next(line for line in text.splitlines() if line.startswith("flags"))
    except (OSError, StopIteration):
        flags = platform.machine()
    return hashlib.sha1(flags.encode()).hexdigest()[:8]


@functools.cache
def extension():
    """The compiled extension module (built on the first call of the process, else loaded from cache)."""
    problem = build_problem()
    if problem:
        raise ComponentUnavailable(problem, fallback="torch")
    from torch.utils.cpp_extension import load

    log.info("loading giga's CPU rasteriser (compiled once, about a minute, then cached)")
    return load(name=f"giga_rasterize_cpu_{cpu_tag()}", sources=[str(CSRC / s) for s in SOURCES],
                extra_cflags=list(CFLAGS), extra_ldflags=["-fopenmp"], verbose=False)


class _Rasterize(torch.autograd.Function):
    """Forward and backward kernels; the forward's state (tile lists, final T, ...) is saved for backward."""

    @staticmethod
    def forward(ctx, means, quats, scales, opacities, colors, viewmat, background, view: View):
        camera = (view.fx, view.fy, view.cx, view.cy, view.width, view.height, NEAR_PLANE, EPS2D)
        inputs = (means, quats, scales, opacities, colors, viewmat, background)
        color, depth, alpha, *state = extension().forward(*inputs, *camera)
        ctx.camera = camera
        ctx.save_for_backward(*inputs, *state)
        return color, depth, alpha

    @staticmethod
    def backward(ctx, g_color, g_depth, g_alpha):
        saved = ctx.saved_tensors
        grads = extension().backward(*saved[:7], *ctx.camera, *saved[7:], g_color, g_depth, g_alpha)
        return (*grads, None, None, None)


def rasterize_cpu(
    means: torch.Tensor,  # [N, 3] world
    quats: torch.Tensor,  # [N, 4] (w, x, y, z), normalised here
    scales: torch.Tensor,  # [N, 3] metres
    opacities: torch.Tensor,  # [N] in (0, 1]
    colors: torch.Tensor,  # [N, 3]
    world_T_cam,  # [4, 4] numpy or torch; no gradient flows to it
    K,  # [3, 3] pinhole camera matrix
    width: int,
    height: int,
    background=(0.0, 0.0, 0.0),  # [3]
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Render colour [H, W, 3], depth [H, W] (alpha-weighted z) and alpha [H, W] on the CPU."""
    view, bg = check_inputs(means, quats, scales, opacities, colors, world_T_cam, K, width, height, background)
    if means.device.type != "cpu":
        raise ValueError(f"rasterize_cpu needs CPU tensors, got means on {means.device}")
    if means.dtype not in (torch.float32, torch.float64):
        raise ValueError(f"rasterize_cpu needs float32 or float64 tensors, got {means.dtype}")
    viewmat = torch.as_tensor(view.viewmat, dtype=means.dtype)
    tensors = (t.contiguous() for t in (means, quats, scales, opacities, colors))
    return _Rasterize.apply(*tensors, viewmat, bg.contiguous(), view)
