"""Every hook a giga plugin can implement, in one module.

A plugin is a module (or object) registered under the entry-point group ``giga`` of its package::

    [project.entry-points.giga]
    my_plugin = "my_package.giga_plugin"

and implements any of these hooks with ``@giga.plugins.hookimpl``. giga's own components are
registered by ``giga.plugins.builtin`` through the same hooks.
"""

from __future__ import annotations

import pluggy

hookspec = pluggy.HookspecMarker("giga")


@hookspec
def giga_config_search_paths() -> list[str]:
    """Return Hydra config search path entries (``pkg://my_package.conf`` or ``file:///abs``).

    Each entry is a folder laid out like giga's ``conf/``: ``tracker/NAME.yaml`` adds the option
    ``tracker=NAME``, ``experiment/NAME.yaml`` adds ``+experiment=NAME``, and so on. Entries are
    searched after giga's own configs, in plugin load order. These options are the registry of
    components: ``giga-plugins`` lists them (with each file's opening comment as its summary) and
    giga's contract tests run on every one.
    """
