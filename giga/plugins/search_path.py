"""Hand the plugins' config folders to Hydra, through giga's entry points only.

Hydra's own ``hydra_plugins`` namespace discovery is fragile under some editable installs and
cannot skip a broken plugin, so giga registers one ``SearchPathPlugin`` itself before
``hydra.main`` runs (as habitat-lab does).
"""

from __future__ import annotations

from hydra.core.config_search_path import ConfigSearchPath
from hydra.core.plugins import Plugins
from hydra.plugins.search_path_plugin import SearchPathPlugin

from giga.plugins.manager import config_search_paths


class GigaSearchPath(SearchPathPlugin):
    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        # Built-in first so that giga's primary config wins; plugins follow in load order.
        for plugin, path in sorted(config_search_paths(), key=lambda e: e[0] != "builtin"):
            search_path.append(provider=f"giga-plugin:{plugin}", path=path)


def register_search_path() -> None:
    """Idempotent: Hydra keeps one registration per class. The schemas the config files start from
    are stored with it: the run's (``giga.run_settings``) and every component option's (``giga.schemas``)."""
    from giga.run_settings import register_run_schema
    from giga.schemas import register_schemas

    Plugins.instance().register(GigaSearchPath)
    register_run_schema()
    register_schemas()
