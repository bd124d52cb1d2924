"""giga's plugin system: pluggy hooks, entry-point discovery, Hydra search paths.

Third-party packages use ``hookimpl`` and ``ComponentSpec`` from here; see ``hookspecs`` for the
hooks and ``manager`` for how plugins are found. No torch import here: ``giga --help`` stays fast.
"""

from __future__ import annotations

from dataclasses import dataclass

import pluggy

hookimpl = pluggy.HookimplMarker("giga")


@dataclass(frozen=True)
class ComponentSpec:
    """A component a plugin provides: which interface, which class, in one line what it is."""

    interface: str  # a key of giga.interfaces.INTERFACES: "tracker", "depth", ...
    target: str  # "package.module.Class", as in the config's _target_
    summary: str = ""


__all__ = ["ComponentSpec", "hookimpl"]
