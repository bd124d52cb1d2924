"""The torch device of a component (``auto`` takes CUDA when present, else the CPU), and the
process-wide CPU threading policy of giga's commands."""

from __future__ import annotations

import os

from giga.errors import ConfigError


def sleeping_openmp_threads() -> None:
    """Make OpenMP's idle threads sleep instead of spinning, unless the user chose otherwise.

    By default an OpenMP thread that runs out of work spins for a while, holding a core that a
    preempted sibling or another job needs: beside one busy process DISK+LightGlue took twice as
    long and a third more CPU, and passively no longer than it takes quietly (docs/benchmarks.md).
    OpenMP reads the variable once, when torch loads it, so this runs before anything imports torch.
    """
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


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
