"""Finding and loading plugins.

giga's built-in plugin is always registered. Installed packages are found through the entry-point
group ``giga``; each is loaded on its own inside try/except so that one broken plugin gives a
warning naming it and the CLI still works. ``GIGA_DISABLE_PLUGIN_AUTOLOAD=1`` turns discovery off
(as pytest's ``PYTEST_DISABLE_PLUGIN_AUTOLOAD``); ``GIGA_PLUGINS=a,b`` then loads just those entry
points by name.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from functools import lru_cache
from importlib.metadata import entry_points

import pluggy

from giga.plugins import hookspecs

GROUP = "giga"
DISABLE_ENV = "GIGA_DISABLE_PLUGIN_AUTOLOAD"
SELECT_ENV = "GIGA_PLUGINS"


@dataclass
class LoadedPlugins:
    """The plugin manager plus what was loaded from where, for ``giga-plugins`` and the run log."""

    manager: pluggy.PluginManager
    distributions: dict[str, str] = field(default_factory=dict)  # plugin name -> "dist version"
    failures: dict[str, str] = field(default_factory=dict)  # plugin name -> error


def _call_each(pm: pluggy.PluginManager, hook_name: str) -> list[tuple[str, list]]:
    """(plugin name, result) for each plugin implementing ``hook_name``."""
    results = []
    for impl in getattr(pm.hook, hook_name).get_hookimpls():
        name = pm.get_name(impl.plugin)
        try:
            value = impl.function()
        except Exception as exc:  # same rule as loading: warn, name the plugin, go on
            warnings.warn(f"giga plugin {name!r} failed in {hook_name}: {type(exc).__name__}: {exc}", stacklevel=2)
            continue
        if value:
            results.append((name, list(value)))
    return results


def _selected_entry_points():
    eps = list(entry_points(group=GROUP))
    if os.environ.get(DISABLE_ENV, "").strip() not in ("", "0", "false", "False"):
        wanted = {n.strip() for n in os.environ.get(SELECT_ENV, "").split(",") if n.strip()}
        eps = [ep for ep in eps if ep.name in wanted]
    return eps


@lru_cache(maxsize=1)
def load_plugins() -> LoadedPlugins:
    """Register the built-in plugin and every installed one (once per process)."""
    from giga.plugins import builtin

    pm = pluggy.PluginManager(GROUP)
    pm.add_hookspecs(hookspecs)
    pm.register(builtin, name="builtin")
    loaded = LoadedPlugins(pm, distributions={"builtin": _giga_distribution()})
    for ep in _selected_entry_points():
        dist = f"{ep.dist.name} {ep.dist.version}" if ep.dist else "unknown distribution"
        try:
            plugin = ep.load()
            pm.register(plugin, name=ep.name)
        except Exception as exc:  # a broken plugin must not brick the CLI
            loaded.failures[ep.name] = f"{type(exc).__name__}: {exc}"
            warnings.warn(
                f"giga plugin {ep.name!r} ({dist}, {ep.value}) failed to load and is skipped: "
                f"{type(exc).__name__}: {exc}",
                stacklevel=2,
            )
            continue
        loaded.distributions[ep.name] = dist
    return loaded


def _giga_distribution() -> str:
    from giga import __version__

    return f"giga-slam {__version__}"


def config_search_paths(loaded: LoadedPlugins | None = None) -> list[tuple[str, str]]:
    """(plugin name, search path entry) for every plugin config folder."""
    loaded = loaded or load_plugins()
    return [(name, path) for name, paths in _call_each(loaded.manager, "giga_config_search_paths") for path in paths]
