"""giga's plugin system: pluggy hooks, entry-point discovery, Hydra search paths.

Third-party packages use ``hookimpl`` from here; see ``hookspecs`` for the hooks and ``manager``
for how plugins are found. A component is registered by its config option alone (a YAML file in a
search path, whose ``_target_`` names the class and whose opening comment says what it is), as
giga's own are. No torch import here: ``giga --help`` stays fast.
"""

from __future__ import annotations

import pluggy

hookimpl = pluggy.HookimplMarker("giga")

__all__ = ["hookimpl"]
