"""The torch device of a component (``auto`` takes CUDA when present, else the CPU), and the
process-wide CPU threading policy of giga's commands."""

from __future__ import annotations

import os

from giga.errors import ConfigError

#: How idle pool threads wait in giga's commands, unless the environment says otherwise: OpenMP's
#: (torch, the CPU rasteriser) sleep at once; OpenBLAS's (numpy, SciPy, OpenCV) spin 2^18 cycles
#: instead of 2^28 (about 0.1 s), short enough to free the core between the tracker's BLAS calls,
#: long enough to stay awake between the small calls inside one factorisation.
IDLE_THREADS = {"OMP_WAIT_POLICY": "PASSIVE", "OPENBLAS_THREAD_TIMEOUT": "18"}


def sleeping_idle_threads() -> None:
    """Make the thread pools' idle threads sleep instead of spinning, unless the user chose otherwise.

    A pool thread that runs out of work spins for a while, holding a core that a preempted sibling,
    another library's pool or another job needs: beside one busy process DISK+LightGlue took twice
    as long with OpenMP's default, and SciPy's and OpenCV's OpenBLAS threads spinning between the
    tracker's calls cost it a third of its frames/s (docs/benchmarks.md). Both libraries read the
    variables once, when they load, so this runs before anything imports numpy or torch (in
    ``giga``; ``giga-render``, whose work is torch's, loads numpy with its module).
    """
    for name, value in IDLE_THREADS.items():
        os.environ.setdefault(name, value)


def resolve_device(name: str = "auto"):
    import torch

    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        device = torch.device(name)
    except (RuntimeError, TypeError) as exc:
        raise ConfigError(f"device={name!r} is not a torch device: use auto, cpu or cuda[:N]") from exc
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"device={name!r} but this machine has no CUDA: use device=auto or device=cpu")
    return device
