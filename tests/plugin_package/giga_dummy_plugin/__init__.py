"""A third-party giga plugin, as a user would write one: hooks, components, config options."""

from giga.plugins import hookimpl


@hookimpl
def giga_config_search_paths():
    return ["pkg://giga_dummy_plugin.conf"]
